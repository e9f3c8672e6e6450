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

import numpy as np

from lc_env.optimum import optimal_sx, optimal_sx_with_feasibility, scenario_arrays, within_limit
from lc_env.trajectory import DEFAULT_LANE_WIDTH, duration, peak_lateral_accel
from lc_env.validation import require_int, require_positive

__all__ = ["optimal_sx", "optimal_sx_with_feasibility", "exhaustive_search", "MAX_CANDIDATES"]

MAX_CANDIDATES = 100_000_000
"""Most candidates :func:`exhaustive_search` accepts for one scenario (e.g. a 250 m range at
2.5 µm resolution); more is refused with a ``ValueError`` rather than run for minutes."""

# Candidate evaluations held in memory at once (scenarios × candidates of one block): a few
# float64 arrays of this many elements, i.e. tens of MB, whatever the range and resolution.
_BLOCK_ELEMENTS = 1 << 21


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
    excluded; among the rest the one with the shortest duration (eq. 11) is chosen (the first on
    a tie). If none remain, the one with the lowest peak |a_y| is chosen and the scenario is
    flagged infeasible.

    The result is at most ``resolution`` above the closed form of :func:`optimal_sx`. Memory is
    bounded whatever the range: scenarios are taken ``chunk_size`` at a time and their candidates
    in blocks. A scenario with more than :data:`MAX_CANDIDATES` candidates is refused.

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
    res = float(require_positive("resolution", resolution))
    chunk = require_int("chunk_size", chunk_size, minimum=1)
    v, lo, hi, a, s = scenario_arrays(speed, sx_min, sx_max, a_lim, sy)
    shape = v.shape
    v, lo, hi, a, s = (arr.ravel() for arr in (v, lo, hi, a, s))
    n_steps = np.ceil((hi - lo) / res)  # grid points below sx_max, per scenario
    too_many = n_steps + 1 > MAX_CANDIDATES
    if too_many.any():
        i = int(np.argmax(too_many))
        at = "" if v.size == 1 else f" (scenario {i})"
        raise ValueError(
            f"exhaustive_search: sx_min={lo[i].item()!r}, sx_max={hi[i].item()!r} at resolution={res!r} m "
            f"gives "
            f"{int(n_steps[i]) + 1} candidates{at}, more than MAX_CANDIDATES={MAX_CANDIDATES}; "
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


def _search_chunk(v, lo, hi, a, s, n_steps, res):
    """Exhaustive search for one chunk of scenarios (1-D arrays), candidates block by block.

    Keeps, per scenario, the best candidate so far of each kind and replaces it only on a strict
    improvement, so the pick is the first minimum over all candidates, exactly as one argmin over
    the whole row would give.
    """
    rows = np.arange(v.size)
    n_cols = int(n_steps.max()) + 1
    block = max(1, _BLOCK_ELEMENTS // v.size)
    fast_T = np.full(v.size, np.inf)  # shortest duration among candidates meeting the limit
    fast_sx = np.empty(v.size)
    gentle_peak = np.full(v.size, np.inf)  # lowest peak among all candidates
    gentle_sx = np.empty(v.size)
    any_ok = np.zeros(v.size, dtype=bool)
    col = (slice(None), None)
    for k0 in range(0, n_cols, block):
        k = np.arange(k0, min(k0 + block, n_cols))
        cand = lo[col] + k[None, :] * res
        # Past the grid, every slot holds sx_max itself, so each row ends with sx_max.
        cand = np.where(k[None, :] < n_steps[col], cand, hi[col])
        peak = peak_lateral_accel(cand, v[col], s[col])
        meets = within_limit(peak, a[col])
        T = np.where(meets, duration(cand, v[col], s[col]), np.inf)
        j = np.argmin(T, axis=1)
        better = T[rows, j] < fast_T
        fast_T = np.where(better, T[rows, j], fast_T)
        fast_sx = np.where(better, cand[rows, j], fast_sx)
        j = np.argmin(peak, axis=1)
        better = peak[rows, j] < gentle_peak
        gentle_peak = np.where(better, peak[rows, j], gentle_peak)
        gentle_sx = np.where(better, cand[rows, j], gentle_sx)
        any_ok |= meets.any(axis=1)
    return np.where(any_ok, fast_sx, gentle_sx), any_ok
