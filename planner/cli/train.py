"""``lc-planner train``: train the shipped planners and benchmarks (paper §III.C–D, §IV.A–C).

``lc-planner train --out planner/pretrained`` retrains the shipped models (fixed seeds, one
torch thread; docs/planner.md says what is and is not reproduced bit for bit). Each model
directory is written atomically, after all requested models have trained.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

DEFAULT_OUT = "models"


def register(sub: argparse._SubParsersAction) -> None:
    from planner.catalog import SHIPPED_PLANNERS as MODEL_NAMES

    p = sub.add_parser(
        "train",
        help="train the dual-head gated planners and Benchmarks 1-3",
        description=(
            "Train planner-pcomf, planner-pmobi (the paper's, linear P head), their -plus "
            "variants (residual P head) and benchmark-1..3, or some of them, at the paper's "
            "settings; print RMSE/MAE per head, tau, epochs and wall time, and write each model "
            "to OUT/<name>/. Stage 1 (backbone + B head on the baseline grid) is trained once "
            "(or reused with --stage1) and is Benchmark 1; every gated planner personalises it."
        ),
    )
    p.add_argument(
        "--models",
        nargs="+",
        default=list(MODEL_NAMES),
        choices=MODEL_NAMES,
        metavar="NAME",
        help=f"models to train (default: all): {', '.join(MODEL_NAMES)}",
    )
    p.add_argument("--out", default=DEFAULT_OUT, help="output directory (default: %(default)s)")
    p.add_argument("--figures", default=None, help="directory for the Fig. 3 analogue PNGs")
    p.add_argument("--seed", type=int, default=0, help="network/batch seed (default: 0)")
    p.add_argument("--data-seed", type=int, default=0, help="LHS dataset seed (default: 0)")
    p.add_argument("--split-seed", type=int, default=0, help="80/10/10 split seed (default: 0)")
    p.add_argument("--n-comfort", type=int, default=None, help="comfort rows (default: 5000)")
    p.add_argument("--n-mobility", type=int, default=None, help="mobility rows (default: 5000)")
    p.add_argument(
        "--n-baseline", type=int, default=None, help="baseline grid subset (default: all 25725)"
    )
    p.add_argument("--max-epochs", type=int, default=None, help="epoch cap (default: 600)")
    p.add_argument("--patience", type=int, default=None, help="early stopping (default: 100)")
    p.add_argument(
        "--p-hidden",
        type=int,
        default=0,
        help="P head hidden width; 0 = the paper's linear P head (default: 0)",
    )
    p.add_argument(
        "--residual-hidden",
        type=int,
        nargs="+",
        default=None,
        metavar="WIDTH",
        help="hidden widths of the -plus planners' residual P head (default: 64 32)",
    )
    p.add_argument(
        "--label-rows",
        choices=("personal", "personal+baseline"),
        default="personal",
        help=(
            "validation rows whose error-winner labels train the gate: the personal ones "
            "(the paper, read literally; default) or both sets (before 0.2)"
        ),
    )
    p.add_argument(
        "--stage1",
        default=None,
        metavar="DIR",
        help=(
            "reuse this stage-1 network (a benchmark-1 artifact trained on the same baseline "
            "data) instead of training it; its backbone and B head are kept bit for bit"
        ),
    )
    p.add_argument(
        "--family",
        choices=("cubic", "quintic"),
        default="cubic",
        help=(
            "trajectory family whose optimum labels the data (default: %(default)s, the "
            "paper's); the planner then plans that family's S_x*"
        ),
    )
    p.add_argument("--huber-delta", type=float, default=None, help="Huber delta (default: 1.0)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument(
        "--check",
        action="store_true",
        help=(
            "train the models twice at a tiny size (sizes not given: --n-baseline 400 "
            "--n-comfort 200 --n-mobility 200 --max-epochs 3) into temporary directories and "
            "exit 1 unless the weights are byte-identical; writes nothing"
        ),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.check:
        return _check(args)
    return _train(args)


def _check(args: argparse.Namespace) -> int:
    from planner.reproducibility import TINY_PLANNERS, report, train_twice

    for key, value in TINY_PLANNERS.items():
        if getattr(args, key) is None:
            setattr(args, key, value)

    def train(out: Path) -> None:
        _train(argparse.Namespace(**{**vars(args), "out": str(out), "figures": None,
                                     "no_progress": True}))  # fmt: skip

    same, text = report(*train_twice(train))
    print(text)
    return 0 if same else 1


def _train(args: argparse.Namespace) -> int:
    from lc_env.validation import require_int
    from planner.catalog import load
    from planner.io import claim_output
    from planner.plotting import plot_training
    from planner.provenance import provenance
    from planner.training import DataSpec, GateConfig, TrainConfig, train_models
    from planner.training.recipe import STAGE1, check_stage1
    from planner.training.summary import summary_rows, table

    require_int("--seed", args.seed, minimum=0)  # as --data-seed is
    kw = {"p_hidden": args.p_hidden, "num_threads": args.threads}
    if args.residual_hidden is not None:
        kw["residual_hidden"] = tuple(args.residual_hidden)
    if args.max_epochs is not None:
        kw["max_epochs"] = args.max_epochs
    if args.patience is not None:
        kw["patience"] = args.patience
    if args.huber_delta is not None:
        kw["huber_delta"] = args.huber_delta
    config = TrainConfig(**kw)
    data = DataSpec(
        n_baseline=args.n_baseline,
        n_comfort=args.n_comfort,
        n_mobility=args.n_mobility,
        data_seed=args.data_seed,
        split_seed=args.split_seed,
        family=args.family,
    )
    gate_config = GateConfig(label_rows=args.label_rows)
    stage1 = None
    if args.stage1 is not None:
        try:
            stage1 = check_stage1(load(args.stage1), data)
        except ValueError as exc:
            raise ValueError(f"--stage1: {exc}") from None
    # Every output is checked before the minutes of training, not after.
    out = Path(args.out)
    for name in args.models:
        claim_output("--out", out / name, "dir", "planner")  # held until the command ends
    if args.figures is not None:
        claim_output("--figures", Path(args.figures) / "fig3.png", "file")
    start = time.perf_counter()
    models = train_models(
        args.models,
        config=config,
        gate_config=gate_config,
        data=data,
        seed=args.seed,
        progress=not args.no_progress,
        stage1=stage1,
    )
    wall = time.perf_counter() - start
    for name, planner in models.items():
        if not (name == STAGE1 and args.stage1 is not None):
            # A reused stage 1 keeps the provenance it came with: it was not trained here.
            planner.metadata["reproduce"] = _reproduce_command(args, name)
            planner.metadata["provenance"] = provenance(
                planner.metadata["reproduce"],
                {"seed": args.seed, "data_seed": args.data_seed, "split_seed": args.split_seed},
                args.threads,
            )
        planner.save(out / name)
    print(table(summary_rows(models)))
    print(f"trained {len(models)} model(s) in {wall:.1f} s wall time -> {out}/")
    if args.figures is not None:
        for name, planner in models.items():
            if planner.kind == "gated":
                personal = planner.metadata["source"]["profile"]
                path = Path(args.figures) / f"fig3-{name}.png"
                plot_training(planner, data.splits("baseline")[1], data.splits(personal)[1], path)
                print(f"figure -> {path}")
    return 0


def _reproduce_command(args: argparse.Namespace, name: str) -> str:
    parts = ["lc-planner", "train", "--models", name, "--seed", str(args.seed)]
    parts += ["--data-seed", str(args.data_seed), "--split-seed", str(args.split_seed)]
    parts += ["--threads", str(args.threads)]
    if args.stage1 is not None:
        parts += ["--stage1", str(args.stage1)]
    if args.p_hidden:
        parts += ["--p-hidden", str(args.p_hidden)]
    if args.residual_hidden is not None:
        parts += ["--residual-hidden", *(str(w) for w in args.residual_hidden)]
    if args.label_rows != "personal":
        parts += ["--label-rows", args.label_rows]
    if args.family != "cubic":
        parts += ["--family", args.family]
    for flag in ("max_epochs", "patience", "huber_delta", "n_comfort", "n_mobility", "n_baseline"):
        v = getattr(args, flag)
        if v is not None:
            parts += [f"--{flag.replace('_', '-')}", str(v)]
    return " ".join(parts)
