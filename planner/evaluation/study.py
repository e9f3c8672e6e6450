"""The comparison study (paper §IV.C–D): every policy on the same scenarios, Figs. 4 and 5.

``lc-planner benchmark`` calls :func:`run_study`. The study draws ``episodes`` scenarios from a
``LaneChange-v0`` traffic source, one seed per episode, and runs every policy on exactly those
scenarios in one episode loop:

- ``synthetic`` traffic (the paper's Monte Carlo study, default): scenarios are pure functions of
  their seeds (:func:`lc_env.scenarios.synthetic.sample_synthetic`, the environment's own
  sampler), so all scenarios are drawn first and each policy answers them in one batch. Each
  policy is a pure function of the scenario, so batching changes no result.
- ``highway`` traffic: one environment is reset per episode, every policy plans on that
  scenario, and :meth:`lc_env.env.LaneChangeEnv.evaluate` scores each plan on the same live
  scene (collisions by the environment's ``safety_check``).

Episode ``i`` uses seed ``episode_seeds(seed, n)[i]``; ``env.reset(seed=that)`` reproduces it.
Policies receive the float64 scenario [V_s, S_x,min, S_x,max] (SB3 agents get it as float32,
like a vectorised environment's observation). Each policy is scored against *its own* profile
(:func:`planner.evaluation.policies.own_profile`): reward, S_x* and |S_x − S_x*| use that profile's
limit, and the limit-violation rate is reported against all three profiles.

Outputs under ``out`` (the directory is replaced atomically; a failed run leaves the previous one):
``episodes.csv`` (one row per episode and policy), ``summary.json`` (top-level key ``policies``;
deterministic for a given seed), ``summary.md``, ``run.json`` (timing, versions, skipped
policies) and the figures ``fig5_monte_carlo.png`` and ``fig4_representative_case.png``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

import lc_env
import planner
from lc_env.constants import mps_to_kmh
from lc_env.env import LaneChangeEnv
from lc_env.optimum import within_limit
from lc_env.profiles import PROFILE_LIMITS, PROFILES, profile_limit
from lc_env.scenarios.synthetic import sample_synthetic
from lc_env.scoring import score
from planner.evaluation.config import StudyArgs
from planner.evaluation.figures import (
    plot_monte_carlo,
    plot_paper_figures,
    plot_representative_case,
)
from planner.evaluation.policies import Choice, Policy, make_policy
from planner.io import atomic_directory, claimed_output

__all__ = ["StudyArgs", "StudyResult", "episode_seeds", "run_study", "PAPER_MEANS"]

PAPER_MEANS = {
    # policy: (mean peak lateral acceleration m/s², mean duration s) from paper §IV.D.3 / Fig. 5
    "benchmark-1": (0.88, None),
    "benchmark-2": (0.54, 8.47),
    "benchmark-3": (1.44, 6.23),
    "planner-pcomf": (0.66, None),
    "planner-pmobi": (1.33, None),
}

CSV_COLUMNS = (
    "episode", "seed", "speed", "sx_min", "sx_max", "policy", "profile", "sx", "duration",
    "peak_lateral_accel", "meets_limit", "reward", "collision", "min_gap", "head", "clamped",
    "sx_star", "abs_sx_error",
)  # fmt: skip


@dataclass
class StudyResult:
    """What :func:`run_study` returns (and writes)."""

    summary: dict[str, Any]
    records: dict[str, np.ndarray]
    skipped: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0
    out: Path | None = None


def episode_seeds(seed: int, n: int) -> np.ndarray:
    """Distinct per-episode seeds (uint32) derived from ``seed`` by numpy's SeedSequence."""
    return np.random.SeedSequence(int(seed)).generate_state(int(n), dtype=np.uint32)


def _progress(iterable, args: StudyArgs, **kw):
    if not args.progress:
        return iterable
    return tqdm(iterable, **kw)


