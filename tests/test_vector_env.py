"""The native vector env (``vectorization_mode="vector_entry_point"``) and its SB3 adapter."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.env import LaneChangeEnv
from lc_env.vector import LaneChangeVectorEnv


def _vec(n, **kw):
    kw.setdefault("traffic", "synthetic")
    return gym.make_vec(
        "lc_env:LaneChange-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw
    )


def test_make_vec_gives_the_native_env_with_batched_spaces():
    venv = _vec(6, profile="comfort")
    assert isinstance(venv, LaneChangeVectorEnv) and venv.num_envs == 6
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP  # as SyncVectorEnv's
    default = gym.make_vec("LaneChange-v0", num_envs=2)  # no mode, no traffic: the native env
    assert isinstance(default, LaneChangeVectorEnv) and default.traffic == "synthetic"
    single = LaneChangeEnv(traffic="synthetic")
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, 6)
    assert venv.action_space == batch_space(single.action_space, 6)
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    assert venv.spec.id == "LaneChange-v0" and venv.spec.kwargs["num_envs"] == 6
    assert info["_sx_star"].all() and info["sx_star"].shape == (6,)


@pytest.mark.parametrize("observation", ["si", "scaled"])
def test_same_seed_same_episodes_as_single_envs_under_the_seed_plus_i_rule(observation):
    kw = {"traffic": "synthetic", "profile": "comfort", "observation": observation,
          "reward_config": {"excess_weight": 3.0}}  # fmt: skip
    n = 5
    venv = _vec(n, autoreset_mode="SAME_STEP", **{k: v for k, v in kw.items() if k != "traffic"})
    singles = [gym.make("lc_env:LaneChange-v0", **kw).unwrapped for _ in range(n)]
    obs, info = venv.reset(seed=11)
    first = [e.reset(seed=11 + i) for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.array([o for o, _ in first]))
    for key in first[0][1]:
        assert [i[key] for _, i in first] == list(info[key]), key
    rng = np.random.default_rng(0)
    for _ in range(60):
        actions = rng.uniform(-1.3, 1.3, (n, 1)).astype(np.float32)
        obs, reward, term, trunc, info = venv.step(actions)
        assert term.all() and not trunc.any() and info["_final_info"].all()
        for i, env in enumerate(singles):
            o_i, r_i, *_, step_info = env.step(actions[i])
            np.testing.assert_array_equal(info["final_obs"][i], o_i)
            assert math.isclose(reward[i], r_i, rel_tol=1e-12)
            final = {k: v for k, v in info["final_info"].items() if not k.startswith("_")}
            assert set(final) == set(step_info)
            for key, value in step_info.items():
                got = final[key][i]
                assert got == value or math.isclose(got, value, rel_tol=1e-12), key
            np.testing.assert_array_equal(obs[i], env.reset()[0])  # the next unseeded reset


def test_vector_spec_survives_a_json_round_trip():
    from gymnasium.envs.registration import EnvSpec

    from lc_env.scoring import RewardConfig

    venv = _vec(3, reward_config=RewardConfig(excess_weight=3.0),
                autoreset_mode=AutoresetMode.SAME_STEP)  # fmt: skip
    spec = EnvSpec.from_json(venv.spec.to_json())
    assert spec.kwargs["reward_config"] == {"excess_weight": 3.0, "collision_penalty": 50.0}
    assert spec.kwargs["num_envs"] == 3 and spec.kwargs["autoreset_mode"] == "SAME_STEP"
    again = gym.make_vec(spec)
    assert isinstance(again, LaneChangeVectorEnv) and again.num_envs == 3
    assert again.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP


def test_seeding_is_reproducible_and_takes_a_seed_list():
    a, b = _vec(4), _vec(4)
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=[3, 4, 5, 6])[0])
    acts = np.zeros((4, 1), np.float32)
    for _ in range(5):
        np.testing.assert_array_equal(a.step(acts)[0], b.step(acts)[0])
    fresh1, fresh2 = a.reset()[0], a.reset()[0]
    assert not np.array_equal(fresh1, fresh2)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"traffic": "highway"}, "vectorization_mode='sync'"),
        ({"render_mode": "rgb_array"}, "render_mode must be None"),
        ({"reward_config": {"penalty": 1}}, "unknown key\\(s\\) 'penalty'.*valid: excess_weight"),
        ({"observation": "raw"}, "observation"),
    ],
)
def test_bad_arguments_are_refused(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        _vec(2, **kwargs)


def test_bad_actions_and_order_are_refused():
    venv = _vec(3)
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((3, 1)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 1\)"):
        venv.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="actions must be finite"):
        venv.step(np.array([[0.0], [np.nan], [0.0]]))
    with pytest.raises(ValueError, match="no reset option but 'reset_mask'"):
        venv.reset(options={"scenario": [20.0, 10.0, 100.0]})


def test_gymnasium_vector_wrappers_work_on_it():
    # Every mode and the other wrappers: tests/test_vector_autoreset.py.
    from gymnasium.wrappers.vector import DictInfoToList, RecordEpisodeStatistics

    venv = RecordEpisodeStatistics(_vec(4, autoreset_mode=AutoresetMode.SAME_STEP))
    venv.reset(seed=0)
    _, reward, *_, info = venv.step(np.zeros((4, 1), np.float32))
    np.testing.assert_allclose(info["episode"]["r"], reward)
    assert (info["episode"]["l"] == 1).all()
    listed = DictInfoToList(_vec(2, autoreset_mode=AutoresetMode.SAME_STEP))
    listed.reset(seed=0)
    infos = listed.step(np.zeros((2, 1), np.float32))[-1]
    assert len(infos) == 2 and "sx" in infos[0]["final_info"]


def test_sb3_adapter_trains_a_tiny_ppo_with_episode_statistics():
    from stable_baselines3 import PPO

    from planner.agents.envs import make_training_env

    venv = make_training_env(16, 0, {"profile": "comfort", "observation": "scaled"}, "native")
    obs = venv.reset()
    assert obs.shape == (16, 3) and np.abs(obs).max() <= 1.0
    _, rewards, dones, infos = venv.step(np.zeros((16, 1), np.float32))
    assert dones.all() and len(infos) == 16
    assert infos[0]["episode"]["l"] == 1 and math.isclose(
        infos[0]["episode"]["r"], rewards[0], rel_tol=1e-6
    )
    assert "terminal_observation" in infos[0] and "sx" in infos[0]
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
