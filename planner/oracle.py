"""The optimal lane-change length S_x* (DESIGN.md, "The optimum").

For a profile with peak lateral-acceleration limit ``a_lim`` the candidate set is every S_x in
[S_x,min, S_x,max] whose peak |a_y| (eq. 8) is at most ``a_lim``. S_x* is the candidate with the
shortest duration (eqs. 10–11). When no candidate meets the limit, S_x* is the candidate with the
lowest peak |a_y|, which is S_x,max, and the scenario is flagged infeasible.

Under constant speed T = S_x / V_s grows with S_x and peak |a_y| falls with S_x, so

    S_x* = clip(sqrt(6 S_y V_s² / a_lim), S_x,min, S_x,max)

(:func:`optimal_sx`; the closed form lives in :mod:`lc_env.optimum`, which the environment and
its scoring share, and is re-exported here). :func:`exhaustive_search` is the paper's
"computationally expensive" way, a search over a discretised candidate set; the two agree to
within the search resolution.
"""

from __future__ import annotations

import math

import numpy as np

from lc_env.bounds import ACCEL_LIMIT, LANE_WIDTH, LENGTH, SPEED
from lc_env.optimum import LIMIT_RTOL, optimal_sx, optimal_sx_with_feasibility, scenario_arrays
from lc_env.trajectory import DEFAULT_LANE_WIDTH
from lc_env.validation import REAL_SCALAR_TYPES, require_float, require_int

__all__ = ["optimal_sx", "optimal_sx_with_feasibility", "exhaustive_search", "MAX_CANDIDATES"]

MAX_CANDIDATES = 100_000_000
"""Most candidates :func:`exhaustive_search` accepts for one scenario (e.g. a 250 m range at
2.5 µm resolution); more is refused with a ``ValueError`` rather than run for minutes."""

# Candidate evaluations held in memory at once (scenarios × candidates of one block): a few
# float64 arrays of this many elements (128 KB each): they stay in cache and below glibc's mmap
# threshold, so no block pays for fresh pages (measured fastest: 138 ms for 10,000 comfort scenarios
# at 0.1 m, against 245 ms with 1 << 16).
_BLOCK_ELEMENTS = 1 << 14


def _scalar_case(values: tuple) -> tuple[float, float, float, float, float] | None:
    """The five inputs as floats when every one is a finite scalar that passes the checks of
    :func:`scenario_arrays`, else None (the array path then checks and words any error)."""
    out = []
    for x in values:
        # Python floats and ints (not bool) and numpy's real scalars only: anything else (a
        # string, a bool, a complex) is for the array path to refuse by name.
        if type(x) not in REAL_SCALAR_TYPES:
            return None
        if type(x) is int and not -(2**53) <= x <= 2**53:
            return None  # (an int beyond float: the array path words the error)
        out.append(float(x))
    v, lo, hi, a, s = out
    if (
        SPEED.minimum <= v <= SPEED.maximum
        and LENGTH.minimum <= lo < hi <= LENGTH.maximum
        and ACCEL_LIMIT.minimum <= a <= ACCEL_LIMIT.maximum
        and LANE_WIDTH.minimum <= s <= LANE_WIDTH.maximum
    ):
        return v, lo, hi, a, s
    return None


