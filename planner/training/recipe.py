"""The shipped-model recipe: what ``lc-planner train`` trains (paper §IV.C).

Benchmark 1 is by definition the single-head network of the planner's configuration trained on
the baseline data only, which is exactly stage 1; so stage 1 is trained once, shipped as
``benchmark-1``, and every personalised planner is built on that same backbone (or on a stage 1
given as ``stage1``, e.g. the shipped ``benchmark-1``, reused bit for bit). Benchmarks 2 and 3
are the same single-head network trained on the comfort and mobility data.

What differs between the gated planners (:data:`VARIANTS`): ``planner-pcomf`` /
``planner-pmobi`` are the paper's, read literally (the linear P head, or the head ``config``
names, and the error-winner gate as ``gate_config`` says, by default labels from the personal
validation rows, unweighted); the ``-plus`` planners have the residual P head and an
error-weighted gate (:mod:`planner.training.gate`), the rest being the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

from lc_env.validation import as_config
from planner.catalog import SHIPPED, SHIPPED_PLANNERS
from planner.datasets import Dataset
from planner.inference import GatedPlanner, SingleHeadPlanner
from planner.training.config import DataSpec, TrainConfig
from planner.training.gate import GateConfig
from planner.training.stages import train_p_head, train_single_head

__all__ = [
    "MODEL_NAMES",
    "PAPER_MODELS",
    "STAGE1",
    "VARIANTS",
    "Variant",
    "train_models",
    "check_stage1",
]

MODEL_NAMES = SHIPPED_PLANNERS
"""The shipped planners, in training order."""

STAGE1 = "benchmark-1"
"""The shipped name of the stage-1 network."""


@dataclass(frozen=True)
class Variant:
    """How a gated planner departs from the configuration given to :func:`train_models`.

    Attributes:
        p_head: the P head kind, or None for the one ``config`` names.
        weighting: the gate's row weighting, or None for ``gate_config``'s.
    """

    p_head: str | None = None
    weighting: str | None = None

    def train_config(self, config: TrainConfig) -> TrainConfig:
        return config if self.p_head is None else replace(config, p_head=self.p_head, p_hidden=0)

    def gate_config(self, config: GateConfig) -> GateConfig:
        return config if self.weighting is None else replace(config, weighting=self.weighting)


VARIANTS: Mapping[str, Variant] = MappingProxyType(
    {
        "planner-pcomf": Variant(),
        "planner-pmobi": Variant(),
        "planner-pcomf-plus": Variant(p_head="residual", weighting="error"),
        "planner-pmobi-plus": Variant(p_head="residual", weighting="error"),
    }
)
"""Each gated planner's :class:`Variant`."""

PAPER_MODELS = tuple(n for n in MODEL_NAMES if not n.endswith("-plus"))
"""The five models of the paper: its two planners and Benchmarks 1–3."""


def check_stage1(stage1: object, data: DataSpec) -> SingleHeadPlanner:
    """``stage1`` if it is a single-head network trained on ``data``'s baseline source, else a
    ``ValueError`` saying what differs (a gated planner's stage 1 must have seen that data for
    its metadata, its baseline validation split and Δ to mean what they say)."""
    if not isinstance(stage1, SingleHeadPlanner):
        raise ValueError(
            f"stage1 must be a single-head planner (a benchmark-1 artifact), got "
            f"{type(stage1).__name__}"
        )
    want = data.source("baseline")
    got = stage1.metadata.get("source")
    if got != want:
        raise ValueError(
            f"stage1 {stage1.name!r} was trained on {got!r}, not on this run's baseline data "
            f"{want!r}"
        )
    return stage1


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
    stage1: SingleHeadPlanner | None = None,
) -> dict[str, GatedPlanner | SingleHeadPlanner]:
    """Train the named shipped models (any subset of :data:`MODEL_NAMES`), sharing stage 1.

    Stage 1 (backbone + B head on the baseline split) is trained once if ``benchmark-1`` or a
    gated planner is asked for, unless ``stage1`` gives it (checked by :func:`check_stage1`;
    then every gated planner's backbone and B head are ``stage1``'s arrays, and ``benchmark-1``
    is ``stage1`` itself). Every model records its per-stage wall time and epochs in
    ``metadata["stages"]`` and the data it saw in ``metadata["data_spec"]``. Returns the models
    in training order.
    """
    config = as_config("config", config, TrainConfig)
    gate_config = as_config("gate_config", gate_config, GateConfig)
    data = as_config("data", data, DataSpec)
    unknown = [n for n in names if n not in MODEL_NAMES]
    if unknown or not names:
        raise ValueError(f"models must be among {', '.join(MODEL_NAMES)}, got {list(names)!r}")
    names = [n for n in MODEL_NAMES if n in names]
    splits = _Splits(data)
    common: dict[str, Any] = {"config": config, "seed": seed, "progress": progress}
    out: dict[str, GatedPlanner | SingleHeadPlanner] = {}
    if stage1 is not None:
        stage1 = check_stage1(stage1, data)
        if STAGE1 in names:
            out[STAGE1] = stage1
    elif any(n == STAGE1 or SHIPPED[n].kind == "gated" for n in names):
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
            variant = VARIANTS[name]
            assert stage1 is not None  # given, or trained above for the gated planners
            out[name] = train_p_head(
                stage1, tr, va, bva, gate_config=variant.gate_config(gate_config), name=name,
                test=te, baseline_test=bte, source=data.source(profile),
                **{**common, "config": variant.train_config(config)},
            )  # fmt: skip
        elif name != STAGE1:
            tr, va, te = splits(profile)
            out[name] = train_single_head(
                tr, va, name=name, test=te, source=data.source(profile), **common
            )
    for planner in out.values():
        planner.metadata["data_spec"] = data.record()
    return {n: out[n] for n in names}
