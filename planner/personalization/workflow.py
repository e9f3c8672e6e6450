"""Personalize a planner from a driver's own recorded lane changes (paper §IV.E).

A shipped planner (pre-trained on theoretical data) keeps its stage-1 backbone and B head
unchanged; stage 2 fits a new P head to the driver's lane changes (their observed S_x are the
targets), and a gate and τ (eqs. 20–25) decide per input which head to trust, so the baseline is
kept wherever the driver's data says nothing.

Pipeline of :func:`personalize_from_records`:

1. read the records (:func:`read_driver_records`: :func:`planner.personalization.recordings.
   read_records` for CSV, :func:`planner.personalization.highd.read_highd` for highD, as
   :class:`ReadOptions` say), refusing malformed input or, with ``skip_invalid``, dropping and
   counting it;
2. check there are enough of them: :func:`min_records` for a held-out split; with fewer (but at
   least :data:`~planner.personalization.small_data.MIN_SMALL_RECORDS`), fit on all of them,
   the physics head's degree falling back to what they support, and report leave-one-out
   errors and a bootstrap interval for the implied limit instead
   (:mod:`planner.personalization.small_data`);
3. split them (seeded, 80/10/10 by default, with at least 5 validation and 5 held-out records:
   :func:`split_sizes`): train → P head, validation → early stopping, gate and τ, held-out test
   → the report's RMSEs;
4. run :func:`planner.training.stages.personalize` on the base with the P head and gate of
   :class:`PersonalizeConfig`. By default the P head is the ``physics`` speed law, fitted
   censoring-aware, and the gate is the ``density-ratio`` domain classifier: it uses the P head
   where it estimates the driver's inputs to be at least a quarter as dense as the baseline's
   (a smooth estimate that spills a little past the data's edge), and the base's B head
   everywhere else, whatever the P head would say there (the defaults were chosen by
   measurement: docs/personalization.md, "Choosing the head and the gate");
5. write, atomically into ``out_dir`` (a failed run leaves an earlier ``out_dir`` as it was):
   the planner (``planner.load(out_dir)``), ``report.md``, ``report.json``, ``gate_region.png``
   and ``records.csv`` (the records used, in the CSV schema).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.constants import G, mps_to_kmh
from lc_env.validation import as_config, require_int
from planner.catalog import resolve_planner
from planner.datasets import Dataset
from planner.inference import GatedPlanner, SingleHeadPlanner
from planner.inference.gate import SUPPORT_PROBABILITY
from planner.io import atomic_directory, claim_output, release_output, write_json
from planner.metrics import head_metrics
from planner.personalization.options import (
    DATA_FORMATS,
    GATES,
    MIN_HELD_OUT,
    P_HEADS,
    Data,
    PersonalizeConfig,
    ReadOptions,
    as_data,
    baseline_row_count,
    min_records,
    read_driver_records,
    refuse_repeated_data,
    split_sizes,
)
from planner.personalization.recordings import RecordSet
from planner.personalization.report import write_gate_figure, write_markdown
from planner.personalization.small_data import (
    COMPARED,
    MIN_SMALL_RECORDS,
    leave_one_out,
    limit_interval,
    supported_degree,
)
from planner.training import GateConfig, TrainConfig, baseline_splits, personalize
from planner.training.gate import fit_density_gate
from planner.training.limits import MIN_GATE_RECORDS, MIN_TRAIN_RECORDS

__all__ = [
    "PersonalizeConfig",
    "ReadOptions",
    "BaselineData",
    "PersonalizationResult",
    "personalize_from_records",
    "read_driver_records",
    "min_records",
    "split_sizes",
    "P_HEADS",
    "GATES",
    "DATA_FORMATS",
    "MIN_HELD_OUT",
]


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


INCOMPLETE_KINDS = ("starts before the scenario", "ends after the scenario")
"""Rejection kinds of lane changes cut off by a scenario's start or end (CommonRoad)."""


