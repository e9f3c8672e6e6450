"""``lc-planner scenarios``: sample LaneChange-v0 scenarios, summarise and plot their distribution."""

from __future__ import annotations

import argparse

from lc_env.constants import DEFAULT_LANE_WIDTH, TRAFFIC_SOURCES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios",
        help="sample LaneChange-v0 scenarios and plot the (V_s, S_x,min, S_x,max) distribution",
        description=(
            "Draw scenarios exactly as LaneChange-v0's reset(seed=SEED+i) does, print summary "
            "statistics, and optionally write them as CSV and/or plot their distribution (one "
            "column per traffic source)."
        ),
    )
    p.add_argument("--traffic", nargs="+", default=["highway"], choices=TRAFFIC_SOURCES)
    p.add_argument(
        "--n", type=int, default=2000, help="scenarios per source (default: %(default)s)"
    )
    p.add_argument("--seed", type=int, default=0, help="first reset seed (default: %(default)s)")
    p.add_argument(
        "--lane-width", type=float, default=DEFAULT_LANE_WIDTH, help="S_y, m (default: %(default)s)"
    )
    p.add_argument("--out", default=None, help="CSV file for the scenarios")
    p.add_argument("--plot", default=None, help="PNG file for the distribution figure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lc_env.validation import require_int, require_positive
    from planner.evaluation.scenarios import (
        MAX_SCENARIOS,
        sample_scenarios,
        summary_lines,
        write_csv,
    )
    from planner.io import check_distinct_outputs, claim_output
    from planner.plotting import plot_scenarios

    require_int("--n", args.n, minimum=1, maximum=MAX_SCENARIOS)
    require_int("--seed", args.seed, minimum=0, maximum=2**63 - 1 - args.n)
    require_positive("--lane-width", args.lane_width)
    if args.plot is not None and not str(args.plot).lower().endswith(".png"):
        raise ValueError(f"--plot must name a .png file, got {args.plot!r}")
    check_distinct_outputs({"--out": args.out, "--plot": args.plot})
    for flag, path in (("--out", args.out), ("--plot", args.plot)):
        if path is not None:
            claim_output(flag, path, "file")  # held until the command ends
    sets = {}
    for traffic in dict.fromkeys(args.traffic):
        sets[traffic] = sample_scenarios(traffic, args.n, args.seed, args.lane_width)
        print("\n".join(summary_lines(traffic, sets[traffic])))
    if args.out is not None:
        write_csv(sets, args.out)
        print(f"scenarios -> {args.out}")
    if args.plot is not None:
        plot_scenarios(sets, args.plot)
        print(f"figure -> {args.plot}")
    return 0
