"""``lc-planner benchmark``: the comparison study (:mod:`planner.evaluation.study`).

The flags are generated from :class:`~planner.evaluation.config.StudyArgs`, the study's own
arguments (this module's :data:`Args`).
"""

from __future__ import annotations

import argparse
import os
import sys

from planner.arguments import add_arguments, from_namespace
from planner.evaluation.config import StudyArgs

Args = StudyArgs
"""The flags of ``lc-planner benchmark``: the study's arguments, validated on construction."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``benchmark`` and its flags (:data:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "benchmark",
        help="run the comparison study (paper's Monte Carlo study, Figs. 4 and 5)",
        description=(
            "Run every policy on the same seeded scenarios and write per-episode records, a "
            "summary (printed, Markdown, JSON) and figures under --out. Policies: "
            + ", ".join(Args().policies)
            + " (SB3 agents are skipped when absent), an artifact directory (a planner's or "
            "an SB3 agent's, DIR[@profile]), or module:attribute[@profile] for any object with "
            "SB3's predict()."
        ),
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def run(ns: argparse.Namespace) -> int:
    """Run the study and print its summary: 0, or 1 when a worker or a shard failed."""
    from planner.evaluation.executors import ShardError
    from planner.evaluation.study import paper_comparison_markdown, run_study, summary_markdown
    from planner.io import claim_output

    study = from_namespace(Args, ns)
    for note in _driven_notes(study):
        print(f"note: {note}", file=sys.stderr)
    claim_output("--out", study.out, "dir", "benchmark")  # held until the command ends
    existed = os.path.lexists(study.out)
    try:
        result = run_study(study)
    except ShardError as exc:  # not the user's input: a worker died or a shard raised
        kept = f"{study.out} is unchanged" if existed else "nothing was written"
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


def _driven_notes(study: StudyArgs) -> list[str]:
    """A line for each shipped driven planner scored on another vehicle than it was trained
    for: it still runs, but its S_x is that vehicle's optimum, not this study's."""
    from planner.catalog import SHIPPED

    scored_on = (study.tracking, study.actuator_lag)
    notes = []
    for spec in study.policies:
        e = SHIPPED.get(spec.partition("@")[0])
        if e is not None and e.driven and (e.tracking, e.actuator_lag) != scored_on:
            notes.append(
                f"{e.name} plans for the lane change driven on {e.tracking.upper()} with a "
                f"{e.actuator_lag:g} s steering lag; add --tracking {e.tracking} --actuator-lag "
                f"{e.actuator_lag:g} to score it on that vehicle"
            )
    return notes
