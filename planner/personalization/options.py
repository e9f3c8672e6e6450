"""How a driver's records are read and what personalization does: the options of
:func:`planner.personalization.workflow.personalize_from_records`, and the reading itself.

No torch or scikit-learn here: reading and checking a driver's records needs numpy alone.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, TypeAlias

import numpy as np

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.validation import as_config, config_to_dict, require_choice, require_int
from planner.personalization.commonroad import (
    CommonRoadExtractionConfig,
    read_commonroad,
    scenario_files,
)
from planner.personalization.highd import ExtractionConfig, read_highd, recording_files
from planner.personalization.recordings import RecordSet, read_records, refuse_repeated_files
from planner.training.config import MAX_LAYER_WIDTH, MAX_PHYSICS_DEGREE, TrainConfig
from planner.training.limits import MIN_GATE_RECORDS, MIN_TRAIN_RECORDS

__all__ = [
    "PersonalizeConfig",
    "ReadOptions",
    "read_driver_records",
    "refuse_repeated_data",
    "min_records",
    "baseline_row_count",
    "split_sizes",
    "P_HEADS",
    "GATES",
    "DATA_FORMATS",
    "MIN_HELD_OUT",
]

P_HEADS = ("physics", "linear", "residual", "hidden")
"""The P heads personalization can train (:mod:`planner.inference.heads`); the first is the
default."""
GATES = ("density-ratio", "error-winner")
"""The gates personalization can fit (:mod:`planner.training.gate`); the first is the default."""
DATA_FORMATS = ("csv", "highd", "commonroad")
MIN_HELD_OUT = 5
"""Fewest held-out records the report's RMSE is computed on."""


@dataclass(frozen=True)
class PersonalizeConfig:
    """What personalization does besides the planner's own training and gate settings.

    The defaults were chosen by measurement on synthetic drivers with a known rule
    (docs/personalization.md, "Choosing the head and the gate").

    Attributes:
        p_head: the P head (:data:`P_HEADS`): ``"physics"`` (a speed law S_x = V_s·e^θ(V_s)
            fitted censoring-aware; default), ``"linear"`` (the paper's), ``"residual"`` (the
            -plus planners' MLP correcting the clamped B output) or ``"hidden"`` (one hidden
            ReLU layer of ``p_hidden`` units).
        p_hidden: width of the hidden P head.
        physics_degree: degree of the physics head's θ in ln V_s (1: a power law a ∝ V_s^k).
        gate: ``"density-ratio"`` (default: the P head where the driver has data, the B head
            where the driver's input density is below a quarter of the baseline's) or
            ``"error-winner"`` (the paper's, labels from the personal validation rows).
        split: train / validation / held-out fractions of the records (paper: 80/10/10). With
            few records the validation and held-out sets keep at least 5 records each
            (:func:`split_sizes`).
        baseline_rows: baseline validation rows the gate and τ search see: ``"all"`` (default),
            ``"Nx"`` (N times as many as the personal validation rows, a seeded subsample) or a
            row count (>= 5).
    """

    p_head: str = "physics"
    p_hidden: int = 16
    physics_degree: int = 1
    gate: str = "density-ratio"
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    baseline_rows: int | str = "all"

    def __post_init__(self) -> None:
        require_choice("p_head", self.p_head, P_HEADS)
        require_int("p_hidden", self.p_hidden, minimum=1, maximum=MAX_LAYER_WIDTH)
        require_int("physics_degree", self.physics_degree, minimum=0, maximum=MAX_PHYSICS_DEGREE)
        require_choice("gate", self.gate, GATES)
        object.__setattr__(self, "split", _checked_split(self.split))
        baseline_row_count(self.baseline_rows, 10, 10)  # validates

    def train_config(self, base: TrainConfig | Mapping[str, Any] | None = None) -> TrainConfig:
        """``base`` (default :class:`~planner.training.config.TrainConfig`, or a mapping of its
        fields) with this P head."""
        return replace(
            as_config("train_config", base, TrainConfig),
            p_head=self.p_head,
            p_hidden=self.p_hidden if self.p_head == "hidden" else 0,
            physics_degree=self.physics_degree,
        )


