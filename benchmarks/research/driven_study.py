"""Planned against driven for every policy, by speed: issue 28's study table and figure.

    .venv/bin/python benchmarks/research/driven_study.py --json results/driven_study.json --figure results/planned_vs_driven.png
    .venv/bin/python benchmarks/research/driven_study.py --quick

The first line is the documented run (about four minutes; it times the main job, so run it on
an otherwise idle machine); ``--quick`` (1,000 episodes) is a smoke run whose numbers are not
the documented ones.

It runs the main job with tracking, ``lc-planner benchmark --tracking st --family F
--actuator-lag L --no-figures --no-progress --workers 2``, for both families and actuator lags
0 and 0.1 s: four studies of the same 10,000 synthetic scenarios (V_s uniform on 20–120 km/h,
seed 0) for every policy, each planned lane change driven on the ST model of the BMW 320i by the
default controller. From each study's ``episodes.csv``, per policy and speed band (20–40, …,
100–120 km/h) and over all speeds, over the planned lane changes:

- planned and driven peak |a_y| (means, m/s²) and the mean ratio of driven to planned;
- the jerk, three ways (means, m/s³): the planned curve's closed form between its ends (the
  study's ``lateral_jerk``: for the cubic it leaves out the steps of a_y at both ends), the
  plan under the driven jerk's filter (a_y sampled at 10 Hz,
  :func:`lc_env.tracking.scores.sampled_planned_jerk`) and the driven jerk (the same filter);
- planned and driven duration (means, s);
- the share of lane changes whose driven peak exceeds the policy's profile limit by more than
  5 % (the study's ``driven_exceeds``), beside the share whose plan already does (a scenario
  whose S_x,max is too short for the limit: no tracking can help those), and the share the
  tracking flagged (not settled inside the window, or above 0.8 g).

The wall time of each ``lc-planner`` run is measured as a whole command (start-up included);
the cubic with no lag is the main job with ``--tracking st``, whose target is ≤ 60 s on
2 cores. The figure has one column per study: driven over planned peak |a_y| by speed (top)
and the share above the limit by more than 5 % (bottom), one line per policy.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.validation import require_float, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

BANDS_KMH = (20.0, 40.0, 60.0, 80.0, 100.0, 120.0)
"""Edges of the speed bands, km/h (the synthetic source's 20–120 km/h)."""
FAMILY_NAMES = ("cubic", "quintic")
TARGET_SECONDS = 60.0
"""The main job with ``--tracking st`` (10,000 episodes, every policy) on 2 cores, s."""
TARGET_EPISODES = 10_000
EXCEED = 1.05
"""The study's ``driven_exceeds``: a peak above this × the profile's limit."""
QUICK = {"episodes": 1_000}


@dataclass(frozen=True)
class Args:
    """The studies' size and settings, and where the numbers go."""

    episodes: int = arg(TARGET_EPISODES, "scenarios of each study")
    seed: int = arg(0, "seed of the episode seeds")
    lags: tuple[float, ...] = arg((0.0, 0.1), "actuator lags, s")
    policies: tuple[str, ...] = arg((), "policies of each study (default: every policy)",
                                    metavar="POLICY")  # fmt: skip
    workers: int = arg(2, "worker processes of each study")
    quick: bool = arg(False, "smoke size (not the documented numbers): --episodes 1000")
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")
    figure: str | None = arg(None, "write the figure to this PNG file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("episodes", self.episodes, minimum=1)
        require_int("seed", self.seed, minimum=0)
        require_int("workers", self.workers, minimum=1, maximum=64)
        if not self.lags:
            raise ValueError("lags: give at least one value")
        for lag in self.lags:
            require_float("lags", lag, minimum=0.0, maximum=1.0)


def command(args: Args, family: str, lag: float, out: Path) -> list[str]:
    """The ``lc-planner benchmark`` command of one study."""
    return [
        sys.executable, "-m", "planner.cli", "benchmark", "--episodes", str(args.episodes),
        "--seed", str(args.seed), "--tracking", "st", "--family", family,
        "--actuator-lag", repr(lag), "--workers", str(args.workers), "--no-figures",
        "--no-progress", "--out", str(out), *(["--policies", *args.policies] if args.policies
                                              else []),
    ]  # fmt: skip


def _means(rec: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """The table's figures over the lane changes ``mask`` selects of one policy's records."""
    from lc_env.profiles import PROFILE_LIMITS
    from lc_env.tracking.scores import sampled_planned_jerk

    n = int(mask.sum())
    if n == 0:
        return {"n": 0}
    r = {k: v[mask] for k, v in rec.items()}
    fam = str(r["family"][0])
    planned = r["peak_lateral_accel"]
    driven = r["driven_peak_lateral_accel"]
    sampled = sampled_planned_jerk(r["speed"], r["sx"], r["lane_width"], fam)
    limit = PROFILE_LIMITS[str(r["profile"][0])]
    flagged = ~r["tracking_ok"].astype(bool) | ~r["tracking_physical"].astype(bool)
    return {
        "n": n,
        "planned_peak": float(planned.mean()),
        "driven_peak": float(driven.mean()),
        "peak_ratio": float((driven / planned).mean()),
        "planned_jerk": float(r["lateral_jerk"].mean()),
        "planned_jerk_10hz": float(sampled.mean()),
        "driven_jerk": float(r["driven_lateral_jerk"].mean()),
        "planned_duration": float(r["duration"].mean()),
        "driven_duration": float(r["driven_duration"].mean()),
        "planned_exceeds_rate": float((planned > EXCEED * limit).mean()),
        "exceeds_rate": float(r["driven_exceeds"].astype(bool).mean()),
        "flagged_rate": float(flagged.mean()),
    }


def aggregate(episodes: dict[str, dict[str, np.ndarray]], lane_width: float) -> dict[str, Any]:
    """Per policy: its profile, the figures over all speeds and per band of :data:`BANDS_KMH`."""
    out: dict[str, Any] = {}
    for policy, rec in episodes.items():
        rec = {k: np.asarray(v) for k, v in rec.items()}
        rec["lane_width"] = np.full(len(rec["speed"]), lane_width)
        planned = rec["planned"].astype(bool)
        kmh = rec["speed"] * 3.6
        bands = []
        for lo, hi in zip(BANDS_KMH[:-1], BANDS_KMH[1:]):
            in_band = (kmh >= lo) & ((kmh < hi) | (hi == BANDS_KMH[-1]) & (kmh <= hi))
            bands.append({"low_kmh": lo, "high_kmh": hi, **_means(rec, planned & in_band)})
        out[policy] = {
            "profile": str(rec["profile"][0]),
            "all": _means(rec, planned),
            "bands": bands,
        }
    return out


def run_study(args: Args, family: str, lag: float) -> dict[str, Any]:
    """One study: run it, time it, read and aggregate its episodes."""
    from planner.evaluation.records import read_episodes

    with tempfile.TemporaryDirectory(prefix="driven-study-") as tmp:
        out = Path(tmp) / "study"
        argv = command(args, family, lag, out)
        env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                   OPENBLAS_NUM_THREADS="1")  # fmt: skip
        started = time.perf_counter()
        res = subprocess.run(argv, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - started
        if res.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} exited {res.returncode}: {res.stderr[-2000:]}")
        run = json.loads((out / "run.json").read_text())
        summary = json.loads((out / "summary.json").read_text())
        episodes = read_episodes(out / "episodes.csv")
    shown = ["lc-planner", *argv[3:]]
    shown[shown.index("--out") + 1] = "DIR"
    return {
        "family": family,
        "actuator_lag": lag,
        "command": " ".join(shown),
        "wall_seconds": wall,
        "compute_seconds": run["compute_seconds"],
        "shards": run["shards"],
        "tracking": summary["meta"]["tracking"],
        "policies": aggregate(episodes, float(run["args"]["lane_width"])),
    }


def _style(name: str, profile: str) -> dict[str, Any]:
    colors = {"baseline": "tab:blue", "comfort": "tab:green", "mobility": "tab:red"}
    if name.startswith("always-"):
        return {"color": "tab:gray", "linestyle": "-.", "linewidth": 1.0}
    kind = "planner-plus" if name.endswith("-plus") else name.split("-")[0]
    dashes = {"oracle": "--", "benchmark": (0, (1, 1)), "sb3": ":", "planner-plus": (0, (6, 2))}
    return {
        "color": colors.get(profile, "tab:gray"),
        "linestyle": dashes.get(kind, "-"),
        "linewidth": 2.0 if kind.startswith("planner") else 1.2,
        "alpha": 0.7 if kind == "oracle" else 1.0,
    }


def figure(studies: list[dict[str, Any]], path: str) -> None:
    """Driven over planned peak |a_y| (top) and the share above the limit + 5 % (bottom) by
    speed band, one column per study, one line per policy."""
    from planner.plotting import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(2, len(studies), figsize=(3.4 * len(studies), 6.4), sharex=True,
                             sharey="row", squeeze=False)  # fmt: skip
    for col, s in enumerate(studies):
        top, bottom = axes[0, col], axes[1, col]
        for name, p in s["policies"].items():
            bands = [b for b in p["bands"] if b["n"]]
            x = [(b["low_kmh"] + b["high_kmh"]) / 2 for b in bands]
            style = _style(name, p["profile"])
            top.plot(x, [b["peak_ratio"] for b in bands], label=name, **style)
            bottom.plot(x, [100 * b["exceeds_rate"] for b in bands], **style)
        lag = f", lag {s['actuator_lag']:g} s" if s["actuator_lag"] else ", no lag"
        top.set_title(f"{s['family']}{lag}", fontsize=10)
        top.axhline(1.0, color="black", linewidth=0.6)
        bottom.set_xlabel("V_s (km/h)")
        top.set_ylim(0.8, 1.6)
        bottom.set_ylim(-2, 102)
    axes[0, 0].set_ylabel("driven / planned peak |a_y|")
    axes[1, 0].set_ylabel("driven peak > limit + 5 % (%)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, -0.08))  # fmt: skip
    fig.suptitle("Planned against driven: ST model, BMW 320i, default controller", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)


# --- the docs' tables ---------------------------------------------------------------------


def _study_label(s: dict[str, Any]) -> str:
    return f"{s['family']}, lag {s['actuator_lag']:g} s"


def table(r: dict[str, Any]) -> str:
    """The docs' tables: the main job's time, the figures over all speeds per study, and the
    share above the limit by speed band."""
    studies = r["studies"]
    lines = ["| study | `lc-planner benchmark` wall time (s) | shards |", "|---|---:|---:|"]
    for s in studies:
        lines.append(f"| {_study_label(s)} | {s['wall_seconds']:.1f} | {s['shards']} |")
    m = r["main_job"]
    lines += ["", f"The main job with `--tracking st` ({m['episodes']:,} episodes, every policy, "
              f"`--workers {m['workers']}`) took {m['wall_seconds']:.1f} s (target ≤ "
              f"{m['target_seconds']:g} s: {'met' if m['met'] else 'missed'}).", ""]  # fmt: skip
    for s in studies:
        lines += [f"**{_study_label(s)}**, over all speeds (means over the planned lane "
                  "changes; jerk: closed form between the ends / the plan at 10 Hz / driven "
                  "at 10 Hz):", "",
                  "| policy | planned peak a_y (m/s²) | driven | driven / planned | jerk "
                  "(m/s³) | planned T (s) | driven T | > limit + 5 %: planned / driven | "
                  "flagged |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for name, p in s["policies"].items():
            a = p["all"]
            lines.append(
                f"| {name} | {a['planned_peak']:.3f} | {a['driven_peak']:.3f} | "
                f"{a['peak_ratio']:.3f} | {a['planned_jerk']:.2f} / {a['planned_jerk_10hz']:.2f}"
                f" / {a['driven_jerk']:.2f} | {a['planned_duration']:.2f} | "
                f"{a['driven_duration']:.2f} | {100 * a['planned_exceeds_rate']:.1f}% / "
                f"{100 * a['exceeds_rate']:.1f}% | "
                f"{100 * a['flagged_rate']:.1f}% |"
            )
        lines.append("")
    bands = studies[0]["policies"][next(iter(studies[0]["policies"]))]["bands"]
    head = " | ".join(f"{b['low_kmh']:g}–{b['high_kmh']:g}" for b in bands)
    lines += ["Share of lane changes whose peak exceeds the profile's limit by more than 5 %, "
              "planned / driven (%), by V_s (km/h):", "", f"| policy | study | {head} |",
              "|---|---|" + "---:|" * len(bands)]  # fmt: skip
    for name in studies[0]["policies"]:
        for s in studies:
            cells = " | ".join(
                f"{100 * b['planned_exceeds_rate']:.1f} / {100 * b['exceeds_rate']:.1f}"
                if b["n"]
                else "—"
                for b in s["policies"][name]["bands"]
            )
            lines.append(f"| {name} | {_study_label(s)} | {cells} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.quick:
        args = dataclasses.replace(args, **QUICK)
    for flag, path in (("--json", args.json), ("--figure", args.figure)):
        if path:
            check_output_path(flag, path)
    started = time.perf_counter()
    studies = []
    for family in FAMILY_NAMES:
        for lag in args.lags:
            studies.append(run_study(args, family, lag))
            print(f"{_study_label(studies[-1])}: {studies[-1]['wall_seconds']:.1f} s", flush=True)
    main_run = next(
        (s for s in studies if s["family"] == "cubic" and s["actuator_lag"] == 0.0), studies[0]
    )
    r = {
        "studies": studies,
        "main_job": {
            "episodes": args.episodes, "workers": args.workers,
            "wall_seconds": main_run["wall_seconds"], "target_seconds": TARGET_SECONDS,
            "met": main_run["wall_seconds"] <= TARGET_SECONDS, "policies": list(args.policies),
        },
        "bands_kmh": list(BANDS_KMH), "cpu_count": os.cpu_count(), "quick": args.quick,
        "seconds": time.perf_counter() - started,
    }  # fmt: skip
    print(table(r))
    if args.quick:
        print("(--quick: smoke size, not the documented numbers)")
    if args.figure:
        figure(studies, args.figure)
        print("wrote", args.figure)
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "results": r}, args.json)  # fmt: skip
        print("wrote", args.json)
    target_applies = (
        args.episodes == TARGET_EPISODES and not args.policies and main_run["actuator_lag"] == 0.0
    )
    return 1 if target_applies and not r["main_job"]["met"] else 0


if __name__ == "__main__":
    sys.exit(main())
