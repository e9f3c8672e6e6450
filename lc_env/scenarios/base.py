"""The scenario record shared by every source."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.constants import TRAFFIC_SOURCES
from lc_env.gap_acceptance import SurroundingVehicles

__all__ = ["SCENARIO_SOURCES", "Scenario"]

SCENARIO_SOURCES = TRAFFIC_SOURCES
"""Valid values of the environment's ``traffic`` keyword (:data:`lc_env.constants.TRAFFIC_SOURCES`)."""


@dataclass(frozen=True)
class Scenario:
    """One lane-change decision.

    Attributes:
        speed: ego speed V_s at the start, m/s.
        sx_min, sx_max: feasible range of S_x, m.
        lane_width: |S_y|, m.
        source: ``"synthetic"``, ``"highway"`` or ``"given"`` (passed through ``reset`` options).
        resamples: scenarios drawn and rejected before this one.
        direction: +1 or −1, the sign of the lateral displacement in the road frame.
        vehicles: surrounding vehicles in the ego frame (empty for synthetic scenarios).
        scene: the live highway-env scene (``HighwayScene``) for highway scenarios, else None.
    """

    speed: float
    sx_min: float
    sx_max: float
    lane_width: float
    source: str
    resamples: int = 0
    direction: int = 1
    vehicles: SurroundingVehicles | None = None
    scene: Any = None

    @property
    def observation(self) -> np.ndarray:
        """[V_s, S_x,min, S_x,max] as float32, the environment's observation."""
        return np.array([self.speed, self.sx_min, self.sx_max], dtype=np.float32)