def baseline_row_count(option: int | str, n_val: int, n_available: int) -> int:
    """Baseline validation rows the gate sees for ``option`` (see :class:`PersonalizeConfig`)."""
    bad = ValueError(
        f"baseline_rows must be 'Nx' (a multiple of the personal validation rows, e.g. '2x'), "
        f"'all' or an integer >= 5, got {option!r}"
    )
    if option == "all":
        return n_available
    if isinstance(option, str):
        if not option.endswith("x"):
            raise bad
        try:
            mult = float(option[:-1])
        except ValueError:
            raise bad from None
        if not (math.isfinite(mult) and mult > 0):
            raise bad
        rows = mult * n_val  # (a float: 1e308 × n overflows to inf, which min() then caps)
        return n_available if rows >= n_available else max(1, int(round(rows)))
    if isinstance(option, bool) or not isinstance(option, (int, np.integer)) or option < 5:
        raise bad
    return min(n_available, int(option))


def _checked_split(split: Any) -> tuple[float, float, float]:
    """``split`` as three fractions > 0 summing to 1, else a ValueError naming it."""
    try:
        fractions = tuple(float(f) for f in split)
    except (TypeError, ValueError):
        fractions = ()
    if (
        len(fractions) != 3
        or not all(math.isfinite(f) and f > 0 for f in fractions)
        or abs(sum(fractions) - 1.0) > 1e-9
    ):
        raise ValueError(
            f"split must be three fractions > 0 summing to 1 (train, validation, held-out), "
            f"got {split!r}"
        )
    return fractions  # three, by the check above


def split_sizes(n: int, split: Sequence[float] = (0.8, 0.1, 0.1)) -> tuple[int, int, int]:
    """Train / validation / held-out sizes of ``n`` records: ``round(f n)`` for validation
    and held-out, but at least :data:`~planner.training.limits.MIN_GATE_RECORDS` and
    :data:`MIN_HELD_OUT`, and the rest for training. With the paper's 80/10/10 the floors
    matter below 50 records: 30 records give 20 / 5 / 5. Needs ``n`` ≥ the two floors."""
    n = require_int("n", n, minimum=0)
    split = _checked_split(split)
    n_val = max(int(round(split[1] * n)), MIN_GATE_RECORDS)
    n_test = max(int(round(split[2] * n)), MIN_HELD_OUT)
    if n_val + n_test > n:
        raise ValueError(
            f"n = {n} records cannot be split {split!r}: validation and held-out need "
            f"{n_val} + {n_test}"
        )
    return n - n_val - n_test, n_val, n_test


@dataclass(frozen=True)
class ReadOptions:
    """How a driver's records are read (:func:`read_driver_records`).

    Attributes:
        data_format: ``"csv"`` (:mod:`planner.personalization.recordings`), ``"highd"``
            (:mod:`planner.personalization.highd`) or ``"commonroad"``
            (:mod:`planner.personalization.commonroad`).
        driver: CSV ``driver`` value, highD vehicle id(s) or CommonRoad obstacle id(s), to
            keep (None: all).
        time_window: ``(start, end)`` selecting records by time (s, or ISO 8601 for CSV).
        skip_invalid: drop invalid rows / vehicles (counted in the report) instead of refusing.
        lane_width: S_y (m) for CSV rows without one.
        vehicle_classes: highD only: tracksMeta classes to keep (None: all).
        extraction: highD: the :class:`~planner.personalization.highd.ExtractionConfig`;
            CommonRoad: the :class:`~planner.personalization.commonroad.
            CommonRoadExtractionConfig` (or a mapping of either's fields).
    """

    data_format: str = "csv"
    driver: str | int | Iterable[str | int] | None = None
    time_window: Sequence[object] | None = None
    skip_invalid: bool = False
    lane_width: float = DEFAULT_LANE_WIDTH
    vehicle_classes: Iterable[str] | None = None
    extraction: ExtractionConfig | CommonRoadExtractionConfig | None = None

    def __post_init__(self) -> None:
        require_choice("data_format", self.data_format, DATA_FORMATS)
        if self.data_format == "csv" and self.extraction is not None:
            raise ValueError("extraction applies to highD and CommonRoad input only")
        if self.data_format != "highd" and self.vehicle_classes is not None:
            raise ValueError("vehicle_classes applies to highD recordings only")
        if self.data_format == "commonroad" and self.skip_invalid:
            raise ValueError(
                "skip_invalid does not apply to CommonRoad input (a vehicle with a bad "
                "trajectory is always skipped and reported; a bad file refuses the input)"
            )
        if self.extraction is not None:
            kind = ExtractionConfig if self.data_format == "highd" else CommonRoadExtractionConfig
            object.__setattr__(self, "extraction", as_config("extraction", self.extraction, kind))

    def describe(self) -> dict[str, Any]:
        """The options as the report records them (the extraction rule's settings too, so two
        runs that read the same files differently can be told apart)."""
        extraction = self.extraction
        if extraction is None and self.data_format != "csv":
            extraction = ExtractionConfig() if self.data_format == "highd" else (
                CommonRoadExtractionConfig()
            )  # fmt: skip
        return {
            "format": self.data_format,
            "driver": None if self.driver is None else str(self.driver),
            "time_window": None if self.time_window is None else [str(t) for t in self.time_window],
            "skip_invalid": bool(self.skip_invalid),
            "extraction": None if extraction is None else config_to_dict(extraction),
        }


