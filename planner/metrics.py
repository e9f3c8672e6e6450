"""Error figures of planners against labelled data (numpy only)."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.datasets import Dataset
from planner.inference import GatedPlanner, SingleHeadPlanner

__all__ = ["errors", "head_metrics"]


def errors(pred: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """RMSE and MAE (m) of ``pred`` against ``y``, and the row count ``n``."""
    e = pred - y
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "mae": float(np.mean(np.abs(e))),
        "n": int(y.size),
    }


def head_metrics(planner: GatedPlanner | SingleHeadPlanner, ds: Dataset) -> dict[str, dict]:
    """RMSE and MAE (m) of each head and of the planner's output on ``ds``, all clamped.

    Returns ``{"B": …, "P": …, "gated": …}`` for a gated planner and ``{"single": …}`` for a
    single-head one; each entry has ``rmse``, ``mae``, ``n`` and ``clamped`` (rows whose raw
    output lay outside the range); ``gated`` also has ``p_share``, the share planned by P.
    """
    X, y = ds.X, ds.y
    lo, hi = X[:, 1], X[:, 2]
    out: dict[str, dict] = {}
    if isinstance(planner, GatedPlanner):
        raw_b, raw_p = planner.head_predictions(X)
        for head, raw in (("B", raw_b), ("P", raw_p)):
            out[head] = errors(np.clip(raw, lo, hi), y) | {
                "clamped": int(((raw < lo) | (raw > hi)).sum())
            }
        d = planner.plan_details(X)
        out["gated"] = errors(d.sx, y) | {
            "clamped": int(d.clamped.sum()),
            "p_share": float(np.mean(d.head == "P")),
        }
    else:
        d = planner.plan_details(X)
        out["single"] = errors(d.sx, y) | {"clamped": int(d.clamped.sum())}
    return out
