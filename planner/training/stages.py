"""The two training stages of the planner (paper §III.C–D, §IV.A–C).

- :func:`train_single_head` — stage 1 (backbone + B head on the baseline data); trained on one
  comfort or mobility dataset instead, the same function gives Benchmarks 2 and 3.
- :func:`train_p_head` — stage 2: a P head on the frozen backbone (linear as the paper's, hidden,
  residual or physics: :mod:`planner.inference.heads`), then the gate and τ.
- :func:`personalize` — stage 2 on top of an existing planner (e.g. recorded lane changes).
- :func:`refit_gate` — another gate for a trained planner, its heads unchanged.

Optimisation follows the paper (:mod:`planner.training.loop`): Huber loss on Yeo–Johnson
targets, AdamW (1e-3 heads, 5e-4 backbone, weight decay 1e-4), batch 32, gradient-norm clipping
at 1.0, ReduceLROnPlateau on the validation loss and early stopping (patience 100) that
restores the best weights, under an epoch cap; what the paper leaves open is in
:class:`~planner.training.config.TrainConfig`.

Stage 2 computes the frozen backbone's features once and trains the head on them alone (fast);
a residual head also gets x̃ and the clamped B output, a physics head is a least-squares fit
(:mod:`planner.training.physics`).
The backbone is in eval mode during stage 2, so with dropout p_d > 0 its features are the
deterministic ones the planner uses at inference.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.extras import requires
from lc_env.validation import as_config
from planner.datasets import Dataset, splits_from_source
from planner.inference import (
    GatedPlanner,
    LogisticGate,
    RobustScaler,
    SingleHeadPlanner,
    YeoJohnson,
)
from planner.inference.heads import SpeedLaw
from planner.metrics import head_metrics
from planner.training.config import TrainConfig
from planner.training.gate import GateConfig, GateFit, fit_gate
from planner.training.limits import MIN_GATE_RECORDS, MIN_TRAIN_RECORDS
from planner.training.loop import StageReport, as_tensor, fit, torch_threads
from planner.training.model import DualHeadMLP, residual_head
from planner.training.physics import fit_speed_law
from planner.training.scaling import fit_yeo_johnson

with requires("train", "planner training"):
    import torch

__all__ = [
    "MIN_TRAIN_RECORDS",
    "train_single_head",
    "train_p_head",
    "personalize",
    "refit_gate",
    "baseline_splits",
]


def _check_dataset(name: str, ds: Any, minimum: int) -> Dataset:
    if not isinstance(ds, Dataset):
        raise ValueError(f"{name} must be a planner.datasets.Dataset, got {type(ds).__name__}")
    if len(ds) < minimum:
        raise ValueError(f"{name} has {len(ds)} rows; at least {minimum} are needed")
    if not np.isfinite(ds.y).all():
        raise ValueError(f"{name}.y must be finite")
    return ds


def _describe(ds: Dataset) -> dict[str, Any]:
    return {"profile": ds.profile, "rows": len(ds), "a_lim": ds.a_lim, "lane_width": ds.lane_width}


# -- stage 1 and benchmarks --------------------------------------------------------------


def train_single_head(
    train: Dataset,
    val: Dataset,
    *,
    config: TrainConfig | None = None,
    seed: int = 0,
    progress: bool = True,
    name: str = "single-head",
    test: Dataset | None = None,
    source: Mapping[str, Any] | None = None,
) -> SingleHeadPlanner:
    """Train backbone + one linear head on one dataset (stage 1, or a benchmark).

    The input scaler (eq. 13) and the Yeo–Johnson target transform are fitted on ``train``;
    early stopping watches ``val``. ``test`` (optional) is only evaluated, for the metadata.
    ``source`` describes where the data came from (see :meth:`DataSpec.source`); stored so that
    :func:`personalize` can regenerate the validation split.
    """
    config = as_config("config", config, TrainConfig)
    train = _check_dataset("train", train, MIN_TRAIN_RECORDS)
    val = _check_dataset("val", val, 1)
    scaler = RobustScaler.fit(train.X)
    yj = fit_yeo_johnson(train.y)
    with torch_threads(config.num_threads), torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        net = DualHeadMLP(config.hidden, config.dropout, p_head=False)
        groups = [
            {"params": net.backbone_parameters(), "lr": config.lr_backbone},
            {"params": list(net.head_b.parameters()), "lr": config.lr_head},
        ]
        report = fit(
            net.forward_b,
            [net],
            groups,
            (as_tensor(scaler.transform(train.X)), as_tensor(yj.transform(train.y))),
            (as_tensor(scaler.transform(val.X)), as_tensor(yj.transform(val.y))),
            config,
            seed,
            f"{name}: backbone + head ({train.profile})",
            progress,
        )
    meta: dict[str, Any] = {
        "name": name,
        "data": {"train": _describe(train), "val": _describe(val)},
        "source": dict(source) if source is not None else None,
        "config": config.to_dict(),
        "seed": int(seed),
        "stages": {"stage1": report.to_dict()},
    }
    planner = SingleHeadPlanner(scaler, yj, net.to_numpy(), meta)
    metrics = {"val": head_metrics(planner, val)["single"]}
    if test is not None:
        metrics["test"] = head_metrics(planner, test)["single"]
    meta["metrics"] = metrics
    return planner


# -- stage 2 and the gate ----------------------------------------------------------------


@dataclass(frozen=True)
class _Stage1:
    """What stage 2 reuses of its base, unchanged: the input scaler, the B-domain transform
    and the backbone + B-head arrays (bit-identical in the result)."""

    scaler: RobustScaler
    yj_b: YeoJohnson
    weights: dict[str, np.ndarray]


@dataclass(frozen=True)
class _Stage2Data:
    """The datasets of one stage-2 run (``test`` and ``baseline_test`` only evaluated)."""

    train: Dataset
    val: Dataset
    baseline_val: Dataset
    test: Dataset | None = None
    baseline_test: Dataset | None = None


def _stage1_of(base: Any) -> _Stage1:
    if isinstance(base, GatedPlanner):
        yj_b = base.yj_b
    elif isinstance(base, SingleHeadPlanner):
        yj_b = base.target
    else:
        raise ValueError(
            f"base must be a GatedPlanner or SingleHeadPlanner, got {type(base).__name__}"
        )
    weights = {k: np.array(v) for k, v in base.weights.items() if not k.startswith("head_p.")}
    return _Stage1(base.input_scaler, yj_b, weights)


@dataclass(frozen=True)
class _TrainedHead:
    """A stage-2 P head: its tensors (none for ``physics``), its speed law (``physics`` only),
    the P domain's transform (None for ``physics``) and the stage's report."""

    kind: str
    tensors: dict[str, np.ndarray]
    law: SpeedLaw | None
    yj_p: YeoJohnson | None
    report: Any


def _frozen_network(s1: _Stage1, config: TrainConfig, fresh_p_head: int | None) -> DualHeadMLP:
    net = DualHeadMLP.from_numpy(s1.weights, dropout=config.dropout, fresh_p_head=fresh_p_head)
    net.eval()
    for p in (*net.backbone.parameters(), *net.head_b.parameters()):
        p.requires_grad_(False)
    return net


def _train_network_head(
    s1: _Stage1,
    yj_p: YeoJohnson,
    data: _Stage2Data,
    config: TrainConfig,
    seed: int,
    desc: str,
    progress: bool,
) -> tuple[dict[str, np.ndarray], StageReport]:
    """A fresh linear, hidden or residual P head trained on the frozen network's outputs."""
    residual = config.p_head == "residual"
    b_head = SingleHeadPlanner(s1.scaler, s1.yj_b, s1.weights) if residual else None

    def head_inputs(net: DualHeadMLP, ds: Dataset) -> torch.Tensor:
        xt = as_tensor(s1.scaler.transform(ds.X))
        with torch.no_grad():
            h = net.features(xt)
        if b_head is None:  # not residual
            return h
        # [h_K, x̃, T_P(clamped B output)]: the head sees the first two, adds to the third.
        base = yj_p.transform(np.clip(b_head.predict_raw(ds.X), ds.X[:, 1], ds.X[:, 2]))
        return torch.cat([h, xt, as_tensor(base)[:, None]], dim=1)

    with torch_threads(config.num_threads), torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        if residual:
            net = _frozen_network(s1, config, None)
            head = residual_head(net.hidden[-1], config.residual_hidden)

            def forward(z: torch.Tensor) -> torch.Tensor:
                return z[:, -1] + head(z[:, :-1]).squeeze(-1)
        else:
            net = _frozen_network(s1, config, config.p_hidden)
            assert net.head_p is not None  # made fresh for p_hidden
            head = net.head_p

            def forward(z: torch.Tensor) -> torch.Tensor:
                return head(z).squeeze(-1)

        report = fit(
            forward,
            [head],
            [{"params": list(head.parameters()), "lr": config.lr_head}],
            (head_inputs(net, data.train), as_tensor(yj_p.transform(data.train.y))),
            (head_inputs(net, data.val), as_tensor(yj_p.transform(data.val.y))),
            config,
            seed,
            desc,
            progress,
        )
    tensors = {
        f"head_p.{k}": v.detach().cpu().numpy().astype(np.float32)
        for k, v in head.state_dict().items()
    }
    return tensors, report


