"""The fewest rows training and gate fitting accept, and the most τ thresholds (plain constants:
no torch or scikit-learn to import)."""

from __future__ import annotations

__all__ = [
    "MIN_TRAIN_RECORDS",
    "MIN_GATE_RECORDS",
    "MAX_TAU_VALUES",
    "HUBER_DELTA_RANGE",
    "VARPI_RANGE",
    "GATE_C_RANGE",
    "MAX_DELTA",
]

MIN_TRAIN_RECORDS = 8
"""Fewest training rows a head is trained on (the Yeo–Johnson fit and a batch need a few)."""

MIN_GATE_RECORDS = 5
"""Fewest validation rows per domain (personal and baseline) that the gate is fitted on."""

MAX_TAU_VALUES = 10_000
"""Most thresholds on the τ grid (each is one pass over the gate's validation rows)."""

HUBER_DELTA_RANGE = (1e-3, 100.0)
"""δ of eq. (18) in the standardised (unit-variance) target scale: below 10⁻³ the loss is nearly
L1, above 100 nearly the squared error."""

VARPI_RANGE = (1e-6, 1e6)
"""ϖ, the weight of the baseline-protection term of J: a weight of 10⁶ either way already lets
one term decide alone."""

GATE_C_RANGE = (1e-6, 1e6)
"""scikit-learn's inverse regularisation strength C of the gate: beyond 10⁶ it is unregularised."""

MAX_DELTA = 10_000.0
"""Largest Δ, the tolerated rise of the baseline RMSE, m: the longest lane change
(``lc_env.bounds.LENGTH``'s maximum)."""
