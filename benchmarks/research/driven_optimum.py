"""Where the optimum of the driven lane change leaves the closed form, and whether the search's
monotonicity holds: issue 32's measurement before training.

    .venv/bin/python benchmarks/research/driven_optimum.py --json results/driven_optimum.json
    .venv/bin/python benchmarks/research/driven_optimum.py --quick

The first line is the documented run (a few minutes); ``--quick`` (3 speeds, coarse scan) is a
smoke run whose numbers are not the documented ones.

1. **The departure.** At V_s = 20, 30, …, 120 km/h and S_y = 3.5 m, with a range that never
   binds ([5 m, twice the closed form]), the tracked optimum
   (:func:`lc_env.tracking.optimum.tracked_optimal_sx`, 0.1 m grid) of each profile, each family
   and each setting of ``--settings`` (the ST model of the BMW 320i with the default controller
   at actuator lags 0 and 0.1 s, and the KS model), against the family's closed form
   (:func:`lc_env.optimum.optimal_sx`): the ratio minus 1 (%) and the difference (m).
2. **Monotonicity.** For the same lane changes, every candidate from 5 m to 1.3 times the
   closed form on a ``--scan-step`` grid is driven, and the scan counts the lane changes where
   "meets the limit" (settled, driven peak at most the limit) is not false-then-true, and the
   steps where the driven peak rises with S_x.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from typing import Any

import numpy as np

from lc_env.validation import require_float
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

SY = 3.5
SX_MIN = 5.0
WIDE = 2.0
"""The range searched is [5 m, WIDE × the closed form]: it never binds (no driven optimum here is
near twice its closed form), and it keeps every lane change short enough to drive."""
SETTINGS = {
    "st": {"model": "st"},
    "st-lag-0.1": {"model": "st", "controller": {"actuator_lag": 0.1}},
    "ks": {"model": "ks"},
}
"""The tracking settings compared (:class:`lc_env.tracking.simulate.TrackingConfig` fields)."""
QUICK = {"speeds": (20.0, 70.0, 120.0), "scan_step": 1.0}


@dataclass(frozen=True)
class Args:
    """Speeds, settings, and where the numbers go."""

    speeds: tuple[float, ...] = arg(tuple(float(v) for v in range(20, 121, 10)), "km/h")
    settings: tuple[str, ...] = arg(tuple(SETTINGS), "tracking settings",
                                    choices=tuple(SETTINGS))  # fmt: skip
    scan_step: float = arg(0.25, "candidate spacing of the monotonicity scan, m")
    quick: bool = arg(False, "smoke size (not the documented numbers): 3 speeds, 1 m scan")
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        if not self.speeds or not self.settings:
            raise ValueError("speeds and settings: give at least one value each")
        for v in self.speeds:
            require_float("speeds", v, minimum=10.0, maximum=180.0)
        for name in self.settings:
            if name not in SETTINGS:
                raise ValueError(f"settings: unknown {name!r}; known: {', '.join(SETTINGS)}")
        require_float("scan_step", self.scan_step, 0.01, 10.0)


PROFILE_NAMES = ("baseline", "comfort", "mobility")


def departure(args: Args, setting: str, family: str) -> list[dict[str, Any]]:
    """Part 1 for one setting and family, every profile at every speed (one search: each lane
    change's is its own)."""
    from lc_env.optimum import optimal_sx
    from lc_env.profiles import PROFILE_LIMITS
    from lc_env.tracking.optimum import tracked_optimal_sx

    n = len(args.speeds)
    v = np.tile(np.array(args.speeds) / 3.6, len(PROFILE_NAMES))
    a = np.repeat([PROFILE_LIMITS[p] for p in PROFILE_NAMES], n)
    closed = optimal_sx(v, SX_MIN, 1e4, a, SY, family=family)
    got = tracked_optimal_sx(v, SX_MIN, WIDE * closed, a, SY, family=family,
                             tracking=SETTINGS[setting])  # fmt: skip
    rows = []
    for j, profile in enumerate(PROFILE_NAMES):
        sl = slice(j * n, (j + 1) * n)
        if not got.feasible[sl].all():
            raise RuntimeError(f"{setting}, {family}, {profile}: no S_x up to {WIDE:g} × the "
                               "closed form meets the limit; widen WIDE")  # fmt: skip
        rows.append({
            "setting": setting, "family": family, "profile": profile,
            "closed_form": closed[sl].tolist(), "tracked": got.sx[sl].tolist(),
            "ratio_pct": (100 * (got.sx[sl] / closed[sl] - 1)).tolist(),
            "difference": (got.sx[sl] - closed[sl]).tolist(),
            "feasible": got.feasible[sl].tolist(), "lane_changes": got.lane_changes,
        })  # fmt: skip
    return rows


def monotonicity(args: Args, setting: str, family: str) -> list[dict[str, Any]]:
    """Part 2 for one setting and family, every profile: every candidate up to 1.3 × the
    closed form, all driven together."""
    from lc_env.optimum import optimal_sx, within_limit
    from lc_env.profiles import PROFILE_LIMITS
    from lc_env.tracking.simulate import track

    v_all, sx_all, owner, lim = [], [], [], []
    for j, profile in enumerate(PROFILE_NAMES):
        a = PROFILE_LIMITS[profile]
        for i, kmh in enumerate(args.speeds):
            v = kmh / 3.6
            top = 1.3 * float(optimal_sx(v, SX_MIN, 1e4, a, SY, family=family))
            sx = np.arange(SX_MIN, top, args.scan_step)
            v_all.append(np.full(sx.size, v))
            sx_all.append(sx)
            owner.append(np.full(sx.size, j * len(args.speeds) + i))
            lim.append(np.full(sx.size, a))
    v_arr, sx_arr, who, a_arr = (np.concatenate(x) for x in (v_all, sx_all, owner, lim))
    d = track(v_arr, sx_arr, SY, family, SETTINGS[setting])
    meets = d.ok & within_limit(d.peak_lateral_accel, a_arr)
    rows = []
    for j, profile in enumerate(PROFILE_NAMES):
        bent, rises, lanes = [], 0, 0
        for i, kmh in enumerate(args.speeds):
            mine = who == j * len(args.speeds) + i
            m, pk = meets[mine], d.peak_lateral_accel[mine]
            first = int(np.argmax(m)) if m.any() else m.size
            if not m[first:].all():
                bent.append(kmh)
            rises += int((np.diff(pk) > 0).sum())
            lanes += int(mine.sum())
        rows.append({
            "setting": setting, "family": family, "profile": profile,
            "lane_changes": lanes, "not_monotone_at_kmh": bent,
            "rising_steps": rises, "steps": lanes - len(args.speeds),
        })  # fmt: skip
    return rows


def table(r: dict[str, Any]) -> str:
    """The docs' tables."""
    speeds = r["speeds_kmh"]
    head = " | ".join(f"{v:g}" for v in speeds)
    lines = ["Tracked optimum over the closed form, minus 1, in % (S_y 3.5 m, range never "
             "binding, 0.1 m grid), at each speed (km/h):", "",
             f"| setting | family | profile | {head} | max (m) |",
             "|---|---|---|" + "---:|" * (len(speeds) + 1)]  # fmt: skip
    for row in r["departure"]:
        cells = " | ".join(f"{x:+.1f}" for x in row["ratio_pct"])
        worst = max(row["difference"], key=abs)
        lines.append(f"| {row['setting']} | {row['family']} | {row['profile']} | {cells} | "
                     f"{worst:+.1f} |")  # fmt: skip
    bent = [m for m in r["monotonicity"] if m["not_monotone_at_kmh"]]
    rises = sum(m["rising_steps"] for m in r["monotonicity"])
    steps = sum(m["steps"] for m in r["monotonicity"])
    lanes = sum(m["lane_changes"] for m in r["monotonicity"])
    lines += ["", f"Monotonicity scan ({r['scan_step']:g} m steps from 5 m to 1.3 × the closed "
              f"form, {lanes:,} lane changes): \"meets the limit\" is false-then-true for good "
              f"in {'every case' if not bent else 'all but ' + str(len(bent)) + ' cases'}; "
              f"the driven peak rises with S_x in {rises:,} of {steps:,} steps "
              f"({100 * rises / max(steps, 1):.2f} %)."]  # fmt: skip
    for m in bent:
        lines.append(
            f"- not monotone: {m['setting']}, {m['family']}, {m['profile']} at "
            f"{', '.join(f'{v:g}' for v in m['not_monotone_at_kmh'])} km/h"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from threadpoolctl import threadpool_limits

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.quick:
        args = dataclasses.replace(args, **QUICK)
    if args.json:
        check_output_path("--json", args.json)
    started = time.perf_counter()
    dep, mono = [], []
    with threadpool_limits(limits=1):
        for setting in args.settings:
            for family in ("cubic", "quintic"):
                dep += departure(args, setting, family)
                mono += monotonicity(args, setting, family)
    r = {"speeds_kmh": list(args.speeds), "scan_step": args.scan_step, "sy": SY,
         "settings": {k: SETTINGS[k] for k in args.settings}, "departure": dep,
         "monotonicity": mono, "quick": args.quick,
         "seconds": time.perf_counter() - started}  # fmt: skip
    print(table(r))
    if args.quick:
        print("(--quick: smoke size, not the documented numbers)")
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "results": r}, args.json)  # fmt: skip
        print("wrote", args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