def _train_head(
    s1: _Stage1, data: _Stage2Data, config: TrainConfig, seed: int, desc: str, progress: bool
) -> _TrainedHead:
    """Stage 2's P head of ``config.p_head`` on ``data.train``."""
    if config.p_head == "physics":
        law, fit_report = fit_speed_law(data.train.X, data.train.y, config.physics_degree)
        return _TrainedHead("physics", {}, law, None, fit_report)
    assert config.p_head is not None  # TrainConfig resolved it
    yj_p = fit_yeo_johnson(data.train.y)
    tensors, report = _train_network_head(s1, yj_p, data, config, seed, desc, progress)
    return _TrainedHead(config.p_head, tensors, None, yj_p, report)


def _fit_gate_for(
    s1: _Stage1,
    head: _TrainedHead,
    weights: dict[str, np.ndarray],
    data: _Stage2Data,
    gate_config: GateConfig,
) -> GateFit:
    """The gate and τ from both heads' clamped predictions on the two validation sets."""
    # A provisional planner (its gate is never used) gives numpy head predictions for the fit.
    dummy_gate = LogisticGate(np.zeros(2), np.ones(2), np.zeros(2), 0.0, constant_=0.0)
    provisional = GatedPlanner(
        s1.scaler, s1.yj_b, head.yj_p, weights, dummy_gate, 1.0, {}, head.kind, head.law
    )

    def clamped_heads(ds: Dataset) -> tuple:
        raw_b, raw_p = provisional.head_predictions(ds.X)
        lo, hi = ds.X[:, 1], ds.X[:, 2]
        return ds.X, ds.y, np.clip(raw_b, lo, hi), np.clip(raw_p, lo, hi)

    return fit_gate(
        clamped_heads(data.val),
        clamped_heads(data.baseline_val),
        gate_config,
        personal_inputs=np.vstack([data.train.X, data.val.X]),
    )


