"""The optimum of the driven lane change: the shortest S_x whose lane change, driven on the
vehicle model by the tracking controller, meets the profile's limit on the driven peak |a_y|.

The planned optimum (:mod:`lc_env.optimum`) has a closed form because the planned peak is
c S_y V_s² / S_x². The driven peak depends on the vehicle, the controller, the speed and the
family, and has none: finding the tracked optimum means driving candidates.

**The candidates** are those of :func:`planner.oracle.exhaustive_search`: S_x,min + k ·
``resolution`` for k = 0, 1, … while below S_x,max, and S_x,max itself. A candidate **meets the
limit** when its driven lane change is ``ok`` (settled in the target lane inside the simulated
window, never diverged: :func:`lc_env.tracking.simulate.track`) and its driven peak |a_y| is at
most ``a_lim`` (:func:`lc_env.optimum.within_limit`). The tracked optimum is the first candidate
that meets it. When none does, it is S_x,max, the gentlest, and the scenario is flagged
infeasible, as the planned optimum's rule has it.

**The search.** The driven lane change depends on V_s, a_lim and S_y and on S_x, not on the
range, so scenarios sharing (V_s, a_lim, S_y) share one search (the baseline dataset's 25,725
rows have 21 speeds). Wherever "meets the limit" is monotone in S_x (false, then true for good),
it has a threshold, and the first candidate above it is the answer: bisection on S_x over the
ranges of the scenarios sharing the lane change brackets the threshold to a quarter of
``resolution`` (about 14 driven lane changes for a 250 m range at 0.1 m), then each scenario
drives its first candidate above the bracket's lower end, and the next one if that one lay
inside the bracket and failed: one or two driven lane changes per scenario. Every lane change of
a call is driven together at each step.

Monotone is what the driven peak measured here is (falling with S_x on 0.25 m grids from 5 m to
1.3 times the closed form, both families, lags 0 and 0.1 s, every profile, 20–120 km/h;
``tests/test_tracked_optimum.py`` checks the search against a per-candidate scan), but nothing
guarantees it. So ``checks`` lengths spread evenly below the bracket are driven too, and a
scenario falls back to a scan of its candidates from the shortest, flagged ``scanned``, when one
of them meets the limit, when a candidate the bracket says meets it does not, or when S_x,max
meets it although the bracket says nothing in range does. A non-monotone stretch narrower than
the checks' spacing is not seen.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.bounds import LENGTH
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.families import Family
from lc_env.families import family as _family
from lc_env.optimum import scenario_arrays, within_limit
from lc_env.tracking.simulate import TrackingConfig, track, tracking_config
from lc_env.validation import require_float, require_int

__all__ = ["TrackedOptimum", "tracked_optimal_sx", "MAX_CANDIDATES"]

MAX_CANDIDATES = 10_000_000
"""Most candidates of one scenario the search accepts (a 250 m range at 25 µm)."""
_SCAN_BATCH = 50_000
"""Lane changes driven in one call of the fallback scan (bounds its memory)."""


@dataclass(frozen=True)
class TrackedOptimum:
    """The tracked optimum of N scenarios; every array has the scenarios' broadcast shape.

    Attributes:
        sx: the tracked optimum S_x, m.
        feasible: some candidate meets the limit (else ``sx`` is S_x,max).
        driven_peak_lateral_accel: the driven peak |a_y| at ``sx``, m/s².
        driven_duration: the driven duration at ``sx``, s.
        scanned: "meets the limit" was found not monotone in S_x for the scenario, which was
            then scanned candidate by candidate (module docstring).
        lane_changes: lane changes driven in all (the search's cost; int).
    """

    sx: np.ndarray
    feasible: np.ndarray
    driven_peak_lateral_accel: np.ndarray
    driven_duration: np.ndarray
    scanned: np.ndarray
    lane_changes: int


class _Grid:
    """The candidates of N scenarios: index k < n is S_x,min + k · res, k = n is S_x,max."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, res: float) -> None:
        self.lo, self.hi, self.res = lo, hi, res
        with np.errstate(over="ignore"):
            steps = np.ceil((hi - lo) / res)
        too_many = steps + 1 > MAX_CANDIDATES
        if too_many.any():
            i = int(np.argmax(too_many))
            raise ValueError(
                f"tracked_optimal_sx: sx_min={lo[i].item()!r}, sx_max={hi[i].item()!r} at "
                f"resolution={res!r} m gives {steps[i] + 1:.4g} candidates, more than "
                f"MAX_CANDIDATES={MAX_CANDIDATES}; use a coarser resolution"
            )
        self.n = steps.astype(np.int64)

    def sx(self, rows: np.ndarray, k: np.ndarray) -> np.ndarray:
        """S_x of candidate ``k`` of scenarios ``rows`` (arrays of one shape), m."""
        return np.where(k < self.n[rows], self.lo[rows] + k * self.res, self.hi[rows])


class _Driver:
    """Drives candidates of the distinct lane changes (V_s, a_lim, S_y), and counts them."""

    def __init__(
        self, v: np.ndarray, a: np.ndarray, s: np.ndarray, fam: Family, cfg: TrackingConfig
    ) -> None:
        self.v, self.a, self.s, self.fam, self.cfg = v, a, s, fam, cfg
        self.count = 0

    def drive(self, keys: np.ndarray, sx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(meets the limit, driven peak m/s², driven duration s) of lane changes ``keys`` driven
        at ``sx`` (1-D arrays of one shape)."""
        self.count += keys.size
        if keys.size == 0:
            empty = np.zeros(0)
            return empty.astype(bool), empty, empty
        d = track(self.v[keys], sx, self.s[keys], self.fam, self.cfg)
        meets = d.ok & within_limit(d.peak_lateral_accel, self.a[keys])
        return meets, d.peak_lateral_accel, d.duration


def tracked_optimal_sx(
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    family: str | Family = "cubic",
    tracking: TrackingConfig | Mapping[str, Any] | str = "st",
    resolution: float = 0.1,
    checks: int = 4,
) -> TrackedOptimum:
    """The tracked optimum of N scenarios (module docstring).

    Args:
        speed: V_s, m/s. sx_min, sx_max: the feasible range, m (0 < sx_min < sx_max).
        a_lim: the limit on the driven peak |a_y|, m/s². sy: the lateral displacement, m
            (> 0). These broadcast together (to any shape; the results have it).
        family: ``"cubic"`` or ``"quintic"``: the planned curve that is driven.
        tracking: how it is driven: ``"st"`` / ``"ks"`` (the default settings on that model), a
            :class:`~lc_env.tracking.simulate.TrackingConfig` or a mapping of its fields.
        resolution: candidate spacing, m (> 0).
        checks: lengths below each threshold driven to check that "meets the limit" is
            monotone there (0: no check).

    Returns:
        :class:`TrackedOptimum`.
    """
    cfg = None if tracking is None else tracking_config(tracking)
    if cfg is None:
        raise ValueError(
            f"tracking must be 'st', 'ks', a TrackingConfig or a mapping, got {tracking!r}"
        )
    fam = _family(family)
    res = float(require_float("resolution", resolution, 0.0, LENGTH.maximum, strict=True))
    n_checks = require_int("checks", checks, minimum=0, maximum=1_000)
    v, lo, hi, a, s = scenario_arrays(speed, sx_min, sx_max, a_lim, sy)
    shape = v.shape
    v, lo, hi, a, s = (np.array(x, dtype=np.float64).ravel() for x in (v, lo, hi, a, s))
    grid = _Grid(lo, hi, res)
    # The driven lane change depends on (V_s, a_lim, S_y) and S_x, not on the range: scenarios
    # that share them share one threshold search (the baseline grid has 21 speeds).
    keys, inv = np.unique(np.stack([v, a, s], axis=1), axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    driver = _Driver(keys[:, 0], keys[:, 1], keys[:, 2], fam, cfg)
    span_lo, span_hi = np.full(len(keys), np.inf), np.full(len(keys), -np.inf)
    np.minimum.at(span_lo, inv, lo)
    np.maximum.at(span_hi, inv, hi)
    below, above = _thresholds(driver, span_lo, span_hi, res / 4.0)
    bent = _not_monotone(driver, span_lo, below, n_checks)
    out = _answers(grid, driver, inv, below, above)
    best, feasible, peak, duration, broken = out
    scanned = bent[inv] | broken
    for i in np.flatnonzero(scanned):
        best[i], feasible[i], peak[i], duration[i] = _scan(grid, driver, int(i), int(inv[i]))
    sx = grid.sx(np.arange(v.size), best)
    return TrackedOptimum(
        sx=sx.reshape(shape), feasible=feasible.reshape(shape),
        driven_peak_lateral_accel=peak.reshape(shape), driven_duration=duration.reshape(shape),
        scanned=scanned.reshape(shape), lane_changes=driver.count,
    )  # fmt: skip


def _thresholds(
    driver: _Driver, span_lo: np.ndarray, span_hi: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per distinct lane change, (below, above): S_x (m) where it does not and does meet the
    limit, ``above − below ≤ tol``, found by bisection on [span_lo, span_hi]; ``below`` is −inf
    where span_lo meets it, ``above`` +inf where span_hi does not."""
    keys = np.arange(span_lo.size)
    below, above = np.full(keys.size, -np.inf), np.full(keys.size, np.inf)
    meets_hi, _, _ = driver.drive(keys, span_hi.copy())
    below[~meets_hi] = span_hi[~meets_hi]
    k = keys[meets_hi]
    meets_lo, _, _ = driver.drive(k, span_lo[k])
    above[k[meets_lo]] = span_lo[k[meets_lo]]
    k = k[~meets_lo]
    below[k], above[k] = span_lo[k], span_hi[k]
    while (k := k[above[k] - below[k] > tol]).size:
        mid = 0.5 * (below[k] + above[k])
        meets, _, _ = driver.drive(k, mid)
        above[k[meets]], below[k[~meets]] = mid[meets], mid[~meets]
    return below, above


def _not_monotone(
    driver: _Driver, span_lo: np.ndarray, below: np.ndarray, n_checks: int
) -> np.ndarray:
    """Per distinct lane change, whether one of ``n_checks`` lengths spread evenly over
    [span_lo, below) meets the limit: then "meets" is not monotone in S_x there."""
    keys = np.flatnonzero(np.isfinite(below) & (below > span_lo))
    bent = np.zeros(below.size, dtype=bool)
    if n_checks == 0 or keys.size == 0:
        return bent
    frac = (np.arange(n_checks) + 0.5) / n_checks
    at = span_lo[keys, None] + frac[None, :] * (below[keys] - span_lo[keys])[:, None]
    k = np.repeat(keys, n_checks)
    meets, _, _ = driver.drive(k, at.ravel())
    bent[k[meets]] = True
    return bent


def _answers(
    grid: _Grid, driver: _Driver, inv: np.ndarray, below: np.ndarray, above: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Each scenario's first candidate that meets the limit, given its lane change's threshold
    (below, above]: the first candidate above ``below``, driven; where that one lies under
    ``above`` and fails, the next. (best index, feasible, driven peak, driven duration, and
    whether a candidate the threshold says meets did not: a scan is needed.)"""
    n = inv.size
    rows = np.arange(n)
    b = below[inv]
    with np.errstate(invalid="ignore"):  # below = −inf: every candidate is above it
        k = np.where(np.isfinite(b), np.floor((b - grid.lo) / grid.res) + 1, 0)
    k = np.clip(k, 0, grid.n).astype(np.int64)
    k = np.where((grid.sx(rows, k) <= b) & (k < grid.n), k + 1, k)  # rounding of lo + k·res
    k = np.where((k > 0) & (grid.sx(rows, np.maximum(k - 1, 0)) > b), k - 1, k)
    best, peak, duration = grid.n.copy(), np.zeros(n), np.zeros(n)
    feasible, broken = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    todo = rows[grid.sx(rows, k) > b]  # rows with no candidate above `below` meet nowhere
    for _ in range(2):
        if todo.size == 0:
            break
        sx = grid.sx(todo, k[todo])
        meets, pk, dur = driver.drive(inv[todo], sx)
        hit = todo[meets]
        best[hit], feasible[hit], peak[hit], duration[hit] = k[hit], True, pk[meets], dur[meets]
        sure = sx >= above[inv[todo]]  # the threshold said it meets
        broken[todo[~meets & sure]] = True
        miss = todo[~meets & ~sure]
        k[miss] += 1
        todo = miss[k[miss] <= grid.n[miss]]
    rest = np.flatnonzero(~feasible & ~broken)  # infeasible: S_x,max, with its figures
    meets, pk, dur = driver.drive(inv[rest], grid.hi[rest].copy())
    best[rest], peak[rest], duration[rest] = grid.n[rest], pk, dur
    broken[rest[meets]] = True  # S_x,max meets after all: not monotone
    return best, feasible, peak, duration, broken


def _scan(grid: _Grid, driver: _Driver, i: int, key: int) -> tuple[int, bool, float, float]:
    """Scenario ``i``, candidate by candidate from the shortest: (index, feasible, driven peak,
    driven duration) of the first that meets the limit, else of S_x,max."""
    n = int(grid.n[i])
    for k0 in range(0, n + 1, _SCAN_BATCH):
        ks = np.arange(k0, min(n + 1, k0 + _SCAN_BATCH))
        rows = np.full(ks.size, i)
        meets, pk, dur = driver.drive(np.full(ks.size, key), grid.sx(rows, ks))
        if meets.any():
            j = int(np.argmax(meets))
            return int(ks[j]), True, float(pk[j]), float(dur[j])
    return n, False, float(pk[-1]), float(dur[-1])
