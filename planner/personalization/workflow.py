"""Personalize a planner from a driver's own recorded lane changes (paper §IV.E).

A shipped planner (pre-trained on theoretical data) keeps its stage-1 backbone and B head
unchanged; stage 2 trains a new P head on the driver's lane changes (their observed S_x are the
targets), and the error-winner gate and τ (eqs. 20–25) decide per input which head to trust, so
the baseline is kept wherever the driver's data says nothing.

Pipeline of :func:`personalize_from_records`:

1. read the records (:func:`read_driver_records`: :func:`planner.personalization.recordings.
   read_records` for CSV, :func:`planner.personalization.highd.read_highd` for highD, as
   :class:`ReadOptions` say), refusing malformed input or, with ``skip_invalid``, dropping and
   counting it;
2. check there are enough of them (:func:`min_records`), else say how many are needed;
3. split them (seeded, 80/10/10 by default): train → P head, validation → early stopping, gate
   and τ, held-out test → the report's RMSEs;
4. run :func:`planner.training.stages.personalize` on the base. **The gate's baseline domain:** the
   gate is fitted on the personal validation rows and on baseline validation rows; the base's
   baseline validation split has 2,572 rows, which would outvote a driver's few dozen in the
   logistic regression and keep the P head off even where the driver's data lies (measured:
   the P head was then used on 0 % of fast-road scenarios, docs/personalization.md). By default
   (``baseline_rows="2x"``) the gate therefore sees a seeded random subsample of the baseline
   validation split twice the size of the personal validation split: the baseline rows cover
   the whole (V_s, width) domain, so away from the driver's data they alone decide (B), while
   in it the driver's rows are not outvoted. ``"Nx"`` for another multiple, ``"all"``, or a
   row count are the alternatives;
5. write, atomically into ``out_dir`` (a failed run leaves an earlier ``out_dir`` as it was):
   the planner (``planner.load(out_dir)``), ``report.md``, ``report.json``, ``gate_region.png``
   and ``records.csv`` (the records used, in the CSV schema).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.validation import require_bool, require_choice, require_int
from planner.catalog import resolve_planner
from planner.datasets import Dataset
from planner.inference import GatedPlanner, SingleHeadPlanner
from planner.io import atomic_directory, check_output_path, write_json
from planner.metrics import head_metrics
from planner.personalization.highd import ExtractionConfig, read_highd
from planner.personalization.recordings import RecordSet, read_records
from planner.personalization.report import write_gate_figure, write_markdown
from planner.training import (
    MIN_GATE_RECORDS,
    MIN_TRAIN_RECORDS,
    GateConfig,
    TrainConfig,
    baseline_splits,
    personalize,
)

__all__ = [
    "PersonalizeConfig",
    "ReadOptions",
    "BaselineData",
    "PersonalizationResult",
    "personalize_from_records",
    "read_driver_records",
    "load_base",
    "min_records",
    "P_HEADS",
    "DATA_FORMATS",
    "MIN_HELD_OUT",
]

P_HEADS = ("linear", "hidden")
DATA_FORMATS = ("csv", "highd")
MIN_HELD_OUT = 5
"""Fewest held-out records the report's RMSE is computed on."""


@dataclass(frozen=True)
class PersonalizeConfig:
    """What personalization does besides the planner's own training and gate settings.

    Attributes:
        p_head: ``"linear"`` (the paper's P head) or ``"hidden"`` (one hidden ReLU layer of
            ``p_hidden`` units before the output).
        p_hidden: width of the hidden P head.
        split: train / validation / held-out fractions of the records (paper: 80/10/10).
        baseline_rows: baseline validation rows the gate is fitted on: ``"Nx"`` (N times as many
            as the personal validation rows, a seeded subsample; default ``"2x"``), ``"all"``,
            or a row count (>= 5).
    """

    p_head: str = "linear"
    p_hidden: int = 16
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    baseline_rows: int | str = "2x"

    def __post_init__(self) -> None:
        require_choice("p_head", self.p_head, P_HEADS)
        require_int("p_hidden", self.p_hidden, minimum=1)
        split = tuple(float(f) for f in self.split)
        if (
            len(split) != 3
            or not all(math.isfinite(f) and f > 0 for f in split)
            or abs(sum(split) - 1.0) > 1e-9
        ):
            raise ValueError(
                f"split must be three fractions > 0 summing to 1 (train, validation, held-out), "
                f"got {self.split!r}"
            )
        object.__setattr__(self, "split", split)
        _baseline_count(self.baseline_rows, 10, 10)  # validates


def _baseline_count(option: int | str, n_val: int, n_available: int) -> int:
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
        return min(n_available, max(1, int(round(mult * n_val))))
    if isinstance(option, bool) or not isinstance(option, (int, np.integer)) or option < 5:
        raise bad
    return min(n_available, int(option))


