import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import lc_env
from lc_env.env import LaneChangeEnv
from lc_env.profiles import PROFILE_LIMITS
from lc_env.scenarios.synthetic import sample_synthetic, synthetic_scenarios_for_seeds
from planner.oracle import optimal_sx_with_feasibility


def _env(**kw):
    return LaneChangeEnv(traffic="synthetic", **kw)


def _no_warnings(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn()
    assert [str(w.message) for w in caught] == []


@pytest.mark.slow
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_gymnasium_check_env_passes_without_warnings(render_mode):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("LaneChange-v0", traffic="synthetic", render_mode=render_mode).unwrapped
    _no_warnings(lambda: check_env(env))


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("LaneChange-v0", traffic="synthetic").unwrapped
    _no_warnings(lambda: check_env(env, warn=True))


def test_step_types_and_info():
    env = _env(profile="comfort")
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs.shape == (3,) and env.observation_space.contains(obs)
    assert info["source"] == "synthetic" and isinstance(info["resamples"], int)
    obs2, r, terminated, truncated, info = env.step(np.array([0.25], dtype=np.float32))
    assert type(r) is float and terminated is True and truncated is False
    np.testing.assert_array_equal(obs, obs2)
    for key in (
        "sx",
        "duration",
        "peak_lateral_accel",
        "lateral_jerk",
        "meets_limit",
        "comfort",
        "mobility",
        "collision",
        "min_gap",
        "min_ttc",
        "sx_star",
        "regret",
    ):
        assert key in info, key
    sc = env.scenario
    assert info["sx"] == pytest.approx(sc.sx_min + 0.625 * (sc.sx_max - sc.sx_min))
    assert info["duration"] == pytest.approx(info["sx"] / sc.speed)
    assert info["collision"] is False and info["safety_check"] == "none"


def test_sx_star_action_gets_the_best_reward_and_zero_regret():
    env = _env(profile="baseline")
    for seed in range(20):
        env.reset(seed=seed)
        sc = env.scenario
        star, _ = optimal_sx_with_feasibility(sc.speed, sc.sx_min, sc.sx_max, env.a_lim)
        a = 2 * (float(star) - sc.sx_min) / (sc.sx_max - sc.sx_min) - 1
        _, r_star, *_, info = env.step(np.array([a], dtype=np.float32))
        assert info["sx_star"] == pytest.approx(float(star))
        assert info["regret"] == pytest.approx(0.0, abs=1e-5)  # float32 action rounding
        for other in (-1.0, -0.3, 0.4, 1.0):
            env.reset(seed=seed)
            _, r, *_ = env.step(np.array([other], dtype=np.float32))
            assert r <= r_star + 1e-5


def test_seeded_reset_is_reproducible_and_matches_the_sampler():
    env = _env()
    a, _ = env.reset(seed=123)
    b, _ = _env().reset(seed=123)
    np.testing.assert_array_equal(a, b)
    c, _ = env.reset(seed=124)
    assert not np.array_equal(a, c)
    # The comparison study reproduces reset(seed=s) from the sampler alone.
    ref = synthetic_scenarios_for_seeds([123, 124])
    np.testing.assert_array_equal(ref.astype(np.float32), np.stack([a, c]))
    sc = sample_synthetic(np.random.default_rng(123))
    env.reset(seed=123)
    assert (sc.speed, sc.sx_min, sc.sx_max) == (
        env.scenario.speed,
        env.scenario.sx_min,
        env.scenario.sx_max,
    )


def test_seeded_reset_is_reproducible_in_another_process():
    code = (
        "import gymnasium as gym;"
        "env = gym.make('lc_env:LaneChange-v0', traffic='synthetic');"
        "print(env.reset(seed=77)[0].tobytes().hex())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    local = _env().reset(seed=77)[0].tobytes().hex()
    assert out.stdout.strip() == local


def test_synthetic_distribution_follows_design():
    rng = np.random.default_rng(0)
    scs = [sample_synthetic(rng) for _ in range(3000)]
    v = np.array([s.speed for s in scs]) * 3.6
    lo = np.array([s.sx_min for s in scs])
    hi = np.array([s.sx_max for s in scs])
    assert v.min() >= 20 and v.max() <= 120 and (lo >= 5).all() and (hi <= 250).all()
    assert (lo < hi).all()
    # Kept only if 0.30 g can be met inside the range; some draws were rejected.
    _, ok = optimal_sx_with_feasibility(v / 3.6, lo, hi, PROFILE_LIMITS["mobility"])
    assert ok.all()
    assert sum(s.resamples for s in scs) > 0
    assert abs(np.mean(v) - 70) < 5  # slightly below 70: fast scenarios are rejected more


@pytest.mark.parametrize("bad", [[np.nan], [np.inf], [-np.inf]])
def test_nan_inf_actions_raise(bad):
    env = _env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array(bad, dtype=np.float32))


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((1, 1)), np.float32(0.0), [], "a"])
def test_wrong_shape_or_type_actions_raise(bad):
    env = _env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_range_actions_are_clipped():
    env = _env()
    env.reset(seed=5)
    sc = env.scenario
    _, _, _, _, info = env.step(np.array([7.0], dtype=np.float32))
    assert info["sx"] == sc.sx_max and info["action"] == 1.0
    env.reset(seed=5)
    _, _, _, _, info = env.step(np.array([-3.0], dtype=np.float32))
    assert info["sx"] == sc.sx_min and info["action"] == -1.0


