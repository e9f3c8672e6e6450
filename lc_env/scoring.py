"""Vectorised scoring of lane changes: the figures ``LaneChange-v0`` reports, and its reward.

One call scores any number of lane changes at once (numpy broadcasting), so the environment and
the comparison study (10,000 episodes × a dozen policies) share one implementation.

Figures (constant longitudinal speed V_s, paper §II.B)
------------------------------------------------------
- ``duration`` T = S_x / V_s, s (eq. 11).
- ``peak_lateral_accel`` 6 S_y V_s² / S_x², m/s² (eq. 8), and ``meets_limit`` = peak ≤ a_lim.
- ``lateral_jerk``: the peak |jerk|, m/s³: for the cubic the magnitude of its constant interior
  jerk 12 S_y V_s³ / S_x³, with ``endpoint_accel_step`` the a_y step at each end (= peak; see
  :mod:`lc_env.trajectory`); for the quintic 60 S_y V_s³ / S_x³ at its ends, with no step.
  ``rms_lateral_jerk``: the RMS jerk over the lane change, m/s³ (the cubic's impulses excluded).

Every function takes ``family="cubic"`` (default, the paper's) or ``"quintic"``
(:mod:`lc_env.families`): the peak-|a_y| constant 6 becomes 10/√3, in the figures, in S_x* and
in T_ref below.
- ``comfort_level`` / :func:`comfort_label`: a class on a five-level verbal scale (below).
- ``mobility``: T_fastest / T = S_x,min / S_x in (0, 1], the manoeuvre's speed relative to the
  fastest lane change the traffic allows (1 = as fast as the range permits).
- ``sx_star``: the profile's oracle S_x* (DESIGN.md), and ``regret`` = reward(S_x*) − reward(S_x)
  (≥ 0 in a collision-free scenario).

Comfort classes
---------------
The paper (§IV.B, after de Winkel et al. [17]) places its three limits on the verbal comfort scale
of [17]: 0.03 g ≈ "excellent", 0.12 g ≈ "so-so", 0.30 g ≈ "terrible". Only these three anchors
are given, so we interpolate two more labels at the geometric means of neighbouring anchors
("good" 0.06 g, "bad" 0.19 g) and put the class boundaries at the geometric means of neighbouring
anchors: 0.042 g, 0.085 g, 0.151 g, 0.239 g (:data:`COMFORT_BOUNDS`). The intermediate labels and
the boundaries are our construction, not values from [17]; each named profile's limit falls in
the class of its anchor.

Reward
------
With T_ref = sqrt(6 S_y / a_lim) (the duration of the unconstrained optimum, a per-profile
constant) and q = T / T_ref,

    r = −T / T_ref − λ · max(0, ln(peak / a_lim)) − c · collision.

Under constant speed peak / a_lim = 1 / q², so for q < 1 the penalty is 2 λ ln(1/q) and
dr/dq = −1 + 2λ/q > 0 for every q < 1 as soon as λ ≥ 1/2, while dr/dq = −1 for q > 1. The reward
is therefore unimodal in S_x with its maximum at q = 1, i.e. S_x = V_s T_ref, and on a range
[S_x,min, S_x,max] it is maximised by clip(V_s T_ref, S_x,min, S_x,max) = the profile's S_x*,
whether or not the limit is reachable. λ = 2 (default) leaves margin. The logarithm keeps the
penalty on the scale of the duration term: over the observation bounds and the named profiles
both terms stay below 17, whereas a linear excess (peak / a_lim − 1, which also satisfies the
argument for λ ≥ 1/2) reaches ~3000 at S_x = 5 m and 120 km/h under the comfort profile and
swamps everything else in RL training. The collision penalty c = 50 exceeds the whole range of
the collision-free reward for the named profiles, so any collision-free choice beats a collision.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.bounds import ACCEL_LIMIT, LANE_WIDTH, LENGTH, SPEED, check_scenario_one
from lc_env.constants import DEFAULT_LANE_WIDTH, G
from lc_env.families import CUBIC, Family
from lc_env.families import family as _family
from lc_env.optimum import optimal_sx_trusted, optimal_sx_with_feasibility, within_limit
from lc_env.trajectory import (
    duration,
    peak_lateral_accel,
)
from lc_env.validation import as_config, as_float_array, require_ordered_range

__all__ = [
    "COMFORT_LABELS",
    "COMFORT_ANCHORS",
    "COMFORT_BOUNDS",
    "RewardConfig",
    "Scores",
    "comfort_level",
    "comfort_label",
    "reference_duration",
    "reward",
    "score",
    "score_one",
    "score_trusted",
]

COMFORT_LABELS = ("excellent", "good", "so-so", "bad", "terrible")
"""Verbal comfort classes, best first; ``comfort_level`` k indexes this tuple."""

COMFORT_ANCHORS = tuple(
    a * G for a in (0.03, math.sqrt(0.03 * 0.12), 0.12, math.sqrt(0.12 * 0.30), 0.30)
)
"""Representative peak |a_y| of each class, m/s² (0.03, 0.06, 0.12, 0.19, 0.30 g)."""

COMFORT_BOUNDS = tuple(math.sqrt(a * b) for a, b in zip(COMFORT_ANCHORS[:-1], COMFORT_ANCHORS[1:]))
"""Upper bounds (inclusive) of the first four classes, m/s² (0.042, 0.085, 0.151, 0.239 g)."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (module notes).

    Attributes:
        excess_weight: λ, weight of the log-excess of peak |a_y| over the limit; must be ≥ 1/2 so
            that the profile's S_x* maximises the reward.
        collision_penalty: c, subtracted when the lane change collides (≥ 0).
    """

    excess_weight: float = 2.0
    collision_penalty: float = 50.0

    def __post_init__(self) -> None:
        lam = float(as_float_array("excess_weight", self.excess_weight))
        if lam < 0.5:
            raise ValueError(
                f"excess_weight must be >= 0.5 (else S_x* no longer maximises the reward), "
                f"got {self.excess_weight!r}"
            )
        c = float(as_float_array("collision_penalty", self.collision_penalty))
        if c < 0:
            raise ValueError(f"collision_penalty must be >= 0, got {self.collision_penalty!r}")
        object.__setattr__(self, "excess_weight", lam)
        object.__setattr__(self, "collision_penalty", c)


_DEFAULT_CONFIG = RewardConfig()


@dataclass(frozen=True)
class Scores:
    """Scores of a batch of lane changes; every field is an array of the broadcast shape.

    Attributes:
        sx: S_x, m. duration: T, s. peak_lateral_accel: peak |a_y|, m/s².
        lateral_jerk: peak |jerk|, m/s³ (the cubic's: interior). endpoint_accel_step: a_y step
        at each end, m/s² (0 for the quintic). rms_lateral_jerk: RMS jerk, m/s³.
        meets_limit: peak ≤ a_lim (bool). comfort_level: index into :data:`COMFORT_LABELS` (int).
        mobility: S_x,min / S_x in (0, 1]. collision: bool. sx_star: the profile's S_x*, m.
        limit_reachable: S_x* meets the limit (bool). reward: see module notes.
        regret: reward(S_x*) − reward, ≥ 0 without collision.
    """

    sx: np.ndarray
    duration: np.ndarray
    peak_lateral_accel: np.ndarray
    lateral_jerk: np.ndarray
    endpoint_accel_step: np.ndarray
    rms_lateral_jerk: np.ndarray
    meets_limit: np.ndarray
    comfort_level: np.ndarray
    mobility: np.ndarray
    collision: np.ndarray
    sx_star: np.ndarray
    limit_reachable: np.ndarray
    reward: np.ndarray
    regret: np.ndarray


def comfort_level(peak: object) -> np.ndarray:
    """Comfort class index (0 = excellent … 4 = terrible) of peak |a_y| values in m/s²."""
    p = as_float_array("peak", peak)
    return np.searchsorted(np.asarray(COMFORT_BOUNDS), p, side="left").astype(np.int64)


def comfort_label(peak: float) -> str:
    """Verbal comfort class of one peak |a_y| in m/s²."""
    return COMFORT_LABELS[int(comfort_level(peak))]


def reference_duration(
    a_lim: object, lane_width: object = DEFAULT_LANE_WIDTH, *, family: str | Family = "cubic"
) -> np.ndarray:
    """T_ref = sqrt(c S_y / a_lim), s (c = 6 cubic, 10/√3 quintic): duration of the profile's
    unconstrained optimum."""
    c = _family(family).peak_accel
    return np.sqrt(
        c * LANE_WIDTH.check("lane_width", lane_width) / ACCEL_LIMIT.check("a_lim", a_lim)
    )


def _sqrt(x: Any) -> Any:
    return math.sqrt(x) if isinstance(x, float) else np.sqrt(x)


def _comfort_level(peak: Any) -> Any:
    """:func:`comfort_level` without its checks: an int for a float, else an int64 array."""
    if isinstance(peak, float):
        return bisect_left(COMFORT_BOUNDS, peak)  # = searchsorted(side="left")
    return np.searchsorted(COMFORT_BOUNDS, peak, side="left").astype(np.int64)


def _log_excess(peak: Any, a_lim: Any) -> Any:
    """max(0, ln(peak / a_lim)): floats (``math``) or arrays (numpy)."""
    if isinstance(peak, float):
        return max(0.0, math.log(peak / a_lim))
    return np.maximum(0.0, np.log(peak / a_lim))


def _reward(T: Any, peak: Any, t_ref: Any, a_lim: Any, collision: Any, cfg: RewardConfig) -> Any:
    """The reward (module notes) from T (s) and peak |a_y| (m/s²): floats or arrays."""
    excess = _log_excess(peak, a_lim)
    return -T / t_ref - cfg.excess_weight * excess - cfg.collision_penalty * collision


def _figures(
    sx: Any,
    speed: Any,
    sx_min: Any,
    a_lim: Any,
    lane_width: Any,
    collision: Any,
    sx_star: Any,
    reachable: Any,
    cfg: RewardConfig,
    fam: Family,
) -> dict[str, Any]:
    """Every score of :class:`Scores` (``limit_reachable`` left out when None), from valid inputs: the one
    definition of the formulas, for plain floats (:func:`score_one`, the environment) and for
    numpy arrays of one shape (:func:`score`, the study; :func:`score_trusted`, the vector env).
    The operations and their order are the same in both, so they differ at most where
    ``math`` and numpy round ``log`` or ``**`` differently (a test checks 1e-12)."""
    sy = lane_width
    T = sx / speed
    peak = fam.peak_accel * sy * (speed * speed) / (sx * sx)
    t_ref = _sqrt(fam.peak_accel * sy / a_lim)
    T_star = sx_star / speed
    peak_star = fam.peak_accel * sy * (speed * speed) / (sx_star * sx_star)
    r = _reward(T, peak, t_ref, a_lim, collision, cfg)
    r_star = _reward(T_star, peak_star, t_ref, a_lim, False, cfg)
    if fam.end_step:
        step = peak
    else:
        step = 0.0 if isinstance(peak, float) else np.zeros_like(peak)
    scores = {
        "sx": sx,
        "duration": T,
        "peak_lateral_accel": peak,
        "lateral_jerk": fam.peak_jerk * sy * speed**3 / sx**3,
        "endpoint_accel_step": step,
        "rms_lateral_jerk": fam.rms_jerk * sy * speed**3 / sx**3,
        "meets_limit": within_limit(peak, a_lim),
        "comfort_level": _comfort_level(peak),
        "mobility": sx_min / sx,
        "collision": collision,
        "sx_star": sx_star,
        "limit_reachable": reachable,
        "reward": r,
        "regret": r_star - r,
    }
    if reachable is None:
        del scores["limit_reachable"]
    return scores


def reward(
    sx: object,
    speed: object,
    a_lim: object,
    lane_width: object = DEFAULT_LANE_WIDTH,
    collision: object = False,
    config: RewardConfig | None = None,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Reward of lane changes of length ``sx`` (m) at ``speed`` (m/s) for limit ``a_lim`` (m/s²).

    All arguments broadcast; ``collision`` is a bool array. See the module notes for the formula.
    """
    fam = _family(family)
    cfg = as_config("config", config, RewardConfig)
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    a = ACCEL_LIMIT.check("a_lim", a_lim)
    sy = LANE_WIDTH.check("lane_width", lane_width)
    col = _collision(collision)
    T = duration(sx_a, v, sy)
    peak = peak_lateral_accel(sx_a, v, sy, family=fam)
    return _reward(T, peak, reference_duration(a, sy, family=fam), a, col, cfg)


def score(
    sx: object,
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    lane_width: object = DEFAULT_LANE_WIDTH,
    collision: object = False,
    config: RewardConfig | None = None,
    *,
    family: str | Family = "cubic",
) -> Scores:
    """Score lane changes of length ``sx`` in scenarios (speed, sx_min, sx_max).

    The arguments but ``config`` and ``family`` broadcast together (e.g. shape (N,) scenarios
    against (P, N) policies' choices).

    Args:
        sx: S_x, m (> 0). speed: V_s, m/s (> 0). sx_min, sx_max: the feasible range, m
            (0 < sx_min < sx_max). a_lim: the profile's limit, m/s² (> 0). lane_width: S_y, m.
        collision: whether each lane change collided (bool).
        config: reward weights.
        family: ``"cubic"`` or ``"quintic"``.

    Returns:
        :class:`Scores` with arrays of the broadcast shape.
    """
    fam = _family(family)
    cfg = as_config("config", config, RewardConfig)
    sx_a = LENGTH.check("sx", sx)
    v = SPEED.check("speed", speed)
    lo, hi = require_ordered_range("sx_min", sx_min, "sx_max", sx_max)
    lo, hi = LENGTH.check("sx_min", lo), LENGTH.check("sx_max", hi)
    a = ACCEL_LIMIT.check("a_lim", a_lim)
    sy = LANE_WIDTH.check("lane_width", lane_width)
    col = _collision(collision)
    shape = np.broadcast_shapes(
        sx_a.shape, v.shape, lo.shape, hi.shape, a.shape, sy.shape, col.shape
    )
    sx_a, v, lo, hi, a, sy, col = (np.broadcast_to(x, shape) for x in (sx_a, v, lo, hi, a, sy, col))

    sx_star, reachable = optimal_sx_with_feasibility(v, lo, hi, a, sy, family=fam)
    sx_a = np.array(sx_a, dtype=np.float64)
    return Scores(**_figures(sx_a, v, lo, a, sy, np.array(col), sx_star, reachable, cfg, fam))


def _collision(collision: object) -> np.ndarray:
    """``collision`` as a bool array, from bools only (a string or a number is refused rather
    than read as true)."""
    col = np.asarray(collision)
    if col.dtype.kind != "b":
        raise ValueError(f"collision must be a bool or bool array, got {collision!r}")
    return col


def score_one(
    sx: float,
    speed: float,
    sx_min: float,
    sx_max: float,
    a_lim: float,
    lane_width: float = DEFAULT_LANE_WIDTH,
    collision: bool = False,
    config: RewardConfig | None = None,
    family: Family | None = None,
) -> dict[str, float | bool | int]:
    """:func:`score` for one lane change, in plain Python floats (the environment's fast path).

    The formulas of :func:`score` (one definition, :func:`_figures`), with the same checks
    (:mod:`lc_env.bounds`, ``sx_min < sx_max``) done on plain floats, so that a valid call
    allocates no numpy array; ``family`` is a :class:`Family` or its name, or None for the
    cubic.
    """
    sx = LENGTH.check_float("sx", sx)
    speed, sx_min, sx_max, a_lim, lane_width = check_scenario_one(
        speed, sx_min, sx_max, a_lim, lane_width, "lane_width"
    )
    fam = CUBIC if family is None else _family(family)
    sx_star, reachable = optimal_sx_trusted(speed, sx_min, sx_max, a_lim, lane_width, fam)
    cfg = _DEFAULT_CONFIG if config is None else as_config("config", config, RewardConfig)
    if not isinstance(collision, (bool, np.bool_)):
        raise ValueError(f"collision must be a bool, got {collision!r}")
    col = bool(collision)
    return _figures(sx, speed, sx_min, a_lim, lane_width, col, sx_star, reachable, cfg, fam)


def score_trusted(
    sx: np.ndarray,
    speed: np.ndarray,
    sx_min: np.ndarray,
    sx_max: np.ndarray,
    a_lim: float,
    lane_width: float,
    config: RewardConfig,
    sx_star: np.ndarray,
    family: Family | None = None,
) -> dict[str, np.ndarray]:
    """:func:`score_one` for (N,) float64 arrays of collision-free lane changes, unvalidated:
    the native vector environment's fast path (it validated its inputs and knows S_x* from the
    reset). The formulas of :func:`score` and :func:`score_one` (:func:`_figures`)."""
    fam = CUBIC if family is None else family
    collision = np.zeros(sx.shape, dtype=bool)
    return _figures(sx, speed, sx_min, a_lim, lane_width, collision, sx_star, None, config, fam)
