"""Dataset labels from the tracked optimum (:mod:`lc_env.tracking.optimum`), optionally in
worker processes.

Labelling by the driven lane change means driving candidates: about one lane change per row of
the baseline grid (its rows share 21 speeds, and rows sharing a speed share one threshold
search) and seven to ten per row of an LHS dataset, whose speeds are all distinct. ``workers``
processes take interleaved blocks of the rows sorted by speed, so that each has the same mix of
short and long lane changes. Every lane change is integrated on its own (elementwise
arithmetic), so the labels do not depend on the blocks: any ``workers`` gives the same labels.
"""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import Future
from typing import Any

import numpy as np

from lc_env.validation import require_int
from planner.parallel import spawned_pool

__all__ = ["tracked_labels", "MAX_LABEL_WORKERS"]

MAX_LABEL_WORKERS = 256
"""Most worker processes of :func:`tracked_labels`."""


def _label_block(
    X: np.ndarray, a_lim: float, lane_width: float, family: str, tracking: Mapping[str, Any]
) -> tuple[np.ndarray, np.ndarray]:
    from lc_env.tracking.optimum import tracked_optimal_sx

    r = tracked_optimal_sx(X[:, 0], X[:, 1], X[:, 2], a_lim, lane_width, family=family,
                           tracking=tracking)  # fmt: skip
    return r.sx, r.feasible


def tracked_labels(
    X: np.ndarray,
    a_lim: float,
    lane_width: float,
    *,
    family: str,
    tracking: Mapping[str, Any],
    workers: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """(S_x* m, feasible) of the rows ``X`` (N, 3) [speed m/s, sx_min m, sx_max m]: the tracked
    optimum for the limit ``a_lim`` (m/s²), S_y = ``lane_width`` (m), the trajectory ``family``
    driven as ``tracking`` says (:class:`lc_env.tracking.simulate.TrackingConfig` fields), in
    ``workers`` processes (1: this one)."""
    workers = require_int("workers", workers, minimum=1, maximum=MAX_LABEL_WORKERS)
    # Every worker takes every workers-th row by speed: blocks with the same spread of speeds
    # (a lane change's cost grows with its duration), each still covering every speed value,
    # whose threshold searches it repeats (21 of them on the baseline grid: negligible).
    order = np.argsort(X[:, 0], kind="stable")
    blocks = [b for b in (order[i::workers] for i in range(workers)) if b.size]
    if len(blocks) <= 1:
        return _label_block(X, a_lim, lane_width, family, tracking)
    y, feasible = np.empty(len(X)), np.empty(len(X), dtype=bool)
    with spawned_pool(len(blocks)) as pool:
        futures: list[Future] = [
            pool.submit(_label_block, X[b], a_lim, lane_width, family, dict(tracking))
            for b in blocks
        ]
        for b, fut in zip(blocks, futures):
            y[b], feasible[b] = fut.result()
    return y, feasible
