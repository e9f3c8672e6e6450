"""``lc-planner datasets``: write the three training datasets and draw the Fig. 2 analogue."""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

from lc_env.families import FAMILIES
from lc_env.profiles import PROFILES
from lc_env.validation import require_choice, require_int
from planner.arguments import add_arguments, arg, from_namespace
from planner.labels import MAX_LABEL_WORKERS
from planner.tracking import TRACKING_MODELS, checked_lag, tracking_settings


@dataclass(frozen=True)
class Args:
    """The flags of ``lc-planner datasets``; validated on construction (messages name the
    flags; the sizes and the seed are checked by :func:`planner.datasets.make_dataset`).

    Attributes:
        out: directory for the ``<profile>.csv`` files (None: none written).
        plot: PNG file for the Fig. 2 analogue (None: none drawn); one of the two is needed.
        profiles: the datasets to make.
        n: rows per LHS dataset (None: :data:`planner.datasets.DEFAULT_SIZES`; the baseline
            grid is always whole).
        seed: seed of the LHS draws.
        family: trajectory family whose optimum labels the rows.
        tracking, actuator_lag: label with the driven lane change's optimum on this vehicle
            model (``"none"``: the planned curve's), with this steering lag (s).
        workers: processes labelling with ``tracking``.
    """

    out: str | None = arg(None, "directory for <profile>.csv files")
    plot: str | None = arg(None, "PNG path for the Fig. 2 analogue")
    profiles: tuple[str, ...] = arg(PROFILES, "", choices=PROFILES, show_default=False)
    n: int | None = arg(None, "rows per LHS dataset (default: planner.datasets.DEFAULT_SIZES)")
    seed: int = arg(0, "", show_default=False)
    family: str = arg(
        "cubic",
        "label with this trajectory family's optimum (default: %(default)s, the paper's)",
        choices=tuple(FAMILIES),
    )
    tracking: str = arg(
        "none",
        "label with the optimum of the driven lane change on this vehicle model (kinematic "
        "or dynamic single-track, BMW 320i, the default controller) instead of the planned "
        "curve's closed form",
        choices=TRACKING_MODELS,
    )
    actuator_lag: float = arg(0.0, "first-order steering lag of the tracked vehicle, s")
    workers: int = arg(1, "processes labelling with --tracking (same labels for any)")

    def __post_init__(self) -> None:
        if self.out is None and self.plot is None:
            raise ValueError("nothing to do: give --out DIR and/or --plot FILE.png")
        if self.plot is not None and not str(self.plot).lower().endswith(".png"):
            raise ValueError(f"--plot must name a .png file, got {self.plot!r}")
        object.__setattr__(self, "profiles", tuple(self.profiles))
        for profile in self.profiles:
            require_choice("--profiles", profile, PROFILES)
        require_choice("--family", self.family, tuple(FAMILIES))
        object.__setattr__(self, "actuator_lag", checked_lag(self.tracking, self.actuator_lag))
        require_int("--workers", self.workers, minimum=1, maximum=MAX_LABEL_WORKERS)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``datasets`` and its flags (:class:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "datasets",
        help="generate the baseline / comfort / mobility datasets (paper §IV.B, Fig. 2)",
        description="Generate the training datasets as CSV and/or plot their distributions.",
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def run(ns: argparse.Namespace) -> int:
    """Make the datasets, print their sizes, write them and/or draw them."""
    from planner.datasets import make_dataset, write_datasets
    from planner.io import check_distinct_outputs, claim_output
    from planner.plotting import plot_datasets

    args = from_namespace(Args, ns)
    check_distinct_outputs({"--out": args.out, "--plot": args.plot})
    # Held until the command ends: a second run into the same paths fails at once.
    if args.out is not None:
        claim_output("--out", args.out, "dir", "datasets")
    if args.plot is not None:
        claim_output("--plot", args.plot, "file")
    tracking = tracking_settings(args.tracking, args.actuator_lag)
    sets = {}
    for p in args.profiles:
        start = time.perf_counter()
        sets[p] = ds = make_dataset(p, n=None if p == "baseline" else args.n, seed=args.seed,
                                    family=args.family, tracking=tracking,
                                    workers=args.workers)  # fmt: skip
        took = f", labelled in {time.perf_counter() - start:.1f} s" if tracking else ""
        print(f"{p:<9} {len(ds):>6} rows, feasible {ds.feasible.mean():6.1%}{took}")
    if args.out is not None:
        paths = write_datasets(sets, args.out)
        print(f"datasets -> {', '.join(map(str, paths))}")
    if args.plot is not None:
        plot_datasets(sets, args.plot)
        print(f"figure -> {args.plot}")
    return 0