def _require_enough(records: RecordSet, config: PersonalizeConfig) -> bool:
    """Whether the records are few (fewer than a held-out split needs, fitted on all); refuse
    fewer than :data:`MIN_SMALL_RECORDS`, or few records with a network P head."""
    needed = min_records(config.split)
    n = len(records)
    if n >= needed:
        return False
    s = records.summary()
    reasons = s["rejection_reasons"]
    incomplete = sum(reasons.get(k, 0) for k in INCOMPLETE_KINDS)
    if n == 0 and s["read"] and s["unselected"] == s["read"]:
        raise ValueError(
            f"no lane change selected: all {s['read']} seen belong to other drivers or lie "
            "outside the time window"
        )
    if n == 0 and incomplete:
        raise ValueError(
            f"no complete lane change in the data: {incomplete} incomplete one"
            f"{'s' if incomplete != 1 else ''} (cut off by a scenario's start or end), "
            f"{s['rejected'] - incomplete} other rejected and {s['unselected']} not selected, "
            f"of {s['read']} seen"
        )
    if n < MIN_SMALL_RECORDS:
        raise ValueError(
            f"{n} usable lane change{'s' if n != 1 else ''} "
            f"({s['read']} read, {s['unselected']} not selected, {s['rejected']} rejected); "
            f"personalization needs at least {MIN_SMALL_RECORDS} (fitted on all of them, "
            f"physics P head), or {needed} for a held-out split"
        )
    if config.p_head != "physics":
        tr, va, te = config.split
        raise ValueError(
            f"{n} usable lane changes: with fewer than {needed} (the {tr:.0%}/{va:.0%}/{te:.0%} "
            f"split: >= {MIN_TRAIN_RECORDS} to train, >= {MIN_GATE_RECORDS} for the gate and "
            f"tau, >= {MIN_HELD_OUT} held out) only the physics P head is fitted, on all "
            f"records; got p_head={config.p_head!r}"
        )
    return True


def _gate_baseline(baseline_val: Dataset, n_val: int, option: int | str, seed: int) -> Dataset:
    """The baseline validation rows the gate sees (see :class:`PersonalizeConfig`)."""
    k = baseline_row_count(option, n_val, len(baseline_val))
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
    small: dict[str, Any] | None = None
    """Few records: fitted on all of them; the leave-one-out and bootstrap report."""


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
                # rejected_lines keeps the first MAX_KEPT_PROBLEMS; this counts them all
                "rejected_problems": sum(self.records.rejection_reasons().values()),
                "lane_changes": _listed_records(self.records),
            },
            "split": {
                "train": len(sp.train),
                "val": len(sp.val),
                "held_out": len(sp.test),
                "seed": self.seed,
                "fitted_on_all": sp.small is not None,
            },
            "p_head": _p_head_report(planner, self.splits.train)
            | {"degree_requested": self.config.physics_degree},
            "gate": {
                "method": planner.gate.method,
                "tau": planner.tau,
                "baseline_rows": len(sp.gate_baseline),
                "baseline_rows_option": self.config.baseline_rows,
                "config": self.gate_config.to_dict(),
                "coefficients": planner.gate.to_dict(),
                "fit": {k: v for k, v in planner.metadata.get("gate", {}).items() if k != "grid"},
            },
            "held_out": None if sp.small is not None else head_metrics(planner, sp.test),
            "small_data": sp.small,
            "baseline_test": head_metrics(planner, self.baseline_test),
            "outside_support": _support_report(planner, sp, self.baseline_test),
            "stage2": (planner.metadata.get("stages") or {}).get("stage2"),
        }


_OUTPUT_FILES = ("planner.json", "report.md", "report.json", "gate_region.png", "records.csv")


def _write_outputs(
    out: Path, planner: GatedPlanner, report: dict, records: RecordSet, splits: _Splits
) -> dict[str, Path]:
    with atomic_directory(out, "personalize") as tmp:
        planner.write_files(tmp)  # no nested swap: this directory is swapped in as a whole
        write_json(report, tmp / "report.json")
        # Few records: the same records trained and gated, so draw them once.
        val = splits.val if splits.small is None else splits.test
        write_gate_figure(planner, splits.train, val, splits.test, tmp / "gate_region.png")
        records.to_csv(tmp / "records.csv")
        write_markdown(report, tmp / "report.md", figure="gate_region.png")
    return {name: out / name for name in _OUTPUT_FILES}


