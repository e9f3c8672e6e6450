"""What a training run depends on: the network and optimiser settings and the data it sees."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.families import FAMILIES
from lc_env.validation import require_choice, require_float, require_int
from planner.datasets import MAX_ROWS, Dataset, splits_from_source, tracking_dict
from planner.inference.heads import P_HEAD_KINDS
from planner.labels import MAX_LABEL_WORKERS
from planner.training.limits import HUBER_DELTA_RANGE

__all__ = ["TrainConfig", "DataSpec"]


MAX_LAYERS = 16
"""Most hidden layers of the backbone or the residual P head."""
MAX_LAYER_WIDTH = 4096
"""Widest hidden layer (a 4096-wide layer is already 16 M weights: far beyond this problem)."""
MAX_EPOCHS = 50_000
"""Most epochs (``max_epochs``, ``patience``, ``lr_patience``); the shipped models stop near 600.
At the measured 1.4 s per epoch of the paper's 20,580 training rows (2-core build machine), the
most is about 20 hours there, under a day."""
MAX_BATCH_SIZE = 1_000_000
"""Largest minibatch (a dataset has at most :data:`planner.datasets.MAX_ROWS` rows)."""
MAX_PHYSICS_DEGREE = 10
"""Highest degree of the physics P head's speed law (higher degrees only fit noise)."""
MAX_THREADS = 256
"""Most torch threads."""


@dataclass(frozen=True)
class TrainConfig:
    """Network and optimisation settings (paper §IV.A where it says; ours where it does not).

    Attributes:
        hidden: backbone widths (paper: 64, 32, 16).
        dropout: p_d (paper: 0).
        p_head: the P head of stage 2 (:data:`planner.inference.heads.P_HEAD_KINDS`):
            ``"linear"`` (the paper's), ``"hidden"`` (one hidden ReLU layer of ``p_hidden``
            units), ``"residual"`` (an MLP of widths ``residual_hidden`` on [h_K, x̃] correcting
            the clamped B output) or ``"physics"`` (a speed law of degree ``physics_degree``,
            fitted to records; no network). None: ``"hidden"`` if ``p_hidden`` > 0, else
            ``"linear"`` (how earlier versions chose).
        p_hidden: the hidden P head's width (None: 16 for ``"hidden"``; resolved to 0 for the
            other heads).
        residual_hidden: the residual P head's hidden widths (ours: 64, 32; measured in
            docs/planner.md, "P heads").
        physics_degree: degree of θ(ln V_s) of the physics P head (1: a power law a ∝ V_s^k).
        lr_backbone, lr_head: AdamW learning rates (paper: 5e-4 and 1e-3).
        weight_decay: AdamW decoupled weight decay (paper: 1e-4).
        batch_size: minibatch size (paper: 32).
        grad_clip: max gradient L2 norm (paper: 1.0).
        huber_delta: δ of eq. (18), in the standardised Yeo–Johnson scale (ours: 1.0).
        max_epochs: epoch cap (ours: 600).
        patience: early-stopping patience in epochs (paper: 100).
        lr_factor, lr_patience, min_lr: ReduceLROnPlateau settings (ours: 0.5, 25, 1e-6).
        num_threads: torch intra-op threads while training (None: leave torch's setting). One
            thread is the default: for a network this small two threads mostly wait for each
            other on a 2-core machine (docs/planner.md, "Training").
    """

    hidden: tuple[int, ...] = (64, 32, 16)
    dropout: float = 0.0
    p_head: str | None = None
    p_hidden: int | None = None
    residual_hidden: tuple[int, ...] = (64, 32)
    physics_degree: int = 1
    lr_backbone: float = 5e-4
    lr_head: float = 1e-3
    weight_decay: float = 1e-4
    batch_size: int = 32
    grad_clip: float = 1.0
    huber_delta: float = 1.0
    max_epochs: int = 600
    patience: int = 100
    lr_factor: float = 0.5
    lr_patience: int = 25
    min_lr: float = 1e-6
    num_threads: int | None = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(self.hidden))
        if not self.hidden:
            raise ValueError("hidden must name at least one layer width")
        if len(self.hidden) > MAX_LAYERS:
            raise ValueError(f"hidden may have at most {MAX_LAYERS} layers, got {len(self.hidden)}")
        for i, width in enumerate(self.hidden):
            require_int(f"hidden[{i}]", width, minimum=1, maximum=MAX_LAYER_WIDTH)
        if self.p_hidden is not None:
            require_int("p_hidden", self.p_hidden, minimum=0, maximum=MAX_LAYER_WIDTH)
        head = self.p_head
        if head is None:
            head = "hidden" if self.p_hidden else "linear"
        require_choice("p_head", head, P_HEAD_KINDS)
        p_width = self.p_hidden
        if head == "hidden":
            p_width = 16 if p_width is None else p_width
            if p_width < 1:
                raise ValueError(
                    f"p_hidden must be >= 1 with p_head='hidden', got {p_width!r} (since 0.2 "
                    "p_head names the head: p_head='linear' for the paper's linear head)"
                )
        elif p_width:
            raise ValueError(
                f"p_hidden applies to p_head='hidden' only, got p_head={head!r}, p_hidden={p_width!r}"
            )
        object.__setattr__(self, "p_head", head)
        object.__setattr__(self, "p_hidden", int(p_width or 0))
        object.__setattr__(self, "residual_hidden", tuple(self.residual_hidden))
        if not self.residual_hidden:
            raise ValueError("residual_hidden must name at least one layer width")
        if len(self.residual_hidden) > MAX_LAYERS:
            raise ValueError(
                f"residual_hidden may have at most {MAX_LAYERS} layers, "
                f"got {len(self.residual_hidden)}"
            )
        for i, width in enumerate(self.residual_hidden):
            require_int(f"residual_hidden[{i}]", width, minimum=1, maximum=MAX_LAYER_WIDTH)
        require_int("physics_degree", self.physics_degree, minimum=0, maximum=MAX_PHYSICS_DEGREE)
        require_int("batch_size", self.batch_size, minimum=1, maximum=MAX_BATCH_SIZE)
        for name in ("max_epochs", "patience", "lr_patience"):
            require_int(name, getattr(self, name), minimum=1, maximum=MAX_EPOCHS)
        require_float("huber_delta", self.huber_delta, *HUBER_DELTA_RANGE)
        for name in ("lr_backbone", "lr_head", "grad_clip"):
            require_float(name, getattr(self, name), 0.0, strict=True)
        for name in ("weight_decay", "min_lr"):
            require_float(name, getattr(self, name), 0.0)
        if not require_float("dropout", self.dropout, 0.0) < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout!r}")
        if not require_float("lr_factor", self.lr_factor, 0.0, strict=True) < 1.0:
            raise ValueError(f"lr_factor must be in (0, 1), got {self.lr_factor!r}")
        if self.num_threads is not None:
            require_int("num_threads", self.num_threads, minimum=1, maximum=MAX_THREADS)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        d["residual_hidden"] = list(self.residual_hidden)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainConfig:
        d = dict(d)
        d["hidden"] = tuple(d["hidden"])
        if "residual_hidden" in d:
            d["residual_hidden"] = tuple(d["residual_hidden"])
        return cls(**d)


