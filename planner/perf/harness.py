"""Performance harness: each figure against a reference measured in the same run.

``lc-planner perf`` prints a table (:mod:`planner.perf.report`) and writes JSON. Every timing
has a warm-up and repeats and is reported as min / median / max (:mod:`planner.perf.timing`).

| figure | reference (same run) | target |
|---|---|---|
| ``plan_batch`` on 10,000 off-grid scenarios (and with 1 / 2 BLAS threads) | the efficient batched exhaustive search at 0.1 m, the closed form | ≥ 20× faster than the search and ≤ 60× the closed form |
| single ``plan()`` p50 / p99 | one efficient exhaustive-search call, the closed form | p50 ≤ 3× the search |

| ``LaneChange-v0`` synthetic episodes/s | — | ≥ 10,000 |
| highway ``"predict"`` episodes/s | raw ``highway-fast-v0`` resets/s | ≥ 0.75× |
| highway ``"simulate"`` episodes/s | the same | report |
| async vector env, 2 workers | single process | report scaling |
| native vector env (synthetic, N = 4,096), episodes/s | single ``LaneChangeEnv`` episodes/s | ≥ 1,000,000 and ≥ 20× |
| training the paper's five models at paper settings (``--training``) | — | ≤ 10 min |
| fresh process: import + ``load_pretrained`` + first ``plan`` | — | ≤ 0.5 s, no torch / sklearn |
| peak memory of that process | — | report |

The planning figures are measured twice: on a quiet machine and with another CPU-bound process
running (:func:`busy_core`); the targets are for both.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from lc_env.constants import DEFAULT_LANE_WIDTH, REPRESENTATIVE_CASE
from lc_env.optimum import optimal_sx_one
from lc_env.validation import require_int
from planner.catalog import resolve_planner
from planner.datasets import off_grid_scenarios
from planner.oracle import exhaustive_search, optimal_sx
from planner.perf.env_speed import (
    episode_runner,
    highway_fast_reset_timing,
    highway_timing,
    native_vector_timing,
    synthetic_timing,
)
from planner.perf.timing import (
    Timing,
    measure,
    measure_interleaved,
    paired_ratio,
    per_call_ns_interleaved,
)

__all__ = ["PerfArgs", "run_perf"]


MAX_REPEAT = 1_000
"""Most timed runs per figure: the default 5 took 80 s on the 2-core build machine, so 1,000
take about 4.5 hours there (``training`` trains the five models once, not per repeat)."""


@dataclass(frozen=True)
class PerfArgs:
    """Sizes of the harness (``quick`` shrinks them for a smoke test).

    Attributes:
        scenarios: off-grid scenarios for ``plan_batch``.
        single_calls: timed single ``plan()`` / exhaustive calls.
        synthetic_episodes, highway_episodes, simulate_episodes: episodes per timed run.
        repeat: timed runs per figure.
        training: also time the training of the paper's five models at paper settings
            (minutes).
        model: the planner measured.
        seed: seeds the scenarios.
    """

    scenarios: int = 10_000
    single_calls: int = 2_000
    synthetic_episodes: int = 20_000
    highway_episodes: int = 300
    simulate_episodes: int = 100
    vector_steps: int = 200
    repeat: int = 5
    training: bool = False
    model: str = "planner-pcomf"
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("scenarios", "single_calls", "synthetic_episodes", "highway_episodes",
                     "simulate_episodes", "vector_steps", "repeat"):  # fmt: skip
            require_int(name, getattr(self, name), minimum=1)
        require_int("repeat", self.repeat, minimum=1, maximum=MAX_REPEAT)
        from planner.catalog import SHIPPED, available_pretrained

        names = available_pretrained()
        if not isinstance(self.model, str) or self.model not in names:
            raise ValueError(f"model must be a shipped or registered planner, got {self.model!r}")
        if self.model in SHIPPED and SHIPPED[self.model].kind == "sb3":
            planners = ", ".join(n for n in names if n not in SHIPPED or SHIPPED[n].kind != "sb3")
            raise ValueError(
                f"model: {self.model!r} is an SB3 agent; the harness measures MLP planners "
                f"({planners})"
            )

    @classmethod
    def quick(cls, **kw: Any) -> PerfArgs:
        small = dict(scenarios=200, single_calls=50, synthetic_episodes=200, highway_episodes=4,
                     simulate_episodes=2, vector_steps=4, repeat=2)  # fmt: skip
        return cls(**{**small, **kw})


def _timing_row(t: Timing) -> dict[str, float]:
    return {**t.as_dict(), **{f"rate_{k}": v for k, v in t.rates().items()}}


@contextlib.contextmanager
def busy_core() -> Iterator[None]:
    """Another CPU-bound process (a Python busy loop) running while the block executes: the
    "busy machine" condition of the planning figures."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.2)  # let it start spinning
        yield
    finally:
        proc.kill()
        proc.wait()


