"""Personalization from a handful of records: what a driver's first week can support.

A held-out split needs :func:`~planner.personalization.options.min_records` records (18 for the
paper's 80/10/10). A driver's first week may give 5–10. With fewer than that (and at least
:data:`MIN_SMALL_RECORDS`), :func:`~planner.personalization.workflow.personalize_from_records`
fits on all of them instead, and this module says how much they can tell:

- :func:`supported_degree`: the speed law's degree falls back to what the records support, one
  coefficient per five records (degree 0, one constant limit, below ten records) and per two
  distinct speeds, and degree 0 when the middle half of their speeds spans less than a factor
  :data:`MIN_SPEED_RATIO` (a slope in speed is not identifiable then, whatever one outlier says);
  this applies to every personalization, split or not;
- :func:`leave_one_out`: each record predicted by the P head refitted on the others, beside the
  base's B head and the paper's Benchmarks 1–3 (which do not learn from the records, so their
  error on each record is already out of sample);
- :func:`limit_interval`: a percentile bootstrap interval for the lateral-acceleration limit the
  records imply (the speed law refitted on resampled records), at the records' median speed.

Only the ``physics`` P head is fitted this way: it is a two-parameter law fitted in closed form,
with no early stopping to hold records out for. Network heads need the split.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.constants import G, mps_to_kmh
from planner.datasets import Dataset
from planner.training.limits import MIN_GATE_RECORDS
from planner.training.physics import fit_speed_law

__all__ = [
    "MIN_SMALL_RECORDS",
    "MIN_SPEED_RATIO",
    "BOOTSTRAP_SAMPLES",
    "COMPARED",
    "supported_degree",
    "leave_one_out",
    "limit_interval",
]

MIN_SMALL_RECORDS = MIN_GATE_RECORDS
"""Fewest records personalization accepts at all (the gate needs five personal rows)."""

MIN_SPEED_RATIO = 1.1
"""Upper / lower quartile of the records' speeds below which the speed law is a constant."""

BOOTSTRAP_SAMPLES = 500
"""Resamples of the limit's bootstrap interval."""

COMPARED = ("benchmark-1", "benchmark-2", "benchmark-3")
"""Shipped planners whose error on the records the small-data report shows beside the heads."""


def supported_degree(X: np.ndarray, requested: int) -> int:
    """The speed-law degree the records with inputs ``X`` (n, 3) support, at most ``requested``
    (module docstring for the rule)."""
    speeds = X[:, 0]
    distinct = len(np.unique(np.round(speeds, 2)))  # to the cm/s
    degree = min(int(requested), max(0, len(X) // 5 - 1), max(0, distinct // 2 - 1))
    low, high = np.percentile(speeds, [25, 75])
    if float(high) < MIN_SPEED_RATIO * float(low):
        degree = 0
    return degree


def _errors(pred: np.ndarray, y: np.ndarray) -> dict[str, float]:
    err = pred - y
    return {
        "mean": float(err.mean()),
        "rmse": float(np.sqrt(np.mean(err**2))),
        "mae": float(np.mean(np.abs(err))),
    }


def leave_one_out(
    records: Dataset, degree: int, b_head: np.ndarray, compared: dict[str, np.ndarray]
) -> dict[str, Any]:
    """Leave-one-out errors (m) of the physics P head on ``records``, beside planners that do
    not learn from them.

    Args:
        records: the driver's records (observed S_x in ``y``).
        degree: the speed law's degree.
        b_head: (n,) the base's B head on the records, clamped into each range, m.
        compared: name → (n,) another planner's S_x on the records, m.

    Returns:
        ``{"n", "P", "B", <name>...}``: each with ``mean`` (signed), ``rmse`` and ``mae`` (m);
        ``P`` also holds the per-record predictions ``pred``.
    """
    X, y = records.X, records.y
    n = len(y)
    pred = np.empty(n)
    for i in range(n):
        keep = np.arange(n) != i
        law, _ = fit_speed_law(X[keep], y[keep], degree)
        pred[i] = np.clip(float(law.sx(X[i, 0])), X[i, 1], X[i, 2])
    out: dict[str, Any] = {"n": n, "P": _errors(pred, y) | {"pred": pred.tolist()}}
    out["B"] = _errors(np.asarray(b_head, dtype=np.float64), y)
    for name, p in compared.items():
        out[name] = _errors(np.asarray(p, dtype=np.float64), y)
    return out


def limit_interval(
    records: Dataset, degree: int, seed: int, samples: int = BOOTSTRAP_SAMPLES
) -> dict[str, Any]:
    """The lateral-acceleration limit the records imply at their median speed, with a 95 %
    percentile bootstrap interval (records resampled with replacement, the law refitted).

    Returns:
        ``{"speed_kmh", "limit_g", "low_g", "high_g", "samples", "failed"}`` (limits in g; a
        resample whose fit fails, e.g. all copies of one record, counts as ``failed``).
    """
    X, y = records.X, records.y
    v = float(np.median(X[:, 0]))
    sy = float(records.lane_width)
    law, _ = fit_speed_law(X, y, degree)
    point = float(law.accel_limit(np.array([v]), sy)[0]) / G
    rng = np.random.default_rng([seed, 29])
    draws, failed = [], 0
    for _ in range(samples):
        idx = rng.integers(0, len(y), len(y))
        if degree > 0 and len(np.unique(X[idx, 0])) <= degree:
            failed += 1
            continue
        try:
            b_law, _ = fit_speed_law(X[idx], y[idx], degree)
        except ValueError:
            failed += 1
            continue
        draws.append(float(b_law.accel_limit(np.array([v]), sy)[0]) / G)
    lo, hi = (float(q) for q in np.percentile(draws, [2.5, 97.5])) if draws else (np.nan, np.nan)
    return {
        "speed_kmh": float(mps_to_kmh(v)),
        "limit_g": point,
        "low_g": lo,
        "high_g": hi,
        "samples": samples,
        "failed": failed,
    }
