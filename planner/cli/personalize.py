"""``lc-planner personalize``: adapt a shipped planner to a driver's recorded lane changes."""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from typing import Any

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.validation import require_choice
from planner.arguments import add_arguments, arg, from_namespace
from planner.personalization.commonroad import CommonRoadExtractionConfig
from planner.personalization.highd import ExtractionConfig
from planner.personalization.options import (
    DATA_FORMATS,
    GATES,
    P_HEADS,
    PersonalizeConfig,
    ReadOptions,
    refuse_repeated_data,
)
from planner.training.config import TrainConfig

OUT_OF_RANGE = ("widen", "reject")
LABEL_ROWS = ("personal", "personal+baseline")
CLASS_WEIGHTS = ("none", "balanced")
_HEAD = "P head and training"
_GATE = "gate (eqs. 20-25)"
_SPLIT = " ".join(map(str, PersonalizeConfig.split))


def _baseline_rows(text: str) -> int | str:
    """``--baseline-rows``'s value: a row count as an int, else the text ("2x", "all");
    :class:`~planner.personalization.options.PersonalizeConfig` validates it."""
    try:
        return int(text)
    except ValueError:
        return text


@dataclass(frozen=True)
class Args:
    """The flags of ``lc-planner personalize``; validated on construction (messages name the
    flags; the P head, split and baseline-row options as
    :class:`~planner.personalization.options.PersonalizeConfig` checks them). The gate and
    training settings left None are GateConfig's and TrainConfig's, checked when the command
    runs.

    Attributes:
        data: CSV file(s), highD recording(s) (``NN_tracks.csv``, a prefix or a directory) or
            CommonRoad scenario(s) (``.xml``, ``.xml.gz`` or a directory), each once (one file
            given twice, however spelt, is refused).
        out: output directory (replaced atomically).
        base: shipped planner name or planner directory to personalize.
        data_format: ``"csv"``, ``"highd"`` or ``"commonroad"`` (the ``--format`` flag).
        driver: keep this driver only (CSV ``driver`` column; highD vehicle id; CommonRoad
            obstacle id).
        time_window: ``(start, end)``: keep records with start <= time <= end (s, or ISO 8601
            for CSV).
        skip_invalid: drop and report invalid rows (highD: vehicles) instead of refusing.
        lane_width: S_y (m) for CSV rows without a ``lane_width``.
        vehicle_class: highD only: tracksMeta classes to keep.
        out_of_range: highD and CommonRoad: an observed S_x outside the gap-acceptance range
            ``"widen"``s the range or ``"reject"``s the lane change.
        p_head, p_hidden, physics_degree, split: as in PersonalizeConfig.
        max_epochs, patience: training settings (None: TrainConfig's).
        seed: seed of split, subsample and training.
        progress: show training progress.
        gate: ``"density-ratio"`` or ``"error-winner"`` (the paper's).
        label_rows, tau_min, tau_max, tau_step, varpi, delta, gate_c, class_weight: the gate's
            settings (GateConfig's ``label_rows``, τ grid, ϖ, Δ in m, ``C``, ``class_weight``;
            None: GateConfig's).
        baseline_rows: baseline validation rows the gate and τ search see.
    """

    data: tuple[str, ...] | None = arg(
        None,
        "CSV file(s); highD recording(s): NN_tracks.csv, a prefix or a directory; "
        "CommonRoad scenario(s): .xml, .xml.gz or a directory",
        metavar="PATH",
        required=True,
    )
    out: str | None = arg(
        None, "output directory (replaced atomically)", metavar="DIR", required=True
    )
    base: str = arg("planner-pcomf", "shipped planner name or planner directory")
    data_format: str = arg("csv", "input format", choices=DATA_FORMATS, flag="format")
    driver: str | None = arg(
        None,
        "keep this driver only (CSV 'driver' column; highD vehicle id; CommonRoad obstacle id)",
        metavar="ID",
    )
    time_window: tuple[str, str] | None = arg(
        None,
        "keep records with START <= time <= END (seconds, or ISO 8601 for CSV)",
        metavar=("START", "END"),
    )
    skip_invalid: bool = arg(
        False, "drop invalid rows (highD: vehicles) and report them instead of refusing"
    )
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "S_y in m for CSV rows without a lane_width")
    vehicle_class: tuple[str, ...] | None = arg(
        None, "highD: keep these tracksMeta classes (e.g. Car)", metavar="CLASS"
    )
    out_of_range: str = arg(
        "widen",
        "highD, CommonRoad: an observed S_x outside the gap-acceptance range widens the range "
        "or rejects the lane change",
        choices=OUT_OF_RANGE,
    )
    p_head: str = arg(
        P_HEADS[0],
        "physics: a speed law fitted censoring-aware (default); linear: the paper's; "
        "residual: the -plus planners' MLP; hidden: one hidden ReLU layer",
        choices=P_HEADS,
        group=_HEAD,
    )
    p_hidden: int = arg(PersonalizeConfig.p_hidden, "hidden P-head width", group=_HEAD)
    physics_degree: int = arg(
        PersonalizeConfig.physics_degree,
        "degree of the physics head's law in ln V_s (default: %(default)s, a power law)",
        group=_HEAD,
    )
    split: tuple[float, float, float] = arg(
        PersonalizeConfig.split,
        f"record fractions (default: {_SPLIT})",
        metavar=("TRAIN", "VAL", "HELD_OUT"),
        group=_HEAD,
    )
    max_epochs: int | None = arg(None, "epoch cap (default: TrainConfig's)", group=_HEAD)
    patience: int | None = arg(
        None, "early-stopping patience (default: TrainConfig's)", group=_HEAD
    )
    seed: int = arg(0, "seed of split, subsample and training", group=_HEAD, show_default=False)
    progress: bool = arg(False, "show training progress", group=_HEAD)
    gate: str = arg(
        GATES[0],
        "density-ratio: the P head where the driver has data (default); error-winner: the paper's",
        choices=GATES,
        group=_GATE,
    )
    label_rows: str | None = arg(
        None,
        "error-winner gate: validation rows whose labels train it (default: personal)",
        choices=LABEL_ROWS,
        group=_GATE,
    )
    tau_min: float | None = arg(None, "", group=_GATE)
    tau_max: float | None = arg(None, "", group=_GATE)
    tau_step: float | None = arg(None, "", group=_GATE)
    varpi: float | None = arg(None, "weight of baseline protection", group=_GATE)
    delta: float | None = arg(None, "tolerated baseline RMSE rise, m", group=_GATE)
    gate_c: float | None = arg(None, "inverse L2 strength of the logistic regression", group=_GATE)
    class_weight: str | None = arg(None, "", choices=CLASS_WEIGHTS, group=_GATE)
    baseline_rows: int | str = arg(
        PersonalizeConfig.baseline_rows,
        "baseline validation rows the gate and tau search see: all (default), Nx (N times "
        "the personal validation rows) or a count",
        type=_baseline_rows,
        group=_GATE,
    )

    def __post_init__(self) -> None:
        if isinstance(self.data, str) or not self.data:
            raise ValueError(f"--data must name one or more files, got {self.data!r}")
        object.__setattr__(self, "data", tuple(self.data))
        if not isinstance(self.out, str):
            raise ValueError(f"--out must name a directory, got {self.out!r}")
        require_choice("--out-of-range", self.out_of_range, OUT_OF_RANGE)
        if self.label_rows is not None:
            require_choice("--label-rows", self.label_rows, LABEL_ROWS)
        if self.class_weight is not None:
            require_choice("--class-weight", self.class_weight, CLASS_WEIGHTS)
        self.personalize_config()  # validates --p-head ... --baseline-rows
        self.reading()  # validates --format, --vehicle-class and --out-of-range together
        # A file given twice (however spelt) is refused, not read once: most likely a typo for
        # another file. Checked here, before --out is claimed or any file read.
        refuse_repeated_data("--data", self.data, self.data_format)

    def personalize_config(self) -> PersonalizeConfig:
        """What personalization does besides training and the gate."""
        return PersonalizeConfig(
            p_head=self.p_head,
            p_hidden=self.p_hidden,
            physics_degree=self.physics_degree,
            gate=self.gate,
            split=self.split,
            baseline_rows=self.baseline_rows,
        )

    def reading(self) -> ReadOptions:
        """How the records are read."""
        fmt = self.data_format
        if fmt != "highd" and self.vehicle_class is not None:
            raise ValueError("--vehicle-class applies to --format highd only")
        if fmt == "csv" and self.out_of_range != "widen":
            raise ValueError("--out-of-range applies to --format highd and commonroad only")
        if fmt == "commonroad" and self.skip_invalid:
            raise ValueError(
                "--skip-invalid does not apply to --format commonroad (vehicles with a bad "
                "trajectory are always skipped and reported; a bad file refuses the input)"
            )
        extraction: ExtractionConfig | CommonRoadExtractionConfig | None = None
        if fmt == "highd":
            extraction = ExtractionConfig(out_of_range=self.out_of_range)
        elif fmt == "commonroad":
            extraction = CommonRoadExtractionConfig(out_of_range=self.out_of_range)
        return ReadOptions(
            data_format=self.data_format,
            driver=self.driver,
            time_window=None if self.time_window is None else list(self.time_window),
            skip_invalid=self.skip_invalid,
            lane_width=self.lane_width,
            vehicle_classes=None if self.vehicle_class is None else list(self.vehicle_class),
            extraction=extraction,
        )

    def train_config(self) -> TrainConfig:
        """The training settings (TrainConfig's own where a flag is None)."""
        names = ("max_epochs", "patience")
        return TrainConfig(**{k: getattr(self, k) for k in names if getattr(self, k) is not None})


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``personalize`` and its flags (:class:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "personalize",
        help="personalize a planner from a driver's recorded lane changes (CSV, highD or "
        "CommonRoad)",
        description=(
            "Train a new P head on a driver's recorded lane changes on top of a shipped planner's "
            "backbone and B head (kept unchanged), fit the gate and tau, and write the planner "
            "(loadable with planner.load(DIR)) with report.md, report.json, gate_region.png and "
            "records.csv into DIR. Malformed input is refused with one line per problem and "
            "nothing is written, unless --skip-invalid drops and reports such rows."
        ),
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def _gate_config(args: Args) -> Any:
    """The gate's settings: GateConfig (scikit-learn, imported here) from the gate flags."""
    from planner.training import GateConfig

    flags = {
        "tau_min": args.tau_min,
        "tau_max": args.tau_max,
        "tau_step": args.tau_step,
        "varpi": args.varpi,
        "delta": args.delta,
        "C": args.gate_c,
        "label_rows": args.label_rows,
    }
    kw: dict[str, Any] = {k: v for k, v in flags.items() if v is not None}
    if args.class_weight is not None:
        kw["class_weight"] = None if args.class_weight == "none" else args.class_weight
    try:
        return GateConfig(method=args.gate, **kw)
    except ValueError as exc:
        # Name the flags the user typed, not GateConfig's fields.
        message = str(exc)
        for field, flag in _GATE_FLAGS.items():
            message = re.sub(rf"\b{field}=", f"{flag} ", message)
        raise ValueError(message) from None


_GATE_FLAGS = {
    "tau_min": "--tau-min",
    "tau_max": "--tau-max",
    "tau_step": "--tau-step",
    "label_rows": "--label-rows",
    "class_weight": "--class-weight",
}


def _print_summary(report: dict, out_dir: Any) -> None:
    rec = report["records"]
    reasons = ", ".join(f"{k}: {v}" for k, v in rec["rejection_reasons"].items())
    print(
        f"records: {rec['read']} read, {rec['unselected']} not selected, "
        f"{rec['rejected']} rejected, {rec['used']} used" + (f" ({reasons})" if reasons else "")
    )
    ho, sd = report["held_out"], report.get("small_data")
    if sd:
        loo, lim = sd["leave_one_out"], sd["limit"]
        print(
            f"{sd['n']} records (< {sd['needed_for_split']}): fitted on all, degree "
            f"{sd['degree']}; leave-one-out RMSE vs observed S_x: P head {loo['P']['rmse']:.2f} m, "
            f"B head {loo['B']['rmse']:.2f} m; implied limit {lim['limit_g']:.3f} g "
            f"(95 % interval {lim['low_g']:.3f}-{lim['high_g']:.3f} g)"
        )
    else:
        print(
            f"held-out RMSE vs observed S_x ({ho['gated']['n']} lane changes): "
            f"P head {ho['P']['rmse']:.2f} m, B head {ho['B']['rmse']:.2f} m, "
            f"gated {ho['gated']['rmse']:.2f} m (P head used on {ho['gated']['p_share']:.0%})"
        )
    print(f"{report['gate']['method']} gate, tau = {report['gate']['tau']:.2f}")
    limits = report["p_head"].get("accel_limit_g")
    if limits:
        shown = ", ".join(f"{a:.3f} g at {v}" for v, a in limits.items())
        print(
            f"physics P head: the records imply an effective lateral-acceleration limit of {shown}"
        )
    out = report.get("outside_support") or {}
    if out.get("n"):
        print(
            f"outside the records' support ({out['n']} of {out['of']} baseline test inputs): "
            f"B head used on {out['b_head_share']:.1%}"
        )
    print(f"planner + report -> {out_dir}")


def run(ns: argparse.Namespace) -> int:
    """Personalize the base planner from the records; write the planner and its report."""
    from planner.catalog import resolve_planner
    from planner.io import claim_output
    from planner.personalization.workflow import personalize_from_records

    args = from_namespace(Args, ns)
    config, reading = args.personalize_config(), args.reading()
    gate_config, train_config = _gate_config(args), args.train_config()
    # The one resolver (name or artifact directory), told by its flag before any record is read.
    base = resolve_planner(args.base, "--base")
    tracking = (base.metadata.get("baseline_source") or base.metadata.get("source") or {}).get(
        "tracking"
    )
    if tracking:
        # Its baseline rows are relabelled by driving them: silence otherwise.
        print(
            f"note: {base.name}'s baseline data is labelled by the optimum of the lane change "
            f"driven on {tracking['model'].upper()}: regenerating it for the gate takes tens of "
            "seconds",
            file=sys.stderr,
        )
    claim_output("--out", args.out, "dir", "personalize")  # held until the command ends
    assert args.data is not None and args.out is not None  # required; Args checked them
    res = personalize_from_records(
        list(args.data),
        args.out,
        base=args.base,
        reading=reading,
        config=config,
        train_config=train_config,
        gate_config=gate_config,
        seed=args.seed,
        progress=args.progress,
    )
    _print_summary(res.report, res.out_dir)
    return 0
