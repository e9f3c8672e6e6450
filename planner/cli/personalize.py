"""``lc-planner personalize``: adapt a shipped planner to a driver's recorded lane changes."""

from __future__ import annotations

import argparse
import re
from typing import Any


def _baseline_rows(text: str):
    # "2x", "all" or a row count; PersonalizeConfig validates the value.
    try:
        return int(text)
    except ValueError:
        return text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "personalize",
        help="personalize a planner from a driver's recorded lane changes (CSV or highD)",
        description=(
            "Train a new P head on a driver's recorded lane changes on top of a shipped planner's "
            "backbone and B head (kept unchanged), fit the gate and tau, and write the planner "
            "(loadable with planner.load(DIR)) with report.md, report.json, gate_region.png and "
            "records.csv into DIR. Malformed input is refused with one line per problem and "
            "nothing is written, unless --skip-invalid drops and reports such rows."
        ),
    )
    _add_data_arguments(p)
    _add_head_arguments(p)
    _add_gate_arguments(p)
    p.set_defaults(func=run)


def _add_data_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--data",
        nargs="+",
        required=True,
        metavar="PATH",
        help="CSV file(s), or highD recording(s): NN_tracks.csv, a prefix or a directory",
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="output directory (replaced atomically)"
    )
    p.add_argument(
        "--base",
        default="planner-pcomf",
        help="shipped planner name or planner directory (default: %(default)s)",
    )
    p.add_argument(
        "--format",
        dest="data_format",
        choices=("csv", "highd"),
        default="csv",
        help="input format (default: %(default)s)",
    )
    p.add_argument(
        "--driver",
        default=None,
        metavar="ID",
        help="keep this driver only (CSV 'driver' column; highD vehicle id)",
    )
    p.add_argument(
        "--time-window",
        nargs=2,
        default=None,
        metavar=("START", "END"),
        help="keep records with START <= time <= END (seconds, or ISO 8601 for CSV)",
    )
    p.add_argument(
        "--skip-invalid",
        action="store_true",
        help="drop invalid rows (highD: vehicles) and report them instead of refusing",
    )
    p.add_argument(
        "--lane-width",
        type=float,
        default=3.5,
        help="S_y in m for CSV rows without a lane_width (default: %(default)s)",
    )
    p.add_argument(
        "--vehicle-class",
        nargs="+",
        default=None,
        metavar="CLASS",
        help="highD: keep these tracksMeta classes (e.g. Car)",
    )
    p.add_argument(
        "--out-of-range",
        choices=("widen", "reject"),
        default="widen",
        help="highD: an observed S_x outside the gap-acceptance range widens the range "
        "or rejects the lane change (default: %(default)s)",
    )


def _add_head_arguments(p: argparse.ArgumentParser) -> None:
    from planner.personalization.options import P_HEADS

    m = p.add_argument_group("P head and training")
    m.add_argument(
        "--p-head",
        choices=P_HEADS,
        default=P_HEADS[0],
        help="physics: a speed law fitted censoring-aware (default); linear: the paper's; "
        "residual: the -plus planners' MLP; hidden: one hidden ReLU layer",
    )
    m.add_argument(
        "--p-hidden", type=int, default=16, help="hidden P-head width (default: %(default)s)"
    )
    m.add_argument(
        "--physics-degree",
        type=int,
        default=1,
        help="degree of the physics head's law in ln V_s (default: %(default)s, a power law)",
    )
    m.add_argument(
        "--split",
        nargs=3,
        type=float,
        default=(0.8, 0.1, 0.1),
        metavar=("TRAIN", "VAL", "HELD_OUT"),
        help="record fractions (default: 0.8 0.1 0.1)",
    )
    m.add_argument(
        "--max-epochs", type=int, default=None, help="epoch cap (default: TrainConfig's)"
    )
    m.add_argument(
        "--patience",
        type=int,
        default=None,
        help="early-stopping patience (default: TrainConfig's)",
    )
    m.add_argument("--seed", type=int, default=0, help="seed of split, subsample and training")
    m.add_argument("--progress", action="store_true", help="show training progress")


def _add_gate_arguments(p: argparse.ArgumentParser) -> None:
    from planner.personalization.options import GATES

    g = p.add_argument_group("gate (eqs. 20-25)")
    g.add_argument(
        "--gate",
        choices=GATES,
        default=GATES[0],
        help="density-ratio: the P head where the driver has data (default); error-winner: "
        "the paper's",
    )
    g.add_argument(
        "--label-rows",
        choices=("personal", "personal+baseline"),
        default=None,
        help="error-winner gate: validation rows whose labels train it (default: personal)",
    )
    g.add_argument("--tau-min", type=float, default=None)
    g.add_argument("--tau-max", type=float, default=None)
    g.add_argument("--tau-step", type=float, default=None)
    g.add_argument("--varpi", type=float, default=None, help="weight of baseline protection")
    g.add_argument("--delta", type=float, default=None, help="tolerated baseline RMSE rise, m")
    g.add_argument(
        "--gate-c", type=float, default=None, help="inverse L2 strength of the logistic regression"
    )
    g.add_argument("--class-weight", choices=("none", "balanced"), default=None)
    g.add_argument(
        "--baseline-rows",
        type=_baseline_rows,
        default="all",
        help="baseline validation rows the gate and tau search see: all (default), Nx (N times "
        "the personal validation rows) or a count",
    )


def _reading(args: argparse.Namespace) -> Any:
    from planner.personalization.highd import ExtractionConfig
    from planner.personalization.workflow import ReadOptions

    if args.data_format != "highd" and (
        args.vehicle_class is not None or args.out_of_range != "widen"
    ):
        raise ValueError("--vehicle-class and --out-of-range apply to --format highd only")
    highd = args.data_format == "highd"
    return ReadOptions(
        data_format=args.data_format,
        driver=args.driver,
        time_window=args.time_window,
        skip_invalid=args.skip_invalid,
        lane_width=args.lane_width,
        vehicle_classes=args.vehicle_class,
        extraction=ExtractionConfig(out_of_range=args.out_of_range) if highd else None,
    )


def _gate_config(args: argparse.Namespace) -> Any:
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


def _train_config(args: argparse.Namespace) -> Any:
    from planner.training import TrainConfig

    kw = {k: getattr(args, k) for k in ("max_epochs", "patience") if getattr(args, k) is not None}
    return TrainConfig(**kw)


def _print_summary(report: dict, out_dir: Any) -> None:
    rec = report["records"]
    reasons = ", ".join(f"{k}: {v}" for k, v in rec["rejection_reasons"].items())
    print(
        f"records: {rec['read']} read, {rec['unselected']} not selected, "
        f"{rec['rejected']} rejected, {rec['used']} used" + (f" ({reasons})" if reasons else "")
    )
    ho = report["held_out"]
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


def run(args: argparse.Namespace) -> int:
    from planner.io import claim_output
    from planner.personalization.workflow import PersonalizeConfig, personalize_from_records

    config = PersonalizeConfig(
        p_head=args.p_head,
        p_hidden=args.p_hidden,
        physics_degree=args.physics_degree,
        gate=args.gate,
        split=tuple(args.split),
        baseline_rows=args.baseline_rows,
    )
    reading = _reading(args)
    gate_config, train_config = _gate_config(args), _train_config(args)
    claim_output("--out", args.out, "dir", "personalize")  # held until the command ends
    res = personalize_from_records(
        args.data,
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
