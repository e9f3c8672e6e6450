"""The performance harness's report: a Markdown table, and the JSON written atomically."""

from __future__ import annotations

import json
from typing import Any

from planner.io import atomic_write_text

__all__ = ["table", "report"]


def table(r: dict[str, Any]) -> str:
    """The results as a Markdown table: figure, measured (median [min–max]), reference, target."""
    pl, env, vec, st = r["planning"], r["env"], r["vector"], r["startup"]

    def rate(row: dict) -> str:
        return f"{row['rate_median']:,.0f}/s [{row['rate_min']:,.0f}–{row['rate_max']:,.0f}]"

    def ms(row: dict) -> str:
        return f"{row['median_s'] * 1e3:.2f} ms [{row['min_s'] * 1e3:.2f}–{row['max_s'] * 1e3:.2f}]"

    ok = lambda cond: "met" if cond else "**missed**"  # noqa: E731
    rows = [
        ("figure", "measured: median [min–max]", "reference in the same run", "target"),
    ]  # fmt: skip
    for cond, label in (("quiet", "quiet"), ("busy", "other core busy")):
        q = pl[cond]
        threads = q["plan_batch_blas_threads"]
        rows += [
            (f"`plan_batch`, {pl['scenarios']:,} off-grid scenarios ({label})", ms(q["plan_batch"]),
             f"efficient exhaustive 0.1 m: {ms(q['exhaustive_search'])} → **{q['speedup_vs_exhaustive']:.1f}×** "
             f"[{q['speedup_vs_exhaustive_range']['min']:.1f}–{q['speedup_vs_exhaustive_range']['max']:.1f}] faster; "
             f"closed form: {ms(q['closed_form'])} → {q['slowdown_vs_closed_form']:.1f}× slower; "
             f"without its own thread limit, at 1 / 2 BLAS threads: {threads['1']['median_s'] * 1e3:.2f} / {threads['2']['median_s'] * 1e3:.2f} ms",
             f"≥ 20× and ≤ 60×: {ok(q['speedup_vs_exhaustive'] >= 20 and q['slowdown_vs_closed_form'] <= 60)}"),
            (f"single `plan()` ({label})", f"p50 {q['plan_single_us']['p50']:.1f} µs, p99 {q['plan_single_us']['p99']:.1f} µs",
             f"one efficient exhaustive call: p50 {q['exhaustive_single_us']['p50']:.1f} µs → ratio "
             f"{q['single_p50_ratio']:.2f}; closed form p50 {q['closed_form_single_us']['p50']:.2f} µs",
             f"p50 ≤ 3×: {ok(q['single_p50_ratio'] <= 3)}"),
        ]  # fmt: skip
    rows += [
        ("`LaneChange-v0` synthetic, episodes/s", rate(env["synthetic"]), "—",
         f"≥ 10,000: {ok(env['synthetic']['rate_median'] >= 10_000)}"),
        ("`LaneChange-v0` highway `predict`, episodes/s", rate(env["highway_predict"]),
         f"raw `highway-fast-v0` resets: {rate(env['highway_fast_v0_reset'])} → "
         f"**{env['predict_over_highway_fast']:.2f}×**",
         f"≥ 0.75×: {ok(env['predict_over_highway_fast'] >= 0.75)}"),
        ("`LaneChange-v0` highway `simulate`, episodes/s", rate(env["highway_simulate"]),
         f"{env['simulate_over_highway_fast']:.2f}× highway-fast-v0", "report"),
        ("async vector env, 2 workers (synthetic)", f"{vec['synthetic']['async2_eps_per_s']:,.0f} eps/s",
         f"single process {vec['synthetic']['single_eps_per_s']:,.0f} → {vec['synthetic']['scaling']:.2f}×",
         "report"),
        (f"native vector env, synthetic, N = {vec['native']['num_envs']:,}",
         f"{vec['native']['eps_per_s']:,.0f} eps/s [{vec['native']['eps_per_s_min']:,.0f}–{vec['native']['eps_per_s_max']:,.0f}]",
         f"single `LaneChangeEnv` {vec['synthetic']['single_eps_per_s']:,.0f} → **{vec['native']['over_single']:.0f}×**",
         f"≥ 1,000,000 and ≥ 20×: {ok(vec['native']['eps_per_s'] >= 1e6 and vec['native']['over_single'] >= 20)}"),
        ("async vector env, 2 workers (highway)", f"{vec['highway']['async2_eps_per_s']:,.0f} eps/s",
         f"single process {vec['highway']['single_eps_per_s']:,.0f} → {vec['highway']['scaling']:.2f}×",
         "report"),
        ("fresh process: `import planner` + `load_pretrained` + first `plan`",
         f"{st['total_s']['median'] * 1e3:.0f} ms [{st['total_s']['min'] * 1e3:.0f}–{st['total_s']['max'] * 1e3:.0f}] "
         f"(whole process incl. interpreter {st['process_wall_s']['median'] * 1e3:.0f} ms)",
         f"torch imported: {st['torch_imported']}, sklearn imported: {st['sklearn_imported']}",
         f"≤ 0.5 s, neither imported: {ok(st['total_s']['median'] <= 0.5 and not st['torch_imported'] and not st['sklearn_imported'])}"),
        ("peak memory of that process", f"{st['peak_rss_mib']:.0f} MiB (max RSS)", "—", "report"),
    ]  # fmt: skip
    if "training" in r:
        tr = r["training"]
        parts = []
        for name, stages in tr["stages"].items():
            for stage, rep in (stages or {}).items():
                # The planners' stage 1 is Benchmark 1's network, trained once: list it once.
                if stage == "stage1" and name.startswith("planner-"):
                    continue
                label = "stage 1 = " + name if stage == "stage1" and name == "benchmark-1" else (
                    f"{name} {stage.replace('stage', 'stage ')}" if name.startswith("planner-") else name
                )  # fmt: skip
                parts.append(f"{label}: {rep.get('seconds', float('nan')):.0f} s, "
                             f"{rep.get('epochs', '?')} epochs")  # fmt: skip
        rows.append(("training, five models at paper settings", f"{tr['total_s']:.0f} s",
                     "; ".join(parts), f"≤ 600 s: {ok(tr['total_s'] <= 600)}"))  # fmt: skip
    lines = ["| " + " | ".join(rows[0]) + " |", "|---|---|---|---|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows[1:]]
    m = r["machine"]
    lines.append("")
    lines.append(
        f"Machine: {m['cpu_count']} cores, {m['processor']}, {m['platform']}, Python {m['python']}; "
        f"load average before/after: {m['load_avg_before'][0]:.2f}/{m['load_avg_after'][0]:.2f}."
    )
    return "\n".join(lines) + "\n"


def report(result: dict[str, Any], json_path: str | None, markdown_path: str | None) -> int:
    """Print the table and write the JSON (and Markdown) atomically."""
    text = table(result)
    print(text)
    if json_path:
        atomic_write_text(json_path, json.dumps(result, indent=2, default=float) + "\n")
    if markdown_path:
        atomic_write_text(markdown_path, text)
    return 0