def _stage2_metadata(
    base: Any,
    name: str,
    data: _Stage2Data,
    source: Mapping[str, Any] | None,
    config: TrainConfig,
    gate_config: GateConfig,
    seed: int,
    head: _TrainedHead,
    gate: GateFit,
) -> dict[str, Any]:
    base_meta = dict(base.metadata)
    return {
        "name": name,
        "base": {k: base_meta.get(k) for k in ("name", "source", "data", "stages", "metrics")},
        "data": {
            "train": _describe(data.train),
            "val": _describe(data.val),
            "baseline_val": _describe(data.baseline_val),
        },
        "source": dict(source) if source is not None else None,
        # A gated base has its own personal source; its baseline is what its stage 1 saw.
        "baseline_source": (
            base_meta.get("baseline_source")
            if isinstance(base, GatedPlanner)
            else base_meta.get("source")
        ),
        "config": config.to_dict(),
        "gate_config": gate_config.to_dict(),
        "seed": int(seed),
        "stages": {
            "stage1": (base_meta.get("stages") or {}).get("stage1"),
            "stage2": head.report.to_dict(),
        },
        "p_head": {"kind": head.kind, "law": None if head.law is None else head.law.to_dict()},
        "gate": gate.summary(),
    }


def _stage2_metrics(planner: GatedPlanner, data: _Stage2Data) -> dict[str, Any]:
    metrics: dict[str, Any] = {
        "personal_val": head_metrics(planner, data.val),
        "baseline_val": head_metrics(planner, data.baseline_val),
    }
    if data.test is not None:
        metrics["personal_test"] = head_metrics(planner, data.test)
    if data.baseline_test is not None:
        metrics["baseline_test"] = head_metrics(planner, data.baseline_test)
    return metrics


