"""The documented results, rendered: every measured number in ``README.md`` and ``docs/`` comes
from a JSON file of ``docs/results/`` through this module.

Two kinds of generated text sit in the Markdown, between HTML comments that GitHub does not
show:

- a **block**, for tables and whole paragraphs::

      <!-- generated: SECTION/BLOCK -->
      ...
      <!-- end generated -->

  whose body is ``BLOCKS[SECTION][BLOCK](results)``;
- a **value**, for a number in a sentence: ``<!--v SECTION PATH FORMAT-->0.628<!--/v-->``.
  ``PATH`` is a dotted path into the section's ``results`` (``^date`` or ``^machine.cpu_model``
  for the file's own provenance), or ``=NAME`` for a derived number, ``FACTS[SECTION][NAME]``.
  ``FORMAT`` is a Python format spec, or one ending in ``P`` (a fraction as ``48.1 %``),
  ``U`` (a Unicode minus, ``−1.662``) or ``date`` (the day of an ISO time).

:func:`render_text` rewrites both from the JSON; ``tests/test_docs_generated.py`` checks that
every page equals its rendering, so a number edited by hand fails there. Pure functions of
the JSON, no measuring: ``benchmarks/report.py`` runs the studies.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"

BLOCK = re.compile(
    r"(?P<open><!-- generated: (?P<section>[\w-]+)/(?P<name>[\w-]+) -->\n)"
    r"(?P<body>.*?)(?P<close><!-- end generated -->)",
    re.DOTALL,
)
VALUE = re.compile(
    r"(?P<open><!--v (?P<section>[\w-]+) (?P<path>[^\s>]+?)(?: (?P<fmt>[^\s>]+?))?-->)"
    r"(?P<body>.*?)(?P<close><!--/v-->)"
)


def pages(root: Path = ROOT) -> list[Path]:
    """The Markdown pages that may hold generated text."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def load(section: str, results_dir: Path = RESULTS) -> dict:
    """The whole file ``docs/results/SECTION.json`` (provenance and ``results``)."""
    path = results_dir / f"{section}.json"
    if not path.is_file():
        raise ValueError(f"section {section!r}: no results file {path}")
    return json.loads(path.read_text(encoding="utf-8"))


# --- formatting ---------------------------------------------------------------------------


def fmt(value, spec: str | None) -> str:
    """``value`` formatted by ``spec`` (see the module docstring)."""
    if value is None:  # not recorded: a file imported from before the report
        return "before the report existed" if spec == "date" else "—"
    if not spec:
        return f"{value:,}" if isinstance(value, int) else str(value)
    if spec == "date":
        return str(value)[:10]
    if spec.endswith("U"):
        return fmt(value, spec[:-1]).replace("-", "−")
    if spec.endswith("P"):
        return f"{100 * value:{spec[:-1]}f} %"
    return format(value, spec)


def pct(x: float | None, digits: int = 1) -> str:
    return fmt(x, f".{digits}P")


def minus(x: float, spec: str = ".3f") -> str:
    return fmt(x, spec + "U")


def _select(rows: list, selector: str, path: str):
    """The one element of ``rows`` whose fields match ``[key=value,...]`` (as strings)."""
    wanted = dict(part.split("=", 1) for part in selector[1:-1].split(","))
    found = [r for r in rows if all(str(r.get(k)) == v for k, v in wanted.items())]
    if len(found) != 1:
        raise ValueError(f"{path}: {selector} matches {len(found)} rows, not one")
    return found[0]


def resolve(doc: dict, path: str):
    """The value at dotted ``path`` of ``doc['results']`` (``^`` prefix: of ``doc``). A
    segment ``[key=value,...]`` picks the one list element with those fields."""
    node = doc if path.startswith("^") else doc["results"]
    for key in path.lstrip("^").split("."):
        if node is None:  # not recorded (a file imported from before the report): shown as —
            return None
        if isinstance(node, list) and key.startswith("["):
            node = _select(node, key, path)
        elif isinstance(node, list):
            node = node[int(key)]
        elif isinstance(node, dict) and key in node:
            node = node[key]
        else:
            raise ValueError(f"{path}: no {key!r}")
    return node


# --- the main study ---------------------------------------------------------------------


def _policies(r: dict) -> dict:
    return r["summary"]["policies"]


PAPER_FIG5 = {  # §IV.D.3, Fig. 5: mean peak a_y (m/s²) and mean duration (s), where given
    "benchmark-1": ("Benchmark 1", 0.88, None),
    "benchmark-2": ("Benchmark 2", 0.54, 8.47),
    "benchmark-3": ("Benchmark 3", 1.44, 6.23),
    "planner-pcomf": ("Planner-Pcomf", 0.66, None),
    "planner-pmobi": ("Planner-Pmobi", 1.33, None),
}


