"""The personalization report: Markdown and the gate-region figure (each written atomically).

The JSON report itself is written with :func:`planner.io.write_json`.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from lc_env.constants import SPEED_RANGE, kmh_to_mps, mps_to_kmh
from planner.io import atomic_write_text
from planner.plotting import gate_surface, pyplot, save_figure

if TYPE_CHECKING:
    from planner.datasets import Dataset
    from planner.inference import GatedPlanner

__all__ = ["write_markdown", "write_gate_figure"]

MAX_LISTED_PROBLEMS = 50
"""Rejected lines listed in the Markdown report (all of them are in the JSON)."""


def _fmt(v: Any, digits: int = 2) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}f}" if math.isfinite(v) else "–"
    return str(v)


def _header(report: dict) -> list[str]:
    p_head, data = report["p_head"], report["data"]
    hidden = f" ({p_head['p_hidden']} hidden units)" if p_head["p_hidden"] else ""
    if p_head.get("accel_limit_g"):
        lo, hi = p_head["data_speed_kmh"]
        limits = ", ".join(f"{a:.3f} g at {v}" for v, a in p_head["accel_limit_g"].items())
        hidden = (
            f" (a speed law; the records, at {lo:.0f}–{hi:.0f} km/h, imply an effective "
            f"lateral-acceleration limit of {limits})"
        )
    paths = data["paths"]
    paths = ", ".join(map(str, paths)) if isinstance(paths, list) else paths
    driver = f", driver {data['driver']}" if data["driver"] else ""
    window = f", time window {data['time_window']}" if data["time_window"] else ""
    return [
        "# Personalization report",
        "",
        f"Base planner: `{report['base']}` (stage-1 backbone and B head reused unchanged); "
        f"P head: {p_head['kind']}{hidden}.",
        "",
        f"Data: {paths} ({data['format']}){driver}{window}.",
        "",
    ]


def _records(report: dict) -> list[str]:
    r = report["records"]
    lines = [
        "## Records",
        "",
        "| read | not selected | rejected | used |",
        "|---:|---:|---:|---:|",
        f"| {r['read']} | {r['unselected']} | {r['rejected']} | {r['used']} |",
        "",
    ]
    if r["rejection_reasons"]:
        lines += [
            "Rejection reasons (problems counted by kind):",
            "",
            "| reason | count |",
            "|---|---:|",
        ]
        lines += [f"| {k} | {v} |" for k, v in r["rejection_reasons"].items()]
        lines.append("")
        listed = r["rejected_lines"][:MAX_LISTED_PROBLEMS]
        lines += ["```", *listed, "```"]
        total = r.get("rejected_problems", len(r["rejected_lines"]))
        if total > len(listed):
            in_json = len(r["rejected_lines"]) - len(listed)
            lines.append(
                f"({total - len(listed)} more problems: the next {in_json} in report.json)"
                if in_json < total - len(listed)
                else f"({in_json} more in report.json)"
            )
        lines.append("")
    if set(r["range_source"]) - {"given"}:
        lines += [
            "Feasible ranges (gap-acceptance model): "
            + ", ".join(f"{k}: {v}" for k, v in r["range_source"].items())
            + " (see planner.personalization.highd for what each means).",
            "",
        ]
    lines += _lane_changes(r.get("lane_changes") or [])
    s = report["split"]
    if s.get("fitted_on_all"):
        lines += [f"No split: all {s['train']} records fitted the P head, the gate and τ.", ""]
    else:
        lines += [
            f"Split (seed {s['seed']}): {s['train']} train (P head), {s['val']} validation "
            f"(early stopping, gate, τ), {s['held_out']} held out (below).",
            "",
        ]
    return lines


_COMPARED_LABELS = {
    "P": "P head (personalized; refitted without the record)",
    "B": "B head (base)",
    "benchmark-1": "Benchmark 1 (baseline, 0.12 g)",
    "benchmark-2": "Benchmark 2 (comfort, 0.03 g)",
    "benchmark-3": "Benchmark 3 (mobility, 0.30 g)",
}


def _small_data(report: dict) -> list[str]:
    """Few records: what they can and cannot tell, with leave-one-out errors."""
    sd = report["small_data"]
    loo, lim = sd["leave_one_out"], sd["limit"]
    lo_kmh, hi_kmh = sd["speed_kmh"]
    law = (
        "one constant lateral-acceleration limit, degree 0"
        if sd["degree"] == 0
        else f"a degree-{sd['degree']} speed law"
    )
    fallback = (
        f" (degree {sd['degree_requested']} was asked for; these records support {sd['degree']})"
        if sd["degree"] != sd["degree_requested"]
        else ""
    )
    out = report.get("outside_support") or {}
    share = out.get("b_head_share")
    elsewhere = "anything outside those speeds" + (
        ""
        if share is None
        else " (the gate keeps the B head there)"
        if share >= 0.999
        else f" (the gate still uses the P head on {_fmt(100 * (1 - share), 1)} % of the "
        "baseline inputs outside the records' support)"
    )
    lines = [
        "## Few records: what they can tell",
        "",
        f"{sd['n']} records: fewer than the {sd['needed_for_split']} a held-out split needs, so "
        "the P head and the gate were fitted on all of them and nothing was held out. The "
        f"P head is {law}{fallback}. Errors below are leave-one-out: each record is predicted "
        "by the P head refitted on the others; the B head and the benchmarks do not learn from "
        "the records, so their errors are out of sample as they stand.",
        "",
        "| planner | mean error | RMSE | MAE |",
        "|---|---:|---:|---:|",
    ]
    for key in ("P", "B", *[k for k in loo if k.startswith("benchmark-")]):
        m = loo[key]
        lines.append(
            f"| {_COMPARED_LABELS.get(key, key)} | {_fmt(m['mean'], 1)} m | {_fmt(m['rmse'], 1)} m "
            f"| {_fmt(m['mae'], 1)} m |"
        )
    p_rmse, b_rmse = loo["P"]["rmse"], loo["B"]["rmse"]
    verdict = (
        "so these records already predict the driver better than the base does"
        if p_rmse < b_rmse
        else "so these records do not yet predict the driver better than the base does: "
        "more records, or the base alone, would serve as well"
    )
    lines += [
        "",
        f"Left out one at a time, the P head's RMSE is {_fmt(p_rmse, 1)} m against the B head's "
        f"{_fmt(b_rmse, 1)} m, {verdict}.",
        "",
        f"Implied lateral-acceleration limit at {_fmt(lim['speed_kmh'], 0)} km/h (flown as "
        f"the cubic): {_fmt(lim['limit_g'], 3)} g, 95 % bootstrap interval "
        f"{_fmt(lim['low_g'], 3)}–{_fmt(lim['high_g'], 3)} g ({lim['samples']} resamples"
        + (f", {lim['failed']} failed" if lim["failed"] else "")
        + ").",
        "",
        f"What the records can tell: the lateral-acceleration limit the driver keeps at "
        f"{lo_kmh:.0f}–{hi_kmh:.0f} km/h, within the interval above. What they cannot: "
        f"{elsewhere}, "
        + (
            "whether the driver's limit changes with speed (too few records, or too narrow a "
            "speed range, for a slope), "
            if sd["degree"] == 0
            else ""
        )
        + "and how well the gate itself generalizes (no record was held out to test it).",
        "",
    ]
    lines += _baseline_protection(report)
    return lines


def _baseline_protection(report: dict) -> list[str]:
    b, gated = report["baseline_test"]["B"], report["baseline_test"]["gated"]
    lines = [
        "Baseline protection, on the base's baseline test split (labels: baseline optimum):",
        "",
        "| | RMSE | n | P share |",
        "|---|---:|---:|---:|",
        f"| B head | {_fmt(b['rmse'])} | {b['n']} | |",
        f"| gated planner | {_fmt(gated['rmse'])} | {gated['n']} | "
        f"{_fmt(100 * gated['p_share'], 1)} % |",
        "",
        "Where the driver has data the gated planner departs from the baseline optimum by design "
        "(that is the personalization); what protects the baseline is what happens elsewhere.",
        "",
    ]
    out = report.get("outside_support") or {}
    if out.get("n"):
        lines += [
            f"Outside the records' support ({out['n']} of the {out['of']} baseline test inputs, "
            "where the records' input density is below a quarter of the baseline's): the B head "
            f"planned {_fmt(100 * out['b_head_share'], 1)} % of them and the output equals the "
            f"B head's within 0.5 m on {_fmt(100 * out['equal_to_b_head'], 1)} %; RMSE against "
            f"the baseline optimum {_fmt(out['rmse_gated'])} m (B head alone "
            f"{_fmt(out['rmse_b_head'])} m).",
            "",
        ]
    return lines


def _lane_changes(rows: list[dict]) -> list[str]:
    """The extracted lane changes used (CommonRoad: with the 10–90 % measures beside)."""
    if not rows:
        return []
    lines = [
        "Lane changes used (S_x and T settled to settled; beside them between 10 % and 90 % of "
        "the lateral offset):",
        "",
        "| source | V_s (km/h) | S_x (m) | T (s) | S_y (m) | S_x 10–90 (m) | T 10–90 (s) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows[:MAX_LISTED_PROBLEMS]:
        lines.append(
            f"| {r['source']} | {_fmt(r['speed_kmh'], 1)} | {_fmt(r['sx'], 1)} | "
            f"{_fmt(r['duration'])} | {_fmt(r['sy'])} | {_fmt(r.get('sx_10_90'), 1)} | "
            f"{_fmt(r.get('duration_10_90'))} |"
        )
    if len(rows) > MAX_LISTED_PROBLEMS:
        lines.append(f"({len(rows) - MAX_LISTED_PROBLEMS} more in records.csv)")
    return [*lines, ""]


def _held_out(report: dict) -> list[str]:
    if report.get("small_data"):
        return _small_data(report)
    lines = [
        "## Held-out lane changes",
        "",
        "RMSE and MAE of the planned S_x against the driver's observed S_x, m (outputs clamped "
        "into each range):",
        "",
        "| | RMSE | MAE | n |",
        "|---|---:|---:|---:|",
    ]
    labels = {"P": "P head (personalized)", "B": "B head (base)", "gated": "gated planner"}
    for head in ("P", "B", "gated"):
        m = report["held_out"][head]
        lines.append(f"| {labels[head]} | {_fmt(m['rmse'])} | {_fmt(m['mae'])} | {m['n']} |")
    share = report["held_out"]["gated"].get("p_share")
    lines += [
        "",
        f"The gated planner used the P head on {_fmt(100 * share, 0)} % of the held-out lane "
        "changes.",
        "",
    ]
    return lines + _baseline_protection(report)


def _personal_rows(split: dict) -> int:
    """Distinct personal records the gate saw (few records train and validate as one set)."""
    return split["train"] if split.get("fitted_on_all") else split["train"] + split["val"]


def _gate(report: dict) -> list[str]:
    g, s = report["gate"], report["split"]
    degenerate = g["coefficients"]["constant"] is not None
    if g.get("method") == "density-ratio":
        lines = [
            "## Gate",
            "",
            f"Density-ratio gate: a logistic domain classifier (quadratic features of [V_s, "
            f"S_x,min, S_x,max]) of the {_personal_rows(s)} training and validation records "
            f"against {g['baseline_rows']} baseline validation inputs, with equal domain weights. "
            f"The P head plans where P_P > τ = {_fmt(g['tau'])}, i.e. where the records' input "
            "density is at least a quarter of the baseline's; elsewhere the B head.",
            "",
        ]
    else:
        both = g["config"]["label_rows"] == "personal+baseline"
        labels = (
            f"labels from the {s['val']} personal and {g['baseline_rows']} baseline validation "
            f"rows (option `personal+baseline`; baseline rows option "
            f"`{g['baseline_rows_option']}`)"
            if both
            else f"labels from the {s['val']} personal validation rows (option `personal`; "
            f"the τ search also scores {g['baseline_rows']} baseline validation rows, option "
            f"`{g['baseline_rows_option']}`)"
        )
        lines = [
            "## Gate",
            "",
            f"Error-winner gate: τ = {_fmt(g['tau'])} (grid search of J(τ), eq. 25); {labels}"
            + ("; **degenerate gate** (one head won on every row)" if degenerate else "")
            + ".",
            "",
        ]
    fit = g.get("fit") or {}
    if fit:
        wins = fit.get("n_P_wins") or {}
        lines += [
            f"J = {_fmt(fit.get('J'))} m, r_P = {_fmt(fit.get('r_P'))} m, "
            f"r_B = {_fmt(fit.get('r_B'))} m, r_B^S1 = {_fmt(fit.get('r_B_S1'))} m; the P head "
            f"won on {wins.get('personal')} of {s['val']} personal and {wins.get('baseline')} of "
            f"{g['baseline_rows']} baseline validation rows.",
            "",
        ]
    return lines


def write_markdown(report: dict, path: str | os.PathLike[str], figure: str | None = None) -> None:
    """A human-readable summary of ``report`` (written by
    :func:`planner.personalization.workflow.personalize_from_records`), atomically."""
    lines = _header(report) + _records(report) + _held_out(report) + _gate(report)
    if figure:
        lines += [f"![gate region]({figure})", ""]
    atomic_write_text(path, "\n".join(lines))


def write_gate_figure(
    planner: GatedPlanner,
    train: Dataset,
    val: Dataset,
    test: Dataset,
    path: str | os.PathLike[str],
) -> None:
    """P_P over (V_s, width) with the τ contour and the driver's records (Fig. 3c style;
    :func:`planner.plotting.gate_surface` says how a density-ratio gate is drawn)."""
    plt = pyplot()
    v = np.linspace(*SPEED_RANGE, 161)
    w = np.linspace(0.0, 245.0, 161)
    V, W = np.meshgrid(v, w)
    P, label = gate_surface(planner.gate, V, W)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    cs = ax.contourf(V, W, P, levels=np.linspace(0, 1, 11), cmap="RdBu_r", vmin=0, vmax=1)
    fig.colorbar(cs, ax=ax, label=label)
    if P.min() < planner.tau < P.max():
        ax.contour(V, W, P, levels=[planner.tau], colors="k", linewidths=2)
    for ds, marker, label in (
        (train, "o", "train"),
        (val, "s", "validation"),
        (test, "^", "held out"),
    ):
        if len(ds):
            ax.scatter(
                ds.X[:, 0],
                ds.X[:, 2] - ds.X[:, 1],
                s=12,
                marker=marker,
                facecolors="none",
                edgecolors="k",
                linewidths=0.7,
                label=f"records: {label} ({len(ds)})",
            )
    ax.set_xlabel("V_s (m/s)")
    ax.set_ylabel("width = S_x,max − S_x,min (m)")
    top = ax.secondary_xaxis("top", functions=(mps_to_kmh, kmh_to_mps))
    top.set_xlabel("V_s (km/h)", labelpad=2)
    ax.set_ylim(0.0, 245.0)
    ax.set_title(f"P head where P_P > τ = {planner.tau:.2f} (black line)", fontsize=10, pad=16)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    save_figure(fig, path, dpi=100)
