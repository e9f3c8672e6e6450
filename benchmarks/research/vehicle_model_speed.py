"""Speed of the vectorized vehicle model's RK4 step against a per-vehicle loop over the library's.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/research/vehicle_model_speed.py --json results/vehicle_model_speed.json
    .venv/bin/python benchmarks/research/vehicle_model_speed.py --sizes 100 1000 --repeat 3

Needs ``commonroad-vehicle-models`` (the ``commonroad`` extra installs it). One RK4 step of
``--dt`` for N vehicles at once (:func:`lc_env.tracking.vehicles.rk4_step` on
:func:`~lc_env.tracking.vehicles.st_dynamics`, or ``ks_dynamics`` with ``--model ks``) against
the same step as a Python loop over the vehicles, each a classic RK4 on the library's
``vehicle_dynamics_st`` (``_ks``) with plain lists, on the same seeded states and inputs
(speeds 5–40 m/s, the steering within its limits, the rates and accelerations partly beyond
theirs). Each figure is the median of ``--repeat`` timed runs after a warm-up, with the min–max
range; the loop is timed on at most ``--loop-max`` vehicles and scaled to N (it is linear in N:
one vehicle after another). The two results are checked equal (max relative difference of the
increments) before anything is timed.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from datetime import datetime, timezone

import numpy as np

from lc_env.tracking.vehicles import VEHICLES, VehicleParameters
from lc_env.validation import require_choice, require_float, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

MODELS = ("st", "ks")


@dataclass(frozen=True)
class Args:
    """Sizes of the measurement and where the numbers go."""

    sizes: tuple[int, ...] = arg((100, 1_000, 10_000), "numbers of vehicles N")
    model: str = arg("st", "vehicle model", choices=MODELS)
    vehicle: str = arg("bmw320i", "parameter set", choices=tuple(VEHICLES))
    dt: float = arg(0.01, "RK4 step, s")
    steps: int = arg(20, "vectorized steps per timed run")
    loop_max: int = arg(2_000, "vehicles the per-vehicle loop is timed on (scaled to N)")
    repeat: int = arg(5, "timed runs per figure")
    seed: int = arg(0, "seed of the states and inputs")
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        if not self.sizes:
            raise ValueError("sizes: give at least one N")
        for n in self.sizes:
            require_int("sizes", n, minimum=1, maximum=10_000_000)
        require_choice("model", self.model, MODELS)
        require_choice("vehicle", self.vehicle, tuple(VEHICLES))
        require_float("dt", self.dt, minimum=0.0, maximum=1.0, strict=True)
        require_int("steps", self.steps, minimum=1)
        require_int("loop_max", self.loop_max, minimum=1)
        require_int("repeat", self.repeat, minimum=1)
        require_int("seed", self.seed, minimum=0)


def batch(p: VehicleParameters, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n ST states and inputs (KS takes the first five columns)."""
    rng = np.random.default_rng(seed)
    x = np.column_stack([
        rng.uniform(-100, 100, (n, 2)), rng.uniform(-0.8, 0.8, n) * p.steering_max,
        rng.uniform(5.0, 40.0, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.5, 0.5, n),
        rng.uniform(-0.1, 0.1, n)])  # fmt: skip
    u = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-13.0, 13.0, n)])
    return x, u


def library_step(fun, p, dt: float):
    """A per-vehicle classic RK4 step on the library's function, with plain lists."""

    def step(x: list[float], u: list[float]) -> list[float]:
        k1 = fun(x, u, p)
        k2 = fun([a + dt / 2 * k for a, k in zip(x, k1)], u, p)
        k3 = fun([a + dt / 2 * k for a, k in zip(x, k2)], u, p)
        k4 = fun([a + dt * k for a, k in zip(x, k3)], u, p)
        return [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]

    return step


def _difference(ours: np.ndarray, ref: np.ndarray) -> float:
    """Max |ours - ref| / max(|ref|, the component's median |ref|) (tests/test_vehicle_models.py:
    a near-cancelling sum is ~0, and its rounding is relative to its terms)."""
    scale = np.maximum(np.abs(ref), np.maximum(np.median(np.abs(ref), axis=0), 1e-300))
    return float((np.abs(ours - ref) / scale).max())


