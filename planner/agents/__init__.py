"""Stable-Baselines3 agents on ``LaneChange-v0``: policies, artifacts, environments, training.

- :mod:`~planner.agents.config` — ``Args`` of a training run (no torch: the CLI reads it);
- :mod:`~planner.agents.policy` — the observation layer and the SAC / TD3 / PPO classes that
  are also lane-change policies (``plan``, ``plan_batch``, deterministic ``predict``);
- :mod:`~planner.agents.artifact` — policy weights in safetensors + checked ``agent.json``
  (nothing unpickled), and the explicit, code-executing import of an SB3 ``model.zip``;
- :mod:`~planner.agents.envs` — vectorised, Monitor-wrapped environments for SB3;
- :mod:`~planner.agents.callback` — the evaluation callback (fixed validation set, best model);
- :mod:`~planner.agents.training` — :func:`~planner.agents.training.train`
  (``lc-planner train-agent``).

The names below load their module (and torch and Stable-Baselines3 with it) on first use, so
importing this package, or :mod:`planner.agents.config`, stays cheap; so does reaching it as
``planner.agents`` after a plain ``import planner`` (a lazy attribute of :mod:`planner`). ``ObservationAffine``
must stay reachable as ``planner.agents.ObservationAffine``: a ``model.zip`` that SB3's own
``save`` writes names it by that path in its pickled ``policy_kwargs`` (see
:mod:`planner.agents.policy`).
"""

from __future__ import annotations

from planner._lazy import exports

__getattr__, __dir__, __all__ = exports(
    __name__,
    {
        "AGENT_FORMAT": "planner.agents.artifact",
        "AGENT_FORMAT_VERSION": "planner.agents.artifact",
        "agent_metadata": "planner.agents.artifact",
        "import_sb3_zip_executing_its_code": "planner.agents.artifact",
        "load_agent": "planner.agents.artifact",
        "save_agent": "planner.agents.artifact",
        "ALGORITHMS": "planner.agents.config",
        "Args": "planner.agents.config",
        "ObservationAffine": "planner.agents.policy",
        "PPO": "planner.agents.policy",
        "SAC": "planner.agents.policy",
        "TD3": "planner.agents.policy",
        "algorithm_class": "planner.agents.policy",
        "fold_vecnormalize": "planner.agents.policy",
        "train": "planner.agents.training",
    },
)