def _policy_table(r: dict, columns: list[tuple[str, Callable[[str, dict], str]]]) -> str:
    """One row per policy of the study's summary, one column per (header, cell function)."""
    lines = ["| policy | " + " | ".join(h for h, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]  # fmt: skip
    for name, s in _policies(r).items():
        lines.append(f"| {name} | " + " | ".join(cell(name, s) for _, cell in columns) + " |")
    return "\n".join(lines) + "\n"


PAPER_AY = {name: f"{ay:.2f}" for name, (_, ay, _) in PAPER_FIG5.items()}
PROFILE = ("profile", lambda n, s: s["profile"])
DURATION = ("mean T (s)", lambda n, s: f"{s['duration']['mean']:.2f}")
PEAK = ("mean peak a_y (m/s²)", lambda n, s: f"{s['peak_lateral_accel']['mean']:.3f}")
REWARD = ("mean reward (oracle)",
          lambda n, s: f"{minus(s['mean_reward'])} ({minus(s['mean_oracle_reward'])})")  # fmt: skip
SX_ERROR = ("mean \\|S_x − S_x*\\| (m)", lambda n, s: f"{s['mean_abs_sx_error']:.2f}")
VIOLATIONS = ("violations > 5 %", lambda n, s: pct(s["own_violation_rate_5pct"]))
P_HEAD = ("P head", lambda n, s: "" if s.get("p_head_rate") is None else pct(s["p_head_rate"]))


def main_headline(r: dict) -> str:
    """The README's table: each policy against its own profile, beside the paper's Fig. 5."""
    paper = ("paper: mean peak a_y", lambda n, s: PAPER_AY.get(n, ""))
    return _policy_table(r, [PROFILE, DURATION, PEAK, paper, REWARD, SX_ERROR, P_HEAD])


def main_table(r: dict) -> str:
    """docs/results.md's table, with the own-limit violations."""
    return _policy_table(r, [PROFILE, DURATION, PEAK, VIOLATIONS, REWARD, SX_ERROR, P_HEAD])


def main_paper(r: dict) -> str:
    """Side by side with the paper's Fig. 5."""
    lines = [
        "| policy | paper mean peak a_y | ours | paper mean duration | ours |",
        "|---|---|---|---|---|",
    ]
    for name, (label, ay, t) in PAPER_FIG5.items():
        s = _policies(r)[name]
        paper_t = "not given" if t is None else f"{t:.2f} s"
        lines.append(
            f"| {label} | {ay:.2f} m/s² | {s['peak_lateral_accel']['mean']:.2f} m/s² | "
            f"{paper_t} | {s['duration']['mean']:.2f} s |"
        )
    return "\n".join(lines) + "\n"


def highway_table(r: dict) -> str:
    collisions = ("collisions", lambda n, s: pct(s["collision_rate"]))
    return _policy_table(r, [DURATION, PEAK, VIOLATIONS, SX_ERROR, collisions, P_HEAD])


def _ratio(r: dict, name: str, profile_oracle: str) -> float:
    s = _policies(r)
    return s[name]["mean_reward"] / s[profile_oracle]["mean_reward"] - 1.0


def _range(values, spec: str = ".2f") -> str:
    lo, hi = min(values), max(values)
    return format(lo, spec) if format(lo, spec) == format(hi, spec) else f"{lo:{spec}}–{hi:{spec}}"


BENCHMARKS = ("benchmark-1", "benchmark-2", "benchmark-3")


def _paper_gap(r: dict) -> str:
    s = _policies(r)
    return _range([abs(s[n]["peak_lateral_accel"]["mean"] - PAPER_FIG5[n][1]) for n in BENCHMARKS])


def _sampling_error(r: dict) -> str:
    s = _policies(r)
    return "≈ " + _range([s[n]["peak_lateral_accel"]["std"] / s[n]["episodes"] ** 0.5
                          for n in BENCHMARKS], ".3f")  # fmt: skip


MAIN_FACTS: dict[str, Callable[[dict], str]] = {
    "paper_gap_ay": _paper_gap,
    "sampling_error": _sampling_error,
    "benchmark_sx_error_range": lambda r: _range(
        [_policies(r)[n]["mean_abs_sx_error"] for n in BENCHMARKS]
    ),
    "sb3_sx_error_range": lambda r: _range(
        [s["mean_abs_sx_error"] for n, s in _policies(r).items() if n.startswith("sb3-")], ".1f"
    ),
    "pcomf_plus_reward_gap": lambda r: pct(_ratio(r, "planner-pcomf-plus", "oracle-comfort")),
    "pmobi_plus_reward_gap": lambda r: pct(_ratio(r, "planner-pmobi-plus", "oracle-mobility"), 2),
    "pcomf_reward_gap": lambda r: pct(_ratio(r, "planner-pcomf", "oracle-comfort"), 0),
    "pmobi_reward_gap": lambda r: pct(_ratio(r, "planner-pmobi", "oracle-mobility"), 0),
    "longest_extra_time": lambda r: (
        f"{_policies(r)['always-longest']['duration']['mean'] - _policies(r)['oracle-comfort']['duration']['mean']:.1f}"  # noqa: E501
    ),
}


# --- study targets ------------------------------------------------------------------------


def targets_table(r: dict) -> str:
    """``study_targets.py``'s table, as it prints it."""
    lines = ["| target | measured | goal | |", "|---|---|---|---|"]
    for t in r["targets"]["targets"]:
        m = t["measured"]
        shown = f"{m:.3f}" if isinstance(m, float) else str(m)
        name = t["target"].replace("|", "\\|")  # a Markdown table cell
        lines.append(f"| {name} | {shown} | {t['goal']} | {'met' if t['met'] else '**missed**'} |")
    return "\n".join(lines) + "\n"


# --- planner targets ----------------------------------------------------------------------


def _personalized(r: dict) -> dict:
    return r["targets"]["personalized"]


def _delta_range(r: dict, part: str) -> str:
    values = [p["delta"][part]["r_B"] for p in _personalized(r).values()]
    return f"{min(values):.1f}–{max(values):.1f}"


PLANNER_FACTS: dict[str, Callable[[dict], str]] = {
    "delta_all": lambda r: _delta_range(r, "all"),
    "delta_outside": lambda r: _delta_range(r, "outside"),
}


# --- RL -----------------------------------------------------------------------------------


def sb3_defaults_table(r: dict) -> str:
    """SB3 with its default hyperparameters, against the 5 m target (mean |S_x − S_x*|)."""
    extra = {row["algo"]: row for row in r["ppo_40k"]["rows"]}
    lines = [
        "| algorithm | steps | training | mean \\|S_x − S_x*\\| | target ≤ 5 m |",
        "|---|---:|---:|---:|---|",
    ]
    for row in r["defaults"]["rows"]:
        verdict = "met" if row["mean_abs_sx_error"] <= 5.0 else "**not met**"
        more = extra.get(row["algo"])
        if more is not None and more["steps"] != row["steps"]:
            verdict += (f" ({more['mean_abs_sx_error']:.2f} m at {more['steps']:,} steps, "
                        f"{more['train_s']:.0f} s)")  # fmt: skip
        lines.append(
            f"| {row['algo'].upper()} | {row['steps']:,} | {row['train_s']:.0f} s | "
            f"{row['mean_abs_sx_error']:.2f} m | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def _native_row(r: dict, n: int = 4096) -> dict:
    return next(
        row for row in r["speed"]["rows"] if row["backend"] == "native" and row["num_envs"] == n
    )


def _adapter_slowdown(r: dict) -> str:
    rows = r["speed"]["rows"]
    sb3 = next(x for x in rows if x["backend"] == "sb3-native")
    native = next(x for x in rows if x["backend"] == "native" and x["num_envs"] == sb3["num_envs"])
    return f"{native['eps_per_s'] / sb3['eps_per_s']:.0f}"


VECTOR_FACTS: dict[str, Callable[[dict], str]] = {
    "adapter_slowdown": _adapter_slowdown,
    "millions": lambda r: f"{_native_row(r)['eps_per_s'] / 1e6:.1f} million",
}


def sb3_defaults_full(r: dict) -> str:
    """docs/rl.md's table: every default-hyperparameter run, with rewards."""
    lines = [
        "| algorithm | steps | training (s) | mean \\|S_x − S_x*\\| (m) | mean reward (oracle) | ≤ 5 m |",
        "|---|---:|---:|---:|---|---|",
    ]
    rows = [*r["defaults"]["rows"], *r["ppo_40k"]["rows"]]
    for i, row in enumerate(rows):
        verdict = ("met" if row["mean_abs_sx_error"] <= 5.0 else "**not met**") if i < len(
            r["defaults"]["rows"]) else "(twice the budget)"  # fmt: skip
        lines.append(
            f"| {row['algo'].upper()} | {row['steps']:,} | {row['train_s']:.1f} | "
            f"{row['mean_abs_sx_error']:.2f} | {minus(row['mean_reward'])} "
            f"({minus(row['oracle_mean_reward'])}) | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def _curve(r: dict) -> list[dict]:
    return r["ppo_40k"]["rows"][0]["curve"]


SB3_DEFAULTS_FACTS: dict[str, Callable[[dict], str]] = {
    "curve_errors": lambda r: (
        ", ".join(f"{c['mean_abs_sx_error']:.2f}" for c in _curve(r)[:-1])
        + f" and {_curve(r)[-1]['mean_abs_sx_error']:.2f}"
    ),
    "curve_steps": lambda r: (
        ", ".join(f"{c['steps']:,}" for c in _curve(r)[:-1]) + f" and {_curve(r)[-1]['steps']:,}"
    ),
}


def sb3_agents_table(r: dict) -> str:
    return _renderer_module("sb3_report").markdown(r["agents"])


def _sb3_study(study: str) -> Callable[[dict], str]:
    def render(r: dict) -> str:
        rows = [x for x in r["rows"] if x["study"] == study]
        seeds = sorted({x["seed"] for x in rows})
        steps = sorted({x["timesteps"] for x in rows})
        head = f"**Study** `{study}` ({', '.join(f'{n}' for n in steps)} steps, seeds {seeds})\n\n"
        return head + _renderer_module("compare_sb3").markdown(rows)

    return render


def _errors(r: dict, study: str, variant: str) -> dict:
    return {(x["profile"], x["seed"]): x["mean_abs_sx_error"] for x in r["rows"]
            if x["study"] == study and x["variant"] == variant}  # fmt: skip


def _sac_over_td3(r: dict) -> str:
    ratios = []
    for study in ("main", "seeds"):
        td3 = _errors(r, study, "algo=td3, obs_norm=bounds")
        sac = _errors(r, study, "algo=sac, obs_norm=bounds")
        ratios += [sac[k] / td3[k] for k in td3 if k in sac]
    return _range(ratios, ".1f")


def _budget(r: dict, variant: str) -> list[dict]:
    return [x for x in r["rows"] if x["study"] == "budget" and x["variant"] == variant]


def _ppo_over_td3_budget(r: dict) -> str:
    ppo = {(x["profile"], x["seed"]): x["mean_abs_sx_error"]
           for x in _budget(r, "algo=ppo, timesteps=100000")}  # fmt: skip
    td3 = {(x["profile"], x["seed"]): x["mean_abs_sx_error"]
           for x in _budget(r, "algo=td3, timesteps=50000")}  # fmt: skip
    return _range([ppo[k] / td3[k] for k in ppo if k in td3], ".1f")


def _mean_time(r: dict, variant: str) -> str:
    rows = _budget(r, variant)
    return f"{sum(x['train_time_s'] for x in rows) / len(rows):.0f}"


SB3_COMPARISON_FACTS: dict[str, Callable[[dict], str]] = {
    "sac_over_td3": _sac_over_td3,
    "ppo_over_td3_budget": _ppo_over_td3_budget,
    "ppo_100k_seconds": lambda r: _mean_time(r, "algo=ppo, timesteps=100000"),
    "td3_50k_seconds": lambda r: _mean_time(r, "algo=td3, timesteps=50000"),
}


# --- speed --------------------------------------------------------------------------------


def perf_headline(r: dict) -> str:
    """The README's speed table: each figure against its reference in the same run."""
    pl, st = r["perf"]["planning"], r["perf"]["startup"]
    q, b = pl["quiet"], pl["busy"]
    ok = lambda cond: "met" if cond else "**missed**"  # noqa: E731

    def batch(x: dict) -> str:
        return (f"{x['speedup_vs_exhaustive']:.1f}× faster ({x['plan_batch']['median_s'] * 1e3:.2f} "
                f"vs {x['exhaustive_search']['median_s'] * 1e3:.0f} ms)")  # fmt: skip

    def single(x: dict) -> str:
        return (f"{x['single_p50_ratio']:.2f}× ({x['plan_single_us']['p50']:.0f} vs "
                f"{x['exhaustive_single_us']['p50']:.0f} µs)")  # fmt: skip

    both = (q, b)
    lines = [
        "| figure | quiet | other core busy | target |",
        "|---|---:|---:|---|",
        f"| `plan_batch` vs the efficient exhaustive search at 0.1 m | {batch(q)} | {batch(b)} | "
        f"≥ 20×: {ok(all(x['speedup_vs_exhaustive'] >= 20 for x in both))} |",
        f"| `plan_batch` vs the closed form | {q['slowdown_vs_closed_form']:.1f}× slower | "
        f"{b['slowdown_vs_closed_form']:.1f}× slower | "
        f"≤ 60×: {ok(all(x['slowdown_vs_closed_form'] <= 60 for x in both))} |",
        f"| one `plan()` vs one efficient search call (p50) | {single(q)} | {single(b)} | "
        f"≤ 3×: {ok(all(x['single_p50_ratio'] <= 3 for x in both))} |",
        f"| fresh process: import, load, first `plan` | {st['total_s']['median'] * 1e3:.0f} ms, "
        f"{'no' if not (st['torch_imported'] or st['sklearn_imported']) else 'with'} torch or "
        f"scikit-learn | | ≤ 0.5 s: {ok(st['total_s']['median'] <= 0.5)} |",
    ]
    return "\n".join(lines) + "\n"


def perf_full(r: dict) -> str:
    """The harness's own table (``lc-planner perf``), from its JSON."""
    from planner.perf.report import table

    return table(r["perf"])


def _harness_native_steps(r: dict) -> str:
    # planner/perf/harness.py's measure_vector times the native env in runs of a quarter of
    # --vector-steps (at least 10), as it did when the committed perf.json was measured.
    return f"{max(r['perf']['args']['vector_steps'] // 4, 10):,}"


PERF_FACTS: dict[str, Callable[[dict], str]] = {
    "native_millions": lambda r: f"{r['perf']['vector']['native']['eps_per_s'] / 1e6:.1f} million",
    "native_steps": _harness_native_steps,
}
"""The harness's native-vector-env row, as the pages that set it beside
``vector_env_speed``'s (a separate run) cite it."""


def vector_table(r: dict) -> str:
    single = r["speed"]["single"]["eps_per_s"]
    lines = [f"| back end | N | episodes/s: median [min–max] | × single env ({single:,.0f}/s) |",
             "|---|---:|---:|---:|"]  # fmt: skip
    for row in r["speed"]["rows"]:
        backend = "SB3 adapter (native)" if row["backend"] == "sb3-native" else row["backend"]
        rate = f"{row['eps_per_s']:,.0f}"
        x = f"{row['x_single']:.1f}"
        if row["backend"] == "native" and row["num_envs"] == 4096:
            rate, x = f"**{rate}**", f"**{x}**"
        lines.append(f"| {backend} | {row['num_envs']:,} | {rate} [{row['min']:,.0f}–"
                     f"{row['max']:,.0f}] | {x} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def scaling_highway(r: dict) -> str:
    h = r["scaling"]["highway"]
    n = r["scaling"]["args"]["highway_episodes"]
    ok = lambda cond: "met" if cond else "**missed**"  # noqa: E731
    return "\n".join([
        "| run | time | speed-up | target |",
        "|---|---:|---:|---|",
        f"| highway traffic, {n:,} episodes, `--workers 1` | {h['workers_1']['seconds']:.1f} s | 1.00× | |",
        f"| the same, `--workers 2` | {h['workers_2']['seconds']:.1f} s | **{h['workers_2']['speedup']:.2f}×** | "
        f"≥ 1.6×: {ok(h['workers_2']['speedup'] >= 1.6)} |",
        f"| the same, `--ray --workers 2` (a new local instance, its start included) | "
        f"{h['ray_2']['seconds']:.1f} s | **{h['ray_2']['speedup']:.2f}×** | ≥ 1.4×: {ok(h['ray_2']['speedup'] >= 1.4)} |",
    ]) + "\n"  # fmt: skip


def scaling_synthetic(r: dict) -> str:
    sc = r["scaling"]
    n = sc["args"]["synthetic_episodes"]
    lines = [f"| synthetic traffic, {n:,} episodes × every policy, one process | time | "
             "peak memory | records |", "|---|---:|---:|---:|"]  # fmt: skip
    for key, label, file in (("synthetic", "`--records csv` (default)", "episodes.csv"),
                             ("synthetic_parquet", "`--records parquet`", "episodes.parquet")):  # fmt: skip
        if key in sc:
            x = sc[key]
            lines.append(f"| {label} | {x['seconds']:.1f} s | **{x['peak_rss_mib']:.0f} MiB** | "
                         f"`{file}` {x['records_bytes'] / 2**30:.2f} GiB |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _parquet_gain(r: dict, key: str) -> str:
    sc = r["scaling"]
    return f"{sc['synthetic'][key] / sc['synthetic_parquet'][key]:.2f}"


def _memory_peak_range(r: dict) -> str:
    return _range([row["peak_mib"] for row in r["memory"]["rows"]], ".0f")


MEMORY_FACTS: dict[str, Callable[[dict], str]] = {"peak_range": _memory_peak_range}
RECORD_MEMORY_FACTS: dict[str, Callable[[dict], str]] = {
    "file_mib": lambda r: f"{r['memory']['file_bytes'] / 2**20:.0f}",
}


def memory_table(r: dict) -> str:
    lines = ["| planner | rows | peak extra MiB | bytes per row |", "|---|---:|---:|---:|"]
    for row in r["memory"]["rows"]:
        lines.append(f"| `{row['model']}` | {row['rows']:,} | {row['peak_mib']:.0f} | "
                     f"{row['bytes_per_row']:.1f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _spread(r: dict, key: str) -> dict:
    return r["spread"]["summary"][key]


def _spread_range(r: dict, key: str, spec: str = ".1f") -> str:
    x = _spread(r, key)
    return f"{x['min']:{spec}}–{x['max']:{spec}}"


SPREAD_FACTS: dict[str, Callable[[dict], str]] = {
    **{
        f"{k.replace('/', '_')}_range": (lambda key: lambda r: _spread_range(r, key))(k)
        for k in (
            "speedup_vs_exhaustive/quiet",
            "speedup_vs_exhaustive/busy",
            "slowdown_vs_closed_form/quiet",
            "slowdown_vs_closed_form/busy",
        )
    },
    "single_p50_ratio_range": lambda r: (
        f"{min(_spread(r, k)['min'] for k in ('single_p50_ratio/quiet', 'single_p50_ratio/busy')):.2f}–"
        f"{max(_spread(r, k)['max'] for k in ('single_p50_ratio/quiet', 'single_p50_ratio/busy')):.2f}"
    ),
    "met_quiet": lambda r: f"{_spread(r, 'speedup_vs_exhaustive/quiet')['met']}",
    "met_busy": lambda r: f"{_spread(r, 'speedup_vs_exhaustive/busy')['met']}",
    "speedup_range": lambda r: (
        f"{min(_spread(r, k)['min'] for k in ('speedup_vs_exhaustive/quiet', 'speedup_vs_exhaustive/busy')):.1f}–"  # noqa: E501
        f"{max(_spread(r, k)['max'] for k in ('speedup_vs_exhaustive/quiet', 'speedup_vs_exhaustive/busy')):.1f}"  # noqa: E501
    ),
    "met_total": lambda r: str(
        sum(
            _spread(r, k)["met"]
            for k in ("speedup_vs_exhaustive/quiet", "speedup_vs_exhaustive/busy")
        )
    ),
    "runs_total": lambda r: str(2 * len(r["spread"]["runs"])),
    "runs": lambda r: str(len(r["spread"]["runs"])),
}


# --- personalization ----------------------------------------------------------------------

INNER = "inner (85-115 km/h)"
NO_DATA = "no data (20-50)"
README_HEADS = (("physics", "density-ratio", "**physics, density-ratio (default)**"),
                ("residual", "density-ratio", "residual, density-ratio"),
                ("linear", "density-ratio", "linear, density-ratio"),
                ("linear", "error-winner", "linear, error-winner (the paper's)"))  # fmt: skip


def _grid_row(r: dict, driver: str, head: str, gate: str, n: int) -> dict | None:
    return next((e for e in r["grid"]["table"] if (e["driver"], e["head"], e["gate"], e["records"])
                 == (driver, head, gate, n)), None)  # fmt: skip


def personalize_headline(r: dict) -> str:
    """RMSE against the fixed driver's rule inside the data, by P head, gate and records."""
    sizes = sorted({e["records"] for e in r["grid"]["table"] if e["driver"] == "fixed"})
    lines = ["| P head, gate | " + " | ".join(f"{n:,} records" if i == 0 else f"{n:,}"
                                             for i, n in enumerate(sizes)) + " |",
             "|---|" + "---:|" * len(sizes)]  # fmt: skip
    for head, gate, label in README_HEADS:
        cells = []
        for n in sizes:
            e = _grid_row(r, "fixed", head, gate, n)
            cell = "" if e is None else f"{e[INNER]['rmse_vs_rule']:.2f} m"
            cells.append(f"**{cell}**" if label.startswith("**") and cell else cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _kept_b_range(r: dict, head: str, gate: str) -> str:
    shares = [e[NO_DATA]["same_as_b"] for e in r["grid"]["table"]
              if (e["driver"], e["head"], e["gate"]) == ("fixed", head, gate)]  # fmt: skip
    lo, hi = min(shares), max(shares)
    return pct(lo, 0) if lo == hi else f"{100 * lo:.0f}–{100 * hi:.0f} %"


def _target(r: dict, driver: str, n: int, metric: str) -> dict:
    return next(t for t in r["grid"]["targets"]
                if (t["driver"], t["records"], t["metric"]) == (driver, n, metric))  # fmt: skip


BETWEEN = "between (50-80)"
HEADS = ("physics", "residual", "linear")
GATES = ("density-ratio", "error-winner")


def personalize_full(r: dict) -> str:
    """RMSE against each driver's rule inside the data, every head and gate, by records."""
    table = r["grid"]["table"]
    sizes = sorted({e["records"] for e in table})
    lines = ["| driver | P head | gate | " + " | ".join(f"{n:,} records" for n in sizes) + " |",
             "|---|---|---|" + "---:|" * len(sizes)]  # fmt: skip
    for driver in dict.fromkeys(e["driver"] for e in table):
        for gate in GATES:
            for head in HEADS:
                default = (head, gate) == ("physics", "density-ratio")
                b = (lambda x: f"**{x}**") if default else (lambda x: x)
                cells = []
                for n in sizes:
                    e = _grid_row(r, driver, head, gate, n)
                    cells.append("" if e is None else b(f"{e[INNER]['rmse_vs_rule']:.2f} m"))
                lines.append(f"| {driver} | {b(head)} | {b(gate)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def personalize_no_data(r: dict, n: int = 300) -> str:
    """Where there is no data: the share of outputs equal to the base's B head, by gate and
    head, at ``n`` records (the fixed driver)."""
    lines = ["| gate | " + " | ".join(HEADS) + " |", "|---|" + "---:|" * len(HEADS)]
    for gate in GATES:
        cells = []
        for head in HEADS:
            e = _grid_row(r, "fixed", head, gate, n)
            cells.append("" if e is None else pct(e[NO_DATA]["same_as_b"]))
        label = (
            gate if gate == "density-ratio" else f"{gate} (labels from the records, the paper's)"
        )
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def personalize_bands(r: dict) -> str:
    """The defaults by speed band, 300 records of the fixed driver, against the base's B head."""
    e = _grid_row(r, "fixed", "physics", "density-ratio", 300)
    labels = {INNER: "85–115 km/h (inside the data)", BETWEEN: "50–80 km/h (below the data)",
              NO_DATA: "20–50 km/h (no data)"}  # fmt: skip
    lines = ["| speed band | RMSE vs rule: personalized | B head | P head used | "
             "output = B head (0.5 m) |", "|---|---:|---:|---:|---:|"]  # fmt: skip
    for band, label in labels.items():
        x = e[band]
        lines.append(f"| {label} | {x['rmse_vs_rule']:.2f} m | {x['b_rmse_vs_rule']:.2f} m | "
                     f"{pct(x['p_share'])} | {pct(x['same_as_b'])} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def personalize_targets(r: dict) -> str:
    """The personalization targets of the defaults, as one sentence per target."""
    lines = []
    for t in r["grid"]["targets"]:
        value = (f"{t['mean']:.2f} m ({t['worst_seed']:.2f} m)" if t["metric"] == "rmse_vs_rule"
                 else f"{pct(t['mean'])} ({pct(t['worst_seed'])})")  # fmt: skip
        what = ("RMSE against the rule" if t["metric"] == "rmse_vs_rule"
                else "share of outputs equal to the B head within 0.5 m")  # fmt: skip
        lines.append(
            f"- `{t['driver']}` driver, {t['records']} records, {t['band']}: {what} "
            f"**{value}**, target {t['target']}: {'met' if t['met'] else '**missed**'}"
        )
    return "\n".join(lines) + "\n"


def _runs(r: dict, **match) -> list[dict]:
    return [x for x in r["grid"]["runs"] if all(x[k] == v for k, v in match.items())]


PERSONALIZE_FACTS: dict[str, Callable[[dict], str]] = {
    "b_head_alone": lambda r: (
        f"{_grid_row(r, 'fixed', 'physics', 'density-ratio', 300)[INNER]['b_rmse_vs_rule']:.0f}"
    ),
    "ew_residual_30_worst": lambda r: pct(
        _grid_row(r, "fixed", "residual", "error-winner", 30)[NO_DATA]["same_as_b_min"]
    ),
    "ew_tau_range_30": lambda r: _range(
        [x["tau"] for x in _runs(r, records=30, gate="error-winner")]
    ),
    "default_kept_b": lambda r: _kept_b_range(r, "physics", "density-ratio"),
    "paper_kept_b": lambda r: _kept_b_range(r, "linear", "error-winner"),
    "falling_300": lambda r: f"{_target(r, 'falling', 300, 'rmse_vs_rule')['mean']:.2f}",
}


SCALING_FACTS: dict[str, Callable[[dict], str]] = {
    "parquet_faster": lambda r: _parquet_gain(r, "seconds"),
    "parquet_smaller": lambda r: _parquet_gain(r, "records_bytes"),
    "identical": lambda r: (
        "byte-identical" if all(r["scaling"]["identical"].values()) else "**differing**"
    ),
}


def _comfort_over_optimum(r: dict) -> str:
    rows = r["peer"]["traffic"]["synthetic"]["paired"]["commonroad-reactive-comfort"]
    peer = next(x for x in rows if x["policy"] == "commonroad-reactive-comfort")
    best = next(x for x in rows if (x["policy"], x["family"]) == ("oracle-comfort", "quintic"))
    return pct(peer["duration"] / best["duration"] - 1.0)


PEER_FACTS: dict[str, Callable[[dict], str]] = {
    "minutes": lambda r: (
        f"{sum(sum(t['wall_seconds'].values()) for t in r['peer']['traffic'].values()) / 60:.0f}"
    ),  # noqa: E501
    "comfort_over_optimum": _comfort_over_optimum,
    "seconds_per_plan": lambda r: "–".join(
        f"{t['reactive_seconds_per_plan']:.1f}"
        for t in sorted(r["peer"]["traffic"].values(), key=lambda t: t["reactive_seconds_per_plan"])
    ),
}


# --- artifacts ----------------------------------------------------------------------------


def artifacts_table(r: dict) -> str:
    """Every shipped artifact's recorded provenance."""
    lines = ["| model | recorded command | torch threads | trained on | weights sha256 |",
             "|---|---|---|---|---|"]  # fmt: skip
    for a in r["artifacts"]["artifacts"]:
        p = a["provenance"] or {}
        cpu = (p.get("machine") or {}).get("cpu_model", "not recorded")
        versions = p.get("versions") or {}
        lines.append(
            f"| {a['name']} | `{p.get('command', 'not recorded')}` | "
            f"{(p.get('threads') or {}).get('torch', '—')} | {cpu}, torch {versions.get('torch', '—')} | "
            f"`{a['sha256'][:12]}…` |"
        )
    return "\n".join(lines) + "\n"


def retrained_table(r: dict) -> str:
    """Shipped artifacts retrained by their own recorded command, on the report's machine."""
    lines = ["| model | retrained in | weights | same CPU model as the shipped run |",
             "|---|---:|---|---|"]  # fmt: skip
    for row in r["artifacts"]["retrained"]:
        same = "**byte-identical**" if row["identical"] else "**different**"
        lines.append(f"| {row['name']} | {row['seconds']:.0f} s | {same} | "
                     f"{'yes' if row['same_cpu_model'] else 'no'} |")  # fmt: skip
    return "\n".join(lines) + "\n"


# --- the planner page ---------------------------------------------------------------------

DATASET_HOW = {
    "baseline": "grid: 20–120 km/h step 5 × every pair 5 m ≤ S_x,min < S_x,max ≤ 250 m step 5",
    "comfort": "Latin hypercube (`scipy.stats.qmc`) + Beta marginals",
    "mobility": "Latin hypercube + Beta marginals",
}
G = {"baseline": "0.12 g", "comfort": "0.03 g", "mobility": "0.30 g"}


def datasets_table(r: dict) -> str:
    lines = ["| profile | a_lim | how | rows (default) | feasible |", "|---|---|---|---|---|"]
    for row in r["datasets"]["rows"]:
        p = row["profile"]
        lines.append(f"| `{p}` | {G[p]} | {DATASET_HOW[p]} | {row['rows']:,} | "
                     f"{pct(row['feasible'])} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def gate_variants_table(r: dict) -> str:
    shipped = {"planner-pcomf": "literal", "planner-pmobi": "literal",
               "planner-pcomf-plus": "error-weighted", "planner-pmobi-plus": "error-weighted"}  # fmt: skip
    label = {"literal": "literal", "both-sets": "both sets (0.1)", "error-weighted":
             "error-weighted", "balanced": "balanced", "density-ratio": "density-ratio"}  # fmt: skip
    lines = [
        "| planner | gate | τ | mean peak a_y (m/s²) | mean \\|S_x − S_x*\\| (m) | "
        "reward gap to own oracle | P share | representative case S_x (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in r["variants"]["rows"]:
        name = label[row["variant"]]
        if shipped.get(row["planner"]) == row["variant"]:
            name = f"**{name} (shipped)**"
        gap = row["reward_gap"]
        lines.append(
            f"| {row['planner']} | {name} | {row['tau']:.2f} | {row['peak_lateral_accel']:.3f} | "
            f"{row['mean_abs_sx_error']:.2f} | {pct(gap, 1 if gap >= 0.01 else 2)} | "
            f"{pct(row['p_share'])} | {row['representative_sx']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def shipped_planners_table(r: dict) -> str:
    """The shipped planners' recorded metrics (``lc-planner train``'s table)."""
    lines = ["| model | head | data | val RMSE m | val MAE m | test RMSE m | test MAE m | epochs | "
             "time s | τ |", "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    stage1_shown = False
    for row in r["artifacts"]["planners"]:
        model, head = row["model"], row["head"]
        if head == "B":  # every gated planner shares stage 1: shown once
            if stage1_shown:
                continue
            stage1_shown, model, head = True, "every gated planner", "B (stage 1)"
        elif head == "P":
            kind = "residual" if model.endswith("-plus") else "linear"
            head = f"P ({kind})"
        val, test = row["val"], row["test"] or {}
        epochs = "" if row["epochs"] is None else str(row["epochs"])
        secs = "" if row["seconds"] is None else f"{row['seconds']:.1f}"
        tau = "" if row["tau"] is None else f"{row['tau']:.2f}"
        lines.append(
            f"| {model} | {head} | {row['data']} | {val['rmse']:.3f} | {val['mae']:.3f} | "
            f"{fmt(test.get('rmse'), '.3f')} | {fmt(test.get('mae'), '.3f')} | {epochs} | "
            f"{secs} | {tau} |"
        )
    return "\n".join(lines) + "\n"


def planner_targets_report(r: dict) -> str:
    text = _renderer_module("planner_targets").report(r["targets"], None)
    return text.split("\n", 2)[2] + "\n"  # without the models directory (a local path)


def _quintic(r: dict, model: str, trained: str, scored: str) -> dict:
    return next(x for x in r["benchmarks"]["rows"]
                if (x["model"], x["trained_on"], x["scored_against"]) == (model, trained, scored))  # fmt: skip


def _quintic_list(
    r: dict, trained: str, key: str, spec: str, scale: float = 1.0, minus_one: bool = False
) -> str:
    values = []
    for n in BENCHMARKS:
        x = _quintic(r, n, trained, "quintic")[key]
        values.append(format(((x - 1.0) if minus_one else x) * scale, spec))
    return ", ".join(values[:-1]) + " and " + values[-1]


QUINTIC_FACTS: dict[str, Callable[[dict], str]] = {
    "cubic_error": lambda r: _quintic_list(r, "cubic", "mean_abs_sx_error", ".3f"),
    "quintic_error": lambda r: _quintic_list(r, "quintic", "mean_abs_sx_error", ".3f"),
    "cubic_longer": lambda r: _quintic_list(
        r, "cubic", "mean_duration_over_optimum", ".2f", 100.0, minus_one=True
    ),
}

# --- the environment page -----------------------------------------------------------------


def scenarios_table(r: dict) -> str:
    """The scenario sources side by side (``scenario_summary.py``)."""
    src = r["scenarios"]["sources"]
    names = list(src)
    n = r["scenarios"]["args"]["n"]
    seed = r["scenarios"]["args"]["seed"]

    def cells(f) -> str:
        return " | ".join(f(src[t]) for t in names)

    def trio(xs, spec=".1f") -> str:
        return " / ".join(format(x, spec) for x in xs)

    bands = " / ".join(
        f"{lo}–{hi}" for lo, hi in zip((20, 40, 60, 80, 100), (40, 60, 80, 100, 120))
    )
    rows = [
        f"| {n:,} scenarios, seeds {seed}–{seed + n - 1} | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
        "| rejected draws per scenario | " + cells(lambda x: f"{x['rejected_per_scenario']:.2f}") + " |",
        "| V_s, km/h: p5 / median / p95 | " + cells(lambda x: trio(x["speed_kmh_p5_p50_p95"])) + " |",
        "| S_x,min, m: p25 / median / p75 | " + cells(lambda x: trio(x["sx_min_quartiles"])) + " |",
        "| S_x,max, m: p25 / median / p75 | " + cells(lambda x: trio(x["sx_max_quartiles"])) + " |",
        "| range width, m: median | " + cells(lambda x: f"{x['width_median']:.1f}") + " |",
        "| S_x,min = 5 m / S_x,max = 250 m | "
        + cells(lambda x: f"{pct(x['at_sx_min_bound'])} / {pct(x['at_sx_max_bound'])}") + " |",
        "| limit unreachable (S_x* = S_x,max): comfort / baseline / mobility | "
        + cells(lambda x: " / ".join(pct(x["unreachable"][p]) for p in ("comfort", "baseline", "mobility")))
        + " |",
        f"| scenarios with V_s in {bands} km/h | "
        + cells(lambda x: " / ".join(str(c) for c in x["speed_band_counts"])) + " |",
    ]  # fmt: skip
    return "\n".join(rows) + "\n"


def _source(r: dict, name: str) -> dict:
    return r["scenarios"]["sources"][name]


SCENARIO_FACTS: dict[str, Callable[[dict], str]] = {
    "highway_interior_min": lambda r: " / ".join(
        f"{x:.0f}" for x in _source(r, "highway")["interior_sx_min_quartiles"]
    ),
    "highway_interior_max": lambda r: " / ".join(
        f"{x:.0f}" for x in _source(r, "highway")["interior_sx_max_quartiles"]
    ),
}


def closed_loop_table(r: dict) -> str:
    lines = ["| safety_check | action | collisions | min gap p1 / p50 (m) | min gap < 2 m |",
             "|---|---|---|---|---|"]  # fmt: skip
    names = {-1.0: "−1 (S_x,min)", 0.0: "0", 1.0: "+1 (S_x,max)"}
    for row in r["closed_loop"]["rows"]:
        lines.append(
            f"| {row['safety_check']} | {names[row['action']]} | {row['collisions']} / "
            f"{row['episodes']} | {minus(row['min_gap_p1'], '.2f')} / {minus(row['min_gap_p50'], '.2f')} | "
            f"{row['below_2m']} |"
        )
    return "\n".join(lines) + "\n"


# --- the registry -------------------------------------------------------------------------


def load_script(name: str) -> ModuleType:
    """A research script of ``benchmarks/research/`` as a module (they are files, not a
    package), for the renderers some of them define."""
    path = ROOT / "benchmarks" / "research" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"research_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # first: dataclasses look the module up by name
    spec.loader.exec_module(module)
    return module


@functools.cache
def _renderer_module(name: str) -> ModuleType:
    """A research script whose renderer a block uses, loaded once per process."""
    return load_script(name)


def _peer_table(r: dict) -> str:
    return _renderer_module("peer_comparison").table(r["peer"])


def _realism_table(r: dict) -> str:
    return _renderer_module("realism").table(r["realism"]["results"])


def _peer_control_table(r: dict) -> str:
    return _renderer_module("peer_control").table(r["peer_control"]["results"])


def _tracking_table(r: dict) -> str:
    return _renderer_module("tracking_targets").table(r["targets"]["results"])


def _driven_optimum_table(r: dict) -> str:
    return _renderer_module("driven_optimum").table(r["optimum"]["results"])


def _driven_planners_table(r: dict) -> str:
    return _renderer_module("driven_planners").table(r["planners"]["results"])


def _driven_training_table(r: dict) -> str:
    from planner.training.summary import table

    return "```\n" + table(r["planners"]["results"]["training"]) + "\n```\n"


def _profile(r: dict, name: str) -> dict:
    """The driven_planners results of profile ``name``."""
    return next(p for p in r["planners"]["results"]["profiles"] if p["profile"] == name)


def _driven_margins(r: dict) -> list[tuple[float, str]]:
    """(points by which each driven twin is above the limit + 5 % less often than today's
    planner of its name, that name), smallest first."""
    out = []
    for p in r["planners"]["results"]["profiles"]:
        by = {row["policy"]: row for row in p["rows"]}
        for name, row in by.items():
            twin = name.removesuffix("-driven")
            if twin != name and twin in by:
                out.append((100 * (by[twin]["exceeds_rate"] - row["exceeds_rate"]), twin))
    return sorted(out)


DRIVEN_PLANNERS_FACTS: dict[str, Callable[[dict], str]] = {
    "margin_min": lambda r: "{:.1f} points ({})".format(*_driven_margins(r)[0]),
    "margin_max": lambda r: "{:.1f} ({})".format(*_driven_margins(r)[-1]),
    # The comfort dataset's rows in the lowest speed band, of all its rows.
    "comfort_low_rows": lambda r: "{:,} of its {:,}".format(
        (rows := _profile(r, "comfort")["dataset_rows_by_band"])[0], sum(rows)
    ),
}


def _driven_study_table(r: dict) -> str:
    return _renderer_module("driven_study").table(r["driven"]["results"])


BLOCKS: dict[str, dict[str, Callable[[dict], str]]] = {
    "main_study": {"headline": main_headline, "table": main_table, "paper": main_paper},
    "highway_study": {"table": highway_table},
    "study_targets": {"table": targets_table},
    "peer_comparison": {"table": _peer_table},
    "sb3_defaults": {"table": sb3_defaults_table, "full": sb3_defaults_full},
    "sb3_agents": {"table": sb3_agents_table},
    "sb3_comparison": {study: _sb3_study(study) for study in ("main", "seeds", "budget")},
    "perf": {"headline": perf_headline, "full": perf_full},
    "vector_env_speed": {"table": vector_table},
    "study_scaling": {"highway": scaling_highway, "synthetic": scaling_synthetic},
    "plan_batch_memory": {"table": memory_table},
    "personalize_records": {
        "headline": personalize_headline,
        "full": personalize_full,
        "no_data": personalize_no_data,
        "bands": personalize_bands,
        "targets": personalize_targets,
    },
    "personalize_example": {"output": lambda r: "```\n" + r["stdout"]["personalize"] + "```\n"},
    "artifact_provenance": {
        "artifacts": artifacts_table,
        "retrained": retrained_table,
        "planners": shipped_planners_table,
    },
    "datasets": {"table": datasets_table},
    "gate_variants": {"table": gate_variants_table},
    "planner_targets": {"report": planner_targets_report},
    "scenarios": {"table": scenarios_table},
    "closed_loop": {"table": closed_loop_table},
    "realism": {"table": _realism_table},
    "peer_control": {"table": _peer_control_table},
    "tracking_targets": {"table": _tracking_table},
    "driven_study": {"table": _driven_study_table},
    "driven_optimum": {"table": _driven_optimum_table},
    "tracked_datasets": {
        "output": lambda r: "".join(
            f"`--workers {w}`:\n\n```\n{r['stdout'][f'workers_{w}']}```\n\n" for w in (1, 2)
        )
    },
    "driven_planners": {
        "table": _driven_planners_table,
        "train": _driven_training_table,
    },
}
"""Section → block name → the function making the block from the section's ``results``."""

FACTS: dict[str, dict[str, Callable[[dict], str]]] = {
    "main_study": MAIN_FACTS,
    "planner_targets": PLANNER_FACTS,
    "vector_env_speed": VECTOR_FACTS,
    "perf": PERF_FACTS,
    "planning_spread": SPREAD_FACTS,
    "personalize_records": PERSONALIZE_FACTS,
    "study_scaling": SCALING_FACTS,
    "peer_comparison": PEER_FACTS,
    "quintic_benchmarks": QUINTIC_FACTS,
    "sb3_defaults": SB3_DEFAULTS_FACTS,
    "sb3_comparison": SB3_COMPARISON_FACTS,
    "plan_batch_memory": MEMORY_FACTS,
    "record_reading_memory": RECORD_MEMORY_FACTS,
    "scenarios": SCENARIO_FACTS,
    "driven_planners": DRIVEN_PLANNERS_FACTS,
}
"""Section → name → a derived number of the section's ``results``, formatted."""


# --- rendering a page ---------------------------------------------------------------------


class Results:
    """The results files, each read once; a section missing from ``results_dir`` is read from
    ``fallback`` when one is given."""

    def __init__(self, results_dir: Path = RESULTS, fallback: Path | None = None) -> None:
        self.dir = results_dir
        self.fallback = fallback
        self._docs: dict[str, dict] = {}

    def __getitem__(self, section: str) -> dict:
        if section not in self._docs:
            here = self.dir / f"{section}.json"
            use = self.dir if here.is_file() or self.fallback is None else self.fallback
            self._docs[section] = load(section, use)
        return self._docs[section]


def _limits_table() -> str:
    from planner.limits import markdown_table

    return markdown_table()


def _bounds_table() -> str:
    from planner.limits import physical_table

    return physical_table()


CODE = "code"
"""The section of blocks made from the code itself, not from a results file."""

CODE_BLOCKS: dict[str, Callable[[], str]] = {"limits": _limits_table, "bounds": _bounds_table}
"""Name → the function making a block of the ``code`` section (no measurement in it)."""


def render_block(results: Results, section: str, name: str) -> str:
    if section == CODE:
        if name not in CODE_BLOCKS:
            raise ValueError(f"generated block {section}/{name}: no such renderer")
        return CODE_BLOCKS[name]()
    if name not in BLOCKS.get(section, {}):
        raise ValueError(f"generated block {section}/{name}: no such renderer")
    return BLOCKS[section][name](results[section]["results"])


def render_value(results: Results, section: str, path: str, spec: str | None) -> str:
    doc = results[section]
    if path.startswith("="):
        name = path[1:]
        if name not in FACTS.get(section, {}):
            raise ValueError(f"generated value {section} {path}: no such fact")
        return FACTS[section][name](doc["results"])
    return fmt(resolve(doc, path), spec)


def render_text(text: str, results: Results) -> str:
    """``text`` with every generated block and value rewritten from ``results``."""

    def block(m: re.Match) -> str:
        body = render_block(results, m["section"], m["name"])
        return m["open"] + body.rstrip("\n") + "\n" + m["close"]

    def value(m: re.Match) -> str:
        return m["open"] + render_value(results, m["section"], m["path"], m["fmt"]) + m["close"]

    return VALUE.sub(value, BLOCK.sub(block, text))


def sections_used(text: str) -> set[str]:
    """The results sections ``text`` draws on (the ``code`` section needs no file)."""
    return ({m["section"] for m in BLOCK.finditer(text)} - {CODE}) | {
        m["section"] for m in VALUE.finditer(text)
    }


def strip_generated(text: str) -> str:
    """``text`` without its generated blocks and values (what a person wrote)."""
    return VALUE.sub("", BLOCK.sub("", text))
