"""``lc-planner perf``: the performance harness (:mod:`planner.perf`)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "perf",
        help="measure planning, environment, start-up (and training) speed against references",
        description=(
            "Run the performance harness: every figure is measured against a reference in the "
            "same run (min / median / max over repeats); prints a Markdown table and writes JSON."
        ),
    )
    p.add_argument("--json", default="results/perf.json", help="JSON output (default: %(default)s)")
    p.add_argument("--markdown", default=None, help="also write the table to this file")
    p.add_argument(
        "--training",
        action="store_true",
        help="also train all five models at paper settings and time them (minutes)",
    )
    p.add_argument(
        "--quick", action="store_true", help="tiny sizes: a smoke test, not a measurement"
    )
    p.add_argument("--repeat", type=int, default=None, help="timed runs per figure (default: 5)")
    p.add_argument(
        "--model", default="planner-pcomf", help="planner measured (default: %(default)s)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.io import check_distinct_outputs, claim_output
    from planner.perf.harness import PerfArgs, run_perf
    from planner.perf.report import report

    check_distinct_outputs({"--json": args.json, "--markdown": args.markdown})
    for flag, path in (("--json", args.json), ("--markdown", args.markdown)):
        if path is not None and not path.strip():
            raise ValueError(f"{flag} must be a file path, got {path!r}")
        if path:
            claim_output(flag, path, "file")  # held until the command ends
    kw = {"training": args.training, "model": args.model}
    if args.repeat is not None:
        kw["repeat"] = args.repeat
    perf_args = PerfArgs.quick(**kw) if args.quick else PerfArgs(**kw)
    return report(run_perf(perf_args), args.json, args.markdown)