def _split_sizes(n: int, split: Sequence[float]) -> tuple[int, int, int]:
    # The same arithmetic as planner.datasets.Dataset.split.
    n_train = int(round(split[0] * n))
    n_val = int(round(split[1] * n))
    return n_train, n_val, n - n_train - n_val


@dataclass(frozen=True)
class ReadOptions:
    """How a driver's records are read (:func:`read_driver_records`).

    Attributes:
        data_format: ``"csv"`` (:mod:`planner.personalization.recordings`) or ``"highd"``
            (:mod:`planner.personalization.highd`).
        driver: CSV ``driver`` value, or highD vehicle id(s), to keep (None: all).
        time_window: ``(start, end)`` selecting records by time (s, or ISO 8601 for CSV).
        skip_invalid: drop invalid rows / vehicles (counted in the report) instead of refusing.
        lane_width: S_y (m) for CSV rows without one.
        vehicle_classes: highD only: tracksMeta classes to keep (None: all).
        extraction: highD only: the :class:`~planner.personalization.highd.ExtractionConfig`.
    """

    data_format: str = "csv"
    driver: str | int | Iterable[str | int] | None = None
    time_window: Sequence[object] | None = None
    skip_invalid: bool = False
    lane_width: float = DEFAULT_LANE_WIDTH
    vehicle_classes: Iterable[str] | None = None
    extraction: ExtractionConfig | None = None

    def __post_init__(self) -> None:
        require_choice("data_format", self.data_format, DATA_FORMATS)
        require_bool("skip_invalid", self.skip_invalid)
        if self.data_format == "csv" and (
            self.vehicle_classes is not None or self.extraction is not None
        ):
            raise ValueError("vehicle_classes and extraction apply to highD recordings only")

    def describe(self) -> dict[str, Any]:
        """The options as the report records them."""
        return {
            "format": self.data_format,
            "driver": None if self.driver is None else str(self.driver),
            "time_window": None if self.time_window is None else [str(t) for t in self.time_window],
            "skip_invalid": bool(self.skip_invalid),
        }


@dataclass(frozen=True)
class BaselineData:
    """Baseline data for the gate (``val``) and the report's baseline-protection check
    (``test``), labelled with the baseline optimum. A part left None is regenerated from the
    base planner's artifact (:func:`planner.training.baseline_splits`)."""

    val: Dataset | None = None
    test: Dataset | None = None

    def completed(self, base: GatedPlanner | SingleHeadPlanner) -> BaselineData:
        """Both parts, the missing ones regenerated from ``base``."""
        if self.val is not None and self.test is not None:
            return self
        val, test = baseline_splits(base)
        return BaselineData(
            self.val if self.val is not None else val, self.test if self.test is not None else test
        )


_READ_KEYWORDS = tuple(f for f in ReadOptions.__dataclass_fields__)


def _legacy_reading(legacy: dict[str, Any], reading: ReadOptions | None) -> ReadOptions | None:
    """``ReadOptions`` from the reading keywords this function took before ``reading`` (they
    still work, with a DeprecationWarning)."""
    unknown = [k for k in legacy if k not in _READ_KEYWORDS]
    if unknown:
        raise TypeError(f"unexpected keyword argument(s): {', '.join(unknown)}")
    if not legacy:
        return reading
    if reading is not None:
        raise ValueError("give the reading options either as reading=ReadOptions(...) or alone")
    warnings.warn(
        f"passing {', '.join(legacy)} directly is deprecated; pass reading=ReadOptions(...)",
        DeprecationWarning,
        stacklevel=3,
    )
    return ReadOptions(**legacy)


def read_driver_records(
    data: str | os.PathLike[str] | Iterable[str | os.PathLike[str]] | RecordSet,
    reading: ReadOptions | None = None,
    **legacy: Any,
) -> RecordSet:
    """Read the records of one driver from CSV files or highD recordings (see the readers).

    A :class:`~planner.personalization.recordings.RecordSet` is returned as it is. The reading
    keywords of :class:`ReadOptions` may still be passed directly (deprecated).
    """
    reading = _legacy_reading(legacy, reading) or ReadOptions()
    if isinstance(data, RecordSet):
        return data
    if reading.data_format == "csv":
        return read_records(
            data,
            driver=reading.driver,
            time_window=reading.time_window,
            skip_invalid=reading.skip_invalid,
            lane_width=reading.lane_width,
        )
    return read_highd(
        data,
        vehicle_ids=reading.driver,
        classes=reading.vehicle_classes,
        time_window=reading.time_window,
        skip_invalid=reading.skip_invalid,
        config=reading.extraction,
    )