def _resolve_policies(args: StudyArgs) -> tuple[list[Policy], dict[str, str]]:
    policies, skipped = [], {}
    for spec in args.policies:
        try:
            policies.append(make_policy(spec, args.lane_width))
        except LookupError as exc:
            # Optional shipped models (the SB3 agents) are skipped, not fatal, when absent.
            if spec.startswith("sb3-"):
                skipped[spec] = str(exc)
            else:
                raise ValueError(f"--policies: {spec}: {exc}") from None
    if not policies:
        raise ValueError("no policy could be loaded: " + "; ".join(skipped.values()))
    return policies, skipped


def _synthetic_episodes(args: StudyArgs, seeds: np.ndarray, policies: list[Policy]):
    X = np.empty((len(seeds), 3))
    for i, s in enumerate(_progress(seeds, args, desc="scenarios", unit="ep", leave=False)):
        sc = sample_synthetic(np.random.default_rng(int(s)), args.lane_width)
        X[i] = (sc.speed, sc.sx_min, sc.sx_max)
    choices = {p.name: p.choose(X) for p in _progress(policies, args, desc="policies", leave=False)}
    collisions = {p.name: np.zeros(len(X), dtype=bool) for p in policies}
    gaps = {p.name: np.full(len(X), np.inf) for p in policies}
    return X, choices, collisions, gaps


def _highway_episodes(args: StudyArgs, seeds: np.ndarray, policies: list[Policy]):
    env = LaneChangeEnv(
        traffic="highway", lane_width=args.lane_width, safety_check=args.safety_check
    )
    n = len(seeds)
    X = np.empty((n, 3))
    parts = {p.name: ([], [], []) for p in policies}
    collisions = {p.name: np.zeros(n, dtype=bool) for p in policies}
    gaps = {p.name: np.empty(n) for p in policies}
    for i, s in enumerate(_progress(seeds, args, desc="episodes", unit="ep")):
        env.reset(seed=int(s))
        sc = env.scenario
        X[i] = (sc.speed, sc.sx_min, sc.sx_max)
        for p in policies:
            c = p.choose(X[i : i + 1])
            _, info = env.evaluate(float(c.sx[0]))
            for store, value in zip(parts[p.name], (c.sx, c.head, c.clamped)):
                store.append(value[0])
            collisions[p.name][i] = info["collision"]
            gaps[p.name][i] = info["min_gap"]
    env.close()
    choices = {
        name: Choice(np.array(sx, dtype=np.float64), np.array(head), np.array(cl, dtype=bool))
        for name, (sx, head, cl) in parts.items()
    }
    return X, choices, collisions, gaps


def _stats(x: np.ndarray) -> dict[str, float]:
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {
        "mean": float(x.mean()),
        "std": float(x.std()),
        "p5": float(p5),
        "p50": float(p50),
        "p95": float(p95),
    }


def _policy_summary(p: Policy, rec: dict[str, np.ndarray], oracle_reward: np.ndarray) -> dict:
    peak = rec["peak_lateral_accel"]
    heads = rec["head"]
    out = {
        "profile": p.profile,
        "episodes": int(len(peak)),
        "duration": _stats(rec["duration"]),
        "peak_lateral_accel": _stats(peak),
        "violation_rate": {
            prof: float(np.mean(~within_limit(peak, PROFILE_LIMITS[prof]))) for prof in PROFILES
        },
        "own_violation_rate": float(np.mean(~rec["meets_limit"])),
        # A learned planner that lands 1 cm short of S_x* "violates" by a hair; this one counts
        # only violations by more than 5 % of the limit.
        "own_violation_rate_5pct": float(
            np.mean(peak > 1.05 * PROFILE_LIMITS.get(p.profile, np.inf))
        ),
        "collision_rate": float(np.mean(rec["collision"])),
        "mean_reward": float(rec["reward"].mean()),
        "mean_oracle_reward": float(oracle_reward.mean()),
        "mean_abs_sx_error": float(rec["abs_sx_error"].mean()),
        "clamped_rate": float(np.mean(rec["clamped"])),
    }
    if np.isin(heads, ["B", "P"]).any():
        out["p_head_rate"] = float(np.mean(heads == "P"))
    return out


