"""Planned against driven: issue 28's targets for lane changes tracked on the CommonRoad
single-track model, and the tracking's speed.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/research/tracking_targets.py --json results/tracking_targets.json
    .venv/bin/python benchmarks/research/tracking_targets.py --quick

The first line is the documented run (the full sizes are the defaults; it times things, so run
it on an otherwise idle machine: about four minutes); ``--quick`` is a smoke run
(3 speeds, N = 200, one repeat, steps down to 5 ms) whose numbers are not the documented ones. Needs
``commonroad-vehicle-models`` (the ``commonroad`` extra) for the library's loop of part 4.

1. **Planned against driven.** Every lane change changes lanes by S_y = 3.5 m at V_s = 20, 30, …,
   120 km/h on each profile's optimum S_x (:func:`lc_env.optimum.optimal_sx` with the range
   [5, 10⁴] m, i.e. unconstrained: its planned peak |a_y| is the profile's limit), both families,
   driven by :func:`lc_env.tracking.simulate.track` on the ST model of the BMW 320i with the
   default controller and with a 0.1 s actuator lag (and on the KS model for reference, no
   lag). Per lane change: planned peak |a_y| (``family.peak_accel`` · S_y V² / S_x²), driven
   peak and their ratio; planned and driven RMS |a_y|; max lateral tracking error; max steering
   angle and rate, and whether a limit saturated; the jerk (the driven a_y sampled at 10 Hz,
   the filter of :mod:`lc_env.tracking.simulate`, against the same filter on the planned a_y;
   and the planned closed form, whose cubic has impulses at both ends); planned and driven
   duration, settle time.
2. **Geometry against tracking.** A car that followed the path exactly at path speed V would
   feel V² κ, κ = y'' / (1 + y'²)^{3/2}; the plan's closed form is V² y''. The geometric part is
   max V² κ (on 200,001 points of the path) over the closed form, the tracking part the driven
   peak over max V² κ: their product is the driven-to-planned ratio.
3. **Step-size convergence.** The driven peak and duration of the baseline optimum at 20, 60 and
   120 km/h with control and RK4 steps of 20, 10, 5 and 2.5 ms, against the finest; the
   environments use :class:`~lc_env.tracking.simulate.TrackingConfig`'s default, 10 ms.
4. **Speed.** ``--sizes[-1]`` seeded random lane changes (V_s uniform on 20–120 km/h, S_x the
   baseline optimum × uniform 0.7–1.3, either family, either side), milliseconds per lane
   change: ``track`` on the first N of them at once, for each N of ``--sizes`` (one call per
   family); a per-episode loop of ``track`` with N = 1; and a per-episode loop over the
   library's own function: the same control law in plain Python (:func:`library_lane_change`),
   each RK4 stage a call of ``vehiclemodels.vehicle_dynamics_st.vehicle_dynamics_st``. The loops
   are timed on the first ``--loop-episodes`` and ``--library-episodes`` lane changes and given
   per lane change, and the library's loop is checked to have given ``track``'s figures on the
   episodes both timed. One BLAS thread (``threadpoolctl``) throughout; each figure the median
   of ``--repeat`` timed runs. The library's loop does what ``track`` does, including its early
   stop once every lane change has settled (when ``track`` has one).

Exit status 1 if a target is missed: the quintic on the ST model, baseline and comfort
profiles, default controller, within 5 % of its planned peak and 0.05 m of its path at every
speed; and, when ``--sizes`` has 10,000, the vectorized tracking at N = 10,000 at least 20× the
library's per-episode loop.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from typing import Any

import numpy as np

from lc_env.families import FAMILIES, Family
from lc_env.profiles import PROFILE_LIMITS, PROFILES
from lc_env.tracking.vehicles import VEHICLES
from lc_env.validation import require_choice, require_float, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

SY = 3.5
"""The lateral displacement of every lane change, m (the environment's lane width)."""
SX_RANGE = (5.0, 1e4)
"""The S_x range of the optimum: wide enough that it never binds at 20–120 km/h."""
TARGET_EXCESS = 0.05
TARGET_ERROR = 0.05
TARGET_N = 10_000
TARGET_SPEEDUP = 20.0
DENSE = 200_001
"""Points of a path on which its largest curvature is found."""
LIBRARY_ID = {"ford_escort": 1, "bmw320i": 2, "vw_vanagon": 3}
"""The library's ``setup_vehicle_parameters(vehicle_id=...)`` of each named set."""
QUICK = {"speeds": (20.0, 120.0), "convergence_speeds": (60.0,), "sizes": (200,),
         "loop_episodes": 8, "library_episodes": 4, "repeat": 1,
         "steps": (0.02, 0.01, 0.005)}  # fmt: skip
"""What ``--quick`` replaces."""


@dataclass(frozen=True)
class Args:
    """Speeds, steps and sizes of the measurement, and where the numbers go."""

    speeds: tuple[float, ...] = arg(tuple(float(v) for v in range(20, 121, 10)),
                                    "speeds of parts 1-2, km/h")  # fmt: skip
    vehicle: str = arg("bmw320i", "parameter set", choices=tuple(VEHICLES))
    lags: tuple[float, ...] = arg((0.0, 0.1), "actuator lags of the ST rows, s")
    convergence_speeds: tuple[float, ...] = arg((20.0, 60.0, 120.0),
                                                "speeds of the step-size test, km/h")  # fmt: skip
    steps: tuple[float, ...] = arg((0.02, 0.01, 0.005, 0.0025),
                                   "control and RK4 steps of the step-size test, s")  # fmt: skip
    sizes: tuple[int, ...] = arg((100, 1_000, TARGET_N), "numbers N of lane changes timed at once")
    loop_episodes: int = arg(50, "lane changes the per-episode loop of track is timed on")
    library_episodes: int = arg(100, "lane changes the library's per-episode loop is timed on")
    repeat: int = arg(3, "timed runs per speed figure")
    seed: int = arg(0, "seed of part 4's lane changes")
    quick: bool = arg(
        False,
        "smoke sizes (not the documented numbers): --speeds 20 60 120 "
        "--sizes 200 --loop-episodes 8 --library-episodes 4 --repeat 1 --steps 0.02 0.01 0.005",
    )
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_choice("vehicle", self.vehicle, tuple(VEHICLES))
        for name in ("speeds", "convergence_speeds", "lags", "steps", "sizes"):
            if not getattr(self, name):
                raise ValueError(f"{name}: give at least one value")
        for v in (*self.speeds, *self.convergence_speeds):
            require_float("speeds", v, minimum=10.0, maximum=180.0)
        for lag in self.lags:
            require_float("lags", lag, minimum=0.0, maximum=1.0)
        for dt in self.steps:
            require_float("steps", dt, minimum=1e-4, maximum=0.05)
        for n in self.sizes:
            require_int("sizes", n, minimum=1, maximum=1_000_000)
        require_int("loop_episodes", self.loop_episodes, minimum=1, maximum=max(self.sizes))
        require_int("library_episodes", self.library_episodes, minimum=1, maximum=max(self.sizes))
        require_int("repeat", self.repeat, minimum=1)
        require_int("seed", self.seed, minimum=0)


# --- parts 1 and 2: planned against driven ------------------------------------------------


def optimum(fam: str, profile: str, speed: np.ndarray) -> np.ndarray:
    """The profile's optimum S_x (m) at ``speed`` (m/s) for S_y = 3.5 m."""
    from lc_env.optimum import optimal_sx

    return optimal_sx(speed, *SX_RANGE, PROFILE_LIMITS[profile], SY, family=fam)


def geometric_peak(fam: Family, speed: np.ndarray, sx: np.ndarray) -> np.ndarray:
    """max V² κ along each path (m/s²): what a car following it exactly at path speed V feels."""
    r = np.linspace(0.0, 1.0, DENSE)
    out = np.empty(len(sx))
    for i, (v, s) in enumerate(zip(speed, sx)):
        dy = SY / s * fam.shape(r, 1)
        ddy = SY / s**2 * fam.shape(r, 2)
        out[i] = v * v * np.max(np.abs(ddy) / (1.0 + dy * dy) ** 1.5)
    return out


def driven_row(model: str, fam_name: str, profile: str, lag: float, args: Args) -> dict:
    """One row of part 1: a profile's optimum driven at every speed of ``args.speeds``."""
    from lc_env.tracking.scores import sampled_planned_jerk
    from lc_env.tracking.simulate import TrackingConfig, track

    fam = FAMILIES[fam_name]
    kmh = np.array(args.speeds, dtype=np.float64)
    v = kmh / 3.6
    sx = optimum(fam_name, profile, v)
    cfg = TrackingConfig(model=model, vehicle=args.vehicle, controller={"actuator_lag": lag})
    d = track(v, sx, SY, fam_name, cfg)
    planned = fam.peak_accel * SY * v**2 / sx**2
    geometric = geometric_peak(fam, v, sx)
    jerk_10hz = sampled_planned_jerk(v, sx, SY, fam)
    speeds = []
    for i in range(len(v)):
        got = d.row(i)
        speeds.append({
            "speed_kmh": float(kmh[i]), "sx": float(sx[i]),
            "planned_peak": float(planned[i]), "driven_peak": got["peak_lateral_accel"],
            "ratio": got["peak_lateral_accel"] / float(planned[i]),
            "geometric_peak": float(geometric[i]),
            "geometric_ratio": float(geometric[i] / planned[i]),
            "tracking_ratio": got["peak_lateral_accel"] / float(geometric[i]),
            "planned_rms": float(fam.rms_accel * SY * v[i] ** 2 / sx[i] ** 2),
            "driven_rms": got["rms_lateral_accel"],
            "max_lateral_tracking_error": got["max_lateral_tracking_error"],
            "max_steering_angle": got["max_steering_angle"],
            "max_steering_rate": got["max_steering_rate"],
            "steering_saturated": got["steering_saturated"],
            "planned_jerk": float(fam.peak_jerk * SY * v[i] ** 3 / sx[i] ** 3),
            "planned_jerk_impulses": fam.end_step,
            "planned_jerk_10hz": float(jerk_10hz[i]), "driven_jerk_10hz": got["lateral_jerk"],
            "planned_duration": float(sx[i] / v[i]), "driven_duration": got["duration"],
            "settle_time": got["settle_time"], "ok": got["ok"], "physical": got["physical"],
        })  # fmt: skip
    excess = [abs(s["ratio"] - 1.0) for s in speeds]
    return {
        "model": model, "family": fam_name, "profile": profile, "actuator_lag": lag,
        "a_lim": PROFILE_LIMITS[profile], "speeds": speeds,
        "max_abs_excess": max(excess),
        "max_excess": max(s["ratio"] - 1.0 for s in speeds),
        "max_lateral_tracking_error": max(s["max_lateral_tracking_error"] for s in speeds),
        "saturated_at_kmh": [s["speed_kmh"] for s in speeds if s["steering_saturated"]],
        "all_ok": all(s["ok"] for s in speeds), "all_physical": all(s["physical"] for s in speeds),
    }  # fmt: skip


def driven_rows(args: Args) -> list[dict]:
    """Part 1 and 2: ST at every lag, KS without one; both families, every profile."""
    rows = []
    for model, lags in (("st", args.lags), ("ks", (0.0,))):
        for fam in FAMILIES:
            for profile in PROFILES:
                for lag in lags:
                    rows.append(driven_row(model, fam, profile, lag, args))
    return rows


# --- part 3: step-size convergence ----------------------------------------------------------


def convergence(args: Args) -> dict:
    """Driven peak and duration of the baseline optimum at each step, against the finest."""
    from lc_env.tracking.simulate import TrackingConfig, track

    kmh = np.array(args.convergence_speeds, dtype=np.float64)
    v = kmh / 3.6
    steps = sorted(args.steps, reverse=True)
    finest = steps[-1]
    chosen = TrackingConfig().dt
    out: dict[str, Any] = {"steps": steps, "finest": finest, "chosen_dt": chosen,
                           "speeds_kmh": kmh.tolist(), "families": {}}  # fmt: skip
    worst = {"peak": 0.0, "duration": 0.0}
    for fam in FAMILIES:
        sx = optimum(fam, "baseline", v)
        runs = {
            dt: track(v, sx, SY, fam, TrackingConfig(vehicle=args.vehicle, dt=dt)) for dt in steps
        }
        ref = runs[finest]
        rows = []
        for i in range(len(v)):
            by_step = []
            for dt in steps:
                d = runs[dt]
                by_step.append({
                    "dt": dt, "peak": float(d.peak_lateral_accel[i]),
                    "duration": float(d.duration[i]),
                    "peak_vs_finest": float(d.peak_lateral_accel[i] / ref.peak_lateral_accel[i] - 1),
                    "duration_vs_finest": float(d.duration[i] - ref.duration[i]),
                })  # fmt: skip
                if dt == chosen:
                    worst["peak"] = max(worst["peak"], abs(by_step[-1]["peak_vs_finest"]))
                    worst["duration"] = max(
                        worst["duration"], abs(by_step[-1]["duration_vs_finest"])
                    )
            rows.append({"speed_kmh": float(kmh[i]), "sx": float(sx[i]), "steps": by_step})
        out["families"][fam] = rows
    out["chosen_vs_finest"] = (
        {"max_abs_peak": worst["peak"], "max_abs_duration": worst["duration"]}
        if chosen in steps
        else None
    )
    return out


# --- part 4: speed --------------------------------------------------------------------------

_SHAPES = {
    "cubic": (
        lambda r: r * r * (3.0 - 2.0 * r),
        lambda r: 6.0 * r * (1.0 - r),
        lambda r: 6.0 * (1.0 - 2.0 * r),
    ),
    "quintic": (
        lambda r: r**3 * (10.0 + r * (-15.0 + 6.0 * r)),
        lambda r: 30.0 * (r * (1.0 - r)) ** 2,
        lambda r: 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r),
    ),
}
"""The families' s, s', s'' on one float (the expressions of :meth:`lc_env.families.Family.shape`)."""