def load_base(base: Any) -> GatedPlanner | SingleHeadPlanner:
    """Deprecated: use :func:`planner.catalog.resolve_planner`."""
    warnings.warn(
        "load_base is deprecated; use planner.catalog.resolve_planner", DeprecationWarning, 2
    )
    return resolve_planner(base)


def min_records(split: Sequence[float] = (0.8, 0.1, 0.1)) -> int:
    """Fewest usable records for ``split``: enough to train the P head, fit the gate and hold
    some out (:data:`planner.training.MIN_TRAIN_RECORDS`,
    :data:`planner.training.gate.MIN_GATE_RECORDS`, :data:`MIN_HELD_OUT`)."""
    for n in range(1, 1_000_000):
        tr, va, te = _split_sizes(n, split)
        if tr >= MIN_TRAIN_RECORDS and va >= MIN_GATE_RECORDS and te >= MIN_HELD_OUT:
            return n
    raise ValueError(f"split {tuple(split)!r} can never give enough records")  # pragma: no cover


def _require_enough(records: RecordSet, split: tuple[float, float, float]) -> None:
    needed = min_records(split)
    if len(records) >= needed:
        return
    tr, va, te = split
    s = records.summary()
    raise ValueError(
        f"{len(records)} usable lane change{'s' if len(records) != 1 else ''} "
        f"({s['read']} read, {s['unselected']} not selected, {s['rejected']} rejected); "
        f"personalization needs at least {needed} with the "
        f"{tr:.0%}/{va:.0%}/{te:.0%} split (>= {MIN_TRAIN_RECORDS} to train the P head, "
        f">= {MIN_GATE_RECORDS} to fit the gate, >= {MIN_HELD_OUT} held out)"
    )


def _gate_baseline(baseline_val: Dataset, n_val: int, option: int | str, seed: int) -> Dataset:
    """The baseline validation rows the gate sees (see :class:`PersonalizeConfig`)."""
    k = _baseline_count(option, n_val, len(baseline_val))
    if k == len(baseline_val):
        return baseline_val
    pick = np.random.default_rng([seed, 2]).choice(len(baseline_val), size=k, replace=False)
    return baseline_val.subset(np.sort(pick))


@dataclass
class PersonalizationResult:
    """What :func:`personalize_from_records` produced.

    Attributes:
        planner: the personalized :class:`planner.inference.GatedPlanner` (saved in ``out_dir``).
        records: the records read.
        report: the JSON report (also written as ``report.json``).
        out_dir: where everything was written.
        files: the files written, by name.
    """

    planner: GatedPlanner
    records: RecordSet
    report: dict
    out_dir: Path
    files: dict[str, Path] = field(default_factory=dict)


@dataclass(frozen=True)
class _Splits:
    train: Dataset
    val: Dataset
    test: Dataset
    gate_baseline: Dataset


@dataclass(frozen=True)
class _Run:
    """One personalization run: what went in and the planner that came out."""

    data: Any
    base_name: str
    reading: ReadOptions
    records: RecordSet
    splits: _Splits
    seed: int
    config: PersonalizeConfig
    gate_config: GateConfig
    baseline_test: Dataset
    planner: GatedPlanner

    def report(self) -> dict[str, Any]:
        """The JSON report (what ``report.json`` holds; ``report.md`` renders it)."""
        data, planner, sp = self.data, self.planner, self.splits
        paths = (
            "RecordSet"
            if isinstance(data, RecordSet)
            else [str(p) for p in ([data] if isinstance(data, (str, os.PathLike)) else data)]
        )
        return {
            "base": str(self.base_name),
            "data": {"paths": paths, **self.reading.describe()},
            "records": self.records.summary()
            | {
                "drivers": sorted(set(self.records.driver)),
                "rejected_lines": [str(p) for p in self.records.rejected],
            },
            "split": {
                "train": len(sp.train),
                "val": len(sp.val),
                "held_out": len(sp.test),
                "seed": self.seed,
            },
            "p_head": {
                "kind": self.config.p_head,
                "p_hidden": planner.metadata["config"]["p_hidden"],
            },
            "gate": {
                "tau": planner.tau,
                "baseline_rows": len(sp.gate_baseline),
                "baseline_rows_option": self.config.baseline_rows,
                "config": self.gate_config.to_dict(),
                "coefficients": planner.gate.to_dict(),
                "fit": {k: v for k, v in planner.metadata.get("gate", {}).items() if k != "grid"},
            },
            "held_out": head_metrics(planner, sp.test),
            "baseline_test": head_metrics(planner, self.baseline_test),
            "stage2": (planner.metadata.get("stages") or {}).get("stage2"),
        }


_OUTPUT_FILES = ("planner.json", "report.md", "report.json", "gate_region.png", "records.csv")


