"""RL Baselines3 Zoo hyperparameters for ``LaneChange-v0``, shipped with the package.

rl_zoo3 reads one configuration per algorithm, keyed by environment id, and takes a Python
module path for ``--conf-file`` (it imports the module and reads its ``hyperparams``). So,
wherever the package is installed::

    python -m rl_zoo3.train --algo td3 --env LaneChange-v0 --gym-packages lc_env \\
        --conf-file planner.agents.zoo.td3 --num-threads 1 --seed 0

Every module here trains on synthetic traffic with the comfort profile and the ``"scaled"``
observation (:mod:`lc_env.observation`), so no ``VecNormalize`` is needed and the saved model
plans on the environment's own observations (docs/rl.md, "The environment in RL loops people use"). ``--env-kwargs`` or a YAML
file of your own can change any environment keyword, configs included, as plain mappings.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ENV_KWARGS", "common"]

ENV_KWARGS: dict[str, Any] = {"traffic": "synthetic", "profile": "comfort", "observation": "scaled"}
"""The environment keywords every shipped configuration uses."""


def common(**settings: Any) -> dict[str, Any]:
    """``{"LaneChange-v0": {...}}``: ``settings`` on top of what every configuration shares
    (a fresh dict each call, since rl_zoo3 pops keys from what it reads)."""
    return {
        "LaneChange-v0": {
            "env_kwargs": dict(ENV_KWARGS),
            "policy": "MlpPolicy",
            # Every transition is terminal (one-step episodes): gamma has no effect.
            "gamma": 0.0,
            **settings,
        }
    }