def personalize_from_records(
    data: Data,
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
) -> PersonalizationResult:
    """Personalize ``base`` on a driver's recorded lane changes and write planner + report.

    Args:
        data: CSV file(s) (schema: :mod:`planner.personalization.recordings`), highD
            recording(s) (:mod:`planner.personalization.highd`), or a
            :class:`~planner.personalization.recordings.RecordSet`. A file named twice
            (however spelt) is refused before anything is read or written.
        out_dir: output directory; replaced atomically when everything succeeded.
        base: a shipped planner name (default ``"planner-pcomf"``), a planner directory, or a
            planner object; its backbone and B head are reused unchanged.
        reading: :class:`ReadOptions` (format, driver, time window, ``skip_invalid`` …).
        config: :class:`PersonalizeConfig` (P head, split, baseline rows of the gate).
        train_config: :class:`planner.training.TrainConfig` for the P head (its ``p_head``,
            ``p_hidden`` and ``physics_degree`` are set from ``config``).
        gate_config: :class:`planner.training.GateConfig` (its ``method`` is set from
            ``config.gate``).
        baseline: baseline data for the gate and the report; None regenerates the base's own
            validation and test splits from its artifact.
        seed: seeds the split, the baseline subsample and the P head's training.
        progress: show training progress bars.

    Raises:
        RecordsError: malformed input (one line per problem).
        ValueError: too few records (saying how many are needed) or a bad argument (a file
            named twice in ``data``, say).
    """
    reading = as_config("reading", reading, ReadOptions)
    config = as_config("config", config, PersonalizeConfig)
    if not isinstance(config, PersonalizeConfig):
        raise ValueError(f"config must be a PersonalizeConfig, got {type(config).__name__}")
    seed = require_int("seed", seed, minimum=0)
    data = as_data(data)
    refuse_repeated_data("data", data, reading.data_format)  # before out_dir is claimed
    # Held from here: a second run into out_dir fails at once, not after the training.
    out = claim_output("out_dir", out_dir, "dir", "personalize")
    try:
        records = read_driver_records(data, reading)
        small = _require_enough(records, config)
        base_planner = resolve_planner(base)
        train_config = config.train_config(train_config)
        gate_config = replace(as_config("gate_config", gate_config, GateConfig), method=config.gate)
        baseline = (baseline or BaselineData()).completed(base_planner)
        assert baseline.val is not None and baseline.test is not None  # completed() fills both
        splits = _splits(records, small, base_planner, config, baseline.val, seed)
        # The speed law's degree falls back to what the training records support.
        degree = supported_degree(splits.train.X, config.physics_degree)
        train_config = replace(train_config, physics_degree=degree)
        train, val = splits.train, splits.val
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
            data,
            base_name,
            reading,
            records,
            splits,
            seed,
            config,
            gate_config,
            baseline.test,
            planner,
        )
        report = run.report()
        planner.metadata["personalization"] = {
            k: report[k] for k in ("base", "data", "split", "p_head")
        } | {"records": records.summary()}
        files = _write_outputs(out, planner, report, records, splits)
    finally:
        release_output(out)
    return PersonalizationResult(planner, records, report, out, files)


def _listed_records(records: RecordSet) -> list[dict[str, Any]]:
    """Each record with its extra measures, for readers that give them (CommonRoad); [] else."""
    if not records.extra:
        return []
    assert records.duration is not None  # RecordSet fills it
    return [
        {
            "source": records.source[i],
            "speed_kmh": float(mps_to_kmh(records.X[i, 0])),
            "sx": float(records.y[i]),
            "duration": float(records.duration[i]),
            "sy": float(records.lane_width[i]),
        }
        | {k: float(v[i]) for k, v in records.extra.items()}
        for i in range(len(records))
    ]