Data: TypeAlias = str | os.PathLike[str] | Iterable[str | os.PathLike[str]] | RecordSet
"""What the records are read from: one path, several, or records already read."""


def as_data(data: Data) -> str | os.PathLike[str] | list[str | os.PathLike[str]] | RecordSet:
    """``data`` with an iterable of paths made a list (so it can be checked, then read)."""
    if isinstance(data, (RecordSet, str, os.PathLike)):
        return data
    return list(data)


def refuse_repeated_data(name: str, data: Data, data_format: str = "csv") -> None:
    """Refuse ``data`` (the argument ``name``) naming one file twice, however spelt
    (:func:`~planner.personalization.recordings.refuse_repeated_files`); for highD, one
    recording twice (a directory and its ``NN_tracks.csv``, say). Looks the paths up only, so
    it runs before anything is read or written. ``data`` must not be a one-pass iterator
    (:func:`as_data`)."""
    if isinstance(data, RecordSet):
        return
    paths = [data] if isinstance(data, (str, os.PathLike)) else list(data)
    if data_format == "highd":
        paths = [t[0] for p in paths for t in recording_files(p)]
    elif data_format == "commonroad":
        paths = [f for p in paths for f in scenario_files(p)]
    refuse_repeated_files(name, paths)


def read_driver_records(data: Data, reading: ReadOptions | None = None) -> RecordSet:
    """Read the records of one driver from CSV files, highD recordings or CommonRoad scenarios
    (see the readers),
    as ``reading`` (a :class:`ReadOptions` or a mapping of its fields; None: the defaults)
    says. A :class:`~planner.personalization.recordings.RecordSet` is returned as it is.
    A file named twice in ``data`` is refused (:func:`refuse_repeated_data`).
    """
    reading = as_config("reading", reading, ReadOptions)
    if isinstance(data, RecordSet):
        return data
    paths = [data] if isinstance(data, (str, os.PathLike)) else list(data)
    refuse_repeated_data("data", paths, reading.data_format)
    if reading.data_format == "csv":
        return read_records(
            paths,
            driver=reading.driver,
            time_window=reading.time_window,
            skip_invalid=reading.skip_invalid,
            lane_width=reading.lane_width,
        )
    if reading.data_format == "commonroad":
        return read_commonroad(
            paths,
            obstacle_ids=reading.driver,
            time_window=reading.time_window,
            config=reading.extraction,  # type: ignore[arg-type]
        )
    return read_highd(
        paths,
        vehicle_ids=reading.driver,
        classes=reading.vehicle_classes,
        time_window=reading.time_window,
        skip_invalid=reading.skip_invalid,
        config=reading.extraction,  # type: ignore[arg-type]
    )


def min_records(split: Sequence[float] = (0.8, 0.1, 0.1)) -> int:
    """Fewest usable records for ``split``: enough to train the P head
    (:data:`planner.training.MIN_TRAIN_RECORDS`) once :func:`split_sizes` has kept the
    validation (:data:`planner.training.gate.MIN_GATE_RECORDS`) and held-out
    (:data:`MIN_HELD_OUT`) records; 18 for the paper's 80/10/10."""
    split = _checked_split(split)
    for n in range(MIN_GATE_RECORDS + MIN_HELD_OUT, 1_000_000):
        if split_sizes(n, split)[0] >= MIN_TRAIN_RECORDS:
            return n
    raise ValueError(f"split {tuple(split)!r} can never give enough records")  # pragma: no cover
