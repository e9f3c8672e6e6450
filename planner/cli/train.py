"""``lc-planner train``: train the shipped planners and benchmarks (paper §III.C–D, §IV.A–C).

``lc-planner train --out planner/pretrained`` retrains the shipped models (fixed seeds, one
torch thread; docs/planner.md says what is and is not reproduced bit for bit). Each model
directory is written atomically, after all requested models have trained.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lc_env.families import FAMILIES
from lc_env.validation import require_choice, require_int
from planner.arguments import add_arguments, arg, from_namespace
from planner.catalog import SHIPPED_PLANNERS as MODEL_NAMES
from planner.datasets import DEFAULT_SIZES
from planner.labels import MAX_LABEL_WORKERS
from planner.tracking import TRACKING_MODELS, checked_lag, tracking_settings
from planner.training.config import DataSpec, TrainConfig

DEFAULT_OUT = "models"
SUFFIX = re.compile(r"[A-Za-z0-9._-]{0,40}")
"""What ``--suffix`` may be: it becomes part of directory names."""
LABEL_ROWS = ("personal", "personal+baseline")
_RESIDUAL = " ".join(map(str, TrainConfig.residual_hidden))


@dataclass(frozen=True)
class Args:
    """The flags of ``lc-planner train``; validated on construction (messages name the flags).
    A size left None is :class:`~planner.training.config.TrainConfig`'s or
    :class:`~planner.training.config.DataSpec`'s, which check the values they take.

    Attributes:
        models: the shipped planners to train (:data:`planner.catalog.SHIPPED_PLANNERS`).
        out: directory the models are written to, one ``OUT/<name><suffix>/`` each.
        suffix: appended to every model's name and directory (``"-driven"`` for the shipped
            planners of the driven lane change); empty by default.
        figures: directory for the Fig. 3 analogue PNGs (None: no figures).
        seed, data_seed, split_seed: network/batch, LHS dataset and 80/10/10 split seeds.
        n_comfort, n_mobility, n_baseline: dataset rows (None: the paper's).
        max_epochs, patience, huber_delta: training settings (None: TrainConfig's).
        p_hidden: P head hidden width (0: the paper's linear P head).
        residual_hidden: hidden widths of the -plus planners' residual P head.
        label_rows: validation rows whose error-winner labels train the gate.
        stage1: a benchmark-1 directory to reuse as stage 1 (None: train it).
        family: trajectory family whose optimum labels the data.
        tracking, actuator_lag: label with the driven lane change's optimum on this vehicle
            model (``"none"``: the planned curve's), with this steering lag (s).
        workers: processes labelling the data with ``tracking``.
        threads: torch threads.
        progress: show progress bars.
        check: train twice at a tiny size and compare the weights; writes nothing.
    """

    models: tuple[str, ...] = arg(
        MODEL_NAMES,
        f"models to train (default: all): {', '.join(MODEL_NAMES)}",
        choices=MODEL_NAMES,
        metavar="NAME",
    )
    out: str = arg(DEFAULT_OUT, "output directory")
    suffix: str = arg(
        "",
        "append SUFFIX to every model's name and directory, e.g. --suffix=-driven (a value "
        "that starts with '-' needs the '=')",
        metavar="SUFFIX",
        show_default=False,
    )
    figures: str | None = arg(None, "directory for the Fig. 3 analogue PNGs")
    seed: int = arg(0, "network/batch seed")
    data_seed: int = arg(0, "LHS dataset seed")
    split_seed: int = arg(0, "80/10/10 split seed")
    n_comfort: int | None = arg(None, f"comfort rows (default: {DEFAULT_SIZES['comfort']})")
    n_mobility: int | None = arg(None, f"mobility rows (default: {DEFAULT_SIZES['mobility']})")
    n_baseline: int | None = arg(
        None, f"baseline grid subset (default: all {DEFAULT_SIZES['baseline']})"
    )
    max_epochs: int | None = arg(None, f"epoch cap (default: {TrainConfig.max_epochs})")
    patience: int | None = arg(None, f"early stopping (default: {TrainConfig.patience})")
    p_hidden: int = arg(0, "P head hidden width; 0 = the paper's linear P head")
    residual_hidden: tuple[int, ...] | None = arg(
        None,
        f"hidden widths of the -plus planners' residual P head (default: {_RESIDUAL})",
        metavar="WIDTH",
    )
    label_rows: str = arg(
        "personal",
        "validation rows whose error-winner labels train the gate: the personal ones "
        "(the paper, read literally; default) or both sets (before 0.2)",
        choices=LABEL_ROWS,
        show_default=False,
    )
    stage1: str | None = arg(
        None,
        "reuse this stage-1 network (a benchmark-1 artifact trained on the same baseline "
        "data) instead of training it; its backbone and B head are kept bit for bit",
        metavar="DIR",
    )
    family: str = arg(
        "cubic",
        "trajectory family whose optimum labels the data (default: %(default)s, the "
        "paper's); the planner then plans that family's S_x*",
        choices=tuple(FAMILIES),
    )
    tracking: str = arg(
        "none",
        "label the data with the optimum of the driven lane change on this vehicle model "
        "(kinematic or dynamic single-track, BMW 320i, the default controller) instead of the "
        "planned curve's closed form; the planner then plans for the driven lane change",
        choices=TRACKING_MODELS,
    )
    actuator_lag: float = arg(0.0, "first-order steering lag of the tracked vehicle, s")
    workers: int = arg(1, "processes labelling the data with --tracking (same labels for any)")
    huber_delta: float | None = arg(None, f"Huber delta (default: {TrainConfig.huber_delta})")
    threads: int = arg(1, "torch threads")
    progress: bool = arg(True, "show progress bars")
    check: bool = arg(
        False,
        "train the models twice at a tiny size (sizes not given: --n-baseline 400 "
        "--n-comfort 200 --n-mobility 200 --max-epochs 3) into temporary directories and "
        "exit 1 unless the weights are byte-identical; writes nothing",
    )

    def __post_init__(self) -> None:
        models = tuple(self.models)
        if not models:
            raise ValueError("--models must name at least one model")
        for name in models:
            require_choice("--models", name, MODEL_NAMES)
        object.__setattr__(self, "models", models)
        if not isinstance(self.suffix, str) or not SUFFIX.fullmatch(self.suffix):
            raise ValueError(
                f"--suffix: letters, digits, '-', '_' and '.' only (at most 40), got "
                f"{self.suffix!r}"
            )
        require_int("--seed", self.seed, minimum=0)  # as DataSpec checks --data-seed
        require_choice("--label-rows", self.label_rows, LABEL_ROWS)
        require_choice("--family", self.family, tuple(FAMILIES))
        object.__setattr__(self, "actuator_lag", checked_lag(self.tracking, self.actuator_lag))
        for name in models:
            _check_shipped_name(name, self)
        require_int("--workers", self.workers, minimum=1, maximum=MAX_LABEL_WORKERS)

    def train_config(self) -> TrainConfig:
        """The network and optimiser settings (TrainConfig's own where a flag is None)."""
        kw: dict[str, Any] = {"p_hidden": self.p_hidden, "num_threads": self.threads}
        if self.residual_hidden is not None:
            kw["residual_hidden"] = tuple(self.residual_hidden)
        for name in ("max_epochs", "patience", "huber_delta"):
            if getattr(self, name) is not None:
                kw[name] = getattr(self, name)
        return TrainConfig(**kw)

    def data_spec(self) -> DataSpec:
        """The datasets trained on."""
        return DataSpec(
            n_baseline=self.n_baseline,
            n_comfort=self.n_comfort,
            n_mobility=self.n_mobility,
            data_seed=self.data_seed,
            split_seed=self.split_seed,
            family=self.family,
            tracking=tracking_settings(self.tracking, self.actuator_lag),
            label_workers=self.workers,
        )


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``train`` and its flags (:class:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "train",
        help="train the dual-head gated planners and Benchmarks 1-3",
        description=(
            "Train planner-pcomf, planner-pmobi (the paper's, linear P head), their -plus "
            "variants (residual P head) and benchmark-1..3, or some of them, at the paper's "
            "settings; print RMSE/MAE per head, tau, epochs and wall time, and write each model "
            "to OUT/<name><suffix>/. Stage 1 (backbone + B head on the baseline grid) is trained "
            "once (or reused with --stage1) and is Benchmark 1; every gated planner personalises "
            "it."
        ),
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def run(ns: argparse.Namespace) -> int:
    """Train (or, with ``--check``, check the reproducibility of) the models; exit status."""
    args = from_namespace(Args, ns)
    if args.check:
        return _check(args)
    return _train(args)


def _check(args: Args) -> int:
    from planner.reproducibility import TINY_PLANNERS, report, train_twice

    tiny: dict[str, Any] = {k: v for k, v in TINY_PLANNERS.items() if getattr(args, k) is None}
    args = dataclasses.replace(args, **tiny)

    def train(out: Path) -> None:
        _train(dataclasses.replace(args, out=str(out), figures=None, progress=False))

    same, text = report(*train_twice(train))
    print(text)
    return 0 if same else 1


def _train(args: Args) -> int:
    from planner.catalog import load
    from planner.io import claim_output
    from planner.plotting import plot_training
    from planner.provenance import provenance
    from planner.training import GateConfig, train_models
    from planner.training.recipe import STAGE1, check_stage1
    from planner.training.summary import summary_rows, table

    config, data = args.train_config(), args.data_spec()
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
        # held until the command ends
        claim_output("--out", out / (name + args.suffix), "dir", "planner")
    if args.figures is not None:
        claim_output("--figures", Path(args.figures) / "fig3.png", "file")
    if data.tracking is not None and args.progress:
        # The labels come first, with no bar of their own: say why nothing moves for minutes.
        print(
            f"labelling the data by the driven lane change's optimum ({args.tracking}, steering "
            f"lag {args.actuator_lag:g} s, {args.workers} worker(s)): minutes at the paper's "
            "sizes",
            file=sys.stderr,
        )
    start = time.perf_counter()
    models = train_models(
        args.models,
        config=config,
        gate_config=gate_config,
        data=data,
        seed=args.seed,
        progress=args.progress,
        stage1=stage1,
    )
    wall = time.perf_counter() - start
    seeds = {"seed": args.seed, "data_seed": args.data_seed, "split_seed": args.split_seed}
    models = {name + args.suffix: planner for name, planner in models.items()}
    for name, planner in models.items():
        if not (name == STAGE1 + args.suffix and args.stage1 is not None):
            # A reused stage 1 keeps the provenance it came with: it was not trained here.
            _rename(planner, args)
            planner.metadata["reproduce"] = _reproduce_command(args, name)
            planner.metadata["provenance"] = provenance(
                planner.metadata["reproduce"], seeds, args.threads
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


def _check_shipped_name(name: str, args: Args) -> None:
    """Refuse a ``--suffix`` that names another shipped model than the one these flags train:
    ``--suffix=-plus`` on ``planner-pcomf``, or a ``-driven`` name trained for another vehicle
    or lag than its catalog entry says (its artifact would pass for the shipped one)."""
    from planner.catalog import DRIVEN_SUFFIX, SHIPPED

    e = SHIPPED.get(name + args.suffix)
    if not args.suffix or e is None:
        return
    same = (
        e.driven
        and e.name == name + DRIVEN_SUFFIX
        and (e.tracking, e.actuator_lag) == (args.tracking, args.actuator_lag)
    )
    if not same:
        if e.driven:
            twin = e.name.removesuffix(DRIVEN_SUFFIX)
            how = f"`lc-planner train --models {twin} --tracking {e.tracking} --actuator-lag "
            how += f"{e.actuator_lag:g}`"
        else:
            how = e.description
        raise ValueError(
            f"--suffix: {name}{args.suffix} is a shipped model trained otherwise ({how}); pick "
            "another suffix"
        )


def _rename(planner: Any, args: Args) -> None:
    """Append ``--suffix`` to the name a model trained here records, and to its stage 1's when
    that was trained here too (a reused ``--stage1`` keeps its own name)."""
    if not args.suffix:
        return
    planner.metadata["name"] += args.suffix
    base = planner.metadata.get("base")
    if isinstance(base, dict) and args.stage1 is None:
        base["name"] += args.suffix


def _reproduce_command(args: Args, name: str) -> str:
    """The command that trains model ``name`` (with ``--suffix``) again as ``args`` did (its
    provenance)."""
    model = name.removesuffix(args.suffix) if args.suffix else name
    parts = ["lc-planner", "train", "--models", model, "--seed", str(args.seed)]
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
    if args.tracking != "none":
        parts += ["--tracking", args.tracking, "--actuator-lag", repr(args.actuator_lag)]
    if args.suffix:
        parts.append(f"--suffix={args.suffix}")
    for flag in ("max_epochs", "patience", "huber_delta", "n_comfort", "n_mobility", "n_baseline"):
        v = getattr(args, flag)
        if v is not None:
            parts += [f"--{flag.replace('_', '-')}", str(v)]
    return " ".join(parts)
