"""Seconds per stage-1 epoch (baseline grid, 20,580 training rows, batch 32) by torch threads.

    .venv/bin/python benchmarks/research/planner_training_speed.py --epochs 3 --threads 1 2 --json results/planner_training_speed.json

Trains with the project's own stage-1 code (``train_single_head``) for a few epochs per thread
count and prints the wall time per epoch. Run it on an otherwise idle machine; it prints the
load average before and after, so a shared machine shows.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

from lc_env.validation import require_int
from planner.arguments import arg, parse
from planner.datasets import make_dataset
from planner.io import check_output_path, write_json
from planner.training import TrainConfig, train_single_head


@dataclass(frozen=True)
class Args:
    """Stage-1 epoch time by torch thread count."""

    epochs: int = arg(3, "epochs per thread count")
    threads: tuple[int, ...] = arg((1, 2), "torch thread counts to time")
    rows: int | None = arg(None, "baseline rows (default: the whole grid)")
    json: str | None = arg(None, "write the timings to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("epochs", self.epochs, minimum=1)
        for t in self.threads:
            require_int("threads", t, minimum=1)
        if self.rows is not None:
            require_int("rows", self.rows, minimum=10)


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.json:
        check_output_path("--json", args.json)
    tr, va, _ = make_dataset("baseline", n=args.rows).split(0)
    before = os.getloadavg()
    print(f"load average before: {before[0]:.2f}")
    rows = []
    for n in args.threads:
        cfg = TrainConfig(max_epochs=args.epochs, num_threads=n)
        p = train_single_head(tr, va, config=cfg, progress=False)
        s = p.metadata["stages"]["stage1"]["seconds"] / args.epochs
        rows.append({"threads": n, "seconds_per_epoch": s, "rows": len(tr),
                     "batches": -(-len(tr) // cfg.batch_size)})  # fmt: skip
        print(f"threads {n}: {s:.3f} s/epoch ({len(tr)} rows, batch {cfg.batch_size})")
    after = os.getloadavg()
    print(f"load average after: {after[0]:.2f}")
    if args.json:
        write_json({"args": asdict(args), "load_before": before, "load_after": after,
                    "rows": rows}, args.json)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