def _write_outputs(
    out: Path, planner: GatedPlanner, report: dict, records: RecordSet, splits: _Splits
) -> dict[str, Path]:
    with atomic_directory(out) as tmp:
        planner.save(tmp)
        write_json(report, tmp / "report.json")
        write_gate_figure(planner, splits.train, splits.val, splits.test, tmp / "gate_region.png")
        records.to_csv(tmp / "records.csv")
        write_markdown(report, tmp / "report.md", figure="gate_region.png")
    return {name: out / name for name in _OUTPUT_FILES}


def personalize_from_records(
    data: str | os.PathLike[str] | Iterable[str | os.PathLike[str]] | RecordSet,
    out_dir: str | os.PathLike[str],
    *,
    base: Any = "planner-pcomf",
    reading: ReadOptions | None = None,
    config: PersonalizeConfig | None = None,
    train_config: TrainConfig | None = None,
    gate_config: GateConfig | None = None,
    baseline: BaselineData | None = None,
    seed: int = 0,
    progress: bool = False,
    **legacy: Any,
) -> PersonalizationResult:
    """Personalize ``base`` on a driver's recorded lane changes and write planner + report.

    Args:
        data: CSV file(s) (schema: :mod:`planner.personalization.recordings`), highD
            recording(s) (:mod:`planner.personalization.highd`), or a
            :class:`~planner.personalization.recordings.RecordSet`.
        out_dir: output directory; replaced atomically when everything succeeded.
        base: a shipped planner name (default ``"planner-pcomf"``), a planner directory, or a
            planner object; its backbone and B head are reused unchanged.
        reading: :class:`ReadOptions` (format, driver, time window, ``skip_invalid`` …). Its
            fields may still be passed as keywords here (deprecated).
        config: :class:`PersonalizeConfig` (P head, split, baseline rows of the gate).
        train_config: :class:`planner.training.TrainConfig` for the P head (its ``p_hidden``
            is set from ``config.p_head``).
        gate_config: :class:`planner.training.GateConfig`.
        baseline: baseline data for the gate and the report; None regenerates the base's own
            validation and test splits from its artifact.
        seed: seeds the split, the baseline subsample and the P head's training.
        progress: show training progress bars.

    Raises:
        RecordsError: malformed input (one line per problem).
        ValueError: too few records (saying how many are needed) or a bad argument.
    """
    baseline = _legacy_baseline(legacy, baseline)
    reading = _legacy_reading(legacy, reading) or ReadOptions()
    config = PersonalizeConfig() if config is None else config
    if not isinstance(config, PersonalizeConfig):
        raise ValueError(f"config must be a PersonalizeConfig, got {type(config).__name__}")
    seed = require_int("seed", seed, minimum=0)
    out = check_output_path("out_dir", out_dir, "dir")
    records = read_driver_records(data, reading)
    _require_enough(records, config.split)
    base_planner = resolve_planner(base)
    train_config = replace(
        TrainConfig() if train_config is None else train_config,
        p_hidden=0 if config.p_head == "linear" else config.p_hidden,
    )
    gate_config = GateConfig() if gate_config is None else gate_config
    baseline = (baseline or BaselineData()).completed(base_planner)
    train, val, test = records.to_dataset().split(seed, config.split)
    splits = _Splits(
        train, val, test, _gate_baseline(baseline.val, len(val), config.baseline_rows, seed)
    )
    planner = personalize(
        base_planner,
        train,
        val,
        baseline_val=splits.gate_baseline,
        config=train_config,
        gate_config=gate_config,
        seed=seed,
        progress=progress,
    )
    base_name = base if isinstance(base, str) else base_planner.name
    run = _Run(
        data, base_name, reading, records, splits, seed, config, gate_config, baseline.test, planner
    )
    report = run.report()
    planner.metadata["personalization"] = {
        k: report[k] for k in ("base", "data", "split", "p_head")
    } | {"records": records.summary()}
    files = _write_outputs(out, planner, report, records, splits)
    return PersonalizationResult(planner, records, report, out, files)


def _legacy_baseline(legacy: dict[str, Any], baseline: BaselineData | None) -> BaselineData | None:
    """``BaselineData`` from the ``baseline_val`` / ``baseline_test`` keywords this function
    took before ``baseline`` (deprecated; a missing one is regenerated from the base)."""
    val, test = legacy.pop("baseline_val", None), legacy.pop("baseline_test", None)
    if val is None and test is None:
        return baseline
    warnings.warn(
        "baseline_val / baseline_test are deprecated; pass baseline=BaselineData(val, test)",
        DeprecationWarning,
        stacklevel=3,
    )
    if baseline is not None:
        raise ValueError("give baseline=BaselineData(...) or baseline_val / baseline_test")
    return BaselineData(val, test)
