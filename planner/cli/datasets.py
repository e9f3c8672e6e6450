"""``lc-planner datasets``: write the three training datasets and draw the Fig. 2 analogue."""

from __future__ import annotations

import argparse

from lc_env.profiles import PROFILES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "datasets",
        help="generate the baseline / comfort / mobility datasets (paper §IV.B, Fig. 2)",
        description="Generate the training datasets as CSV and/or plot their distributions.",
    )
    p.add_argument("--out", default=None, help="directory for <profile>.csv files")
    p.add_argument("--plot", default=None, help="PNG path for the Fig. 2 analogue")
    p.add_argument("--profiles", nargs="+", default=list(PROFILES), choices=PROFILES)
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help="rows per LHS dataset (default: planner.datasets.DEFAULT_SIZES)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--family",
        choices=("cubic", "quintic"),
        default="cubic",
        help="label with this trajectory family's optimum (default: %(default)s, the paper's)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:

    from planner.datasets import make_dataset, write_datasets
    from planner.io import check_distinct_outputs, claim_output
    from planner.plotting import plot_datasets

    if args.out is None and args.plot is None:
        raise ValueError("nothing to do: give --out DIR and/or --plot FILE.png")
    if args.plot is not None and not str(args.plot).lower().endswith(".png"):
        raise ValueError(f"--plot must name a .png file, got {args.plot!r}")
    check_distinct_outputs({"--out": args.out, "--plot": args.plot})
    # Held until the command ends: a second run into the same paths fails at once.
    if args.out is not None:
        claim_output("--out", args.out, "dir", "datasets")
    if args.plot is not None:
        claim_output("--plot", args.plot, "file")
    sets = {
        p: make_dataset(
            p, n=None if p == "baseline" else args.n, seed=args.seed, family=args.family
        )
        for p in args.profiles
    }
    for name, ds in sets.items():
        print(f"{name:<9} {len(ds):>6} rows, feasible {ds.feasible.mean():6.1%}")
    if args.out is not None:
        paths = write_datasets(sets, args.out)
        print(f"datasets -> {', '.join(map(str, paths))}")
    if args.plot is not None:
        plot_datasets(sets, args.plot)
        print(f"figure -> {args.plot}")
    return 0
