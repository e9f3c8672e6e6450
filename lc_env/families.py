"""Trajectory families: the paper's cubic lane change and a jerk-bounded quintic.

With r = x / S_x in [0, 1], a family is a shape s(r) from s(0) = 0 to s(1) = 1, and the lateral
offset is y(x) = S_y s(x / S_x):

- ``cubic`` (paper eq. 6): s = 3r² − 2r³. Zero slope at both ends, but a curvature of ±6 at them:
  a_y jumps from 0 to its peak when the lane change starts and back when it ends, so the jerk
  there is an impulse (no real vehicle follows it exactly).
- ``quintic`` (Werling's Frenet planner, Apollo's lattice planner, CommonRoad's reactive planner,
  PythonRobotics): s = 10r³ − 15r⁴ + 6r⁵, the minimum-jerk lane change. Zero slope *and* zero
  curvature at both ends, so a_y starts and ends at 0 and the jerk is finite everywhere.

At constant speed V (a_y = V² y'', jerk = V³ y''') every figure is a constant times
S_y V^k / S_x^k, and the constants are exact:

==================================  ======================  =========================
figure (× S_x^k / (S_y V^k))        cubic                   quintic
==================================  ======================  =========================
peak |a_y| (k = 2)                  6, at both ends         10/√3 ≈ 5.774, at r = (3 ∓ √3)/6
RMS a_y (k = 2)                     2√3 ≈ 3.464             √(120/7) ≈ 4.140
peak |jerk| (k = 3)                 12 inside, and impulses 60, at both ends
RMS jerk (k = 3)                    12 (inside)             12√5 ≈ 26.83
==================================  ======================  =========================

For the quintic, y'' = 60 S_y r(1 − r)(1 − 2r) / S_x², whose extrema are where
y''' = 60 S_y (1 − 6r + 6r²) / S_x³ vanishes, r = (3 ∓ √3)/6, where r(1 − r) = 1/6 and
|1 − 2r| = 1/√3: peak |y''| = 60 · (1/6) · (1/√3) S_y / S_x² = (10/√3) S_y / S_x². |y'''| is
largest at the ends (60 S_y / S_x³; −30 in the middle). The same peak |a_y| therefore needs an
S_x of √((10/√3)/6) ≈ 0.981 times the cubic's: the quintic is about 2 % shorter at equal comfort
by peak |a_y|, because its a_y is not at its peak for long.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

__all__ = ["CUBIC", "FAMILIES", "QUINTIC", "Family", "family"]


@dataclass(frozen=True)
class Family:
    """One trajectory family: its shape s(r) and the exact constants of its figures.

    Attributes:
        name: ``"cubic"`` or ``"quintic"``.
        peak_accel: c with peak |a_y| = c S_y V² / S_x² at constant speed V.
        peak_jerk: c with peak |jerk| = c S_y V³ / S_x³ (cubic: the interior jerk; its ends are
            impulses, see :attr:`end_step`).
        rms_accel: c with RMS a_y over the lane change (in x, hence in time at constant speed)
            = c S_y V² / S_x².
        rms_jerk: c with RMS jerk = c S_y V³ / S_x³ (cubic: interior, impulses excluded).
        end_step: whether a_y jumps at the ends (the cubic's steps of size peak |a_y|).
    """

    name: str
    peak_accel: float
    peak_jerk: float
    rms_accel: float
    rms_jerk: float
    end_step: bool

    def shape(self, r: np.ndarray, order: int = 0) -> np.ndarray:
        """d^k s / d r^k at ``r`` in [0, 1] (k = ``order``, 0 to 3)."""
        if self.name == "cubic":
            terms = (
                lambda: r * r * (3.0 - 2.0 * r),
                lambda: 6.0 * r * (1.0 - r),
                lambda: 6.0 * (1.0 - 2.0 * r),
                lambda: np.full_like(r, -12.0),
            )
        else:
            terms = (
                lambda: r**3 * (10.0 + r * (-15.0 + 6.0 * r)),
                lambda: 30.0 * (r * (1.0 - r)) ** 2,
                lambda: 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r),
                lambda: 60.0 * (1.0 + r * (-6.0 + 6.0 * r)),
            )
        return terms[order]()

    def shape_one(self, r: float, order: int = 0) -> float:
        """:meth:`shape` for one float (the environment's per-step path)."""
        return float(self.shape(np.asarray(float(r)), order))


CUBIC = Family("cubic", 6.0, 12.0, 2.0 * math.sqrt(3.0), 12.0, True)
# RMS of 60 r(1-r)(1-2r) over [0, 1]: 3600 ∫ r²(1-r)²(1-2r)² dr = 3600 / 210, so √(120/7).
QUINTIC = Family("quintic", 10.0 / math.sqrt(3.0), 60.0, math.sqrt(120.0 / 7.0),
                 12.0 * math.sqrt(5.0), False)  # fmt: skip

FAMILIES = MappingProxyType({"cubic": CUBIC, "quintic": QUINTIC})
"""The trajectory families by name; ``"cubic"`` is the paper's and every default."""


def family(name: str | Family) -> Family:
    """The :class:`Family` called ``name`` (a Family passes through); ``ValueError`` naming the
    argument otherwise."""
    if isinstance(name, Family):
        return name
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        raise ValueError(f"family must be one of {', '.join(FAMILIES)}, got {name!r}") from None