def _percentiles_us(ns: np.ndarray) -> dict[str, float]:
    return {
        "p50": float(np.percentile(ns, 50)) / 1e3,
        "p99": float(np.percentile(ns, 99)) / 1e3,
        "min": float(ns.min()) / 1e3,
        "max": float(ns.max()) / 1e3,
    }


def _planning_pass(model: Any, X: np.ndarray, a_lim: float, args: PerfArgs) -> dict[str, Any]:
    """One pass of the planning figures on the scenarios X (N, 3), under the current load.

    The planner and its references run interleaved, round by round (batches) and call by call
    (single scenarios), and each ratio is the median of the per-round ratios: this machine's
    speed drifts by tens of percent within a minute, which would otherwise land on one side."""
    from threadpoolctl import threadpool_limits

    from planner.inference import compiled

    v, lo, hi = X[:, 0], X[:, 1], X[:, 2]

    def batch() -> None:
        model.plan_batch(X)

    def search() -> None:
        exhaustive_search(v, lo, hi, a_lim, resolution=0.1)

    def closed() -> None:
        optimal_sx(v, lo, hi, a_lim)

    # About equal wall time per name and round: the search is ~20x a batch, ~200x the closed form.
    t = measure_interleaved({"plan_batch": (batch, 10), "search": (search, 1),
                             "closed": (closed, 100)}, args.repeat)  # fmt: skip
    per_call = {k: Timing(1, tuple(s / v.n for s in v.seconds)) for k, v in t.items()}
    # The same batch with the planner's own one-thread limit off, at 1 and at 2 BLAS threads.
    by_threads = {}
    compiled.LIMIT_BLAS_THREADS = False
    try:
        for n in (1, 2):
            with threadpool_limits(n, user_api="blas"):
                timing = measure(lambda _: model.plan_batch(X), 1, args.repeat)
                by_threads[str(n)] = _timing_row(timing)
    finally:
        compiled.LIMIT_BLAS_THREADS = True

    # Cycle through the scenarios so that no call is served from a warm cache of the same input.
    rows = [(float(a), float(b), float(c)) for a, b, c in X]
    cursor = iter(range(10**12))

    def one_plan() -> None:
        model.plan(*rows[next(cursor) % len(rows)])

    def one_search() -> None:
        exhaustive_search(*rows[next(cursor) % len(rows)], a_lim, resolution=0.1)

    def one_closed() -> None:
        optimal_sx_one(*rows[next(cursor) % len(rows)], a_lim, DEFAULT_LANE_WIDTH)

    ns = per_call_ns_interleaved(
        {"plan": one_plan, "search": one_search, "closed": one_closed}, args.single_calls
    )
    plan_us, search_us, closed_us = (_percentiles_us(np.array(ns[k])) for k in ns)
    return {
        "plan_batch": _timing_row(per_call["plan_batch"]),
        "plan_batch_blas_threads": by_threads,
        "exhaustive_search": _timing_row(per_call["search"]),
        "closed_form": _timing_row(per_call["closed"]),
        "speedup_vs_exhaustive": paired_ratio(t["search"], t["plan_batch"])["median"],
        "speedup_vs_exhaustive_range": paired_ratio(t["search"], t["plan_batch"]),
        "slowdown_vs_closed_form": paired_ratio(t["plan_batch"], t["closed"])["median"],
        "slowdown_vs_closed_form_range": paired_ratio(t["plan_batch"], t["closed"]),
        "plan_single_us": plan_us,
        "exhaustive_single_us": search_us,
        "closed_form_single_us": closed_us,
        "single_p50_ratio": plan_us["p50"] / search_us["p50"],
        "single_over_closed_form": plan_us["p50"] / closed_us["p50"],
    }