def train_p_head(
    base: GatedPlanner | SingleHeadPlanner,
    train: Dataset,
    val: Dataset,
    baseline_val: Dataset,
    *,
    config: TrainConfig | None = None,
    gate_config: GateConfig | None = None,
    seed: int = 0,
    progress: bool = True,
    name: str = "planner",
    test: Dataset | None = None,
    baseline_test: Dataset | None = None,
    source: Mapping[str, Any] | None = None,
) -> GatedPlanner:
    """Stage 2: a new P head on ``base``'s frozen backbone, then the gate and τ (eqs. 20–25).

    ``base``'s backbone, B head, input scaler and B-domain Yeo–Johnson transform are reused
    unchanged (bit-identical). ``config.p_head`` picks the P head. The P-domain transform is
    fitted on ``train.y`` (network heads); early stopping watches ``val``. The gate
    (``gate_config``, :mod:`planner.training.gate`) is fitted on ``val`` and, for the τ search,
    ``baseline_val`` (against the baseline labels). ``test`` / ``baseline_test`` are only
    evaluated.
    """
    config = as_config("config", config, TrainConfig)
    gate_config = as_config("gate_config", gate_config, GateConfig)
    physics = config.p_head == "physics"
    data = _Stage2Data(
        # A physics head is a closed-form law, not a network: it needs no batch or transform,
        # so a handful of records (the gate's minimum) can train it.
        _check_dataset("train", train, MIN_GATE_RECORDS if physics else MIN_TRAIN_RECORDS),
        _check_dataset("val", val, MIN_GATE_RECORDS),
        _check_dataset("baseline_val", baseline_val, MIN_GATE_RECORDS),
        test,
        baseline_test,
    )
    s1 = _stage1_of(base)
    head = _train_head(
        s1, data, config, seed, f"{name}: {config.p_head} P head ({data.train.profile})", progress
    )
    # The backbone and B head are the base's own arrays, reused as they are (bit-identical);
    # only the P head comes from stage 2.
    weights = {**s1.weights, **head.tensors}
    gate = _fit_gate_for(s1, head, weights, data, gate_config)
    meta = _stage2_metadata(base, name, data, source, config, gate_config, seed, head, gate)
    planner = GatedPlanner(
        s1.scaler, s1.yj_b, head.yj_p, weights, gate.gate, gate.tau, meta, head.kind, head.law
    )
    meta["metrics"] = _stage2_metrics(planner, data)
    return planner


