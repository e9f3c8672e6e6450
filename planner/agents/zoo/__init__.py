"""RL Baselines3 Zoo hyperparameters for ``LaneChange-v0``, shipped with the package.

rl_zoo3 reads one configuration per algorithm, keyed by environment id, and takes a Python
module path for ``--conf-file`` (it imports the module and reads its ``hyperparams``). So,
wherever the package is installed::

    python -m rl_zoo3.train --algo td3 --env LaneChange-v0 --gym-packages lc_env \\
        --conf-file planner.agents.zoo.td3 --num-threads 1 --seed 0 --log-interval 5000

Every module here trains the environment's default task (synthetic traffic) with the comfort
profile and the ``"scaled"`` observation (:data:`ENV_KWARGS`). The observation is the one
setting that overrides the environment's default (SI), and it does so on purpose: RL Zoo builds
a plain ``MlpPolicy``, which learns poorly from inputs of 5 to 250 (TD3 collapsed on the raw SI
observation, docs/rl.md), and the alternative, ``VecNormalize``, keeps its statistics in a
pickle beside the model that an imported artifact would not carry. With the scaled observation
the saved model plans on the environment's own observations.

``--env-kwargs`` replaces a configuration's whole ``env_kwargs`` (rl_zoo3 does not merge them).
So every module also sets ``env_wrapper`` to :class:`ZooSettings`, which rl_zoo3 keeps, and
which keeps :data:`ENV_KWARGS` where the replacement does not name them: the traffic is the
environment's default anyway, the scaled observation is computed from the scenario, bit for bit
what ``observation="scaled"`` gives, and a profile (the reward's limit, which a wrapper cannot
change) that the replacement leaves out is refused with the flag to add (docs/rl.md, "RL
Baselines3 Zoo"). Any keyword the replacement names wins, configs included as plain mappings.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from lc_env.observation import OBSERVATIONS, observation_space, to_observation

__all__ = ["ENV_KWARGS", "OFF_POLICY", "ZooSettings", "common", "hyperparams_attribute"]

ENV_KWARGS: dict[str, Any] = {"traffic": "synthetic", "profile": "comfort", "observation": "scaled"}
"""The environment keywords every shipped configuration uses."""

WRAPPER = "planner.agents.zoo.ZooSettings"
"""The ``env_wrapper`` every shipped configuration names (rl_zoo3 imports it by this path)."""

OFF_POLICY: dict[str, Any] = {
    "n_envs": 4,
    "n_timesteps": 50_000,
    "policy_kwargs": "dict(net_arch=[64, 64])",
    "learning_rate": 1e-3,
    "buffer_size": 100_000,
    "learning_starts": 1000,
    "batch_size": 256,
    "train_freq": 1,
    "gradient_steps": 1,
}
"""The settings SAC and TD3 share (those of ``lc-planner train-agent``, 64×64 networks)."""


def _named_kwargs(env: gym.Env) -> dict[str, Any] | None:
    """The keywords ``gym.make`` made ``env`` with (its spec's), or None without a spec."""
    spec = env.unwrapped.spec
    kwargs = getattr(spec, "kwargs", None)
    return dict(kwargs) if isinstance(kwargs, dict) else None


class ZooSettings(gym.ObservationWrapper):
    """Keeps a configuration's environment settings when ``--env-kwargs`` replaced them.

    Args:
        env: a ``LaneChange-v0`` made by ``gym.make`` (as rl_zoo3 makes it, under its
            ``Monitor``).
        **settings: the configuration's ``env_kwargs`` (:data:`ENV_KWARGS` for the shipped
            modules).

    For each setting the environment was not made with (``env.unwrapped.spec.kwargs``): if the
    environment's value already equals it (the default traffic), nothing changes; an
    ``observation`` is supplied by this wrapper (computed from the scenario's float64 values,
    exactly what the environment emits with that observation); any other (the ``profile``)
    raises ``ValueError`` naming the ``--env-kwargs`` to add. Settings that were named are left
    as given. Without a spec (an environment built by hand) the wrapper changes nothing.
    """

    def __init__(self, env: gym.Env, **settings: Any) -> None:
        super().__init__(env)
        base = env.unwrapped
        named = _named_kwargs(env)
        self._observation: str | None = None
        if named is None:
            return
        lost = {
            key: value
            for key, value in settings.items()
            if key not in named and getattr(base, key, value) != value
        }
        if "observation" in lost:
            kind = lost.pop("observation")
            if kind not in OBSERVATIONS:
                raise ValueError(f"observation must be one of {OBSERVATIONS}, got {kind!r}")
            self._observation = kind
            self.observation_space = observation_space(kind)
        if lost:
            flags = " ".join(f"{key}:{_zoo_literal(value)}" for key, value in lost.items())
            raise ValueError(
                f"RL Zoo's --env-kwargs replaced this configuration's env_kwargs {settings} with "
                f"{named}, which leaves out {lost} (the environment would use "
                f"{ {key: getattr(base, key, None) for key in lost} }); add them to "
                f"--env-kwargs: {flags}"
            )

    def observation(self, observation: Any) -> Any:
        if self._observation is None:
            return observation
        sc = self.env.unwrapped.scenario  # type: ignore[attr-defined]
        return to_observation(np.array([sc.speed, sc.sx_min, sc.sx_max]), self._observation)


def _zoo_literal(value: Any) -> str:
    """``value`` as ``--env-kwargs`` takes it from a shell: rl_zoo3 evaluates each value as
    Python, so a string needs quotes that survive the shell's (``profile:"'comfort'"``)."""
    return f"\"'{value}'\"" if isinstance(value, str) else repr(value)


def common(**settings: Any) -> dict[str, Any]:
    """``{"LaneChange-v0": {...}}``: ``settings`` on top of what every configuration shares
    (a fresh dict each call, since rl_zoo3 pops keys from what it reads)."""
    return {
        "LaneChange-v0": {
            "env_kwargs": dict(ENV_KWARGS),
            "env_wrapper": [{WRAPPER: dict(ENV_KWARGS)}],
            "policy": "MlpPolicy",
            # Every transition is terminal (one-step episodes): gamma has no effect.
            "gamma": 0.0,
            **settings,
        }
    }


def hyperparams_attribute(**settings: Any) -> Callable[[str], Any]:
    """A module ``__getattr__`` whose ``hyperparams`` is a fresh :func:`common` ``(**settings)``
    at every access. rl_zoo3 changes the dict it reads in place (its learning rate becomes a
    schedule object, which it then refuses to read again), so a module-level dict would serve
    one run per process; this serves any number (notebooks, Optuna, the test suite's runs)."""

    def __getattr__(name: str) -> Any:
        if name == "hyperparams":
            return common(**settings)
        raise AttributeError(name)

    return __getattr__