def measure_planning(args: PerfArgs) -> dict[str, Any]:
    """``plan_batch`` vs the efficient batched exhaustive search and the closed form (with 1 and
    2 BLAS threads), single ``plan()`` vs one efficient search and the closed form; on a quiet
    machine and with another CPU-bound process running (:func:`busy_core`)."""
    model = resolve_planner(args.model, "model")  # a registered directory may hold an agent
    a_lim = float(model.metadata.get("a_lim") or 0.03 * 9.81)
    X = off_grid_scenarios(args.scenarios, args.seed)
    out: dict[str, Any] = {"model": args.model, "scenarios": int(len(X)), "a_lim": a_lim}
    out["quiet"] = _planning_pass(model, X, a_lim, args)
    with busy_core():
        out["busy"] = _planning_pass(model, X, a_lim, args)
    return out


def measure_env(args: PerfArgs) -> dict[str, Any]:
    """Episodes per second of ``LaneChange-v0`` and resets per second of raw highway-fast-v0."""
    out: dict[str, Any] = {
        "synthetic": _timing_row(synthetic_timing(args.synthetic_episodes, args.repeat)),
        "highway_fast_v0_reset": _timing_row(
            highway_fast_reset_timing(args.highway_episodes, args.repeat)
        ),
        "highway_predict": _timing_row(
            highway_timing("predict", args.highway_episodes, args.repeat)
        ),
        "highway_simulate": _timing_row(
            highway_timing("simulate", args.simulate_episodes, args.repeat)
        ),
    }
    ref = out["highway_fast_v0_reset"]["rate_median"]
    out["predict_over_highway_fast"] = out["highway_predict"]["rate_median"] / ref
    out["simulate_over_highway_fast"] = out["highway_simulate"]["rate_median"] / ref
    return out


