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

__all__ = ["ENV_KWARGS", "OFF_POLICY", "common"]

ENV_KWARGS: dict[str, Any] = {"traffic": "synthetic", "profile": "comfort", "observation": "scaled"}
"""The environment keywords every shipped configuration uses."""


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
