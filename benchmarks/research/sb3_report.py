"""Measure SB3 agents on the yardstick and draw their learning curves.

    .venv/bin/python benchmarks/research/sb3_report.py                # the shipped sb3-* agents
    .venv/bin/python benchmarks/research/sb3_report.py --agents models/sb3-comfort --figure curve.png

For each agent: the 2,000 yardstick scenarios (:mod:`planner.evaluation.yardstick`) scored against its
profile's oracle — mean |S_x − S_x*| (median, p95), mean reward against the oracle's, the
avoidable limit-violation rate — plus its training wall time and model size from the artifact.
The learning curve (validation mean |S_x − S_x*| and mean regret against environment steps)
comes from the artifact's ``agent.json``, recorded by the training run's evaluation callback.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from planner.arguments import arg, parse
from planner.io import atomic_write_text


@dataclass(frozen=True)
class Args:
    """Which agents to measure and where the results go."""

    agents: tuple[str, ...] | None = arg(None, "agent directories (default: the shipped ones)")
    figure: str | None = arg(None, "learning-curve PNG to write")
    out: str | None = arg(None, "path stem for OUT.json and OUT.md")


def measure(paths: list[Path]) -> list[dict]:
    from planner.agents.artifact import agent_metadata, load_agent
    from planner.evaluation.yardstick import yardstick_metrics, yardstick_scenarios

    X = yardstick_scenarios()
    rows = []
    for path in paths:
        meta = agent_metadata(path)
        m = meta["metadata"]
        model = load_agent(path)
        y = yardstick_metrics(model, m["profile"], X, m["lane_width"])
        rows.append(
            {
                "name": m["name"],
                "path": str(path),
                "algo": m["algo"],
                "profile": m["profile"],
                "timesteps": m["args"]["timesteps"],
                "seed": m["args"]["seed"],
                "train_time_s": m["train_time_s"],
                "weights_kB": (Path(meta["path"]) / meta["weights"]["file"]).stat().st_size / 1000,
                **y,
                "learning_curve": m["learning_curve"],
            }
        )
    return rows


def markdown(rows: list[dict]) -> str:
    head = (
        "| agent | algo | steps | train time s | mean \\|S_x − S_x*\\| m | median / p95 m "
        "| mean reward | oracle mean reward | violations (> 5 %) | weights kB |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| `{r['name']}` | {r['algo'].upper()} | {r['timesteps']} | {r['train_time_s']:.0f} "
        f"| {r['mean_abs_sx_error']:.2f} | {r['median_abs_sx_error']:.2f} / "
        f"{r['p95_abs_sx_error']:.2f} | {r['mean_reward']:.4f} | {r['oracle_mean_reward']:.4f} "
        f"| {r['violation_rate']:.1%} ({r['violation_rate_5pct']:.1%}) | {r['weights_kB']:.0f} |"
        for r in rows
    ]
    return head + "\n".join(lines) + "\n"


def plot_curves(rows: list[dict], path: str) -> None:
    from planner.plotting import pyplot, save_figure

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for r in rows:
        curve = r["learning_curve"]
        t = [p["timesteps"] for p in curve]
        ax1.plot(t, [p["mean_abs_sx_error"] for p in curve], marker=".", label=r["name"])
        ax2.plot(t, [p["oracle_mean_reward"] - p["mean_reward"] for p in curve], marker=".")
    ax1.axhline(5.0, color="grey", ls="--", lw=0.8, label="target 5 m")
    ax1.set(xlabel="environment steps", ylabel="mean |S_x − S_x*|, m", yscale="log")
    ax2.set(xlabel="environment steps", ylabel="mean regret (oracle − agent reward)", yscale="log")
    ax1.set_title("validation (500 fixed scenarios)", fontsize=9)
    ax2.set_title("validation (500 fixed scenarios)", fontsize=9)
    ax1.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def main(argv: list[str] | None = None) -> int:
    from planner.catalog import SHIPPED, shipped_names

    ns = parse(Args, argv, "Yardstick figures and learning curves of SB3 agents.")
    paths = (
        [Path(a) for a in ns.agents]
        if ns.agents
        else [SHIPPED[n].path for n in shipped_names("sb3")]
    )
    rows = measure(paths)
    text = markdown(rows)
    print(text)
    if ns.figure:
        plot_curves(rows, ns.figure)
        print(f"figure -> {ns.figure}")
    if ns.out:
        slim = [{k: v for k, v in r.items() if k != "learning_curve"} for r in rows]
        atomic_write_text(f"{ns.out}.json", json.dumps(slim, indent=1) + "\n")
        atomic_write_text(f"{ns.out}.md", text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