def measure_vector(args: PerfArgs) -> dict[str, Any]:
    """Highway episodes/s: one process vs ``gym.make_vec(..., "async")`` with 2 workers."""
    out: dict[str, Any] = {}
    for traffic in ("synthetic", "highway"):
        n_single = args.vector_steps * (50 if traffic == "synthetic" else 2)
        single = gym.make("LaneChange-v0", traffic=traffic).unwrapped
        single.reset(seed=args.seed)
        t1 = measure(episode_runner(single), n_single, args.repeat)
        # SAME_STEP autoreset (as SB3 does it): every step finishes one episode per worker and
        # resets it; the default NEXT_STEP mode would spend every other step on a reset.
        venv = gym.make_vec(
            "LaneChange-v0",
            num_envs=2,
            vectorization_mode="async",
            vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP},
            traffic=traffic,
        )
        venv.reset(seed=args.seed)
        actions = np.zeros((2, 1), dtype=np.float32)

        def vec_steps(
            n: int, venv: gym.vector.VectorEnv = venv, actions: np.ndarray = actions
        ) -> None:
            for _ in range(n):
                venv.step(actions)

        tv = measure(vec_steps, n_single // 2, args.repeat)
        venv.close()
        single_rate = t1.rates()["median"]
        vec_rate = 2 * tv.rates()["median"]
        out[traffic] = {"single_eps_per_s": single_rate, "async2_eps_per_s": vec_rate,
                        "scaling": vec_rate / single_rate}  # fmt: skip
        if traffic == "synthetic":
            n_native = 4096
            native = native_vector_timing(n_native, max(args.vector_steps // 4, 10), args.repeat)
            rate = n_native * native.rates()["median"]
            out["native"] = {"num_envs": n_native, "eps_per_s": rate,
                             "eps_per_s_min": n_native * native.rates()["min"],
                             "eps_per_s_max": n_native * native.rates()["max"],
                             "over_single": rate / single_rate}  # fmt: skip
    return out


_STARTUP = textwrap.dedent(
    """
    import time
    t0 = time.perf_counter()
    import planner
    p = planner.load_pretrained({model!r})
    t1 = time.perf_counter()
    sx = p.plan(*{case!r})
    t2 = time.perf_counter()
    import json, resource, sys
    # VmHWM is this process image's own peak; ru_maxrss would also count the parent's memory
    # copied at fork, before exec.
    try:
        with open("/proc/self/status") as fh:
            peak = next(int(l.split()[1]) for l in fh if l.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({{
        "import_and_load_s": t1 - t0, "first_plan_s": t2 - t1, "total_s": t2 - t0,
        "sx": sx, "peak_rss_mib": peak,
        "torch_imported": "torch" in sys.modules, "sklearn_imported": "sklearn" in sys.modules,
    }}))
    """
)


def measure_startup(args: PerfArgs) -> dict[str, Any]:
    """A fresh interpreter: import planner, load the shipped model, plan once (median of runs)."""
    runs = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        probe = _STARTUP.format(model=args.model, case=REPRESENTATIVE_CASE)
        res = subprocess.run([sys.executable, "-c", probe],
                             capture_output=True, text=True, check=False)  # fmt: skip
        wall = time.perf_counter() - t0
        if res.returncode != 0:
            raise RuntimeError(f"start-up probe failed: {res.stderr.strip()}")
        runs.append({**json.loads(res.stdout), "process_wall_s": wall})
    key = lambda name: [r[name] for r in runs]  # noqa: E731
    return {
        "total_s": {
            "min": min(key("total_s")),
            "median": float(np.median(key("total_s"))),
            "max": max(key("total_s")),
        },  # fmt: skip
        "process_wall_s": {
            "min": min(key("process_wall_s")),
            "median": float(np.median(key("process_wall_s"))),
            "max": max(key("process_wall_s")),
        },  # fmt: skip
        "peak_rss_mib": max(key("peak_rss_mib")),
        "torch_imported": any(key("torch_imported")),
        "sklearn_imported": any(key("sklearn_imported")),
    }


def measure_training(args: PerfArgs) -> dict[str, Any]:
    """Train the paper's five models at paper settings (seed 0, as shipped) and time each stage
    (the -plus planners, not among them, add about 3 minutes each)."""
    from planner.training.recipe import PAPER_MODELS, train_models  # torch: only when measured

    t0 = time.perf_counter()
    models = train_models(PAPER_MODELS, seed=args.seed, progress=True)
    total = time.perf_counter() - t0
    # Per-stage wall time and epochs (the per-epoch loss curves stay in the artifacts).
    stages = {
        name: {
            stage: {k: v for k, v in rep.items() if k != "val_loss"}
            for stage, rep in (m.metadata.get("stages") or {}).items()
        }
        for name, m in models.items()
    }
    return {"total_s": total, "stages": stages}


def machine() -> dict[str, Any]:
    """The machine a measurement ran on: cores, platform, processor, Python and the load
    average now (``load_avg_before``; add ``load_avg_after`` when done)."""
    return {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "load_avg_before": os.getloadavg(),
    }


def run_perf(args: PerfArgs) -> dict[str, Any]:
    """Every measurement, with the machine described."""
    result: dict[str, Any] = {"machine": machine(), "args": asdict(args)}
    steps = [
        ("planning", "plan_batch / plan() against exhaustive search", measure_planning),
        ("env", "LaneChange-v0 against raw highway-fast-v0", measure_env),
        ("vector", "async vector env against one process", measure_vector),
        ("startup", "fresh-process start-up", measure_startup),
    ]
    if args.training:
        steps.append(
            ("training", "training of the paper's five models (minutes)", measure_training)
        )
    for i, (key, what, measure_fn) in enumerate(steps, 1):
        # The run takes minutes: say what is being measured (on stderr, away from the table).
        print(f"[{i}/{len(steps)}] {what} ...", file=sys.stderr, flush=True)
        result[key] = measure_fn(args)
    result["machine"]["load_avg_after"] = os.getloadavg()
    return result
