"""Vectorised, Monitor-wrapped ``LaneChange-v0`` environments for Stable-Baselines3.

Four back ends (``make_training_env(..., vec_env=...)``):

- ``"dummy"``: SB3's ``DummyVecEnv`` (one process; fastest for this cheap environment);
- ``"subproc"``: SB3's ``SubprocVecEnv`` (one process per environment);
- ``"gym-async"``: Gymnasium's own ``gym.make_vec(..., vectorization_mode="async")``, adapted to
  SB3's ``VecEnv`` API by :class:`GymnasiumVecEnv`;
- ``"native"``: the numpy vector env (:class:`lc_env.vector.LaneChangeVectorEnv`, synthetic
  traffic): all environments in one numpy call in this process, so 256 or more parallel
  scenarios cost little more than one; adapted by :class:`GymnasiumVecEnv` and wrapped in SB3's
  ``VecMonitor`` for the ``Monitor``-style episode statistics (:func:`make_native_vec_env`).

SB3 resets a sub-environment in the step that ends its episode, which is Gymnasium's
``AutoresetMode.SAME_STEP``; both Gymnasium back ends ask for it explicitly (the native env's
and ``SyncVectorEnv``'s default is ``NEXT_STEP``, whose reset-only steps SB3 would take for
transitions).

Sub-processes find the environment through the id ``"lc_env:LaneChange-v0"``, which makes
Gymnasium import ``lc_env`` (and so register the environment) in every worker.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from lc_env.extras import requires
from planner.agents.config import VEC_ENVS

with requires("agents", "an SB3 agent"):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

__all__ = [
    "ENV_SPEC",
    "VEC_ENVS",
    "GymnasiumVecEnv",
    "make_gym_vec_env",
    "make_native_vec_env",
    "make_training_env",
]

ENV_SPEC = "lc_env:LaneChange-v0"


def _rows(info: dict[str, Any], n: int) -> list[dict[str, Any]] | None:
    """Every sub-environment's info dict at once, when no key is masked out (the native vector
    env): one pass over the columns instead of N passes over the keys. None otherwise."""
    keys = [k for k in info if not k.startswith("_") and k not in ("final_info", "final_obs")]
    if any(isinstance(info[k], dict) for k in keys):
        return None
    if not all(info.get(f"_{k}") is None or info[f"_{k}"].all() for k in keys):
        return None
    columns = [info[k].tolist() if isinstance(info[k], np.ndarray) else list(info[k]) for k in keys]
    rows = [dict(zip(keys, values)) for values in zip(*columns)] if keys else [{} for _ in range(n)]
    return rows


def _unbatch(info: dict[str, Any], i: int | np.integer) -> dict[str, Any]:
    """Environment i's info dict out of Gymnasium's batched one (keys with ``_key`` masks)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_") or key in ("final_info", "final_obs"):
            continue
        mask = info.get(f"_{key}")
        if mask is not None and not mask[i]:
            continue
        out[key] = _unbatch(value, i) if isinstance(value, dict) else value[i]
    return out


