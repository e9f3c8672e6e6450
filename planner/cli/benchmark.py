"""``lc-planner benchmark``: the comparison study (:mod:`planner.evaluation.study`).

The flags are generated from :class:`~planner.evaluation.config.StudyArgs`.
"""

from __future__ import annotations

import argparse
import os
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from planner.arguments import add_arguments
    from planner.evaluation.config import StudyArgs

    p = sub.add_parser(
        "benchmark",
        help="run the comparison study (paper's Monte Carlo study, Figs. 4 and 5)",
        description=(
            "Run every policy on the same seeded scenarios and write per-episode records, a "
            "summary (printed, Markdown, JSON) and figures under --out. Policies: "
            + ", ".join(StudyArgs().policies)
            + " (SB3 agents are skipped when absent), or module:attribute[@profile] for any "
            "object with SB3's predict()."
        ),
    )
    add_arguments(p, StudyArgs)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.arguments import from_namespace
    from planner.evaluation.config import StudyArgs
    from planner.evaluation.executors import ShardError
    from planner.evaluation.study import paper_comparison_markdown, run_study, summary_markdown
    from planner.io import claim_output

    claim_output("--out", args.out, "dir", "benchmark")  # held until the command ends
    study = from_namespace(StudyArgs, args)
    existed = os.path.lexists(args.out)
    try:
        result = run_study(study)
    except ShardError as exc:  # not the user's input: a worker died or a shard raised
        kept = f"{args.out} is unchanged" if existed else "nothing was written"
        print(f"lc-planner benchmark: failed: {exc}; {kept}", file=sys.stderr)
        return 1
    print(summary_markdown(result.summary))
    print("Paper (§IV.D.3) side by side:\n")
    print(paper_comparison_markdown(result.summary))
    print(
        f"wrote {result.out}/ (episodes.{study.records}, summary.json, summary.md, run.json"
        + (", figures" if study.figures else "")
        + f") in {result.wall_time:.1f} s"
    )
    return 0
