"""Training the planners (paper §III.C–D, §IV.A–C): torch and scikit-learn live here only.

- :mod:`~planner.training.config` — :class:`TrainConfig` (network, optimiser) and
  :class:`DataSpec` (which data);
- :mod:`~planner.training.model` — the torch network of eqs. (14)–(16);
- :mod:`~planner.training.loop` — the optimisation loop every stage shares;
- :mod:`~planner.training.stages` — stage 1, stage 2 and :func:`personalize`;
- :mod:`~planner.training.gate` — fitting the error-winner gate and choosing τ;
- :mod:`~planner.training.scaling` — fitting the Yeo–Johnson target transform;
- :mod:`~planner.training.recipe` — the shipped models (``lc-planner train``).

The trained planners are the numpy classes of :mod:`planner.inference`.
"""

from __future__ import annotations

from planner.datasets import splits_from_source as regenerate_splits
from planner.metrics import head_metrics
from planner.training.config import DataSpec, TrainConfig
from planner.training.gate import MIN_GATE_RECORDS, GateConfig, GateFit, fit_gate, tau_grid
from planner.training.loop import StageReport
from planner.training.recipe import MODEL_NAMES, train_models
from planner.training.scaling import fit_yeo_johnson
from planner.training.stages import (
    MIN_TRAIN_RECORDS,
    baseline_splits,
    personalize,
    train_p_head,
    train_single_head,
)

__all__ = [
    "DataSpec",
    "GateConfig",
    "GateFit",
    "MIN_GATE_RECORDS",
    "MIN_TRAIN_RECORDS",
    "MODEL_NAMES",
    "StageReport",
    "TrainConfig",
    "baseline_splits",
    "fit_gate",
    "fit_yeo_johnson",
    "head_metrics",
    "personalize",
    "regenerate_splits",
    "tau_grid",
    "train_models",
    "train_p_head",
    "train_single_head",
]