class GymnasiumVecEnv(VecEnv):
    """SB3 ``VecEnv`` view of a Gymnasium ``VectorEnv`` in ``AutoresetMode.SAME_STEP``.

    SB3 expects the sub-environment to be reset in the step that ends its episode, with the
    last observation in ``info["terminal_observation"]``; Gymnasium's same-step autoreset does
    exactly that and returns it as ``info["final_obs"]``. The other modes are refused: the
    default next-step mode would spend every other step of this one-step environment on a
    reset-only transition, which SB3 would learn from as if it were real.

    Args:
        venv: the Gymnasium vector environment.
        monitor_wrapped: whether each sub-environment is wrapped in SB3's ``Monitor`` (reported
            by :meth:`env_is_wrapped`, which ``evaluate_policy`` consults).
    """

    def __init__(self, venv: gym.vector.VectorEnv, monitor_wrapped: bool = False) -> None:
        mode = venv.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                "venv must use autoreset_mode=AutoresetMode.SAME_STEP (the native env: "
                "gym.make_vec(..., autoreset_mode='SAME_STEP'); sync or async: "
                f"vector_kwargs={{'autoreset_mode': AutoresetMode.SAME_STEP}}), got {mode!r}"
            )
        # Set before VecEnv.__init__, which queries render_mode through get_attr.
        self.venv = venv
        self._monitor_wrapped = monitor_wrapped
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        # VectorEnv.reset is annotated seed: int | None; every vector env gym.make_vec makes
        # (Sync, Async, LaneChange-v0's native one) takes a list of seeds as well.
        obs, _ = self.venv.reset(seed=seeds, options=options)  # type: ignore[arg-type]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = np.logical_or(terminated, truncated)
        final_info = info.get("final_info", {})
        if dones.all() and (infos := _rows(final_info, self.num_envs)) is not None:
            # Every episode ended (one-step episodes): build the N infos column-wise.
            final_obs = info["final_obs"]
            for i, row in enumerate(infos):
                row["terminal_observation"] = final_obs[i]
                row["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            return obs, np.asarray(rewards, dtype=np.float32), dones, infos
        infos = [_unbatch(info, i) for i in range(self.num_envs)]
        for j in np.flatnonzero(dones):
            infos[j] = _unbatch(final_info, j)
            infos[j]["terminal_observation"] = info["final_obs"][j]
            infos[j]["TimeLimit.truncated"] = bool(truncated[j] and not terminated[j])
        return obs, np.asarray(rewards, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    # get_attr, set_attr and call: VectorEnv does not declare them, but every vector env
    # gym.make_vec makes (Sync, Async, LaneChange-v0's native one) has them.
    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        values = list(self.venv.get_attr(attr_name))  # type: ignore[attr-defined]
        return [values[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        if indices is not None:
            raise ValueError("GymnasiumVecEnv.set_attr supports all environments only")
        self.venv.set_attr(attr_name, value)  # type: ignore[attr-defined]

    def env_method(
        self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
    ) -> list[Any]:
        values = list(self.venv.call(method_name, *args, **kwargs))  # type: ignore[attr-defined]
        return [values[i] for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        flag = self._monitor_wrapped and issubclass(Monitor, wrapper_class)
        return [flag for _ in self._get_indices(indices)]


def make_gym_vec_env(
    n_envs: int, env_kwargs: dict[str, Any], vectorization_mode: str = "async"
) -> GymnasiumVecEnv:
    """``gym.make_vec`` of Monitor-wrapped environments (same-step autoreset), for SB3."""
    venv = gym.make_vec(
        ENV_SPEC,
        num_envs=n_envs,
        vectorization_mode=vectorization_mode,
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        wrappers=[Monitor],
        **env_kwargs,
    )
    return GymnasiumVecEnv(venv, monitor_wrapped=True)


def make_native_vec_env(n_envs: int, env_kwargs: dict[str, Any]) -> VecEnv:
    """The native numpy vector env of ``n_envs`` synthetic scenarios as an SB3 ``VecEnv``, with
    ``VecMonitor`` episode statistics (``info["episode"]``: return ``r``, length ``l``, time
    ``t``), in same-step autoreset (what SB3 needs). ``env_kwargs`` are ``LaneChangeEnv``'s
    keywords; ``traffic`` must be synthetic."""
    kwargs = {"traffic": "synthetic", **env_kwargs}
    venv = gym.make_vec(
        ENV_SPEC,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **kwargs,
    )
    return VecMonitor(GymnasiumVecEnv(venv))


def make_training_env(
    n_envs: int, seed: int, env_kwargs: dict[str, Any], vec_env: str = "dummy"
) -> VecEnv:
    """``n_envs`` Monitor-wrapped environments, seeded ``seed, seed + 1, ...``.

    Args:
        n_envs: number of environments (≥ 1).
        seed: seed of the first environment.
        env_kwargs: ``gym.make`` keywords (``traffic``, ``profile``, ``lane_width``, ...).
        vec_env: one of :data:`VEC_ENVS`.
    """
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {', '.join(VEC_ENVS)}, got {vec_env!r}")
    if vec_env in ("gym-async", "native"):
        venv = (
            make_gym_vec_env(n_envs, env_kwargs)
            if vec_env == "gym-async"
            else make_native_vec_env(n_envs, env_kwargs)
        )
        venv.seed(seed)
        return venv
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return make_vec_env(ENV_SPEC, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls)