def library_lane_change(
    v0: float, sx: float, sy: float, fam: str, cfg: Any, dynamics: Any, lib_p: Any
) -> dict[str, float | bool]:
    """One lane change driven as :func:`lc_env.tracking.simulate.track` drives it, in plain
    Python floats, with ``dynamics`` (the library's ``vehicle_dynamics_st``, parameters
    ``lib_p``) at each RK4 stage: the same path projection, control law (the same gains) and
    figures, one vehicle at a time. ST, any actuator lag; returns :class:`Driven`'s fields."""
    from lc_env.tracking import simulate
    from lc_env.tracking.controller import gains
    from lc_env.tracking.simulate import (
        JERK_SAMPLE,
        PHYSICAL_LIMIT,
        SETTLE_HEADING,
        SETTLE_LATERAL,
    )

    # track stops a lane change early once it has settled for this long (None: it runs the
    # whole window): the loop does what track does.
    settled_for = getattr(simulate, "SETTLED_FOR", None)
    s0, s1, s2 = _SHAPES[fam]
    p, dt, law = cfg.vehicle, cfg.dt, cfg.controller
    lag, speed_gain = law.actuator_lag, law.speed_gain
    sched = gains("st", p, dt, law)
    K, g, C = (a[0].tolist() for a in sched.at(np.array([v0])))
    nodes = sched.nodes.tolist()
    s_min, s_max, r_min, r_max = (p.steering_min, p.steering_max, p.steering_rate_min,
                                  p.steering_rate_max)  # fmt: skip

    def path(x: float) -> tuple[float, float, float]:
        r = x / sx
        rc = min(max(r, 0.0), 1.0)
        if 0.0 < r < 1.0:
            return sy * s0(rc), sy / sx * s1(rc), sy / sx**2 * s2(rc)
        return sy * s0(rc), 0.0, 0.0

    def curvature(x: float) -> float:
        _, dy, ddy = path(x)
        return ddy / (1.0 + dy * dy) ** 1.5

    T = sx / v0
    t_end = T + cfg.settle_window
    steps = int(math.ceil(t_end / dt))
    jerk_every = max(1, int(round(JERK_SAMPLE / dt)))
    x = [0.0, 0.0, 0.0, v0, 0.0, 0.0, 0.0]
    delta_c = 0.0
    peak = sq_sum = sq_at_settle = last_out = jerk = a_sample = 0.0
    max_err = max_delta = max_rate = 0.0
    sq_at_T: float | None = None
    saturated = diverged = False
    for k in range(steps + 1):
        t = k * dt
        if t > t_end:
            break
        X, Y = x[0], x[1]
        xp = X  # the foot point: two Newton steps from x = X
        for _ in range(2):
            y, dy, ddy = path(xp)
            dF = 1.0 + dy * dy + (y - Y) * ddy
            xp = xp - ((xp - X) + (y - Y) * dy) / (dF if abs(dF) > 1e-9 else 1.0)
        yp, dyp, _ = path(xp)
        theta = math.atan(dyp)
        e_y = -(X - xp) * math.sin(theta) + (Y - yp) * math.cos(theta)
        e_psi = x[4] - theta
        ahead = [curvature(xp + x[3] * node) for node in nodes]
        kappa = ahead[0]
        delta = x[2]
        z = [e_y - kappa * g[0], e_psi - kappa * g[1], x[5] - kappa * g[2], x[6] - kappa * g[3],
             delta - kappa * g[-1]]  # fmt: skip
        if lag > 0:
            z.append(delta_c - kappa * g[-1])
        u_cmd = sum(c * a for c, a in zip(C, ahead)) - sum(kk * zz for kk, zz in zip(K, z))
        rate = min(max(u_cmd, r_min), r_max)
        if lag > 0:
            target = delta_c + rate * dt
            sat = u_cmd != rate or target > s_max or target < s_min
            delta_c = min(max(target, s_min), s_max)
            rate = min(max((delta_c - delta) / lag, r_min), r_max)
        else:
            target = delta + rate * dt
            step_to = min(max(target, s_min), s_max)
            sat = u_cmd != rate or step_to != target
            rate = (step_to - delta) / dt
        u = [rate, speed_gain * (v0 - x[3])]
        k1 = dynamics(x, u, p=lib_p)
        a_y = k1[3] * math.sin(x[6]) + x[3] * math.cos(x[6]) * (k1[6] + x[5])
        k2 = dynamics([a + 0.5 * dt * b for a, b in zip(x, k1)], u, p=lib_p)
        k3 = dynamics([a + 0.5 * dt * b for a, b in zip(x, k2)], u, p=lib_p)
        k4 = dynamics([a + dt * b for a, b in zip(x, k3)], u, p=lib_p)
        x_new = [a + (dt / 6.0) * (b + 2.0 * c + 2.0 * d + e)
                 for a, b, c, d, e in zip(x, k1, k2, k3, k4)]  # fmt: skip
        # The running figures (lc_env.tracking.simulate._Figures).
        peak, max_err = max(peak, abs(a_y)), max(max_err, abs(e_y))
        max_delta, max_rate = max(max_delta, abs(delta)), max(max_rate, abs(rate))
        saturated = saturated or bool(sat)
        if k % jerk_every == 0:
            if k > 0:
                jerk = max(jerk, abs(a_y - a_sample) / (jerk_every * dt))
            a_sample = a_y
        sq_next = sq_sum + a_y * a_y * dt
        if not (abs(x[1] - sy) <= SETTLE_LATERAL and abs(x[4]) <= SETTLE_HEADING):
            last_out, sq_at_settle = t + dt, sq_next
        if sq_at_T is None and t + dt >= T:
            sq_at_T = sq_next
        sq_sum = sq_next
        if abs(e_y) > cfg.lateral_bound or not all(math.isfinite(a) for a in x_new):
            diverged = True
            break
        x = x_new
        if (
            settled_for is not None
            and k % 10 == 0
            and (t >= t_end or (t >= T and last_out <= t - settled_for))
        ):
            break  # track's early stop: settled for good
    duration = max(T, last_out)
    at_T = sq_sum if sq_at_T is None else sq_at_T
    sq = sq_at_settle if last_out > T else at_T
    return {
        "peak_lateral_accel": peak, "rms_lateral_accel": math.sqrt(sq / duration),
        "lateral_jerk": jerk, "duration": duration, "settle_time": last_out,
        "max_lateral_tracking_error": max_err, "max_steering_angle": max_delta,
        "max_steering_rate": max_rate, "steering_saturated": saturated,
        "ok": not diverged and last_out < t_end - dt, "physical": peak <= PHYSICAL_LIMIT,
    }  # fmt: skip