def _splits(
    records: RecordSet,
    small: bool,
    base: GatedPlanner | SingleHeadPlanner,
    config: PersonalizeConfig,
    baseline_val: Dataset,
    seed: int,
) -> _Splits:
    """The seeded train / validation / held-out split, or for few records all of them."""
    if small:
        return _small_splits(records, base, config, baseline_val, seed)
    n = len(records)
    n_train, n_val, n_test = split_sizes(n, config.split)
    train, val, test = records.to_dataset().split(seed, (n_train / n, n_val / n, n_test / n))
    return _Splits(
        train, val, test, _gate_baseline(baseline_val, len(val), config.baseline_rows, seed)
    )


def _small_splits(
    records: RecordSet,
    base: GatedPlanner | SingleHeadPlanner,
    config: PersonalizeConfig,
    baseline_val: Dataset,
    seed: int,
) -> _Splits:
    """Few records: all of them train the P head and fit the gate (no held-out split), and
    what they can tell is measured instead (:mod:`planner.personalization.small_data`)."""
    from planner.catalog import load_pretrained

    ds = records.to_dataset()
    degree = supported_degree(ds.X, config.physics_degree)
    X, lo, hi = ds.X, ds.X[:, 1], ds.X[:, 2]
    # The base's B head, which the personalized planner keeps: a single-head base is its B head.
    raw_b = base.head_predictions(X)[0] if isinstance(base, GatedPlanner) else base.plan_batch(X)
    b_head = np.clip(raw_b, lo, hi)
    compared = {name: np.asarray(load_pretrained(name).plan_batch(X)) for name in COMPARED}
    small = {
        "n": len(ds),
        "needed_for_split": min_records(config.split),
        "degree_requested": config.physics_degree,
        "degree": degree,
        "speed_kmh": [float(mps_to_kmh(X[:, 0].min())), float(mps_to_kmh(X[:, 0].max()))],
        "leave_one_out": leave_one_out(ds, degree, b_head, compared),
        "limit": limit_interval(ds, degree, seed),
    }
    empty = ds.subset(np.zeros(0, dtype=np.int64))
    gate_rows = _gate_baseline(baseline_val, len(ds), config.baseline_rows, seed)
    return _Splits(ds, ds, empty, gate_rows, small)


def _p_head_report(planner: GatedPlanner, train: Dataset) -> dict[str, Any]:
    """The P head's kind and, for a physics head, its speed law and the lateral-acceleration
    limit it implies (g) at the low end, middle and high end of the training records' speeds
    (lane width: the records' median)."""
    out: dict[str, Any] = {
        "kind": planner.p_head,
        "p_hidden": planner.metadata["config"]["p_hidden"],
    }
    if planner.law is not None:
        lo, hi = float(train.speed.min()), float(train.speed.max())
        speeds = np.array([lo, 0.5 * (lo + hi), hi])
        limits = planner.law.accel_limit(speeds, float(train.lane_width)) / G
        out["law"] = planner.law.to_dict()
        out["data_speed_kmh"] = [float(mps_to_kmh(lo)), float(mps_to_kmh(hi))]
        out["accel_limit_g"] = {
            f"{mps_to_kmh(v):.0f} km/h": float(a) for v, a in zip(speeds, limits)
        }
    return out


def _support_report(planner: GatedPlanner, splits: _Splits, baseline_test: Dataset) -> dict:
    """The baseline test inputs outside the records' support (their density below a quarter of
    the baseline's, by the density-ratio classifier) and what the planner does there."""
    personal = np.vstack([splits.train.X, splits.val.X])
    support = fit_density_gate(personal, splits.gate_baseline.X, GateConfig())
    outside = support.probability_of(baseline_test.X) < SUPPORT_PROBABILITY
    X = baseline_test.X[outside]
    if not len(X):
        return {"n": 0}
    d = planner.plan_details(X)
    b_head = np.clip(planner.head_predictions(X)[0], X[:, 1], X[:, 2])
    y = baseline_test.y[outside]
    return {
        "n": int(outside.sum()),
        "of": len(baseline_test),
        "b_head_share": float(np.mean(d.head == "B")),
        "equal_to_b_head": float(np.mean(np.abs(d.sx - b_head) <= 0.5)),
        "rmse_gated": float(np.sqrt(np.mean((d.sx - y) ** 2))),
        "rmse_b_head": float(np.sqrt(np.mean((b_head - y) ** 2))),
    }
