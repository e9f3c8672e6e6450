"""Training the planners (paper §III.C–D, §IV.A–C): torch and scikit-learn live here only.

- :mod:`~planner.training.config` — :class:`TrainConfig` (network, optimiser) and
  :class:`DataSpec` (which data);
- :mod:`~planner.training.model` — the torch network of eqs. (14)–(16);
- :mod:`~planner.training.loop` — the optimisation loop every stage shares;
- :mod:`~planner.training.stages` — stage 1, stage 2, :func:`personalize` and
  :func:`refit_gate`;
- :mod:`~planner.training.gate` — fitting the gates (error-winner, density-ratio) and choosing τ;
- :mod:`~planner.training.physics` — fitting the physics P head's speed law;
- :mod:`~planner.training.scaling` — fitting the Yeo–Johnson target transform;
- :mod:`~planner.training.recipe` — the shipped models (``lc-planner train``).

The trained planners are the numpy classes of :mod:`planner.inference`. The names below load
their module on first use, so :mod:`planner.training.limits` and
:mod:`planner.training.config` can be imported without torch.
"""

from __future__ import annotations

from planner._lazy import exports

_C, _G, _S = "planner.training.config", "planner.training.gate", "planner.training.stages"
__getattr__, __dir__, __all__ = exports(
    __name__,
    {
        "DataSpec": _C,
        "TrainConfig": _C,
        "GateConfig": _G,
        "GateFit": _G,
        "fit_gate": _G,
        "tau_grid": _G,
        "MIN_GATE_RECORDS": "planner.training.limits",
        "MIN_TRAIN_RECORDS": "planner.training.limits",
        "StageReport": "planner.training.loop",
        "MODEL_NAMES": "planner.training.recipe",
        "train_models": "planner.training.recipe",
        "fit_yeo_johnson": "planner.training.scaling",
        "baseline_splits": _S,
        "personalize": _S,
        "refit_gate": _S,
        "train_p_head": _S,
        "train_single_head": _S,
        "head_metrics": "planner.metrics",
        "regenerate_splits": "planner.datasets:splits_from_source",
    },
)