def exhaustive_search(
    speed: object,
    sx_min: object,
    sx_max: object,
    a_lim: object,
    sy: object = DEFAULT_LANE_WIDTH,
    *,
    resolution: float = 0.1,
    chunk_size: int = 512,
) -> tuple[np.ndarray, np.ndarray]:
    """S_x* by exhaustive search over the candidate set, vectorised with numpy.

    The candidates of each scenario are ``sx_min + k * resolution`` for k = 0, 1, … while below
    ``sx_max``, plus ``sx_max`` itself. Candidates whose peak |a_y| (eq. 8) exceeds ``a_lim`` are
    excluded; among the rest the one with the shortest duration (eq. 11) is chosen. If none
    remain, the one with the lowest peak |a_y| is chosen and the scenario is flagged infeasible.

    This is the paper's "computationally expensive" way, implemented as efficiently as it
    honestly can be, so that the planner's speed is measured against the best of it
    (``lc-planner perf``). Under constant speed the duration S_x / V_s grows and the peak
    6 S_y V_s² / S_x² falls along the sorted candidates, so the shortest candidate meeting the
    limit is the first one that meets it, and the gentlest is ``sx_max``: the search evaluates
    the peak of every candidate in order, block by block, and stops at the first block where each
    scenario has found one. The result is at most ``resolution`` above the closed form of
    :func:`optimal_sx`. One scenario given as scalars takes a path without array set-up. Memory
    is bounded whatever the range: scenarios are taken ``chunk_size`` at a time and their
    candidates in blocks. A scenario with more than :data:`MAX_CANDIDATES` candidates is refused.

    Args:
        speed, sx_min, sx_max, a_lim, sy: as :func:`optimal_sx_with_feasibility`.
        resolution: candidate spacing, m (> 0).
        chunk_size: scenarios evaluated at once (>= 1).

    Returns:
        ``(sx_star, feasible)`` arrays of the broadcast shape.

    Raises:
        ValueError: for invalid arguments, or more than :data:`MAX_CANDIDATES` candidates in a
            scenario (naming ``sx_min``, ``sx_max`` and ``resolution``).
    """
    # Plain-float checks for the common case keep a single search free of array overhead.
    if type(resolution) is float and 0.0 < resolution <= LENGTH.maximum:
        res = resolution
    else:  # (a step longer than the longest lane change would overflow the grid's products)
        res = float(require_float("resolution", resolution, 0.0, LENGTH.maximum, strict=True))
    if type(chunk_size) is int and chunk_size >= 1:
        chunk = chunk_size
    else:
        chunk = require_int("chunk_size", chunk_size, minimum=1)
    case = _scalar_case((speed, sx_min, sx_max, a_lim, sy))
    if case is not None:
        steps = (case[2] - case[1]) / res
        if steps + 1 <= MAX_CANDIDATES:  # False for inf too; the array path words the error
            sx, ok = _search_one(*case, math.ceil(steps), res)
            return np.asarray(sx), np.asarray(ok)
    v, lo, hi, a, s = scenario_arrays(speed, sx_min, sx_max, a_lim, sy)
    shape = v.shape
    v, lo, hi, a, s = (arr.ravel() for arr in (v, lo, hi, a, s))
    with np.errstate(over="ignore"):  # a resolution too fine overflows to inf: refused below
        n_steps = np.ceil((hi - lo) / res)  # grid points below sx_max, per scenario
    too_many = n_steps + 1 > MAX_CANDIDATES
    if too_many.any():
        i = int(np.argmax(too_many))
        at = "" if v.size == 1 else f" (scenario {i})"
        raise ValueError(
            f"exhaustive_search: sx_min={lo[i].item()!r}, sx_max={hi[i].item()!r} at resolution={res!r} m "
            f"gives "
            f"{n_steps[i] + 1:.4g} candidates{at}, more than MAX_CANDIDATES={MAX_CANDIDATES}; "
            "use a coarser resolution or a narrower range"
        )
    n_steps = n_steps.astype(np.int64)
    best = np.empty(v.shape)
    feasible = np.empty(v.shape, dtype=bool)
    for start in range(0, v.size, chunk):
        sl = slice(start, start + chunk)
        best[sl], feasible[sl] = _search_chunk(
            v[sl], lo[sl], hi[sl], a[sl], s[sl], n_steps[sl], res
        )
    return best.reshape(shape), feasible.reshape(shape)


def _search_one(
    v: float, lo: float, hi: float, a: float, s: float, n: int, res: float
) -> tuple[float, bool]:
    """One scenario: the first of the ``n`` grid candidates meeting the limit, else sx_max."""
    k6 = 6.0 * s * (v * v)  # peak = k6 / S_x², as peak_lateral_accel computes it
    thr = a * (1.0 + LIMIT_RTOL)  # within_limit's comparison
    for k0 in range(0, n, _BLOCK_ELEMENTS):
        cand = lo + np.arange(k0, min(n, k0 + _BLOCK_ELEMENTS)) * res
        meets = k6 / (cand * cand) <= thr
        i = int(meets.argmax())
        if meets[i]:
            return float(cand[i]), True
    return hi, bool(k6 / (hi * hi) <= thr)


def _search_chunk(
    v: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    a: np.ndarray,
    s: np.ndarray,
    n_steps: np.ndarray,
    res: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Exhaustive search for one chunk of scenarios (1-D arrays), candidates block by block:
    per scenario the first grid candidate meeting the limit, else sx_max. A scenario leaves the
    search once it has found one or run out of grid, and each block spends its memory budget on
    the scenarios still searching."""
    k6 = 6.0 * s * (v * v)  # peak = k6 / S_x², as peak_lateral_accel computes it
    thr = a * (1.0 + LIMIT_RTOL)  # within_limit's comparison
    best = hi.copy()
    found = np.zeros(v.size, dtype=bool)
    active = np.flatnonzero(n_steps > 0)
    k0 = 0
    while active.size:
        block = max(1, _BLOCK_ELEMENTS // active.size)
        k = np.arange(k0, k0 + block)
        lo_a, n_a = lo[active], n_steps[active]
        cand = lo_a[:, None] + k[None, :] * res
        meets = (k6[active, None] / (cand * cand) <= thr[active, None]) & (
            k[None, :] < n_a[:, None]
        )
        j = meets.argmax(axis=1)
        rows = np.arange(active.size)
        hit = meets[rows, j]
        best[active[hit]] = cand[rows[hit], j[hit]]
        found[active[hit]] = True
        k0 += block
        active = active[~hit & (n_a > k0)]
    return best, found | (k6 / (hi * hi) <= thr)
