"""A realism yardstick: real drivers' lane changes (CommonRoad NGSIM US-101) against every policy.

    .venv/bin/python benchmarks/research/realism.py --json results/realism.json
    .venv/bin/python benchmarks/research/realism.py --data path/to/scenarios

Extracts the complete lane changes of the scenario files (:mod:`planner.personalization.
commonroad`; by default the four shipped in ``tests/data/commonroad-us101/``) and puts every
policy at each one's V_s and feasible range: each profile's closed-form optimum (cubic and
quintic, for the lane change's own S_y), and the shipped planners and SB3 agents (which plan as
for the environment's S_y = 3.5 m). Per policy: the error of its S_x and of its duration
T = S_x / V_s against the drivers' (mean and RMSE). Then the lateral-acceleration limit the
drivers' S_x imply, flown as the cubic (6 S_y V_s² / S_x²) and as the quintic
((10/√3) S_y V_s² / S_x²), each record with its own S_y: the geometric mean with a 95 %
percentile bootstrap interval. Beside them, published human lane-change durations as a second
yardstick. Prints a Markdown table; ``--json`` writes everything (``table`` renders it).
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from lc_env.constants import G, mps_to_kmh
from lc_env.families import FAMILIES, family
from lc_env.optimum import optimal_sx
from lc_env.profiles import PROFILE_LIMITS, PROFILES
from lc_env.validation import require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_DATA = ROOT / "tests" / "data" / "commonroad-us101"
PLANNERS = ("planner-pcomf", "planner-pmobi", "planner-pcomf-plus", "planner-pmobi-plus",
            "benchmark-1", "benchmark-2", "benchmark-3", "sb3-baseline", "sb3-comfort",
            "sb3-mobility")  # fmt: skip
"""The shipped planners and agents (all plan for the environment's S_y = 3.5 m)."""

PUBLISHED = (
    {
        "figure": "mean duration 5–6 s on freeways",
        "mean_s": None,
        "range_s": [5.0, 6.0],
        "source": "Toledo & Zohar, Transportation Research Record 1999 (2007), "
        "'Modeling duration of lane changes'",
    },
    {
        "figure": "mean 6.28 s, SD 2.0 s over 7,192 single lane changes of 16 commuters",
        "mean_s": 6.28,
        "range_s": None,
        "source": "Lee, Olsen & Wierwille (VTTI), NHTSA DOT HS 809 702 (2004), "
        "'A comprehensive examination of naturalistic lane-changes'",
    },
    {
        "figure": "median 5.51 s for cars in highD",
        "mean_s": None,
        "range_s": None,
        "median_s": 5.51,
        "source": "Zhang et al., arXiv 2108.05710",
    },
)
"""Published human lane-change durations (cited, not measured here)."""


@dataclass(frozen=True)
class Args:
    """Where the scenarios are and where the numbers go."""

    data: tuple[str, ...] = arg((str(DEFAULT_DATA.relative_to(ROOT)),),
                                "scenario files or directories (relative to the repository "
                                "or absolute)", metavar="PATH")  # fmt: skip
    bootstrap: int = arg(10_000, "bootstrap resamples of the implied limits")
    seed: int = arg(0, "seed of the bootstrap")
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("bootstrap", self.bootstrap, minimum=100, maximum=1_000_000)
        require_int("seed", self.seed, minimum=0)


def _err(pred: np.ndarray, obs: np.ndarray) -> dict[str, float]:
    e = pred - obs
    return {"mean": float(e.mean()), "rmse": float(np.sqrt(np.mean(e**2)))}


def _geo_mean_interval(a: np.ndarray, samples: int, rng: np.random.Generator) -> dict:
    """Geometric mean of ``a`` (m/s²) in g, with a 95 % percentile bootstrap interval."""
    logs = np.log(a / G)
    idx = rng.integers(0, len(a), (samples, len(a)))
    boot = np.exp(logs[idx].mean(axis=1))
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {"g": float(np.exp(logs.mean())), "low_g": float(lo), "high_g": float(hi),
            "min_g": float(a.min() / G), "max_g": float(a.max() / G)}  # fmt: skip


def measure(args: Args) -> dict:
    """Every number of the yardstick (see the module docstring)."""
    from planner.catalog import load_pretrained
    from planner.personalization.commonroad import extract_lane_changes

    ex = extract_lane_changes([p if Path(p).is_absolute() else ROOT / p for p in args.data])
    if ex.file_problems:
        raise ValueError("; ".join(str(p) for p in ex.file_problems))
    lcs = ex.lane_changes
    if not lcs:
        raise ValueError(f"no complete lane change in {', '.join(args.data)}")
    X = np.array([[r.speed, r.sx_min, r.sx_max] for r in lcs])
    sx = np.array([r.sx for r in lcs])
    sy = np.array([r.sy for r in lcs])
    dur = np.array([r.duration for r in lcs])
    v = X[:, 0]
    plans: dict[str, np.ndarray] = {}
    for fam in FAMILIES:
        for p in PROFILES:
            suffix = "" if fam == "cubic" else f" ({fam})"
            # Each lane change's own S_y: the profile's optimum for the manoeuvre made.
            plans[f"oracle-{p}{suffix}"] = optimal_sx(v, X[:, 1], X[:, 2], PROFILE_LIMITS[p],
                                                       sy, family=fam)  # fmt: skip
    for name in PLANNERS:
        plans[name] = np.asarray(load_pretrained(name).plan_batch(X), dtype=np.float64)
    policies = {
        name: {
            "sx": _err(s, sx),
            "duration": _err(s / v, dur),
            "mean_duration": float(np.mean(s / v)),
        }
        for name, s in plans.items()
    }
    rng = np.random.default_rng(args.seed)
    implied = {
        fam: _geo_mean_interval(family(fam).peak_accel * sy * v**2 / sx**2, args.bootstrap, rng)
        for fam in FAMILIES
    }
    nearest = {
        fam: min(PROFILES, key=lambda p: abs(math.log(PROFILE_LIMITS[p] / G / implied[fam]["g"])))
        for fam in FAMILIES
    }
    best = min((n for n in plans if n.startswith("oracle-") and "(" not in n),
               key=lambda n: policies[n]["sx"]["rmse"])  # fmt: skip
    return {
        "lane_changes": [
            {
                "scenario": r.scenario,
                "obstacle": r.obstacle,
                "speed_kmh": float(mps_to_kmh(r.speed)),
                "sx": r.sx,
                "duration": r.duration,
                "sy": r.sy,
                "sx_10_90": r.sx_10_90,
                "duration_10_90": r.duration_10_90,
                "sx_min": r.sx_min,
                "sx_max": r.sx_max,
                "range_source": r.range_source,
                "direction": r.direction,
            }  # fmt: skip
            for r in lcs
        ],
        "counts": {
            "complete": len(lcs),
            "incomplete": ex.n_incomplete,
            "rejected": len(ex.rejected) - ex.n_incomplete,
            "seen": ex.n_read,
        },  # fmt: skip
        "drivers": {
            "mean_duration": float(dur.mean()),
            "mean_duration_10_90": float(np.mean([r.duration_10_90 for r in lcs])),
            "mean_sx": float(sx.mean()),
            "speed_kmh": [float(mps_to_kmh(v.min())), float(mps_to_kmh(v.max()))],
        },
        "policies": policies,
        "implied_limit": implied,
        "nearest_profile": nearest,
        "closest_oracle_by_sx": best,
        "published": list(PUBLISHED),
        "sy_range": [float(sy.min()), float(sy.max())],
    }


def table(r: dict) -> str:
    """The yardstick as Markdown (also the docs' generated block)."""
    c, d = r["counts"], r["drivers"]
    lo, hi = d["speed_kmh"]
    lines = [
        f"{c['complete']} complete lane changes at {lo:.0f}–{hi:.0f} km/h ({c['incomplete']} "
        f"incomplete, cut off by a scenario's ends, and {c['rejected']} rejected, of "
        f"{c['seen']} seen). The drivers' mean duration is {d['mean_duration']:.2f} s settled "
        f"to settled and {d['mean_duration_10_90']:.2f} s between 10 % and 90 % of the lateral "
        "offset.",
        "",
        f"The oracles plan each lane change for its own S_y ({r['sy_range'][0]:.2f}–"
        f"{r['sy_range'][1]:.2f} m); the shipped planners and agents plan as for the "
        "environment's 3.5 m, which they were trained at.",
        "",
        "| policy | S_x error, mean (m) | S_x RMSE (m) | T error, mean (s) | T RMSE (s) | mean T (s) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, p in r["policies"].items():
        lines.append(
            f"| {name} | {p['sx']['mean']:+.1f} | {p['sx']['rmse']:.1f} | "
            f"{p['duration']['mean']:+.2f} | {p['duration']['rmse']:.2f} | "
            f"{p['mean_duration']:.2f} |"
        )
    lines += ["", "| flown as | implied limit (geometric mean) | 95 % interval | range | nearest profile |",
              "|---|---:|---:|---:|---|"]  # fmt: skip
    for fam, a in r["implied_limit"].items():
        lines.append(
            f"| {fam} | {a['g']:.3f} g | {a['low_g']:.3f}–{a['high_g']:.3f} g | "
            f"{a['min_g']:.3f}–{a['max_g']:.3f} g | {r['nearest_profile'][fam]} |"
        )
    lines += ["", "Published human lane-change durations (a second yardstick):", ""]
    lines += [f"- {p['figure']} ({p['source']})" for p in r["published"]]
    return "\n".join(lines) + "\n"


def _relative(path: str) -> str:
    """``path`` relative to the repository when inside it."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.json:
        check_output_path("--json", args.json)
    r = measure(args)
    print(table(r))
    print("lane changes:")
    for lc in r["lane_changes"]:
        print(f"  {lc['scenario']} obstacle {lc['obstacle']}: V_s {lc['speed_kmh']:.1f} km/h, "
              f"S_x {lc['sx']:.1f} m, T {lc['duration']:.2f} s, S_y {lc['sy']:.2f} m "
              f"(10-90 %: {lc['sx_10_90']:.1f} m, {lc['duration_10_90']:.2f} s)")  # fmt: skip
    if args.json:
        shown = [_relative(p) for p in args.data]  # no machine's paths in committed results
        write_json({"args": asdict(args) | {"data": shown},
                    "date": datetime.now(timezone.utc).isoformat(), "results": r},
                   args.json)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
