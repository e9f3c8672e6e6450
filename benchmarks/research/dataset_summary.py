"""The three training datasets at their default sizes: rows, the share where the profile's
limit can be met inside the range, and the mean speed (paper §IV.B; docs/planner.md#datasets).

    .venv/bin/python benchmarks/research/dataset_summary.py --json results/dataset_summary.json

Builds each dataset exactly as training does (``planner.datasets.make_dataset``, seed 0).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass

import numpy as np

from lc_env.validation import require_choice, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

PROFILES = ("baseline", "comfort", "mobility")


@dataclass(frozen=True)
class Args:
    """Which datasets, and where the numbers go."""

    seed: int = arg(0, "LHS seed of the comfort and mobility draws")
    family: str = arg("cubic", "trajectory family whose optimum labels the rows",
                      choices=("cubic", "quintic"))  # fmt: skip
    json: str | None = arg(None, "write the summary to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("seed", self.seed, minimum=0)
        require_choice("family", self.family, ("cubic", "quintic"))


def main(argv: list[str] | None = None) -> int:
    from planner.datasets import make_dataset

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.json:
        check_output_path("--json", args.json)
    rows = []
    print("| profile | rows | feasible | mean speed |\n|---|---|---|---|")
    for profile in PROFILES:
        ds = make_dataset(profile, seed=args.seed, family=args.family)
        row = {"profile": profile, "rows": len(ds.y), "feasible": float(np.mean(ds.feasible)),
               "mean_speed_kmh": float(np.mean(ds.X[:, 0]) * 3.6),
               "a_lim": float(ds.a_lim)}  # fmt: skip
        rows.append(row)
        print(f"| {profile} | {row['rows']:,} | {row['feasible']:.1%} | "
              f"{row['mean_speed_kmh']:.0f} km/h |")  # fmt: skip
    if args.json:
        write_json({"args": asdict(args), "rows": rows}, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
