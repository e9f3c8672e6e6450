"""Plan-time code: the planners, their scaling and gate, and their artifact format.

numpy (and ``safetensors.numpy`` to read weights) only: nothing here imports torch,
scikit-learn, Stable-Baselines3, matplotlib or :mod:`planner.training` (a test holds this).
"""

from __future__ import annotations

from planner.inference.artifact import FORMAT, FORMAT_VERSION
from planner.inference.gate import LogisticGate, gate_features
from planner.inference.planners import (
    GatedPlanner,
    PlanDetails,
    SingleHeadPlanner,
    load_planner,
    validate_inputs,
)
from planner.inference.scaling import RobustScaler, YeoJohnson

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "GatedPlanner",
    "LogisticGate",
    "PlanDetails",
    "RobustScaler",
    "SingleHeadPlanner",
    "YeoJohnson",
    "gate_features",
    "load_planner",
    "validate_inputs",
]