def _score_policy(p, X, choice, collision, gap, lane_width):
    speed, lo, hi = X[:, 0], X[:, 1], X[:, 2]
    sx = np.clip(choice.sx, lo, hi)  # float32 observations can put a clamp a rounding outside
    a_lim = profile_limit(p.profile)
    s = score(sx, speed, lo, hi, a_lim, lane_width, collision)
    return {
        "sx": sx,
        "duration": s.duration,
        "peak_lateral_accel": s.peak_lateral_accel,
        "meets_limit": s.meets_limit,
        "reward": s.reward,
        "collision": s.collision,
        "min_gap": gap,
        "head": choice.head,
        "clamped": choice.clamped,
        "sx_star": s.sx_star,
        "abs_sx_error": np.abs(sx - s.sx_star),
    }, s.reward + s.regret


def _episodes_csv(seeds, X, policies, per_policy) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for p in policies:
        r = per_policy[p.name]
        cols = zip(
            range(len(X)), seeds.tolist(), X[:, 0].tolist(), X[:, 1].tolist(), X[:, 2].tolist(),
            r["sx"].tolist(), r["duration"].tolist(), r["peak_lateral_accel"].tolist(),
            r["meets_limit"].tolist(), r["reward"].tolist(), r["collision"].tolist(),
            r["min_gap"].tolist(), r["head"].tolist(), r["clamped"].tolist(),
            r["sx_star"].tolist(), r["abs_sx_error"].tolist(),
        )  # fmt: skip
        for i, s, v, lo, hi, sx, T, pk, ok, rew, col, gap, head, cl, star, err in cols:
            w.writerow(
                (i, s, repr(v), repr(lo), repr(hi), p.name, p.profile, repr(sx), repr(T),
                 repr(pk), int(ok), repr(rew), int(col), repr(gap), head, int(cl), repr(star),
                 repr(err))
            )  # fmt: skip
    return buf.getvalue()


