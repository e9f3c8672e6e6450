"""Gap acceptance: the feasible range [S_x,min, S_x,max] from the surrounding traffic.

Shared by the environment's highway scenarios and by the extraction of recorded (highD) lane
changes, so both derive the range the same way.

Model
-----
The ego starts at the origin at speed V (constant) and changes lane along the cubic of eq. (6):
x_e(t) = V t, y_e(t) = S_y h(V t / S_x) with h(u) = 3u² − 2u³, for 0 ≤ t ≤ T = S_x / V (or, with
``family="quintic"``, h(u) = 10u³ − 15u⁴ + 6u⁵, :mod:`lc_env.families`); after
that it keeps to the target lane (y_e = S_y) for ``post_horizon`` seconds. Each surrounding
vehicle j is predicted at constant speed: x_j(t) = x_j + v_j t, y_j fixed.

Ego and vehicle j *overlap laterally* when |y_e − y_j| < (W_e + W_j)/2 + ``lateral_margin``.
While they overlap, the bumper-to-bumper gap must stay above a safe gap: if j is ahead,
``min_gap + time_headway·V`` (the ego follows); if j is behind, ``min_gap + time_headway·v_j``
(j follows). A candidate S_x is **feasible** when no vehicle violates its safe gap at any time of
[0, T + post_horizon].

Because h is monotone and the relative longitudinal motion is linear in t, both the lateral
overlap and the gap violation are time intervals, found in closed form; the check is exact (no
time sampling) and vectorised over candidates × vehicles.

Candidates are S_x on a grid of ``resolution`` metres over ``sx_bounds`` (default [5, 250] m).
The feasible range is the longest contiguous run of feasible candidates (ties go to the shorter
S_x); a run narrower than ``min_width`` counts as no feasible range.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from lc_env.bounds import LANE_WIDTH, LENGTH, SPEED
from lc_env.constants import SX_BOUNDS
from lc_env.families import Family
from lc_env.families import family as _family
from lc_env.trajectory import MAX_SAMPLES
from lc_env.validation import as_float_array, require_positive

__all__ = [
    "GapAcceptanceConfig",
    "SurroundingVehicles",
    "FeasibleRange",
    "candidate_feasibility",
    "feasible_range",
    "clearance_along",
    "predicted_collision",
    "inverse_progress",
]


@dataclass(frozen=True)
class GapAcceptanceConfig:
    """Parameters of the gap-acceptance model. Lengths m, times s.

    Attributes:
        ego_length, ego_width: ego footprint (highway-env's default car is 5 m × 2 m).
        min_gap: standstill bumper-to-bumper gap s0.
        time_headway: headway added to the gap, times the follower's speed.
        lateral_margin: extra lateral clearance for counting two vehicles as overlapping.
        post_horizon: time after the manoeuvre during which the target-lane gap must hold.
        sx_bounds: the candidate range (DESIGN.md: 5 m ≤ S_x,min < S_x,max ≤ 250 m).
        resolution: candidate spacing.
        min_width: narrowest range accepted as feasible.
    """

    ego_length: float = 5.0
    ego_width: float = 2.0
    min_gap: float = 2.0
    time_headway: float = 0.5
    lateral_margin: float = 0.0
    post_horizon: float = 1.0
    sx_bounds: tuple[float, float] = SX_BOUNDS
    resolution: float = 0.5
    min_width: float = 5.0

    def __post_init__(self) -> None:
        for name in ("ego_length", "ego_width", "resolution"):
            require_positive(name, getattr(self, name))
        for name in ("min_gap", "time_headway", "lateral_margin", "post_horizon", "min_width"):
            v = float(as_float_array(name, getattr(self, name)))
            if v < 0:
                raise ValueError(f"{name} must be >= 0, got {v!r}")
        bounds = as_float_array("sx_bounds", self.sx_bounds)
        if bounds.shape != (2,):
            raise ValueError(f"sx_bounds must be a pair (lo, hi), got {self.sx_bounds!r}")
        lo, hi = float(bounds[0]), float(bounds[1])
        if not 0 < lo < hi:
            raise ValueError(f"sx_bounds must satisfy 0 < lo < hi, got {self.sx_bounds!r}")
        object.__setattr__(self, "sx_bounds", (lo, hi))  # a list from JSON/YAML → a tuple

    def candidates(self) -> np.ndarray:
        """The candidate S_x grid, m."""
        lo, hi = self.sx_bounds
        n = int(np.floor((hi - lo) / self.resolution + 1e-9))
        return lo + self.resolution * np.arange(n + 1)


@dataclass(frozen=True)
class SurroundingVehicles:
    """Surrounding vehicles at the start of the lane change, in the ego's frame. Shapes (J,).

    Attributes:
        x: longitudinal position of each centre relative to the ego's centre, m, positive ahead.
        y: lateral position of each centre relative to the ego's lane centre, m, in the same
            sense as the (signed) lateral displacement S_y of the lane change.
        speed: longitudinal speed, m/s, along the ego's driving direction.
        length, width: footprint, m.
    """

    x: np.ndarray
    y: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    width: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("x", "y", "speed", "length", "width"):
            arrays[name] = np.atleast_1d(as_float_array(name, getattr(self, name)))
        n = arrays["x"].shape
        for name, arr in arrays.items():
            if arr.ndim != 1 or arr.shape != n:
                raise ValueError(f"{name} must have shape {n}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if (arrays["length"] <= 0).any() or (arrays["width"] <= 0).any():
            raise ValueError("length and width must be > 0")

    @classmethod
    def empty(cls) -> SurroundingVehicles:
        z = np.zeros(0)
        return cls(z, z, z, z, z)

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass(frozen=True)
class FeasibleRange:
    """Result of :func:`feasible_range`.

    Attributes:
        feasible: whether a range of at least ``min_width`` exists.
        sx_min, sx_max: the range, m (NaN when not feasible).
        candidates: the S_x grid checked, m, shape (K,).
        mask: per-candidate feasibility, shape (K,).
    """

    feasible: bool
    sx_min: float
    sx_max: float
    candidates: np.ndarray
    mask: np.ndarray


def inverse_progress(c: np.ndarray, family: str | Family = "cubic") -> np.ndarray:
    """Solve h(u) = c for u in [0, 1] (c clipped to [0, 1]).

    Cubic, h(u) = 3u² − 2u³, in closed form: with u = 1/2 + sin φ, h(u) = 1/2 + sin(3φ)/2, so
    u = 1/2 + sin(arcsin(2c − 1)/3). Quintic (increasing on [0, 1], no closed form): bisection to
    the last bit (53 halvings of [0, 1]).
    """
    c = np.clip(c, 0.0, 1.0)
    fam = _family(family)
    if fam.name == "cubic":
        return 0.5 + np.sin(np.arcsin(2.0 * c - 1.0) / 3.0)
    lo, hi = np.zeros_like(c), np.ones_like(c)
    for _ in range(53):
        mid = 0.5 * (lo + hi)
        below = fam.shape(mid) < c
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _conflict_flags(
    sx: np.ndarray,
    speed: float,
    others: SurroundingVehicles,
    sy: float,
    cfg: GapAcceptanceConfig,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Bool (K, J): candidate k conflicts with vehicle j. ``sx`` has shape (K,)."""
    sx = np.asarray(sx, dtype=np.float64)[:, None]
    direction = 1.0 if sy > 0 else -1.0
    abs_sy = abs(sy)
    y = direction * others.y[None, :]  # now the lane change goes from 0 to +|S_y|
    half = 0.5 * (cfg.ego_width + others.width[None, :]) + cfg.lateral_margin
    # Lateral overlap while y_e in (y - half, y + half); y_e = |S_y| h(u) is increasing in u.
    lo_c = (y - half) / abs_sy
    hi_c = (y + half) / abs_sy
    overlaps = (hi_c > 0.0) & (lo_c < 1.0)
    u_in = np.where(lo_c <= 0.0, 0.0, inverse_progress(lo_c, family))
    T = sx / speed
    t_in = u_in * T
    # Still overlapping at the end of the manoeuvre -> overlap continues through post_horizon.
    t_out = np.where(hi_c >= 1.0, T + cfg.post_horizon, inverse_progress(hi_c, family) * T)
    # Longitudinal violation: d(t) = d0 + (v_j - V) t in (-R_behind, R_ahead).
    half_len = 0.5 * (cfg.ego_length + others.length[None, :])
    r_ahead = half_len + cfg.min_gap + cfg.time_headway * speed
    r_behind = half_len + cfg.min_gap + cfg.time_headway * np.maximum(others.speed[None, :], 0.0)
    d0 = others.x[None, :]
    dv = others.speed[None, :] - speed
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (-r_behind - d0) / dv
        tb = (r_ahead - d0) / dv
    moving = dv != 0.0
    v_lo = np.where(
        moving, np.minimum(ta, tb), np.where((d0 > -r_behind) & (d0 < r_ahead), -np.inf, np.inf)
    )
    v_hi = np.where(
        moving, np.maximum(ta, tb), np.where((d0 > -r_behind) & (d0 < r_ahead), np.inf, -np.inf)
    )
    # Open violation interval (v_lo, v_hi) meets closed overlap interval [t_in, t_out].
    return overlaps & (v_lo < t_out) & (v_hi > t_in)


def _signed_displacement(sy: object) -> float:
    """``sy`` (m) as a float whose magnitude is in :data:`lc_env.bounds.LANE_WIDTH` (its sign is
    the direction), else a ``ValueError`` naming it."""
    sy_f = float(as_float_array("sy", sy))
    if not LANE_WIDTH.contains(abs(sy_f)):
        raise ValueError(f"|sy| must be in {LANE_WIDTH.text()} (signed), got {sy_f!r}")
    return sy_f


def candidate_feasibility(
    speed: float,
    others: SurroundingVehicles,
    sy: float,
    candidates: np.ndarray,
    config: GapAcceptanceConfig | None = None,
    *,
    family: str | Family = "cubic",
) -> np.ndarray:
    """Per-candidate feasibility (bool, shape (K,)) of lane changes of length ``candidates`` (m).

    Args:
        speed: ego speed V_s, m/s (> 0).
        others: surrounding vehicles in the ego frame.
        sy: signed lateral displacement of the lane change, m (non-zero).
        candidates: S_x values to check, m (> 0), shape (K,).
        config: model parameters.
        family: the lane change's shape, ``"cubic"`` or ``"quintic"``.
    """
    fam = _family(family)
    cfg = config or GapAcceptanceConfig()
    v = float(SPEED.check("speed", speed))
    sy_f = _signed_displacement(sy)
    cand = np.atleast_1d(LENGTH.check("candidates", candidates))
    if len(others) == 0:
        return np.ones(cand.shape, dtype=bool)
    return ~np.any(_conflict_flags(cand, v, others, sy_f, cfg, fam), axis=1)


def feasible_range(
    speed: float,
    others: SurroundingVehicles,
    sy: float,
    config: GapAcceptanceConfig | None = None,
    *,
    min_sx_max: float = 0.0,
) -> FeasibleRange:
    """The feasible S_x range: the longest contiguous run of feasible candidates (see module).

    Args:
        speed, others, sy, config: as :func:`candidate_feasibility`.
        min_sx_max: only runs that reach at least this S_x (m) count. The highway scenarios pass
            the shortest S_x that meets the most permissive profile (0.30 g), so that, as in the
            synthetic source, some conflict-free lane change of the range is one a driver would
            make; runs that end below it (e.g. [5, 30] m at 100 km/h, a 1 g swerve) are ignored.
    """
    cfg = config or GapAcceptanceConfig()
    reach = float(as_float_array("min_sx_max", min_sx_max))
    cand = cfg.candidates()
    mask = candidate_feasibility(speed, others, sy, cand, cfg)
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, stops = edges[0::2], edges[1::2] - 1  # inclusive run ends
    widths = cand[stops] - cand[starts]
    eligible = (widths >= max(cfg.min_width, cfg.resolution)) & (cand[stops] >= reach)
    if eligible.any():
        best = int(np.argmax(np.where(eligible, widths, -np.inf)))  # first max: shorter S_x
        return FeasibleRange(True, float(cand[starts[best]]), float(cand[stops[best]]), cand, mask)
    return FeasibleRange(False, float("nan"), float("nan"), cand, mask)


def clearance_along(
    sx: float,
    speed: float,
    others: SurroundingVehicles,
    sy: float,
    config: GapAcceptanceConfig | None = None,
    dt: float = 0.05,
    *,
    family: str | Family = "cubic",
) -> tuple[float, float]:
    """Smallest bumper-to-bumper gap (m) and time-to-collision (s) to laterally overlapping
    vehicles along the constant-speed prediction of a lane change of length ``sx``.

    Sampled every ``dt`` seconds over [0, T + post_horizon]. A negative gap means the footprints
    overlap (a predicted collision). Returns ``(inf, inf)`` if no vehicle ever overlaps laterally;
    TTC is ``inf`` when no overlapping pair is closing.
    """
    cfg = config or GapAcceptanceConfig()
    v = float(SPEED.check("speed", speed))
    sx_f = float(LENGTH.check("sx", sx))
    sy_f = _signed_displacement(sy)
    dt_f = float(require_positive("dt", dt))
    T = sx_f / v
    if not (T + cfg.post_horizon) / dt_f < MAX_SAMPLES:  # (may overflow to inf: refused too)
        raise ValueError(
            f"dt={dt_f!r} s gives more than MAX_SAMPLES={MAX_SAMPLES} samples over the "
            f"{T + cfg.post_horizon!r} s prediction; use a coarser step"
        )
    if len(others) == 0:
        return float("inf"), float("inf")
    t = np.append(np.arange(0.0, T + cfg.post_horizon, dt_f), T + cfg.post_horizon)
    u = np.clip(v * t / sx_f, 0.0, 1.0)
    fam = _family(family)
    y_e = sy_f * u**2 * (3.0 - 2.0 * u) if fam.name == "cubic" else sy_f * fam.shape(u)
    half_w = 0.5 * (cfg.ego_width + others.width) + cfg.lateral_margin
    overlap = np.abs(y_e[:, None] - others.y[None, :]) < half_w[None, :]
    d = others.x[None, :] + (others.speed[None, :] - v) * t[:, None]
    gap = np.abs(d) - 0.5 * (cfg.ego_length + others.length)[None, :]
    closing = -np.sign(d) * (others.speed[None, :] - v)  # > 0 when the gap shrinks
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(overlap & (closing > 0), np.maximum(gap, 0.0) / closing, np.inf)
    gaps = np.where(overlap, gap, np.inf)
    return float(gaps.min()), float(ttc.min())


def predicted_collision(
    sx: float,
    speed: float,
    others: SurroundingVehicles,
    sy: float,
    config: GapAcceptanceConfig | None = None,
    *,
    family: str | Family = "cubic",
) -> bool:
    """Whether the ego's footprint overlaps a vehicle's along the constant-speed prediction
    of a lane change of ``family``.

    The exact (closed-form) conflict test of :func:`candidate_feasibility` with no margins:
    zero standstill gap, zero headway and zero lateral margin, over [0, T + post_horizon].
    """
    cfg = config or GapAcceptanceConfig()
    bare = replace(cfg, min_gap=0.0, time_headway=0.0, lateral_margin=0.0)
    return not bool(
        candidate_feasibility(speed, others, sy, np.array([sx]), bare, family=family)[0]
    )
