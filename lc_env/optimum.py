"""The optimal lane-change length S_x* (DESIGN.md, "The optimum"), in one place.

For a profile with peak lateral-acceleration limit ``a_lim`` the candidate set is every S_x in
[S_x,min, S_x,max] whose peak |a_y| (eq. 8) is at most ``a_lim``. S_x* is the candidate with the
shortest duration (eqs. 10–11). When no candidate meets the limit, S_x* is the candidate with the
lowest peak |a_y|, which is S_x,max, and the limit is flagged unreachable. Under constant speed
T = S_x / V_s grows with S_x and peak |a_y| falls with S_x, so

    S_x* = clip(sqrt(6 S_y V_s² / a_lim), S_x,min, S_x,max),
    limit reachable  ⇔  sqrt(6 S_y V_s² / a_lim) ≤ S_x,max.

For the quintic family (:mod:`lc_env.families`) the same argument holds with 10/√3 in place of
6: its S_x* is √((10/√3)/6) ≈ 0.981 times the cubic's wherever neither is clipped.

:func:`optimal_sx_with_feasibility` / :func:`optimal_sx` are the validated, vectorised forms (the
oracle's labels, the scoring of batches); :func:`optimal_sx_one` is the same formula on plain
floats for the environment's per-episode hot path (a test checks they agree bit for bit).
``planner.oracle`` re-exports the vectorised forms and adds the exhaustive search.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np

from lc_env.bounds import ACCEL_LIMIT, LANE_WIDTH, LENGTH, SPEED, check_scenario_one
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.families import Family
from lc_env.trajectory import sx_for_peak_accel
from lc_env.validation import require_ordered_range

__all__ = [
    "LIMIT_RTOL",
    "within_limit",
    "scenario_arrays",
    "optimal_sx_with_feasibility",
    "optimal_sx",
    "optimal_sx_one",
    "optimal_sx_trusted",
]

LIMIT_RTOL = 1e-9
"""Relative slack when comparing a peak |a_y| (or S_x) against its limit: sqrt() then squaring
may move S_x* by an ulp, and S_x* must still count as meeting the limit."""


@overload
def within_limit(value: np.ndarray, limit: np.ndarray | float) -> np.ndarray: ...
@overload
def within_limit(value: float, limit: np.ndarray) -> np.ndarray: ...
@overload
def within_limit(value: float, limit: float) -> bool | np.bool_: ...
def within_limit(
    value: np.ndarray | float, limit: np.ndarray | float
) -> np.ndarray | bool | np.bool_:
    """``value <= limit`` up to :data:`LIMIT_RTOL` (arrays broadcast; floats give a bool).

    Used for "peak |a_y| meets a_lim" and for "the unconstrained optimum fits below S_x,max".
    """
    return value <= limit * (1.0 + LIMIT_RTOL)


def scenario_arrays(
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    sy: object = DEFAULT_LANE_WIDTH,
) -> tuple[np.ndarray, ...]:
    """Validate and broadcast (speed, sx_min, sx_max, a_lim, sy) to float64 arrays of one shape.

    Raises ``ValueError`` naming the argument for a non-finite or non-positive value, or for
    sx_min ≥ sx_max.
    """
    v = SPEED.check("speed", speed)
    lo, hi = require_ordered_range("sx_min", sx_min, "sx_max", sx_max)
    lo, hi = LENGTH.check("sx_min", lo), LENGTH.check("sx_max", hi)
    a = ACCEL_LIMIT.check("a_lim", a_lim)
    s = LANE_WIDTH.check("sy", sy)
    return tuple(np.broadcast_arrays(v, lo, hi, a, s))


def optimal_sx_with_feasibility(
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    family: str | Family = "cubic",
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form S_x* (m) and whether the limit can be met inside the range.

    The arguments but ``family`` broadcast together.

    Args:
        speed: V_s, m/s (> 0). sx_min, sx_max: feasible range, m (0 < sx_min < sx_max).
        a_lim: peak lateral-acceleration limit, m/s² (> 0). sy: lateral displacement, m (> 0).
        family: ``"cubic"`` (the paper's) or ``"quintic"``.

    Returns:
        ``(sx_star, feasible)``: float64 and bool arrays of the broadcast shape.
    """
    v, lo, hi, a, s = scenario_arrays(speed, sx_min, sx_max, a_lim, sy)
    unconstrained = sx_for_peak_accel(v, a, s, family=family)
    return np.clip(unconstrained, lo, hi), within_limit(unconstrained, hi)


def optimal_sx(
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Closed-form S_x*, m; see :func:`optimal_sx_with_feasibility` for the arguments."""
    return optimal_sx_with_feasibility(speed, sx_min, sx_max, a_lim, sy, family=family)[0]


def optimal_sx_one(
    speed: float,
    sx_min: float,
    sx_max: float,
    a_lim: float,
    sy: float = DEFAULT_LANE_WIDTH,
    family: Family | None = None,
) -> tuple[float, bool]:
    """:func:`optimal_sx_with_feasibility` for one scenario, in plain Python floats.

    The environment's fast path: the inputs are checked on plain floats
    (:func:`lc_env.bounds.check_scenario_one`), so a valid call allocates no numpy array;
    ``family`` is a :class:`Family`, or None for the cubic. Same operations in the same order as
    the vectorised form, hence the same bits (IEEE sqrt is correctly rounded in both).

    Returns:
        ``(sx_star m, limit_reachable)``.
    """
    speed, sx_min, sx_max, a_lim, sy = check_scenario_one(speed, sx_min, sx_max, a_lim, sy)
    return optimal_sx_trusted(speed, sx_min, sx_max, a_lim, sy, family)


def optimal_sx_trusted(
    speed: float, sx_min: float, sx_max: float, a_lim: float, sy: float, family: Family | None
) -> tuple[float, bool]:
    """:func:`optimal_sx_one` on floats the caller has checked (``score_one`` checks them
    once for both)."""
    c = 6.0 if family is None else family.peak_accel
    unconstrained = speed * math.sqrt(c * sy / a_lim)
    return min(max(unconstrained, sx_min), sx_max), unconstrained <= sx_max * (1.0 + LIMIT_RTOL)