def summary_markdown(summary: dict[str, Any]) -> str:
    """The per-policy summary as a Markdown table (units in the header)."""
    meta = summary["meta"]
    lines = [
        f"Comparison study: {meta['episodes']:,} {meta['traffic']} episodes, seed {meta['seed']}, "
        f"lane width {meta['lane_width']} m"
        + (f", safety check {meta['safety_check']}" if meta["traffic"] == "highway" else "")
        + ".",
        "",
        "| policy | profile | mean T (s) | std T | T p5/p50/p95 (s) | mean peak a_y (m/s²) | "
        "std peak | peak p5/p50/p95 | viol. own (>5 %) | viol. b/c/m | collisions | mean reward "
        "(oracle) | mean \\|S_x − S_x*\\| (m) | clamped | P head |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in summary["policies"].items():
        T, pk, vr = s["duration"], s["peak_lateral_accel"], s["violation_rate"]
        p_head = f"{s['p_head_rate']:.1%}" if "p_head_rate" in s else "—"
        lines.append(
            f"| {name} | {s['profile']} | {T['mean']:.2f} | {T['std']:.2f} | "
            f"{T['p5']:.2f}/{T['p50']:.2f}/{T['p95']:.2f} | {pk['mean']:.3f} | {pk['std']:.3f} | "
            f"{pk['p5']:.2f}/{pk['p50']:.2f}/{pk['p95']:.2f} | {s['own_violation_rate']:.1%} "
            f"({s['own_violation_rate_5pct']:.1%}) | "
            f"{vr['baseline']:.1%}/{vr['comfort']:.1%}/{vr['mobility']:.1%} | "
            f"{s['collision_rate']:.2%} | {s['mean_reward']:.3f} ({s['mean_oracle_reward']:.3f}) | "
            f"{s['mean_abs_sx_error']:.2f} | {s['clamped_rate']:.1%} | {p_head} |"
        )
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


def _summary(args: StudyArgs, X: np.ndarray, policies: dict[str, Any]) -> dict[str, Any]:
    return {
        "policies": policies,
        "meta": {
            "episodes": args.episodes,
            "traffic": args.traffic,
            "seed": args.seed,
            "lane_width": args.lane_width,
            "safety_check": args.safety_check,
            "scenarios": {
                "speed_kmh": _stats(mps_to_kmh(X[:, 0])),
                "sx_min": _stats(X[:, 1]),
                "sx_max": _stats(X[:, 2]),
                "width": _stats(X[:, 2] - X[:, 1]),
            },
        },
    }


def _write_outputs(
    tmp: Path, args: StudyArgs, summary: dict[str, Any], csv_text: str, policies: list[Policy]
) -> None:
    (tmp / "episodes.csv").write_text(csv_text)
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (tmp / "summary.md").write_text(
        summary_markdown(summary)
        + "\nPaper (§IV.D.3) side by side:\n\n"
        + paper_comparison_markdown(summary)
    )
    if args.figures:
        plot_monte_carlo(summary, tmp / "fig5_monte_carlo.png")
        plot_representative_case(policies, args.lane_width, tmp / "fig4_representative_case.png")
    if args.paper_figures:
        plot_paper_figures(tmp, args.lane_width)


def run_study(args: StudyArgs) -> StudyResult:
    """Run the study described by ``args`` and write its outputs (see the module notes)."""
    t0 = time.perf_counter()
    # Held from here: a second run into args.out fails at once, not after the episodes.
    with claimed_output("out", args.out, "dir", "benchmark"):
        policies, skipped = _resolve_policies(args)
        _check_memory(args.episodes, len(policies))
        for name, why in skipped.items():
            print(f"skipping {name}: {why}")
        seeds = episode_seeds(args.seed, args.episodes)
        runner = _synthetic_episodes if args.traffic == "synthetic" else _highway_episodes
        X, choices, collisions, gaps = runner(args, seeds, policies)
        per_policy, summary_policies = {}, {}
        for p in policies:
            rec, oracle_reward = _score_policy(
                p, X, choices[p.name], collisions[p.name], gaps[p.name], args.lane_width
            )
            per_policy[p.name] = rec
            summary_policies[p.name] = _policy_summary(p, rec, oracle_reward)
        summary = _summary(args, X, summary_policies)
        compute_time = time.perf_counter() - t0
        out = Path(args.out)
        with atomic_directory(out, "benchmark") as tmp:
            _write_outputs(
                tmp, args, summary, _episodes_csv(seeds, X, policies, per_policy), policies
            )
            run = {
                "args": _args_dict(args),
                "compute_seconds": compute_time,
                "wall_seconds": time.perf_counter() - t0,
                "skipped_policies": skipped,
                "versions": {"lc_env": lc_env.__version__, "planner": planner.__version__},
            }
            (tmp / "run.json").write_text(json.dumps(run, indent=2) + "\n")
        wall = time.perf_counter() - t0
        return StudyResult(summary, per_policy, skipped, wall, out)


BYTES_PER_EPISODE_AND_POLICY = 600
"""Memory a study holds per episode and policy until it writes (measured: 8.2 kB per episode
with the 15 default policies, from peak RSS at 20,000 and 100,000 episodes)."""


def _available_memory() -> int | None:
    """Bytes the system can give without swapping (Linux's MemAvailable, which counts the page
    cache it would drop; MemFree would not), else free pages, else None."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def _check_memory(episodes: int, n_policies: int) -> None:
    """Refuse, before any episode runs, a study that would not fit in the memory available."""
    need = episodes * max(1, n_policies) * BYTES_PER_EPISODE_AND_POLICY
    free = _available_memory()
    if free is None:  # not known here: no check
        return
    if need > 0.8 * free:
        raise ValueError(
            f"episodes: {episodes} episodes of {n_policies} policies need about "
            f"{need / 2**30:.1f} GiB, and {free / 2**30:.1f} GiB are free; run fewer episodes"
        )


def _args_dict(args: StudyArgs) -> dict[str, Any]:
    d = asdict(args)
    d["policies"] = list(args.policies)
    return d
