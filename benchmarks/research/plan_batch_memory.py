"""Working memory of ``plan_batch`` on large batches (issue 17: 10⁷ rows in under 1 GiB extra).

    .venv/bin/python benchmarks/research/plan_batch_memory.py --rows 10000000
    .venv/bin/python benchmarks/research/plan_batch_memory.py --rows 20000 --models benchmark-1

The peak of Python-tracked allocations (``tracemalloc``, which numpy reports to) during one
``plan_batch`` call, after a warm-up, for off-grid scenarios: the validated copy of the input
(24 bytes a row), the result (8) and one chunk's temporaries (``planner.inference.planners.
CHUNK_ROWS`` rows at a time).
"""

from __future__ import annotations

import tracemalloc
from dataclasses import dataclass

from lc_env.validation import require_int
from planner.arguments import arg, parse


@dataclass(frozen=True)
class Args:
    """Sizes of the measurement."""

    rows: int = arg(10_000_000, "scenarios in the batch")
    models: tuple[str, ...] = arg(
        ("planner-pcomf", "planner-pcomf-plus", "benchmark-1"), "planners"
    )

    def __post_init__(self) -> None:
        require_int("rows", self.rows, minimum=1)


def main(argv: list[str] | None = None) -> int:
    import planner
    from planner.datasets import off_grid_scenarios

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    X = off_grid_scenarios(args.rows, 0)
    print("| planner | rows | peak extra MiB | bytes per row |\n|---|---:|---:|---:|")
    for name in args.models:
        p = planner.load_pretrained(name)
        p.plan_batch(X[:1000])
        tracemalloc.start()
        sx = p.plan_batch(X)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del sx
        print(f"| {name} | {args.rows} | {peak / 2**20:.1f} | {peak / args.rows:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