def personalize(
    base: GatedPlanner | SingleHeadPlanner,
    train: Dataset,
    val: Dataset,
    *,
    baseline_val: Dataset | None = None,
    config: TrainConfig | None = None,
    gate_config: GateConfig | None = None,
    seed: int = 0,
    progress: bool = True,
) -> GatedPlanner:
    """Personalise ``base`` (e.g. ``load_pretrained("planner-pcomf")``) on new data.

    The base's backbone, B head, input scaler and B-domain Yeo–Johnson transform are kept
    bit-identical; a new P head (and P-domain transform) is trained on ``train`` (its ``y`` are
    the S_x to imitate, e.g. observed lane changes; ``a_lim`` may be NaN), early-stopped on
    ``val``, and the gate and τ are fitted on ``val`` and the baseline validation data.

    Args:
        base: a planner with a backbone and B head (a :class:`GatedPlanner`, or a
            :class:`SingleHeadPlanner` such as ``benchmark-1``).
        train: at least :data:`MIN_TRAIN_RECORDS` rows (a ``physics`` P head:
            :data:`~planner.training.limits.MIN_GATE_RECORDS`).
        val: at least :data:`planner.training.gate.MIN_GATE_RECORDS` rows. If on every row the
            same head wins, the gate becomes a constant (see :mod:`planner.training.gate`).
        baseline_val: the baseline validation data; None regenerates the base's baseline
            validation split deterministically from the data source stored in its artifact.
        config: :class:`TrainConfig` (its ``p_head`` picks the P head; the backbone settings
            are those of the base and are not used).
        gate_config: :class:`planner.training.gate.GateConfig`.
        seed: seeds the P head's initialisation and the batch order.
        progress: show a progress bar.

    Returns:
        A new :class:`GatedPlanner`; ``metadata`` records the base, the data it was trained and
        gated on, the configuration, the stage report, the gate fit and validation metrics.
    """
    if baseline_val is None:
        baseline_val = baseline_splits(base)[0]
    planner = train_p_head(
        base,
        train,
        val,
        baseline_val,
        config=config,
        gate_config=gate_config,
        seed=seed,
        progress=progress,
        name=f"{base.name}+personalized",
    )
    planner.metadata["personalized_from"] = base.name
    return planner


def refit_gate(
    planner: GatedPlanner, gate_config: GateConfig | None = None, *, name: str | None = None
) -> GatedPlanner:
    """``planner`` with its gate and τ fitted again under ``gate_config`` (None: the
    :class:`GateConfig` defaults), its heads unchanged,
    on the validation splits its artifact records (its personal data source and the baseline
    source of its stage 1; a density-ratio gate also uses the personal training split).

    For trying another gate without retraining (docs/planner.md, "The gate"). A planner
    personalised from records does not record a regenerable source: refit it with
    :func:`personalize` instead.
    """
    if not isinstance(planner, GatedPlanner):
        raise ValueError(f"planner must be a GatedPlanner, got {type(planner).__name__}")
    source = planner.metadata.get("source")
    if not source or source.get("profile") not in ("comfort", "mobility", "baseline"):
        raise ValueError(
            f"planner {planner.name!r} does not record a regenerable data source; refit its gate "
            "with planner.training.personalize"
        )
    gate_config = as_config("gate_config", gate_config, GateConfig)
    train, val, _ = splits_from_source(source)
    data = _Stage2Data(train, val, baseline_splits(planner)[0])
    head = _TrainedHead(planner.p_head, {}, planner.law, planner.yj_p, None)
    s1 = _Stage1(planner.input_scaler, planner.yj_b, {})
    fit = _fit_gate_for(s1, head, dict(planner.weights), data, gate_config)
    meta = dict(planner.metadata)
    meta["name"] = name or f"{planner.name} (gate refitted)"
    meta["gate_config"] = gate_config.to_dict()
    meta["gate"] = fit.summary()
    meta.pop("metrics", None)
    return GatedPlanner(
        planner.input_scaler, planner.yj_b, planner.yj_p, dict(planner.weights), fit.gate,
        fit.tau, meta, planner.p_head, planner.law,
    )  # fmt: skip


def baseline_splits(base: GatedPlanner | SingleHeadPlanner) -> tuple[Dataset, Dataset]:
    """The baseline validation and test splits ``base``'s stage 1 saw, regenerated from the
    data source its artifact records."""
    source = base.metadata.get("baseline_source") or base.metadata.get("source")
    if not source or source.get("profile") != "baseline":
        raise ValueError(
            f"base {base.name!r} does not record its baseline data source; pass baseline_val "
            "explicitly"
        )
    _, val, test = splits_from_source(source)
    return val, test
