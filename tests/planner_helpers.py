"""Tiny planners for the tests (small data, few epochs: seconds, not minutes).

The test session trains them once: ``tests/conftest.py`` wraps these builders in
session-scoped fixtures (``splits``, ``tiny_stage1``, ``tiny_gated``).
"""

from __future__ import annotations

from planner.datasets import make_dataset
from planner.training import TrainConfig, train_p_head, train_single_head

TINY = TrainConfig(max_epochs=40, patience=15, lr_patience=5)
BASELINE_SOURCE = {"profile": "baseline", "n": 1500, "seed": 3, "split_seed": 0, "lane_width": 3.5}


def make_splits(profile: str):
    """Train / validation / test splits of a small dataset of ``profile``."""
    if profile == "baseline":
        ds = make_dataset("baseline", n=BASELINE_SOURCE["n"], seed=BASELINE_SOURCE["seed"])
    else:
        ds = make_dataset(profile, n=500, seed=3)
    return ds.split(0)


def train_tiny_stage1(splits):
    tr, va, te = splits("baseline")
    return train_single_head(
        tr, va, config=TINY, seed=0, progress=False, name="tiny-b1", test=te, source=BASELINE_SOURCE
    )


def train_tiny_gated(stage1, splits, profile: str):
    tr, va, te = splits(profile)
    _, bva, bte = splits("baseline")
    return train_p_head(
        stage1,
        tr,
        va,
        bva,
        config=TINY,
        seed=0,
        progress=False,
        name=f"tiny-{profile}",
        test=te,
        baseline_test=bte,
    )