@dataclass(frozen=True)
class DataSpec:
    """Which datasets the shipped models are trained on, reproducibly.

    Attributes:
        n_baseline: rows of the baseline grid (None: the paper's full 25,725-row grid).
        n_comfort, n_mobility: LHS rows (None: :data:`planner.datasets.DEFAULT_SIZES`).
        data_seed: seed of the LHS draws (and of a baseline subset).
        split_seed: seed of the 80/10/10 split of every dataset.
        lane_width: S_y, m.
        family: the trajectory family whose optimum labels every dataset (``"cubic"``, the
            paper's, or ``"quintic"``); a planner trained on it plans that family's S_x*.
        tracking: None (labels: the planned curve's optimum), or the tracking settings whose
            driven optimum labels every dataset (:func:`planner.datasets.make_dataset`): a
            planner trained on it plans for the driven lane change.
        label_workers: processes labelling a tracked dataset (not part of the data: any
            number gives the same labels, so it is not in :meth:`source`).
    """

    n_baseline: int | None = None
    n_comfort: int | None = None
    n_mobility: int | None = None
    data_seed: int = 0
    split_seed: int = 0
    lane_width: float = DEFAULT_LANE_WIDTH
    family: str = "cubic"
    tracking: Mapping[str, Any] | None = None
    label_workers: int = 1

    def __post_init__(self) -> None:
        require_choice("family", self.family, tuple(FAMILIES))
        object.__setattr__(self, "tracking", tracking_dict(self.tracking))
        require_int("label_workers", self.label_workers, minimum=1, maximum=MAX_LABEL_WORKERS)
        for name in ("n_baseline", "n_comfort", "n_mobility"):
            if getattr(self, name) is not None:
                require_int(name, getattr(self, name), minimum=10, maximum=MAX_ROWS)
        for name in ("data_seed", "split_seed"):
            require_int(name, getattr(self, name), minimum=0)

    def source(self, profile: str) -> dict[str, Any]:
        """JSON-ready description of a profile's dataset, enough to regenerate it
        (:func:`planner.datasets.splits_from_source`)."""
        return {
            "profile": profile,
            "n": getattr(self, f"n_{profile}"),
            "seed": self.data_seed,
            "split_seed": self.split_seed,
            "lane_width": self.lane_width,
            # Recorded only when not the paper's cubic, so earlier artifacts still match.
            **({"family": self.family} if self.family != "cubic" else {}),
            **({"tracking": dict(self.tracking)} if self.tracking is not None else {}),
        }

    def record(self) -> dict[str, Any]:
        """The data as an artifact records it (``metadata["data_spec"]``): the fields, without
        ``label_workers`` (which changes no label) and with ``tracking`` only where the labels
        were driven, so a planned-label artifact records what it always did."""
        out = asdict(self)
        del out["label_workers"]
        if out["tracking"] is None:
            del out["tracking"]
        return out

    def splits(self, profile: str) -> tuple[Dataset, Dataset, Dataset]:
        """Train / validation / test splits of ``profile``'s dataset."""
        return splits_from_source(self.source(profile), workers=self.label_workers)
