"""The shipped-model recipe: what ``lc-planner train`` trains (paper §IV.C).

Benchmark 1 is by definition the single-head network of the planner's configuration trained on
the baseline data only, which is exactly stage 1; so stage 1 is trained once, shipped as
``benchmark-1``, and both personalised planners are built on that same backbone. Benchmarks 2
and 3 are the same single-head network trained on the comfort and mobility data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

from planner.catalog import SHIPPED, SHIPPED_PLANNERS
from planner.datasets import Dataset
from planner.inference import GatedPlanner, SingleHeadPlanner
from planner.training.config import DataSpec, TrainConfig
from planner.training.gate import GateConfig
from planner.training.stages import train_p_head, train_single_head

__all__ = ["MODEL_NAMES", "train_models"]

MODEL_NAMES = SHIPPED_PLANNERS
"""The shipped planners, in training order."""

STAGE1 = "benchmark-1"
"""The shipped name of the stage-1 network."""


class _Splits:
    """Each profile's train / validation / test splits, made once and shared by the models."""

    def __init__(self, data: DataSpec) -> None:
        self._data = data
        self._cache: dict[str, tuple[Dataset, Dataset, Dataset]] = {}

    def __call__(self, profile: str) -> tuple[Dataset, Dataset, Dataset]:
        if profile not in self._cache:
            self._cache[profile] = self._data.splits(profile)
        return self._cache[profile]


def train_models(
    names: Sequence[str] = MODEL_NAMES,
    *,
    config: TrainConfig | None = None,
    gate_config: GateConfig | None = None,
    data: DataSpec | None = None,
    seed: int = 0,
    progress: bool = True,
) -> dict[str, GatedPlanner | SingleHeadPlanner]:
    """Train the named shipped models (any subset of :data:`MODEL_NAMES`), sharing stage 1.

    Stage 1 (backbone + B head on the baseline split) is trained once if ``benchmark-1`` or a
    gated planner is asked for. Every model records its per-stage wall time and epochs in
    ``metadata["stages"]`` and the data it saw in ``metadata["data_spec"]``. Returns the models
    in training order.
    """
    config = TrainConfig() if config is None else config
    data = DataSpec() if data is None else data
    unknown = [n for n in names if n not in MODEL_NAMES]
    if unknown or not names:
        raise ValueError(f"models must be among {', '.join(MODEL_NAMES)}, got {list(names)!r}")
    names = [n for n in MODEL_NAMES if n in names]
    splits = _Splits(data)
    common = {"config": config, "seed": seed, "progress": progress}
    out: dict[str, GatedPlanner | SingleHeadPlanner] = {}
    stage1 = None
    if any(n == STAGE1 or SHIPPED[n].kind == "gated" for n in names):
        tr, va, te = splits("baseline")
        stage1 = train_single_head(
            tr, va, name=STAGE1, test=te, source=data.source("baseline"), **common
        )
        stage1.metadata["note"] = "stage-1 network (backbone + B head) = Benchmark 1"
        if STAGE1 in names:
            out[STAGE1] = stage1
    for name in names:
        profile = SHIPPED[name].profile
        if SHIPPED[name].kind == "gated":
            tr, va, te = splits(profile)
            _, bva, bte = splits("baseline")
            out[name] = train_p_head(
                stage1, tr, va, bva, gate_config=gate_config, name=name, test=te,
                baseline_test=bte, source=data.source(profile), **common,
            )  # fmt: skip
        elif name != STAGE1:
            tr, va, te = splits(profile)
            out[name] = train_single_head(
                tr, va, name=name, test=te, source=data.source(profile), **common
            )
    for planner in out.values():
        planner.metadata["data_spec"] = asdict(data)
    return {n: out[n] for n in names}
