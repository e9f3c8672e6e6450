"""What ``summary.md`` holds: the per-policy summary as a Markdown table, with tracking the
planned figures against the driven ones, and the paper's Monte Carlo means (§IV.D.3) next to
ours."""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER_MEANS", "summary_markdown", "tracking_markdown", "paper_comparison_markdown"]

PAPER_MEANS = {
    # policy: (mean peak lateral acceleration m/s², mean duration s) from paper §IV.D.3 / Fig. 5
    "benchmark-1": (0.88, None),
    "benchmark-2": (0.54, 8.47),
    "benchmark-3": (1.44, 6.23),
    "planner-pcomf": (0.66, None),
    "planner-pmobi": (1.33, None),
}


def summary_markdown(summary: dict[str, Any]) -> str:
    """The per-policy summary as a Markdown table (units in the header). A ``no plan`` column
    (the failure rate; the other columns are over planned episodes) appears when a policy
    failed to plan some episodes. A study with tracking adds :func:`tracking_markdown`'s
    table after it."""
    meta = summary["meta"]
    failed = [n for n, s in summary["policies"].items() if s.get("failure_rate", 0.0) > 0]
    failures = bool(failed)
    lines = [
        f"Comparison study: {meta['episodes']:,} {meta['traffic']} episodes, seed {meta['seed']}, "
        f"lane width {meta['lane_width']} m, {meta.get('family', 'cubic')} lane changes"
        + (f", safety check {meta['safety_check']}" if meta["traffic"] == "highway" else "")
        + ".",
        "",
        "| policy | profile | mean T (s) | std T | T p5/p50/p95 (s) | mean peak a_y (m/s²) | "
        "std peak | peak p5/p50/p95 | viol. own (>5 %) | viol. b/c/m | collisions | mean reward "
        "(oracle) | mean \\|S_x − S_x*\\| (m) | clamped | P head | mean peak / RMS jerk (m/s³) |"
        + (" no plan |" if failures else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        + ("---|" if failures else ""),
    ]
    for name, s in summary["policies"].items():
        if s["duration"] is None:  # planned no episode
            row = f"| {name} | {s['profile']} |" + " — |" * 14
            lines.append(row + (f" {s['failure_rate']:.1%} |" if failures else ""))
            continue
        T, pk, vr = s["duration"], s["peak_lateral_accel"], s["violation_rate"]
        p_head = f"{s['p_head_rate']:.1%}" if "p_head_rate" in s else "—"
        lines.append(
            f"| {name} | {s['profile']} | {T['mean']:.2f} | {T['std']:.2f} | "
            f"{T['p5']:.2f}/{T['p50']:.2f}/{T['p95']:.2f} | {pk['mean']:.3f} | {pk['std']:.3f} | "
            f"{pk['p5']:.2f}/{pk['p50']:.2f}/{pk['p95']:.2f} | {s['own_violation_rate']:.1%} "
            f"({s['own_violation_rate_5pct']:.1%}) | "
            f"{vr['baseline']:.1%}/{vr['comfort']:.1%}/{vr['mobility']:.1%} | "
            f"{s['collision_rate']:.2%} | {s['mean_reward']:.3f} ({s['mean_oracle_reward']:.3f}) | "
            f"{s['mean_abs_sx_error']:.2f} | {s['clamped_rate']:.1%} | {p_head} | "
            f"{s['lateral_jerk']['mean']:.3f} / {s['rms_lateral_jerk']['mean']:.3f} |"
            + (f" {s.get('failure_rate', 0.0):.1%} |" if failures else "")
        )
    if failures:
        lines += ["", f"{', '.join(failed)}: every column but *no plan* and *collisions* is over "
                  "the episodes it planned, not over all of them; compare on the same episodes "
                  "with `benchmarks/research/peer_comparison.py`."]  # fmt: skip
    text = "\n".join(lines) + "\n"
    return text + "\n" + tracking_markdown(summary) if "tracking" in meta else text


def _rate(s: dict[str, Any], key: str) -> str:
    return "—" if s.get(key) is None else f"{s[key]:.1%}"


def tracking_markdown(summary: dict[str, Any]) -> str:
    """The *Planned against driven* table of a study with tracking: each policy's mean planned
    and driven peak |a_y|, jerk and duration, the share of its lane changes whose driven peak
    exceeds its profile's limit by more than 5 %, and the share that saturated the steering;
    then which policies had lane changes that did not settle or were beyond linear tyres."""
    cfg = summary["meta"]["tracking"]
    lag = cfg["controller"]["actuator_lag"]
    lines = [
        f"Planned against driven: every planned lane change driven on the {cfg['model'].upper()} "
        f"model, {cfg['vehicle']}, steering lag {lag:g} s, control step {cfg['dt'] * 1e3:g} ms "
        "(means over the planned lane changes; planned jerk: the curve's peak |jerk| between "
        "its ends, driven jerk: of a_y sampled at 10 Hz).",
        "",
        "| policy | planned peak a_y (m/s²) | driven peak a_y | planned jerk (m/s³) | "
        "driven jerk | planned T (s) | driven T | driven > limit + 5 % | saturated |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    flagged = []
    for name, s in summary["policies"].items():
        if s["duration"] is None or s.get("driven_duration") is None:  # planned no episode
            lines.append(f"| {name} |" + " — |" * 8)
            continue
        figures = [s[k]["mean"] for k in ("peak_lateral_accel", "driven_peak_lateral_accel",
                   "lateral_jerk", "driven_lateral_jerk", "duration", "driven_duration")]  # fmt: skip
        cells = [f"{v:.3f}" if i < 2 else f"{v:.2f}" for i, v in enumerate(figures)]
        cells += [_rate(s, "driven_exceeds_rate"), _rate(s, "steering_saturated_rate")]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
        bad = [f"{s[k]:.2%} {what}" for k, what in (("tracking_failed_rate", "not settled"),
               ("tracking_unphysical_rate", "above 0.8 g")) if s.get(k)]  # fmt: skip
        if bad:
            flagged.append(f"{name} ({', '.join(bad)})")
    if flagged:
        lines += ["", "Lane changes flagged by the tracking (counted in the figures above; "
                  "`tracking_ok`, `tracking_physical` in episodes.csv): "
                  + "; ".join(flagged) + "."]  # fmt: skip
    return "\n".join(lines) + "\n"


def paper_comparison_markdown(summary: dict[str, Any]) -> str:
    """Our Monte Carlo means next to the paper's (§IV.D.3)."""
    lines = [
        "| policy | paper mean peak a_y (m/s²) | ours | paper mean duration (s) | ours |",
        "|---|---|---|---|---|",
    ]
    for name, (paper_peak, paper_T) in PAPER_MEANS.items():
        s = summary["policies"].get(name)
        if s is None:
            continue
        T = "not given" if paper_T is None else f"{paper_T:.2f}"
        lines.append(
            f"| {name} | {paper_peak:.2f} | {s['peak_lateral_accel']['mean']:.2f} | {T} | "
            f"{s['duration']['mean']:.2f} |"
        )
    return "\n".join(lines) + "\n"