def random_lane_changes(n: int, seed: int) -> dict[str, np.ndarray]:
    """Part 4's lane changes: V_s (m/s), S_x (m), S_y (m, either side) and the family index
    (0 cubic, 1 quintic)."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(20.0, 120.0, n) / 3.6
    fam = rng.integers(0, 2, n)
    factor = rng.uniform(0.7, 1.3, n)
    sy = SY * rng.choice([-1.0, 1.0], n)
    sx = np.empty(n)
    for i, name in enumerate(FAMILIES):
        sx[fam == i] = optimum(name, "baseline", v[fam == i]) * factor[fam == i]
    return {"speed": v, "sx": sx, "sy": sy, "family": fam}


def _ms(timing: Any, per_run: int) -> dict[str, float]:
    """Milliseconds per lane change: median, min and max over the timed runs."""
    return {"median_ms": 1e3 * timing.median / per_run, "min_ms": 1e3 * timing.min / per_run,
            "max_ms": 1e3 * timing.max / per_run}  # fmt: skip


def speed(args: Args) -> dict:
    """Part 4 (one BLAS thread is the caller's)."""
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    from lc_env.tracking.simulate import TrackingConfig, track
    from planner.perf.timing import measure

    cfg = TrackingConfig(vehicle=args.vehicle)
    lib_p = setup_vehicle_parameters(vehicle_id=LIBRARY_ID[args.vehicle])
    names = tuple(FAMILIES)
    lc = random_lane_changes(max(args.sizes), args.seed)

    def vectorized(n: int) -> Any:
        idx = [np.flatnonzero(lc["family"][:n] == i) for i in range(len(names))]

        def run(k: int) -> None:
            for _ in range(k):
                for name, m in zip(names, idx):
                    if m.size:
                        track(lc["speed"][m], lc["sx"][m], lc["sy"][m], name, cfg)

        return run

    def one(i: int) -> tuple:
        return lc["speed"][i], lc["sx"][i], lc["sy"][i], names[lc["family"][i]]

    checked = min(args.loop_episodes, args.library_episodes)
    ours: list[dict] = []
    theirs: list[dict] = []

    def episode_loop(k: int) -> None:
        for _ in range(k):
            ours.clear()
            for i in range(args.loop_episodes):
                v, sx, sy, name = one(i)
                ours.append(track([v], [sx], [sy], name, cfg).row(0))

    def library_loop(k: int) -> None:
        for _ in range(k):
            theirs.clear()
            for i in range(args.library_episodes):
                v, sx, sy, name = one(i)
                theirs.append(library_lane_change(v, sx, sy, name, cfg, vehicle_dynamics_st, lib_p))

    load_before = os.getloadavg()
    rows = []
    for n in args.sizes:
        rows.append({"n": n, **_ms(measure(vectorized(n), 1, args.repeat), n)})
    episode = _ms(measure(episode_loop, 1, args.repeat, warmup=0), args.loop_episodes)
    library = _ms(measure(library_loop, 1, args.repeat, warmup=0), args.library_episodes)
    load_after = os.getloadavg()
    # The library's loop drove the lane changes as track did (the last timed runs' figures).
    difference = {"peak_lateral_accel": 0.0, "max_lateral_tracking_error": 0.0, "duration": 0.0}
    same_flags = True
    for a, b in zip(ours[:checked], theirs[:checked]):
        for key in difference:
            difference[key] = max(difference[key], abs(b[key] - a[key]) / max(abs(a[key]), 1e-12))
        same_flags &= all(a[k] == b[k] for k in ("steering_saturated", "ok", "physical"))
    for r in rows:
        r["x_episode_loop"] = episode["median_ms"] / r["median_ms"]
        r["x_library_loop"] = library["median_ms"] / r["median_ms"]
    at_target = next((r["x_library_loop"] for r in rows if r["n"] == TARGET_N), None)
    met = None if at_target is None else bool(at_target >= TARGET_SPEEDUP)
    return {
        "vectorized": rows,
        "episode_loop": episode | {"timed_on": args.loop_episodes},
        "library_loop": library | {"timed_on": args.library_episodes},
        "library_matches_track": {
            "episodes": checked,
            "max_relative_difference": difference,
            "same_flags": bool(same_flags),
        },
        "target": {"n": TARGET_N, "min_speedup": TARGET_SPEEDUP, "speedup": at_target, "met": met},
        "load_average": {"before": list(load_before), "after": list(load_after)},
    }


# --- the targets, the table and main ------------------------------------------------------


def targets(rows: list[dict]) -> dict:
    """The accuracy target (quintic, ST, baseline and comfort, every lag: met or not; the
    issue's target is at lag 0) and the cubic's excess, per lag."""
    out: dict[str, Any] = {"quintic": [], "cubic_excess": []}
    for r in rows:
        if r["model"] != "st":
            continue
        if r["family"] == "quintic" and r["profile"] in ("baseline", "comfort"):
            out["quintic"].append({
                "profile": r["profile"], "actuator_lag": r["actuator_lag"],
                "max_abs_excess": r["max_abs_excess"],
                "max_lateral_tracking_error": r["max_lateral_tracking_error"],
                "met": bool(r["max_abs_excess"] < TARGET_EXCESS
                            and r["max_lateral_tracking_error"] <= TARGET_ERROR),
            })  # fmt: skip
        if r["family"] == "cubic":
            out["cubic_excess"].append({"profile": r["profile"], "actuator_lag": r["actuator_lag"],
                                        "max_excess": r["max_excess"]})  # fmt: skip
    out["met"] = all(q["met"] for q in out["quintic"] if q["actuator_lag"] == 0.0)
    return out


def _label(r: dict) -> str:
    return r["model"].upper() + (f", lag {r['actuator_lag']:g} s" if r["actuator_lag"] else "")


def _span(values: list[float], fmt: str) -> str:
    lo, hi = min(values), max(values)
    return format(lo, fmt) if format(lo, fmt) == format(hi, fmt) else f"{lo:{fmt}}–{hi:{fmt}}"


def table(r: dict) -> str:
    """The results as Markdown (also the docs' generated block)."""
    rows = r["rows"]
    kmh = [s["speed_kmh"] for s in rows[0]["speeds"]]
    head = " | ".join(f"{v:g}" for v in kmh)
    lines = [
        f"S_y = {SY:g} m on each profile's optimum S_x, {r['vehicle']}, {1e3 * r['dt']:g} ms steps. "
        "Driven peak |a_y| over planned, minus 1, in %, at each speed (km/h):",
        "",
        f"| family | profile | model | {head} | max error (mm) | saturated at (km/h) |",
        "|---|---|---|" + "---:|" * len(kmh) + "---:|---|",
    ]
    for row in rows:
        cells = " | ".join(f"{100 * (s['ratio'] - 1):+.1f}" for s in row["speeds"])
        sat = ", ".join(f"{v:g}" for v in row["saturated_at_kmh"]) or "–"
        flags = "" if row["all_ok"] and row["all_physical"] else (
            " (not settled)" if not row["all_ok"] else " (above 0.8 g)")  # fmt: skip
        lines.append(f"| {row['family']} | {row['profile']} | {_label(row)} | {cells} | "
                     f"{1e3 * row['max_lateral_tracking_error']:.1f} | {sat}{flags} |")  # fmt: skip
    lines += ["", "Geometry and tracking, mobility profile (ST): max V²κ over V²y''_max "
              "(geometric) and the driven peak over max V²κ (tracking), minus 1, in %:", "",
              f"| family | part | {head} |", "|---|---|" + "---:|" * len(kmh)]  # fmt: skip
    for fam in FAMILIES:
        mob = [x for x in rows if x["model"] == "st" and x["family"] == fam
               and x["profile"] == "mobility"]  # fmt: skip
        if not mob:
            continue
        cells = " | ".join(f"{100 * (s['geometric_ratio'] - 1):+.1f}" for s in mob[0]["speeds"])
        lines.append(f"| {fam} | geometric | {cells} |")
        for row in mob:
            cells = " | ".join(f"{100 * (s['tracking_ratio'] - 1):+.1f}" for s in row["speeds"])
            lines.append(f"| {fam} | tracking, {_label(row)} | {cells} |")
    lines += ["", "Jerk (a_y sampled at 10 Hz), steering and duration over the speeds:", "",
              "| family | profile | model | driven jerk (m/s³) | planned jerk, same filter | "
              "max steering rate (rad/s) | driven − planned duration (s) |",
              "|---|---|---|---:|---:|---:|---:|"]  # fmt: skip
    for row in rows:
        s = row["speeds"]
        lines.append(
            f"| {row['family']} | {row['profile']} | {_label(row)} | "
            f"{_span([x['driven_jerk_10hz'] for x in s], '.2f')} | "
            f"{_span([x['planned_jerk_10hz'] for x in s], '.2f')} | "
            f"{_span([x['max_steering_rate'] for x in s], '.3f')} | "
            f"{_span([x['driven_duration'] - x['planned_duration'] for x in s], '+.2f')} |"
        )
    c = r["convergence"]
    steps = c["steps"]
    lines += ["", f"Step size (baseline optimum, ST, no lag): driven peak and duration against "
              f"the finest step, {1e3 * c['finest']:g} ms:", "",
              "| family | km/h | " + " | ".join(f"{1e3 * dt:g} ms" for dt in steps) + " |",
              "|---|---:|" + "---:|" * len(steps)]  # fmt: skip
    for fam, by_speed in c["families"].items():
        for row in by_speed:
            cells = []
            for s in row["steps"]:
                if s["dt"] == c["finest"]:
                    cells.append(f"{s['peak']:.3f} m/s², {s['duration']:.2f} s")
                else:
                    cells.append(f"{100 * s['peak_vs_finest']:+.2f} %, "
                                 f"{s['duration_vs_finest']:+.2f} s")  # fmt: skip
            lines.append(f"| {fam} | {row['speed_kmh']:g} | " + " | ".join(cells) + " |")
    if c["chosen_vs_finest"] is not None:
        w = c["chosen_vs_finest"]
        lines += ["", f"The environments' step, {1e3 * c['chosen_dt']:g} ms, is within "
                  f"{100 * w['max_abs_peak']:.2f} % (peak) and {w['max_abs_duration']:.2f} s "
                  f"(duration) of {1e3 * c['finest']:g} ms."]  # fmt: skip
    sp = r["speed"]
    lib, ep = sp["library_loop"], sp["episode_loop"]
    lines += ["", "Speed, ms per tracked lane change (ST, one BLAS thread; median of the "
              "timed runs [min–max]):", "",
              "| how | ms per lane change | library loop / this |", "|---|---:|---:|"]  # fmt: skip
    for row in sp["vectorized"]:
        lines.append(f"| `track`, N = {row['n']:,} at once | {row['median_ms']:.3f} "
                     f"[{row['min_ms']:.3f}–{row['max_ms']:.3f}] | "
                     f"{row['x_library_loop']:.1f}× |")  # fmt: skip
    lines.append(f"| `track` with N = 1, per episode (timed on {ep['timed_on']:,}) | "
                 f"{ep['median_ms']:.2f} [{ep['min_ms']:.2f}–{ep['max_ms']:.2f}] | "
                 f"{lib['median_ms'] / ep['median_ms']:.1f}× |")  # fmt: skip
    lines.append(f"| the library's `vehicle_dynamics_st`, per episode (timed on "
                 f"{lib['timed_on']:,}) | {lib['median_ms']:.2f} [{lib['min_ms']:.2f}–"
                 f"{lib['max_ms']:.2f}] | 1.0× |")  # fmt: skip
    t = sp["target"]
    if t["speedup"] is not None:
        lines += ["", f"At N = {t['n']:,} the vectorized tracking is {t['speedup']:.1f}× the "
                  f"library's per-episode loop (target ≥ {t['min_speedup']:g}×: "
                  f"{'met' if t['met'] else 'missed'})."]  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from threadpoolctl import threadpool_info, threadpool_limits

    from lc_env.tracking.simulate import TrackingConfig

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.quick:
        args = dataclasses.replace(args, **QUICK)
    if args.json:
        check_output_path("--json", args.json)
    try:
        import vehiclemodels  # noqa: F401
    except ModuleNotFoundError:
        print("needs commonroad-vehicle-models: pip install 'lc-planner[commonroad]'")
        return 2
    started = time.perf_counter()
    with threadpool_limits(limits=1):
        threads = sorted({(p["internal_api"], p["num_threads"]) for p in threadpool_info()})
        rows = driven_rows(args)
        conv = convergence(args)
        sp = speed(args)
    r = {
        "vehicle": args.vehicle, "sy": SY, "dt": TrackingConfig().dt,
        "settle_window": TrackingConfig().settle_window, "rows": rows, "targets": targets(rows),
        "convergence": conv, "speed": sp,
        "threads": {"blas": "threadpoolctl.threadpool_limits(1)",
                    "pools": [{"api": a, "num_threads": n} for a, n in threads],
                    "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")},
        "quick": args.quick, "seconds": time.perf_counter() - started,
    }  # fmt: skip
    print(table(r))
    if args.quick:
        print("(--quick: smoke sizes, not the documented numbers)")
    met = r["targets"]["met"] and sp["target"]["met"] is not False
    print("targets:", "met" if met else "MISSED", f"({r['seconds']:.0f} s)")
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "results": r}, args.json)  # fmt: skip
        print("wrote", args.json)
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
