"""Plain-mapping configs, JSON specs, scaled observations, highway-env's info names, and copies
of a rendered environment."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.observation import observation_to_si, to_observation
from lc_env.scoring import RewardConfig


def _episode(env, seed=5, action=-1.0, scenario=None):
    # a = -1: the shortest lane change; with ``scenario`` (given) it exceeds the limit, so the
    # reward's weights count.
    obs, info = env.reset(seed=seed, options=None if scenario is None else {"scenario": scenario})
    out = env.step(np.array([action], dtype=np.float32))
    return obs, info, out[1], out[4]


def test_a_dict_config_gives_the_same_episode_as_the_typed_one():
    typed = gym.make("lc_env:LaneChange-v0", traffic="synthetic",
                     reward_config=RewardConfig(excess_weight=4.0, collision_penalty=10.0))  # fmt: skip
    plain = gym.make("lc_env:LaneChange-v0", traffic="synthetic",
                     reward_config={"excess_weight": 4.0, "collision_penalty": 10.0})  # fmt: skip
    assert typed.unwrapped.reward_config == plain.unwrapped.reward_config
    a, b = _episode(typed), _episode(plain)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[2] == b[2] and a[3] == b[3]
    hard = [30.0, 10.0, 200.0]
    default = gym.make("lc_env:LaneChange-v0", traffic="synthetic")
    assert _episode(default, scenario=hard)[2] != _episode(plain, scenario=hard)[2]


@pytest.mark.parametrize("typed", [True, False])
def test_spec_survives_a_json_round_trip(typed):
    cfg = RewardConfig(excess_weight=3.0) if typed else {"excess_weight": 3.0}
    env = gym.make(
        "lc_env:LaneChange-v0", traffic="synthetic", profile="comfort", reward_config=cfg
    )
    text = env.spec.to_json()
    again = gym.make(EnvSpec.from_json(text))
    assert again.unwrapped.reward_config == RewardConfig(excess_weight=3.0)
    a, b = _episode(env), _episode(again)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[2] == b[2] and a[3] == b[3]


@pytest.mark.slow
def test_highway_configs_take_mappings_and_the_spec_round_trips():
    kw = {"traffic": "highway", "highway_config": {"vehicles_ahead": [1, 1], "warmup_time": 1.0},
          "gap_acceptance": {"min_gap": 3.0}}  # fmt: skip
    env = gym.make("lc_env:LaneChange-v0", **kw)
    assert env.unwrapped.gap_acceptance.min_gap == 3.0
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    a, b = _episode(env), _episode(again)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[2] == b[2]


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (
            {"reward_config": {"collision": 1.0}},
            r"reward_config: unknown key\(s\) 'collision' for RewardConfig; valid: excess_weight, collision_penalty",
        ),
        ({"reward_config": {"excess_weight": 0.1}}, "reward_config: excess_weight must be >= 0.5"),
        ({"reward_config": 3}, "reward_config must be a RewardConfig or a mapping of its fields"),
        ({"gap_acceptance": {"gap": 1}}, r"gap_acceptance: unknown key\(s\) 'gap'"),
    ],
)
def test_bad_configs_are_refused_naming_the_valid_keys(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        gym.make("lc_env:LaneChange-v0", traffic="synthetic", **kwargs)


def test_scaled_observation_and_predict_on_either_observation():
    from planner.catalog import load_pretrained

    env = gym.make("lc_env:LaneChange-v0", traffic="synthetic", observation="scaled")
    space = env.observation_space
    assert (space.low == -1).all() and (space.high == 1).all()
    obs, _ = env.reset(seed=2)
    assert space.contains(obs)
    X = env.unwrapped.scenario
    si = np.array([X.speed, X.sx_min, X.sx_max])
    np.testing.assert_array_equal(obs, to_observation(si, "scaled"))
    np.testing.assert_allclose(observation_to_si(obs)[0], si, rtol=1e-6)
    planner = load_pretrained("planner-pcomf")
    a_si, _ = planner.predict(si.astype(np.float32))
    a_scaled, _ = planner.predict(obs)
    np.testing.assert_allclose(a_scaled, a_si, atol=1e-4)
    with pytest.raises(ValueError, match="mixes scaled rows"):
        planner.predict(np.vstack([obs, si.astype(np.float32)]))


def test_info_carries_highway_env_names():
    env = gym.make("lc_env:LaneChange-v0", traffic="synthetic")
    _, info = env.reset(seed=0)
    assert info["crashed"] is False and info["speed"] == env.unwrapped.scenario.speed
    _, _, _, _, step_info = env.step(np.zeros(1, np.float32))
    assert step_info["crashed"] == step_info["collision"] and step_info["speed"] > 0


@pytest.mark.parametrize("traffic", ["synthetic", pytest.param("highway", marks=pytest.mark.slow)])
def test_deepcopy_and_pickle_after_render(traffic):
    env = gym.make("lc_env:LaneChange-v0", traffic=traffic, render_mode="rgb_array").unwrapped
    env.reset(seed=1)
    env.step(np.zeros(1, np.float32))
    frame = env.render()
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        assert clone.scenario.speed == env.scenario.speed
        np.testing.assert_array_equal(clone.render(), frame)


def test_planner_configs_take_mappings_too():
    from planner.personalization.options import PersonalizeConfig, ReadOptions
    from planner.training import GateConfig, TrainConfig
    from planner.training.gate import fit_gate

    rng = np.random.default_rng(0)
    X = np.column_stack(
        [rng.uniform(10, 30, 40), rng.uniform(10, 40, 40), rng.uniform(60, 200, 40)]
    )
    y = X[:, 2] - 1.0
    rows = (X, y, y + 5.0, y + rng.normal(0, 3, 40))
    typed = fit_gate(rows, rows, GateConfig(tau_step=0.1))
    plain = fit_gate(rows, rows, {"tau_step": 0.1})
    assert typed.tau == plain.tau and np.array_equal(typed.taus, plain.taus)
    with pytest.raises(ValueError, match=r"config: unknown key\(s\) 'step' for GateConfig"):
        fit_gate(rows, rows, {"step": 0.1})
    from_mapping = PersonalizeConfig().train_config({"max_epochs": 7})
    assert isinstance(from_mapping, TrainConfig) and from_mapping.max_epochs == 7
    reading = ReadOptions(data_format="highd", extraction={"out_of_range": "reject"})
    assert reading.extraction.out_of_range == "reject"
