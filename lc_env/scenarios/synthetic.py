"""Synthetic scenarios: the paper's Monte Carlo setting (DESIGN.md, "Scenario sources").

V_s is uniform in 20–120 km/h; (S_x,min, S_x,max) is an ordered pair uniform in [5, 250] m (two
uniform draws, sorted); a scenario is kept only if the most permissive profile (``mobility``,
0.30 g) can be met inside its range, i.e. sqrt(6 S_y V_s² / a_mob) ≤ S_x,max. Rejected draws are
counted in ``resamples``.

:func:`sample_synthetic` draws from a numpy ``Generator``; the environment calls it with its own
``np_random``, so ``sample_synthetic(gymnasium.utils.seeding.np_random(s)[0])`` (equivalently
``np.random.default_rng(s)``) reproduces exactly the scenario of ``env.reset(seed=s)``.
:func:`synthetic_scenarios_for_seeds` does that for many seeds at once.

:func:`sample_synthetic_batch` draws ``n`` scenarios of the same source at once, vectorised (for
datasets, studies and synthetic drivers); it may also narrow the speed band. It is the same
distribution, not the same random stream as successive :func:`sample_synthetic` calls.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from lc_env.bounds import LANE_WIDTH, MAX_SCENARIOS, SPEED
from lc_env.constants import (
    DEFAULT_LANE_WIDTH,
    MPS_PER_KMH,
    SPEED_RANGE,
    SPEED_RANGE_KMH,
    SX_BOUNDS,
    mps_to_kmh,
)
from lc_env.profiles import PROFILE_LIMITS
from lc_env.scenarios.base import Scenario
from lc_env.validation import as_float_array, require_int

__all__ = [
    "SPEED_RANGE_KMH",
    "SX_BOUNDS",
    "sample_synthetic",
    "shortest_sx_per_speed",
    "sample_synthetic_batch",
    "synthetic_scenarios_for_seeds",
]

_MOST_PERMISSIVE = max(PROFILE_LIMITS.values())
_MAX_DRAWS = 10_000


def shortest_sx_per_speed(lane_width: float) -> float:
    """k such that V_s · k is the shortest S_x meeting 0.30 g (eq. 8 solved for S_x), s."""
    return float(np.sqrt(6.0 * lane_width / _MOST_PERMISSIVE))


def sample_synthetic(rng: np.random.Generator, lane_width: float = DEFAULT_LANE_WIDTH) -> Scenario:
    """Draw one synthetic scenario from ``rng`` (consumes 3 uniforms per attempt).

    Args:
        rng: the random generator (the environment passes its ``np_random``).
        lane_width: S_y, m (> 0), used by the "0.30 g reachable" acceptance test.
    """
    sy = LANE_WIDTH.check_float("lane_width", lane_width)  # (per reset: no numpy for a float)
    lo_v, hi_v = SPEED_RANGE
    lo_s, hi_s = SX_BOUNDS
    k = shortest_sx_per_speed(sy)
    for attempt in range(_MAX_DRAWS):
        u = rng.random(3)
        speed = lo_v + (hi_v - lo_v) * float(u[0])
        a = lo_s + (hi_s - lo_s) * float(u[1])
        b = lo_s + (hi_s - lo_s) * float(u[2])
        sx_min, sx_max = (a, b) if a < b else (b, a)
        if sx_min < sx_max and speed * k <= sx_max:
            return Scenario(speed, sx_min, sx_max, sy, "synthetic", resamples=attempt)
    raise ValueError(  # only reachable with an absurd lane_width
        f"no synthetic scenario can meet 0.30 g with lane_width={lane_width!r} m"
    )


def sample_synthetic_batch(
    n: int,
    seed: int | np.random.Generator = 0,
    lane_width: float = DEFAULT_LANE_WIDTH,
    speed_range_kmh: tuple[float, float] = SPEED_RANGE_KMH,
) -> np.ndarray:
    """``n`` synthetic scenarios at once, as an (n, 3) float64 array [V_s m/s, S_x,min m, S_x,max m].

    V_s is uniform in ``speed_range_kmh`` (default the source's 20–120 km/h), (S_x,min, S_x,max)
    an ordered pair uniform in :data:`SX_BOUNDS`, and a draw is kept only if 0.30 g can be met
    inside its range at this ``lane_width`` — the acceptance rule of :func:`sample_synthetic`.

    Args:
        n: number of scenarios (>= 1).
        seed: an integer seed or a numpy ``Generator`` (advanced in blocks of draws).
        lane_width: S_y, m (> 0).
        speed_range_kmh: (low, high) band of V_s, km/h, 0 < low <= high.
    """
    n = require_int("n", n, minimum=1, maximum=MAX_SCENARIOS)
    sy = float(LANE_WIDTH.check("lane_width", lane_width))
    band = as_float_array("speed_range_kmh", speed_range_kmh)
    lowest, highest = mps_to_kmh(SPEED.minimum), mps_to_kmh(SPEED.maximum)
    if band.shape != (2,) or not lowest <= band[0] <= band[1] <= highest:
        raise ValueError(
            f"speed_range_kmh must be (low, high) km/h with {lowest:g} <= low <= high <= "
            f"{highest:g} (lc_env.bounds.SPEED), got {speed_range_kmh!r}"
        )
    lo_v, hi_v = float(band[0]), float(band[1])
    k = shortest_sx_per_speed(sy)
    rng = np.random.default_rng(seed)
    parts, have = [], 0
    for _ in range(_MAX_DRAWS):
        m = 2 * (int(n) - have) + 16  # ~70 % of draws are kept at 3.5 m; rarely a second round
        speed = rng.uniform(lo_v, hi_v, m) * MPS_PER_KMH
        pair = np.sort(rng.uniform(SX_BOUNDS[0], SX_BOUNDS[1], (m, 2)), axis=1)
        ok = (pair[:, 0] < pair[:, 1]) & (speed * k <= pair[:, 1])
        parts.append(np.column_stack([speed, pair])[ok])
        have += int(ok.sum())
        if have >= n:
            return np.concatenate(parts)[: int(n)]
    raise ValueError(  # only reachable with an absurd lane_width or speed band
        f"no synthetic scenario can meet 0.30 g with lane_width={lane_width!r} m "
        f"and speed_range_kmh={speed_range_kmh!r}"
    )


def synthetic_scenarios_for_seeds(
    seeds: Iterable[int], lane_width: float = DEFAULT_LANE_WIDTH
) -> np.ndarray:
    """The scenarios ``env.reset(seed=s)`` gives for each seed, as an (N, 3) float64 array
    [V_s m/s, S_x,min m, S_x,max m] (the environment's observation before float32 rounding)."""
    out = []
    for s in seeds:
        sc = sample_synthetic(np.random.default_rng(int(s)), lane_width)
        out.append((sc.speed, sc.sx_min, sc.sx_max))
    return np.array(out, dtype=np.float64).reshape(-1, 3)
