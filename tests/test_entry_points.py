"""One task whatever the entry point: the first 100 episodes (observations, rewards for a fixed
action sequence, ``info["source"]``) of ``gym.make``, ``gym.make_vec`` in every vectorization
and autoreset mode, ``lc-planner train-agent``'s environments, the shipped RL Zoo modules (as
rl_zoo3 builds their environments, ``--env-kwargs`` included) and the study, against
``LaneChangeEnv`` under the seed rule: sub-environment i is ``reset(seed=s + i)``, then its
unseeded resets."""

from __future__ import annotations

import importlib
import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.actions import action_to_sx
from lc_env.env import LaneChangeEnv
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from lc_env.scoring import score
from lc_env.vector import LaneChangeVectorEnv

SEED, N, K = 0, 4, 25
"""Seed, sub-environments, episodes of each: 100 episodes."""
ACTIONS = np.random.default_rng(30).uniform(-1.2, 1.2, (K, N, 1)).astype(np.float32)
"""Episode k of sub-environment i acts with ``ACTIONS[k, i]``."""


def _reference(**kw) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(observations (K, N, 3), rewards (K, N), sources (K, N)) of N ``LaneChangeEnv(**kw)``
    under the seed rule."""
    return _singles(lambda: LaneChangeEnv(**kw))


def _singles(make) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    obs, rewards, sources = np.zeros((K, N, 3), np.float32), np.zeros((K, N)), []
    envs = [make() for _ in range(N)]
    for k in range(K):
        row = []
        for i, env in enumerate(envs):
            obs[k, i] = env.reset(seed=SEED + i)[0] if k == 0 else env.reset()[0]
            _, rewards[k, i], terminated, _, info = env.step(ACTIONS[k, i])
            assert terminated
            row.append(info["source"])
        sources.append(row)
    return obs, rewards, np.array(sources)


def _gymnasium_vector(venv: gym.vector.VectorEnv):
    """The episodes of a Gymnasium vector env in any autoreset mode: each sub-environment's
    k-th real step acts with ``ACTIONS[k, i]`` (a reset-only step's action is ignored); in
    DISABLED mode finished sub-environments are reset with ``reset_mask``."""
    mode = venv.metadata["autoreset_mode"]
    obs_k, rewards, sources = (
        np.zeros((K, N, 3), np.float32),
        np.zeros((K, N)),
        np.empty((K, N), object),
    )
    count = np.zeros(N, dtype=int)
    obs, _ = venv.reset(seed=SEED)
    while count.min() < K:
        actions = ACTIONS[np.minimum(count, K - 1), np.arange(N)]
        new_obs, reward, terminated, truncated, info = venv.step(actions)
        assert not truncated.any()
        step_info = info["final_info"] if mode is AutoresetMode.SAME_STEP else info
        for i in np.flatnonzero(terminated):
            if count[i] < K:
                obs_k[count[i], i], rewards[count[i], i] = obs[i], reward[i]
                sources[count[i], i] = step_info["source"][i]
            count[i] += 1
        obs = new_obs
        if mode is AutoresetMode.DISABLED and terminated.any():
            obs, _ = venv.reset(options={"reset_mask": terminated.copy()})
    venv.close()
    return obs_k, rewards, sources


def _sb3(venv):
    """The episodes of an SB3 ``VecEnv`` seeded ``SEED``, rewards in the dtype it returns
    (float32 but for ``SubprocVecEnv``)."""
    obs_k, rewards, sources = np.zeros((K, N, 3), np.float32), [], []
    obs = venv.reset()
    for k in range(K):
        obs_k[k] = obs
        obs, reward, dones, infos = venv.step(ACTIONS[k])
        assert dones.all()
        rewards.append(reward)
        sources.append([info["source"] for info in infos])
    venv.close()
    return obs_k, np.array(rewards), np.array(sources)


def _assert_same(got, want, rtol: float = 0.0) -> None:
    np.testing.assert_array_equal(got[0], want[0])  # bit for bit
    # SB3's rewards are the float32 rounding of the environment's
    np.testing.assert_allclose(got[1], want[1].astype(got[1].dtype), rtol=rtol, atol=0)
    assert got[2].tolist() == [["synthetic"] * N] * K == want[2].tolist()


def test_the_defaults_are_one_task():
    from planner.agents.config import Args
    from planner.evaluation.config import StudyArgs

    env = gym.make("LaneChange-v0").unwrapped
    venv = gym.make_vec("LaneChange-v0", num_envs=2)
    assert env.traffic == venv.traffic == Args().traffic == StudyArgs().traffic == "synthetic"
    assert env.observation == venv.observation == "si"
    assert "observation" not in Args().env_kwargs()  # train-agent: the default observation
    assert isinstance(venv, LaneChangeVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP


def test_make_vec_with_two_envs_and_sync_report_the_same_source():
    infos = []
    for mode in (None, "sync"):
        venv = gym.make_vec("LaneChange-v0", num_envs=2, vectorization_mode=mode)
        _, reset_info = venv.reset(seed=0)
        *_, info = venv.step(np.zeros((2, 1), np.float32))
        infos.append((reset_info["source"].tolist(), info["source"].tolist()))
        venv.close()
    assert infos[0] == infos[1] == (["synthetic"] * 2, ["synthetic"] * 2)


def test_gym_make_gives_the_reference_episodes():
    _assert_same(_singles(lambda: gym.make("LaneChange-v0")), _reference())


@pytest.mark.parametrize(
    "kwargs, rtol",
    [
        ({}, 1e-12),  # gym.make_vec's default: the native env in NEXT_STEP mode
        ({"autoreset_mode": "SAME_STEP"}, 1e-12),
        ({"autoreset_mode": "DISABLED"}, 1e-12),
        ({"vectorization_mode": "sync"}, 0.0),
        ({"vectorization_mode": "sync",
          "vector_kwargs": {"autoreset_mode": AutoresetMode.SAME_STEP}}, 0.0),
        ({"vectorization_mode": "async"}, 0.0),
    ],
    ids=["native", "native-same-step", "native-disabled", "sync", "sync-same-step", "async"],
)  # fmt: skip
def test_make_vec_gives_the_reference_episodes_in_every_mode(kwargs, rtol):
    # rtol: the native env's numpy log may differ from math.log in the last bit.
    venv = gym.make_vec("lc_env:LaneChange-v0", num_envs=N, **kwargs)
    _assert_same(_gymnasium_vector(venv), _reference(), rtol=rtol)


def test_make_vec_with_a_profile_and_the_scaled_observation():
    kw = {"profile": "comfort", "observation": "scaled"}
    for mode in ("vector_entry_point", "sync"):
        venv = gym.make_vec("LaneChange-v0", num_envs=N, vectorization_mode=mode, **kw)
        _assert_same(_gymnasium_vector(venv), _reference(**kw), rtol=1e-12)


# ------------------------------------------------------------- train-agent, RL Zoo, the study

needs_sb3 = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="stable-baselines3 missing"
)


@needs_sb3
@pytest.mark.parametrize(
    "vec_env", ["dummy", "native", "gym-async", pytest.param("subproc", marks=pytest.mark.slow)]
)
def test_train_agent_environments_give_the_reference_episodes(vec_env):
    from planner.agents.config import Args
    from planner.agents.envs import make_training_env

    args = Args(vec_env=vec_env, n_envs=N, seed=SEED)  # train-agent's defaults otherwise
    venv = make_training_env(args.n_envs, args.seed, args.env_kwargs(), args.vec_env)
    rtol = 1e-7 if vec_env == "native" else 0.0  # float32 of a reward 1e-12 apart
    _assert_same(_sb3(venv), _reference(profile=args.profile), rtol=rtol)


def _zoo_envs(module: str, env_kwargs: dict | None):
    """The training envs of an rl_zoo3 run of ``module`` as rl_zoo3 builds them
    (``ExperimentManager.create_envs``): its ``env_kwargs``, replaced whole by
    ``--env-kwargs`` when given, ``spec.make``, SB3's ``make_vec_env`` seeded with ``--seed``,
    and the ``env_wrapper`` imported by its dotted path (``rl_zoo3.utils.get_wrapper_class``)."""
    from stable_baselines3.common.env_util import make_vec_env

    hyperparams = importlib.import_module(module).hyperparams["LaneChange-v0"]
    if "env_kwargs" in hyperparams and env_kwargs:
        hyperparams["env_kwargs"] = env_kwargs  # rl_zoo3 replaces, it does not merge
    wrappers = []
    for entry in hyperparams.get("env_wrapper", []):
        ((path, kwargs),) = entry.items()
        cls = getattr(importlib.import_module(path.rpartition(".")[0]), path.rpartition(".")[2])
        wrappers.append((cls, kwargs))

    def wrap(env):
        for cls, kwargs in wrappers:
            env = cls(env, **kwargs)
        return env

    spec = gym.spec("LaneChange-v0")
    return make_vec_env(spec.make, n_envs=N, seed=SEED, wrapper_class=wrap,
                        env_kwargs=hyperparams["env_kwargs"])  # fmt: skip


@needs_sb3
@pytest.mark.parametrize("module", ["td3", "sac", "ppo"])
@pytest.mark.parametrize(
    "env_kwargs, want",
    [
        (None, {"profile": "comfort", "observation": "scaled"}),
        # --env-kwargs profile:"'mobility'": the module's scaled observation survives.
        ({"profile": "mobility"}, {"profile": "mobility", "observation": "scaled"}),
        ({"profile": "mobility", "observation": "si"}, {"profile": "mobility"}),
    ],
    ids=["module", "env-kwargs-profile", "env-kwargs-si"],
)
def test_zoo_modules_give_the_reference_episodes(module, env_kwargs, want):
    venv = _zoo_envs(f"planner.agents.zoo.{module}", env_kwargs)
    _assert_same(_sb3(venv), _reference(**want))


@needs_sb3
def test_zoo_modules_refuse_env_kwargs_that_drop_their_profile():
    with pytest.raises(ValueError, match="""add them to --env-kwargs: profile:"'comfort'\""""):
        _zoo_envs("planner.agents.zoo.td3", {"lane_width": 3.2})


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed")
@pytest.mark.parametrize("env_kwargs", [None, {"profile": "mobility"}])
def test_zoo_environments_made_by_rl_zoo3_itself(tmp_path, env_kwargs):
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    exp = ExperimentManager(argparse.Namespace(), "td3", "LaneChange-v0", str(tmp_path),
                            env_kwargs=env_kwargs, config="planner.agents.zoo.td3", seed=SEED,
                            verbose=0)  # fmt: skip
    hyperparams, _ = exp.read_hyperparameters()
    _, exp.env_wrapper, _, _ = exp._preprocess_hyperparams(hyperparams)
    venv = exp.create_envs(N, no_log=True)
    profile = "comfort" if env_kwargs is None else "mobility"
    _assert_same(_sb3(venv), _reference(profile=profile, observation="scaled"))