def _summary(timing, per_run: int) -> dict[str, float]:
    """Seconds per operation: median, min and max over the timed runs."""
    return {"median_s": timing.median / per_run, "min_s": timing.min / per_run,
            "max_s": timing.max / per_run}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    from lc_env.tracking.vehicles import ks_dynamics, rk4_step, st_dynamics
    from planner.perf.timing import measure

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    if args.json:
        check_output_path("--json", args.json)
    try:
        from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks
        from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
        from vehiclemodels.vehicle_parameters import setup_vehicle_parameters
    except ModuleNotFoundError:
        print("needs commonroad-vehicle-models: pip install 'lc-planner[commonroad]'")
        return 2
    library_id = {"ford_escort": 1, "bmw320i": 2, "vw_vanagon": 3}[args.vehicle]
    p, lib_p = VEHICLES[args.vehicle], setup_vehicle_parameters(vehicle_id=library_id)
    ours, theirs, n_x = {"st": (st_dynamics, vehicle_dynamics_st, 7),
                         "ks": (ks_dynamics, vehicle_dynamics_ks, 5)}[args.model]  # fmt: skip
    one = library_step(theirs, lib_p, args.dt)
    rows = []
    for n in args.sizes:
        x, u = batch(p, n, args.seed)
        x = np.ascontiguousarray(x[:, :n_x])
        m = min(n, args.loop_max)
        xl, ul = x[:m].tolist(), u[:m].tolist()
        ref = np.array([one(a, b) for a, b in zip(xl, ul)])
        got = rk4_step(ours, x[:m], u[:m], p, args.dt)
        difference = _difference(got - x[:m], ref - x[:m])

        def vectorized(k: int, x: np.ndarray = x, u: np.ndarray = u) -> None:
            for _ in range(k):
                rk4_step(ours, x, u, p, args.dt)

        def loop(k: int, xl: list = xl, ul: list = ul) -> None:
            for _ in range(k):
                for a, b in zip(xl, ul):
                    one(a, b)

        vec = _summary(measure(vectorized, args.steps, args.repeat), args.steps)
        per = _summary(measure(loop, 1, args.repeat), m)  # seconds per vehicle-step
        lib = {k: v * n for k, v in per.items()}
        rows.append({"n": n, "vectorized": vec, "loop": lib, "loop_timed_on": m,
                     "speedup": lib["median_s"] / vec["median_s"],
                     "max_difference": difference})  # fmt: skip
    print(f"one RK4 step of {args.dt:g} s, {args.model.upper()} model, {args.vehicle}; "
          f"median of {args.repeat} runs [min–max]:\n")  # fmt: skip
    print("| N | vectorized (ms) | per-vehicle loop on the library (ms) | speed-up | "
          "µs per vehicle-step, vectorized |\n|---:|---:|---:|---:|---:|")  # fmt: skip
    for r in rows:
        v, lib = r["vectorized"], r["loop"]
        scaled = "" if r["loop_timed_on"] == r["n"] else f" (timed on {r['loop_timed_on']:,})"
        print(f"| {r['n']:,} | {1e3 * v['median_s']:.3f} [{1e3 * v['min_s']:.3f}–"
              f"{1e3 * v['max_s']:.3f}] | {1e3 * lib['median_s']:.2f} [{1e3 * lib['min_s']:.2f}–"
              f"{1e3 * lib['max_s']:.2f}]{scaled} | {r['speedup']:.1f}× | "
              f"{1e6 * v['median_s'] / r['n']:.3f} |")  # fmt: skip
    worst = max(r["max_difference"] for r in rows)
    print(f"\nlargest difference of the two steps' increments: {worst:.1e} relative "
          "(to the larger of the library's and the component's median, as the tests)")  # fmt: skip
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "rows": rows}, args.json)  # fmt: skip
        print("wrote", args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
