"""The fewest rows training and gate fitting accept, and the most τ thresholds (plain constants:
no torch or scikit-learn to import)."""

from __future__ import annotations

__all__ = ["MIN_TRAIN_RECORDS", "MIN_GATE_RECORDS", "MAX_TAU_VALUES"]

MIN_TRAIN_RECORDS = 8
"""Fewest training rows a head is trained on (the Yeo–Johnson fit and a batch need a few)."""

MIN_GATE_RECORDS = 5
"""Fewest validation rows per domain (personal and baseline) that the gate is fitted on."""

MAX_TAU_VALUES = 10_000
"""Most thresholds on the τ grid (each is one pass over the gate's validation rows)."""
