"""Constants every part of the package shares: the design bounds, units and choice tuples.

Kept in one module so that the environment, the datasets, the planners and the study agree by
construction (DESIGN.md, "Units and symbols" and "Scenario sources").
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "G",
    "KMH_PER_MPS",
    "MPS_PER_KMH",
    "kmh_to_mps",
    "mps_to_kmh",
    "DEFAULT_LANE_WIDTH",
    "SPEED_RANGE_KMH",
    "SPEED_RANGE",
    "SX_BOUNDS",
    "REPRESENTATIVE_SPEED_KMH",
    "REPRESENTATIVE_CASE",
    "TRAFFIC_SOURCES",
    "SAFETY_CHECKS",
]

G = 9.81
"""Standard gravity used throughout, m/s²."""

KMH_PER_MPS = 3.6
"""km/h in one m/s."""

MPS_PER_KMH = 1.0 / 3.6
"""m/s in one km/h. Multiplying by it and dividing by :data:`KMH_PER_MPS` can differ in the last
bit; each call site keeps the form it has always used so that results stay bit-identical."""


def kmh_to_mps(speed_kmh: Any) -> Any:
    """km/h → m/s (``speed_kmh / 3.6``; floats or numpy arrays)."""
    return speed_kmh / KMH_PER_MPS


def mps_to_kmh(speed: Any) -> Any:
    """m/s → km/h (``speed * 3.6``; floats or numpy arrays)."""
    return speed * KMH_PER_MPS


DEFAULT_LANE_WIDTH = 3.5
"""Default lateral displacement S_y (one lane), m."""

SPEED_RANGE_KMH = (20.0, 120.0)
"""Design range of V_s, km/h (paper §IV.B; the synthetic source and the highway ego speed)."""

SPEED_RANGE = (SPEED_RANGE_KMH[0] / KMH_PER_MPS, SPEED_RANGE_KMH[1] / KMH_PER_MPS)
"""Design range of V_s, m/s (5.556 to 33.333)."""

SX_BOUNDS = (5.0, 250.0)
"""Design range of S_x,min and S_x,max, m (5 m ≤ sx_min < sx_max ≤ 250 m)."""

REPRESENTATIVE_SPEED_KMH = 97.40
"""V_s of the representative case of paper §IV.D.2, km/h."""

REPRESENTATIVE_CASE = (REPRESENTATIVE_SPEED_KMH / KMH_PER_MPS, 67.66, 239.04)
"""The representative case of paper §IV.D.2: (V_s m/s, S_x,min m, S_x,max m)."""

TRAFFIC_SOURCES = ("highway", "synthetic")
"""Scenario sources: the ``traffic`` keyword of ``LaneChange-v0`` and ``lc-planner``."""

SAFETY_CHECKS = ("predict", "simulate")
"""Collision checks of highway scenarios: the ``safety_check`` keyword."""