def test_the_study_draws_the_environments_episodes():
    # The study's episode i is reset(seed=episode_seeds(seed, n)[i]) of the default env: the
    # same as sub-environment i of a vector env reset with that list of seeds.
    from planner.evaluation.config import StudyArgs
    from planner.evaluation.study import episode_seeds

    args = StudyArgs()
    seeds = episode_seeds(args.seed, 100)
    X = synthetic_scenarios_for_seeds(seeds.tolist(), args.lane_width)  # what the study draws
    env = gym.make("LaneChange-v0", lane_width=args.lane_width)
    actions = ACTIONS.reshape(-1, 1)
    firsts, rewards = [], []
    for s, action in zip(seeds.tolist(), actions, strict=True):
        firsts.append(env.reset(seed=s)[0])
        _, reward, _, _, info = env.step(action)
        rewards.append(reward)
        assert info["source"] == "synthetic"
    np.testing.assert_array_equal(X.astype(np.float32), np.array(firsts))
    venv = gym.make_vec("LaneChange-v0", num_envs=100, lane_width=args.lane_width)
    np.testing.assert_array_equal(venv.reset(seed=seeds.tolist())[0], np.array(firsts))
    # The study scores a plan as the environment does (its records' reward column).
    sx = action_to_sx(np.clip(actions[:, 0], -1, 1), X[:, 1], X[:, 2])
    scored = score(sx, X[:, 0], X[:, 1], X[:, 2], profile_limit("baseline"), args.lane_width)
    np.testing.assert_allclose(scored.reward, rewards, rtol=1e-12)
