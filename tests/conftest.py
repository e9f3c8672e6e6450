"""Session-wide fixtures: the tiny planners many tests share, trained once per session."""

from __future__ import annotations

import functools

import pytest
from planner_helpers import make_splits, train_tiny_gated, train_tiny_stage1


@pytest.fixture(scope="session")
def splits():
    """``splits(profile)``: the (train, val, test) datasets of a small ``profile`` dataset."""
    return functools.cache(make_splits)


@pytest.fixture(scope="session")
def tiny_stage1(splits):
    """A stage-1 network (backbone + B head) on 1,200 baseline rows."""
    return train_tiny_stage1(splits)


@pytest.fixture(scope="session")
def tiny_gated(tiny_stage1, splits):
    """``tiny_gated(profile)``: a gated planner on ``tiny_stage1`` for that profile."""
    return functools.cache(lambda profile="comfort": train_tiny_gated(tiny_stage1, splits, profile))