def test_step_before_reset_and_after_the_end_raise():
    env = _env()
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(1, dtype=np.float32))
    with pytest.raises(gym.error.ResetNeeded, match="episode has ended"):
        env.step(np.zeros(1, dtype=np.float32))


@pytest.mark.parametrize(
    ("kw", "listed"),
    [
        ({"traffic": "city"}, "'highway', 'synthetic'"),
        ({"safety_check": "guess"}, "'predict', 'simulate'"),
        ({"render_mode": "ansi"}, "'human', 'rgb_array'"),
        ({"profile": "sporty"}, "baseline, comfort, mobility"),
    ],
)
def test_unknown_keyword_values_list_the_valid_ones(kw, listed):
    with pytest.raises(ValueError, match=listed):
        LaneChangeEnv(**{"traffic": "synthetic", **kw})


@pytest.mark.parametrize(
    "kw", [{"lane_width": 0.0}, {"lane_width": float("nan")}, {"profile": -1.0}]
)
def test_bad_numeric_keywords_raise(kw):
    with pytest.raises(ValueError):
        _env(**kw)


def test_custom_profile_limit():
    env = _env(profile=2.0)
    assert env.a_lim == 2.0
    _, info = env.reset(seed=0)
    assert info["a_lim"] == 2.0


def test_given_scenario_via_options():
    env = _env(profile="comfort")
    obs, info = env.reset(options={"scenario": [97.4 / 3.6, 67.66, 239.04]})
    assert info["source"] == "given"
    assert info["sx_star"] == pytest.approx(228.54, abs=0.01)  # README representative case
    with pytest.raises(ValueError, match="sx_min must be < sx_max"):
        env.reset(options={"scenario": [20.0, 100.0, 50.0]})
    with pytest.raises(ValueError, match="outside the observation bounds"):
        env.reset(options={"scenario": [50.0, 10.0, 50.0]})
    with pytest.raises(ValueError, match="shape"):
        env.reset(options={"scenario": [20.0, 10.0]})


def test_registration_is_idempotent_and_works_without_import():
    lc_env.register_envs()
    lc_env.register_envs()
    assert "LaneChange-v0" in gym.registry
    # The default task is synthetic traffic: it needs no highway-env.
    code = (
        "import sys, gymnasium as gym;"
        "env = gym.make('lc_env:LaneChange-v0');"
        "obs, info = env.reset(seed=0);"
        "print(obs.shape, info['source'], 'highway_env' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(3,) synthetic False"


def test_synthetic_traffic_and_the_si_observation_are_the_defaults():
    env = LaneChangeEnv()
    obs, info = env.reset(seed=3)
    assert env.traffic == "synthetic" and env.observation == "si" and info["source"] == "synthetic"
    np.testing.assert_array_equal(obs, _env().reset(seed=3)[0])
    assert gym.make("LaneChange-v0").unwrapped.traffic == "synthetic"


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs(mode):
    envs = gym.make_vec("LaneChange-v0", num_envs=2, vectorization_mode=mode, traffic="synthetic")
    try:
        obs, info = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 3) and obs.dtype == np.float32
        np.testing.assert_array_equal(obs[0], _env().reset(seed=1)[0])
        obs, r, term, trunc, info = envs.step(np.zeros((2, 1), dtype=np.float32))
        assert r.shape == (2,) and term.all() and not trunc.any()
        assert info["duration"].shape == (2,)
    finally:
        envs.close()


@pytest.mark.slow
def test_rgb_array_render_of_the_plan():
    env = _env(render_mode="rgb_array")
    env.reset(seed=0)
    before = env.render()
    env.step(np.zeros(1, dtype=np.float32))
    after = env.render()
    assert before.ndim == 3 and before.shape[2] == 3 and before.dtype == np.uint8
    assert before.shape == after.shape and not np.array_equal(before, after)  # the plan is drawn
    env.close()


def test_render_without_mode_warns_and_returns_none():
    env = _env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_unknown_reset_options_are_refused_listing_the_valid_ones():
    env = _env()
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) 'foo'.*valid: 'scenario'"):
        env.reset(options={"foo": 1})
    with pytest.raises(ValueError, match="'scenarios'"):  # a typo no longer falls back silently
        env.reset(seed=0, options={"scenarios": [20.0, 10.0, 100.0]})
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(options=[("scenario", [20.0, 10.0, 100.0])])
    _, info = env.reset(seed=0, options={})  # an empty dict is what vector envs pass
    assert info["source"] == "synthetic"


@pytest.mark.parametrize("flag", [True, False, np.True_, np.array(True)])
def test_bool_profiles_are_refused(flag):
    from lc_env.profiles import profile_limit

    with pytest.raises(ValueError, match="bool"):
        profile_limit(flag)
    with pytest.raises(ValueError, match="bool"):
        gym.make("LaneChange-v0", traffic="synthetic", profile=flag)
