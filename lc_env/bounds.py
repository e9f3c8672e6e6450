"""The accepted range of every physical input, in SI units: one table for every public
function, the environments and the command line (``planner.limits`` lists them with the
command-line flags, and ``docs/limits.md`` is generated from that list).

Why bounds at all: every formula here is finite for finite inputs only up to a point. The peak
lateral acceleration grows as S_y·V_s²/S_x², the duration as S_x/V_s, the jerk as
S_y·V_s³/S_x³, so a finite but absurd input (``1e300`` m/s, a lane change of ``1e-300`` m)
gives ``inf`` or an overflow warning where a user expects an answer or a refusal. The ranges
below are wide enough for any road vehicle and any lane change, far beyond the design range of
the paper (``lc_env.constants.SPEED_RANGE``, ``SX_BOUNDS``), where the learned planners
extrapolate, and narrow enough that every figure stays finite: within them the peak lateral
acceleration is at most 6·10·100²/1² = 6·10⁵ m/s², the duration at most 10⁴ s.

A value outside its bound is refused with a ``ValueError`` that names the argument, the value
and the range, exactly like a NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lc_env.validation import as_float_array

__all__ = [
    "Bound",
    "SPEED",
    "LENGTH",
    "LANE_WIDTH",
    "ACCEL_LIMIT",
    "PHYSICAL",
    "MAX_SCENARIOS",
    "check_scenario_one",
]


@dataclass(frozen=True)
class Bound:
    """The closed range ``[minimum, maximum]`` a quantity must lie in.

    Attributes:
        quantity: what is bounded, in words (for the docs).
        minimum, maximum: the range, in ``unit``.
        unit: the SI unit ("" for a count).
        why: the reason for the range, in one sentence (for the docs).
    """

    quantity: str
    minimum: float
    maximum: float
    unit: str
    why: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)):
            raise ValueError(f"a bound must be finite, got [{self.minimum}, {self.maximum}]")
        if not self.minimum <= self.maximum:
            raise ValueError(f"a bound's minimum exceeds its maximum: {self}")

    def text(self) -> str:
        """The range as the error messages and the docs write it, e.g. ``[1, 100] m/s``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"[{self.minimum:g}, {self.maximum:g}]{unit}"

    def contains(self, value: float) -> bool:
        """Whether the float ``value`` lies in the range (False for NaN)."""
        return self.minimum <= value <= self.maximum

    def check(self, name: str, value: object) -> np.ndarray:
        """``value`` as a float64 array, every element finite and in the range; else a
        ``ValueError`` naming ``name``, the first bad value and its index."""
        arr = as_float_array(name, value)
        bad = (arr < self.minimum) | (arr > self.maximum)
        if bad.any():
            idx = np.argwhere(bad)[0]
            where = "" if arr.ndim == 0 else f" at index {tuple(int(i) for i in idx)}"
            raise ValueError(
                f"{name} must be in {self.text()}, got {arr[tuple(idx)].item()!r}{where}"
            )
        return arr

    def check_float(self, name: str, value: float) -> float:
        """:meth:`check` for one real number, without numpy when it is in range (the scalar
        fast paths); returns it as a float."""
        if isinstance(value, float) and self.minimum <= value <= self.maximum:
            return float(value)  # (a Python float, or numpy's float64, a float subclass)
        arr = self.check(name, value)  # anything else: converted, or the error worded
        if arr.ndim != 0:
            raise ValueError(f"{name} must be a single number, got shape {arr.shape}")
        return float(arr)


SPEED = Bound(
    "speed V_s",
    1.0,
    100.0,
    "m/s",
    "from walking pace (3.6 km/h) to 360 km/h: any road vehicle",
)
LENGTH = Bound(
    "longitudinal length S_x (and S_x,min, S_x,max)",
    1.0,
    10_000.0,
    "m",
    "from a one-metre swerve to a ten-kilometre drift across the lane",
)
LANE_WIDTH = Bound(
    "lateral displacement S_y (lane width)",
    1.0,
    10.0,
    "m",
    "from a narrow lane to two wide ones",
)
ACCEL_LIMIT = Bound(
    "lateral acceleration limit a_lim",
    0.01,
    100.0,
    "m/s²",
    "from 0.001 g to 10 g",
)

PHYSICAL: dict[str, Bound] = {
    "speed": SPEED,
    "sx": LENGTH,
    "lane_width": LANE_WIDTH,
    "a_lim": ACCEL_LIMIT,
}
"""The physical bounds by the name the API's arguments use."""

MAX_SCENARIOS = 10_000_000
"""Most scenarios one call draws or runs at once (a synthetic batch, the vector environment's
``num_envs``, the study's scenario sample): a few float64 arrays of this length are about
0.4 GB, and more is refused rather than left to fail while allocating."""


def check_scenario_one(
    speed: float, sx_min: float, sx_max: float, a_lim: float, sy: float, sy_name: str = "sy"
) -> tuple[float, float, float, float, float]:
    """The five numbers of one scenario as floats, each in its bound and ``sx_min < sx_max``,
    else a ``ValueError`` naming the argument (``sy`` as ``sy_name``); the scalar fast paths:
    no numpy array for valid Python floats."""
    v = SPEED.check_float("speed", speed)
    lo = LENGTH.check_float("sx_min", sx_min)
    hi = LENGTH.check_float("sx_max", sx_max)
    if not lo < hi:
        raise ValueError(f"sx_min must be < sx_max, got sx_min={lo!r}, sx_max={hi!r}")
    return v, lo, hi, ACCEL_LIMIT.check_float("a_lim", a_lim), LANE_WIDTH.check_float(sy_name, sy)
