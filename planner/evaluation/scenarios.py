"""``LaneChange-v0`` scenarios exactly as ``reset(seed=SEED + i)`` draws them: a sample, its
summary and its CSV (behind ``lc-planner scenarios``)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from lc_env import bounds
from lc_env.constants import DEFAULT_LANE_WIDTH, SX_BOUNDS, mps_to_kmh
from lc_env.env import LaneChangeEnv
from lc_env.validation import require_int
from planner.columns import ScenarioColumns
from planner.io import atomic_write_text

__all__ = ["MAX_SCENARIOS", "ScenarioSample", "sample_scenarios", "summary_lines", "write_csv"]

MAX_SCENARIOS = bounds.MAX_SCENARIOS
"""Most scenarios :func:`sample_scenarios` draws (:data:`lc_env.bounds.MAX_SCENARIOS`)."""


@dataclass(frozen=True, eq=False)
class ScenarioSample(ScenarioColumns):
    """Scenarios of one traffic source.

    Attributes:
        seed: (N,) the reset seed of each scenario.
        X: (N, 3) [V_s m/s, S_x,min m, S_x,max m].
        resamples: (N,) draws rejected before each scenario.
    """

    seed: np.ndarray
    X: np.ndarray
    resamples: np.ndarray


def sample_scenarios(
    traffic: str, n: int, seed: int = 0, lane_width: float = DEFAULT_LANE_WIDTH
) -> ScenarioSample:
    """The scenarios of ``reset(seed=seed + i)`` for i < ``n`` on ``traffic``: at most
    :data:`MAX_SCENARIOS` (about 40 bytes each), seeds in [0, 2⁶³ − n) so that every seed is an
    exact 64-bit integer."""
    n = require_int("n", n, minimum=1, maximum=MAX_SCENARIOS)
    seed = require_int("seed", seed, minimum=0, maximum=2**63 - 1 - n)
    env = LaneChangeEnv(traffic=traffic, lane_width=lane_width)
    X = np.empty((n, 3))
    resamples = np.empty(n, dtype=np.int64)
    for i in range(n):
        env.reset(seed=seed + i)
        sc = env.scenario
        assert sc is not None  # reset() drew it
        X[i] = sc.speed, sc.sx_min, sc.sx_max
        resamples[i] = sc.resamples
    env.close()
    return ScenarioSample(seed + np.arange(n, dtype=np.int64), X, resamples)


def summary_lines(name: str, s: ScenarioSample) -> list[str]:
    """Counts and percentiles of a sample, one line each."""
    q = (5, 25, 50, 75, 95)
    lines = [
        f"{name}: {len(s)} scenarios, {s.resamples.sum()} rejected draws "
        f"({s.resamples.mean():.2f} per scenario)"
    ]
    for label, v in (
        ("V_s km/h", mps_to_kmh(s.speed)),
        ("S_x,min m", s.sx_min),
        ("S_x,max m", s.sx_max),
        ("width m", s.sx_max - s.sx_min),
    ):
        pct = " ".join(f"{x:7.1f}" for x in np.percentile(v, q))
        lines.append(f"  {label:<10} mean {np.mean(v):7.1f}  p5/25/50/75/95 {pct}")
    lo, hi = SX_BOUNDS
    lines.append(
        f"  S_x,min = {lo:g} m: {np.mean(s.sx_min <= lo):.1%}   "
        f"S_x,max = {hi:g} m: {np.mean(s.sx_max >= hi):.1%}"
    )
    return lines


def write_csv(sets: Mapping[str, ScenarioSample], path: str | os.PathLike[str]) -> None:
    """All samples in one CSV (``source, seed, speed_mps, speed_kmh, sx_min, sx_max,
    resamples``), floats written exactly (``repr``), atomically."""
    lines = ["source,seed,speed_mps,speed_kmh,sx_min,sx_max,resamples"]
    for name, s in sets.items():
        for i in range(len(s)):
            v, lo, hi = (float(x) for x in s.X[i])
            lines.append(
                f"{name},{int(s.seed[i])},{v!r},{mps_to_kmh(v)!r},{lo!r},{hi!r},"
                f"{int(s.resamples[i])}"
            )
    atomic_write_text(path, "\n".join(lines) + "\n")
