"""What a training run depends on: the network and optimiser settings and the data it sees."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.validation import require_float, require_int
from planner.datasets import Dataset, splits_from_source

__all__ = ["TrainConfig", "DataSpec"]


@dataclass(frozen=True)
class TrainConfig:
    """Network and optimisation settings (paper §IV.A where it says; ours where it does not).

    Attributes:
        hidden: backbone widths (paper: 64, 32, 16).
        dropout: p_d (paper: 0).
        p_hidden: 0 for the paper's linear P head, else the width of the P head's own hidden
            ReLU layer.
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
    p_hidden: int = 0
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
        for i, width in enumerate(self.hidden):
            require_int(f"hidden[{i}]", width, minimum=1)
        require_int("p_hidden", self.p_hidden, minimum=0)
        for name in ("batch_size", "max_epochs", "patience", "lr_patience"):
            require_int(name, getattr(self, name), minimum=1)
        for name in ("lr_backbone", "lr_head", "grad_clip", "huber_delta"):
            require_float(name, getattr(self, name), 0.0, strict=True)
        for name in ("weight_decay", "min_lr"):
            require_float(name, getattr(self, name), 0.0)
        if not require_float("dropout", self.dropout, 0.0) < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout!r}")
        if not require_float("lr_factor", self.lr_factor, 0.0, strict=True) < 1.0:
            raise ValueError(f"lr_factor must be in (0, 1), got {self.lr_factor!r}")
        if self.num_threads is not None:
            require_int("num_threads", self.num_threads, minimum=1)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainConfig:
        d = dict(d)
        d["hidden"] = tuple(d["hidden"])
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
    """

    n_baseline: int | None = None
    n_comfort: int | None = None
    n_mobility: int | None = None
    data_seed: int = 0
    split_seed: int = 0
    lane_width: float = DEFAULT_LANE_WIDTH

    def __post_init__(self) -> None:
        for name in ("n_baseline", "n_comfort", "n_mobility"):
            if getattr(self, name) is not None:
                require_int(name, getattr(self, name), minimum=10)

    def source(self, profile: str) -> dict[str, Any]:
        """JSON-ready description of a profile's dataset, enough to regenerate it
        (:func:`planner.datasets.splits_from_source`)."""
        return {
            "profile": profile,
            "n": getattr(self, f"n_{profile}"),
            "seed": self.data_seed,
            "split_seed": self.split_seed,
            "lane_width": self.lane_width,
        }

    def splits(self, profile: str) -> tuple[Dataset, Dataset, Dataset]:
        """Train / validation / test splits of ``profile``'s dataset."""
        return splits_from_source(self.source(profile))
