"""The comparison that decides issue 32: planners trained on the driven lane change's optimum
against today's, the planned curve's closed form and the tracked optimum itself, all driven.

    .venv/bin/python benchmarks/research/driven_planners.py --json results/driven_planners.json
    .venv/bin/python benchmarks/research/driven_planners.py --models DIR --episodes 300 --repeat 1

The first line is the documented run, on the shipped driven planners (``benchmark-1-driven``
and the rest of :data:`planner.catalog.SHIPPED_DRIVEN`, which ``lc-planner train --tracking st
--actuator-lag 0.1 --workers 2 --suffix=-driven --out planner/pretrained`` trains in about
thirteen minutes). ``--models DIR`` compares others: ``DIR/NAME-driven`` (``lc-planner train
--suffix=-driven --out DIR``), else ``DIR/NAME`` (the same without ``--suffix``); a planner
whose labels were not driven as ``--tracking`` and ``--actuator-lag`` say is refused. It times
things: run it on an otherwise idle machine.

On ``--episodes`` fresh scenarios (:func:`planner.datasets.off_grid_scenarios`, seed
``--seed``: V_s uniform on 20–120 km/h, an ordered pair uniform on [5, 250] m, none on the
training grid), for each profile and its limit, every S_x below is driven as the new planners'
data was labelled (``--tracking``, ``--actuator-lag``; the paper's cubic):

- **the tracked optimum** (:func:`lc_env.tracking.optimum.tracked_optimal_sx`, 0.1 m grid),
  the yardstick;
- **the closed form** of the planned curve (:func:`lc_env.optimum.optimal_sx`): what the
  planned-curve oracle plans;
- **today's planners** of the profile (the shipped Benchmark and gated planners);
- **the new ones**: the same names in ``--models``, shown with a ``-driven`` suffix.

Per policy: the share of lane changes whose driven peak |a_y| exceeds the limit by more than
5 %, the share that did not settle (``tracking_ok`` false), the mean driven duration, the mean
and RMS |S_x − S_x*_tracked|, and the seconds per 10,000 plans (the median of ``--repeat``
timed calls of ``plan_batch``, of the closed form, and one timed run of the tracked optimum's
search, all on one BLAS thread).

Exit status 1 if a target is missed (with the full sizes): each new Benchmark within 1 m of the
tracked optimum on average, above the limit + 5 % at most 1 point more often than the tracked
optimum itself, and its ``plan_batch`` at least 1,000× faster than the search.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.validation import require_float, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

PROFILE_POLICIES = {
    "baseline": ("benchmark-1",),
    "comfort": ("benchmark-2", "planner-pcomf", "planner-pcomf-plus"),
    "mobility": ("benchmark-3", "planner-pmobi", "planner-pmobi-plus"),
}
"""The planners scored against each profile's limit (today's and, from ``--models``, the new)."""
BENCHMARKS = {"baseline": "benchmark-1", "comfort": "benchmark-2", "mobility": "benchmark-3"}
EXCEED = 1.05
TARGET_SX = 1.0
TARGET_POINTS = 0.01
TARGET_SPEEDUP = 1_000.0
TARGET_EPISODES = 10_000
BANDS_KMH = (20, 40, 60, 80, 100, 120)
"""The speed bands (km/h) the share above the limit is also given by."""


@dataclass(frozen=True)
class Args:
    """Which models, on how many scenarios, driven how."""

    models: str | None = arg(None, "directory of the new planners (lc-planner train --tracking "
                             "... --out DIR; default: the shipped -driven ones)",
                             metavar="DIR")  # fmt: skip
    episodes: int = arg(TARGET_EPISODES, "fresh scenarios")
    seed: int = arg(12345, "seed of the fresh scenarios")
    tracking: str = arg("st", "vehicle model", choices=("ks", "st"))
    actuator_lag: float = arg(0.1, "steering lag, s")
    repeat: int = arg(5, "timed calls per plan_batch / closed-form figure")
    profiles: tuple[str, ...] = arg(tuple(PROFILE_POLICIES), "profiles compared",
                                    choices=tuple(PROFILE_POLICIES))  # fmt: skip
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("episodes", self.episodes, minimum=10, maximum=1_000_000)
        require_int("seed", self.seed, minimum=0)
        require_float("actuator_lag", self.actuator_lag, 0.0, 1.0)
        require_int("repeat", self.repeat, minimum=1)
        if not self.profiles or not set(self.profiles) <= set(PROFILE_POLICIES):
            raise ValueError(f"profiles: give some of {', '.join(PROFILE_POLICIES)}, got "
                             f"{self.profiles!r}")  # fmt: skip


def _timed(fn: Any, repeat: int) -> tuple[Any, float]:
    """(fn's result, the median of ``repeat`` timed calls, s)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def speed_band(speed: np.ndarray) -> np.ndarray:
    """The index into :data:`BANDS_KMH` of each speed (m/s)."""
    edges = np.asarray(BANDS_KMH[1:-1], dtype=float) / 3.6
    return np.searchsorted(edges, speed, side="right")


def dataset_rows_by_band(profile: str) -> list[int]:
    """How many rows of the profile's default dataset (the one the planners trained on, before
    its 80/10/10 split) fall in each speed band: where a planner has data to learn from."""
    from planner.datasets import DEFAULT_SIZES, SAMPLING_MARGINALS, baseline_grid, lhs_scenarios

    if profile == "baseline":
        X = baseline_grid()
    else:
        X = lhs_scenarios(SAMPLING_MARGINALS[profile], DEFAULT_SIZES[profile], seed=0)
    return np.bincount(speed_band(X[:, 0]), minlength=len(BANDS_KMH) - 1).tolist()


def _row(name: str, sx: np.ndarray, driven: Any, best: np.ndarray, a: float, seconds: float,
         band: np.ndarray) -> dict[str, Any]:  # fmt: skip
    err = np.abs(sx - best)
    exceeds = driven["peak"] > EXCEED * a
    return {
        "policy": name,
        "exceeds_rate": float(exceeds.mean()),
        # None for a band without scenarios (a small run)
        "exceeds_by_band": [
            float(exceeds[band == b].mean()) if (band == b).any() else None
            for b in range(len(BANDS_KMH) - 1)
        ],  # fmt: skip
        "failed_rate": float((~driven["ok"]).mean()),
        "mean_driven_duration": float(driven["duration"].mean()),
        "mean_driven_peak": float(driven["peak"].mean()),
        "mean_abs_sx_error": float(err.mean()),
        "rmse_sx": float(np.sqrt((err**2).mean())),
        "seconds_per_10k": seconds * 10_000 / len(sx),
    }


def compare_profile(args: Args, profile: str, X: np.ndarray, models: dict[str, Any],
                    tracking: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """Every policy of ``profile`` on the scenarios ``X``, driven."""
    from lc_env.optimum import optimal_sx
    from lc_env.profiles import PROFILE_LIMITS
    from lc_env.tracking.optimum import tracked_optimal_sx
    from lc_env.tracking.simulate import track

    a = PROFILE_LIMITS[profile]
    v, lo, hi = X[:, 0], X[:, 1], X[:, 2]
    t0 = time.perf_counter()
    opt = tracked_optimal_sx(v, lo, hi, a, tracking=tracking)
    search_s = time.perf_counter() - t0
    best = opt.sx
    rows = []
    plans: dict[str, tuple[np.ndarray, float]] = {
        "tracked optimum": (best, search_s),
        "closed form": _timed(lambda: optimal_sx(v, lo, hi, a), args.repeat),
    }
    for name, model in models.items():
        if name.removesuffix("-driven") in PROFILE_POLICIES[profile]:
            plans[name] = _timed(lambda m=model: m.plan_batch(X), args.repeat)
    band = speed_band(v)
    for name, (sx, seconds) in plans.items():
        d = track(v, sx, 3.5, "cubic", tracking)
        driven = {"peak": d.peak_lateral_accel, "ok": d.ok, "duration": d.duration}
        rows.append(_row(name, sx, driven, best, a, seconds, band))
    return {"profile": profile, "a_lim": a, "search_seconds": search_s,
            "search_lane_changes": opt.lane_changes, "scanned": int(opt.scanned.sum()),
            "feasible_rate": float(opt.feasible.mean()), "rows": rows,
            "band_scenarios": np.bincount(band, minlength=len(BANDS_KMH) - 1).tolist(),
            "dataset_rows_by_band": dataset_rows_by_band(profile)}  # fmt: skip


def targets(profiles: list[dict[str, Any]]) -> dict[str, Any]:
    """The new Benchmarks against the tracked optimum (module docstring)."""
    out = []
    for p in profiles:
        by = {r["policy"]: r for r in p["rows"]}
        name = BENCHMARKS[p["profile"]] + "-driven"
        if name not in by:
            continue
        new, opt = by[name], by["tracked optimum"]
        speedup = opt["seconds_per_10k"] / new["seconds_per_10k"]
        out.append({
            "policy": name, "mean_abs_sx_error": new["mean_abs_sx_error"],
            "sx_met": new["mean_abs_sx_error"] <= TARGET_SX,
            "exceeds_rate": new["exceeds_rate"], "optimum_exceeds_rate": opt["exceeds_rate"],
            "exceeds_met": new["exceeds_rate"] <= opt["exceeds_rate"] + TARGET_POINTS,
            "speedup": speedup, "speedup_met": speedup >= TARGET_SPEEDUP,
        })  # fmt: skip
    return {
        "rows": out,
        "met": bool(out)
        and all(r["sx_met"] and r["exceeds_met"] and r["speedup_met"] for r in out),
    }


def _band_table(p: dict[str, Any]) -> list[str]:
    """Above the limit + 5 % by speed band, for the optimum and the profile's Benchmarks, with
    the rows of the dataset they trained on in each band."""
    bench = BENCHMARKS[p["profile"]]
    shown = ("tracked optimum", bench, bench + "-driven")
    bands = [f"{lo}–{hi}" for lo, hi in zip(BANDS_KMH, BANDS_KMH[1:])]
    lines = [f"Above the limit + 5 % by V_s (km/h), {p['profile']}:", "",
             "| | " + " | ".join(bands) + " |", "|---|" + "---:|" * len(bands),
             "| scenarios | " + " | ".join(f"{c:,}" for c in p["band_scenarios"]) + " |",
             f"| rows of the {p['profile']} dataset | "
             + " | ".join(f"{c:,}" for c in p["dataset_rows_by_band"]) + " |"]  # fmt: skip
    for row in p["rows"]:
        if row["policy"] in shown:
            cells = " | ".join("—" if x is None else f"{100 * x:.1f} %"
                               for x in row["exceeds_by_band"])  # fmt: skip
            lines.append(f"| {row['policy']} | {cells} |")
    return [*lines, ""]


def table(r: dict[str, Any]) -> str:
    """The docs' tables."""
    t = r["tracking"]
    lines = [f"{r['episodes']:,} fresh scenarios (seed {r['seed']}), every S_x driven on the "
             f"{t['model'].upper()} model ({t['vehicle']}), steering lag "
             f"{t['controller']['actuator_lag']:g} s, the paper's cubic.", ""]  # fmt: skip
    for p in r["profiles"]:
        lines += [f"**{p['profile']}** (limit {p['a_lim']:.3f} m/s²; the tracked optimum meets "
                  f"it in {100 * p['feasible_rate']:.1f} % of the scenarios, "
                  f"{p['search_lane_changes'] / r['episodes']:.1f} driven lane changes each):",
                  "", "| policy | > limit + 5 % | not settled | mean driven T (s) | mean |S_x − "
                  "S_x*_tracked| (m) | RMS (m) | s per 10,000 plans |",
                  "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for row in p["rows"]:
            lines.append(
                f"| {row['policy']} | {100 * row['exceeds_rate']:.1f} % | "
                f"{100 * row['failed_rate']:.1f} % | {row['mean_driven_duration']:.2f} | "
                f"{row['mean_abs_sx_error']:.2f} | {row['rmse_sx']:.2f} | "
                f"{row['seconds_per_10k']:.4g} |"
            )
        lines += ["", *_band_table(p)]
    tg = r["targets"]
    for row in tg["rows"]:
        lines.append(
            f"- {row['policy']}: mean |S_x − S_x*_tracked| {row['mean_abs_sx_error']:.2f} m "
            f"(target ≤ {TARGET_SX:g} m: {'met' if row['sx_met'] else 'missed'}); above the "
            f"limit + 5 % in {100 * row['exceeds_rate']:.1f} % against the optimum's "
            f"{100 * row['optimum_exceeds_rate']:.1f} % (target: at most 1 point more: "
            f"{'met' if row['exceeds_met'] else 'missed'}); plan_batch {row['speedup']:,.0f}× "
            f"faster than the search (target ≥ {TARGET_SPEEDUP:,.0f}×: "
            f"{'met' if row['speedup_met'] else 'missed'})"
        )
    return "\n".join(lines) + "\n"


def new_planners(models: str | None, names: list[str], tracking: dict[str, Any]) -> dict[str, Any]:
    """The new planners, as ``NAME-driven``: the shipped ones, or those in ``models``
    (``NAME-driven``, else ``NAME``). A ``ValueError`` for one whose labels were not driven as
    ``tracking`` says: it would be scored against another optimum than it learnt."""
    from planner.catalog import DRIVEN_SUFFIX, entry, load, load_pretrained

    found = {}
    for n in names:
        if models is None:
            if entry(n + DRIVEN_SUFFIX).path.is_dir():
                found[n + DRIVEN_SUFFIX] = load_pretrained(n + DRIVEN_SUFFIX)
            continue
        for directory in (Path(models) / (n + DRIVEN_SUFFIX), Path(models) / n):
            if directory.is_dir():
                found[n + DRIVEN_SUFFIX] = load(directory)
                break
    for name, model in found.items():
        recorded = model.metadata.get("source", {}).get("tracking")
        if recorded != tracking:
            raise ValueError(
                f"{name} ({model.name}) was trained on labels driven as {recorded}, not as "
                f"--tracking and --actuator-lag say ({tracking})"
            )
    return found


def main(argv: list[str] | None = None) -> int:
    from threadpoolctl import threadpool_limits

    from planner.catalog import SHIPPED_PLANNERS, load_pretrained
    from planner.datasets import off_grid_scenarios
    from planner.tracking import tracking_settings
    from planner.training.summary import summary_rows

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.json:
        check_output_path("--json", args.json)
    tracking = tracking_settings(args.tracking, args.actuator_lag)
    assert tracking is not None  # (ks or st)
    wanted = {n for p in args.profiles for n in PROFILE_POLICIES[p]}
    names = [n for n in SHIPPED_PLANNERS if n in wanted]  # in training order
    try:
        new = new_planners(args.models, names, tracking)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not new:
        where = args.models or "planner/pretrained (the shipped -driven planners)"
        print(
            f"no planner in {where}: train them with lc-planner train --tracking "
            f"{args.tracking} --actuator-lag {args.actuator_lag:g} --suffix=-driven --out "
            f"{args.models or 'planner/pretrained'}"
        )
        return 2
    models = {n: load_pretrained(n) for n in names} | new
    X = off_grid_scenarios(args.episodes, args.seed)
    started = time.perf_counter()
    with threadpool_limits(limits=1):
        profiles = [compare_profile(args, p, X, models, tracking) for p in args.profiles]
    r = {"episodes": args.episodes, "seed": args.seed, "tracking": tracking,
         "models": args.models or "shipped", "profiles": profiles, "targets": targets(profiles),
         "training": summary_rows(new), "seconds": time.perf_counter() - started}  # fmt: skip
    print(table(r))
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "results": r}, args.json)  # fmt: skip
        print("wrote", args.json)
    full = args.episodes == TARGET_EPISODES and len(args.profiles) == len(PROFILE_POLICIES)
    return 1 if full and not r["targets"]["met"] else 0


if __name__ == "__main__":
    sys.exit(main())
