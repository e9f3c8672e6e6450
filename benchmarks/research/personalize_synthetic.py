"""Personalization on synthetic drivers with a known rule (the worked example of
docs/personalization.md).

    .venv/bin/python benchmarks/research/personalize_synthetic.py            # base planner-pcomf
    .venv/bin/python benchmarks/research/personalize_synthetic.py --base DIR --seeds 0 1 2 --json out.json

The driver follows the oracle at ``--rule-g`` (default 0.06 g) plus ``--noise`` m (default 2 m)
Gaussian noise on S_x, on fast roads only (``--speed-kmh``, default 80-120 km/h):
:func:`planner.personalization.synthetic.synthetic_driver`. For each seed, ``--n`` lane changes
are written as a CSV in the documented schema and personalized with
:func:`planner.personalization.personalize_from_records` on ``--base``. The planner is then compared
with Benchmark 1 (the base's stage-1 network: ``benchmark-1``, or the base itself if it is a
single-head planner) on fresh scenarios (DESIGN.md ``synthetic`` source) in three speed bands:

- where the data lies (80-120 km/h): RMSE and median |error| against the driver's rule;
- in between (50-80 km/h) and where there is no data (20-50 km/h): how often the P head is
  used and how far the planner moves from Benchmark 1.

(The highD path is covered by the tests: extraction of generated recordings is checked against
the known S_x and V_s, and a generated recording is personalized end to end.)
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lc_env.constants import G
from lc_env.validation import require_float, require_int
from planner.arguments import arg, parse
from planner.catalog import available_pretrained, load, load_pretrained, resolve_planner
from planner.inference import SingleHeadPlanner
from planner.io import atomic_write_text
from planner.oracle import optimal_sx
from planner.personalization.synthetic import synthetic_driver, synthetic_scenarios
from planner.personalization.workflow import PersonalizeConfig, personalize_from_records
from planner.training import TrainConfig

BANDS = {"data (80-120 km/h)": (80, 120), "between (50-80)": (50, 80), "no data (20-50)": (20, 50)}


def _rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e))))


def benchmark_1(base_name: str, base):
    """Benchmark 1 for a base: the shipped ``benchmark-1`` next to a shipped base, the stage-1
    network saved beside it, or the base itself when it is a single-head planner."""
    if isinstance(base, SingleHeadPlanner):
        return base
    if base_name in available_pretrained():
        return load_pretrained("benchmark-1")
    sibling = Path(base_name).parent / "benchmark-1"
    if sibling.is_dir():
        return load(sibling)
    raise SystemExit(f"cannot find Benchmark 1 for base {base_name!r}")


def evaluate(planner, bench1, rule_a: float, n: int, seed: int) -> dict:
    out = {}
    for band, (lo, hi) in BANDS.items():
        X = synthetic_scenarios(n, (lo, hi), seed=seed + lo)
        rule = optimal_sx(X[:, 0], X[:, 1], X[:, 2], rule_a)
        ours, b1 = planner.plan_batch(X), bench1.plan_batch(X)
        out[band] = {
            "rmse_vs_rule": _rmse(ours - rule),
            "bench1_rmse_vs_rule": _rmse(b1 - rule),
            "median_abs_vs_rule": float(np.median(np.abs(ours - rule))),
            "bench1_median_abs_vs_rule": float(np.median(np.abs(b1 - rule))),
            "p_share": float(np.mean(planner.plan_details(X).head == "P")),
            "rmse_vs_bench1": _rmse(ours - b1),
            "same_as_bench1": float(np.mean(ours == b1)),
        }
    return out


@dataclass(frozen=True)
class Args:
    """The drivers, the base planner and the evaluation."""

    base: str = arg("planner-pcomf", "shipped name or planner directory")
    n: int = arg(300, "lane changes per driver")
    rule_g: float = arg(0.06, "the driver's limit, g")
    noise: float = arg(2.0, "noise on S_x, m")
    speed_kmh: tuple[float, ...] = arg((80.0, 120.0), "the drivers' speed band, km/h")
    seeds: tuple[int, ...] = arg((0, 1, 2, 3, 4), "one driver per seed")
    eval_n: int = arg(2000, "scenarios per speed band")
    p_head: str = arg("linear", "P head", choices=("linear", "hidden"))
    baseline_rows: str = arg("2x", "2x, Nx, all or a row count")
    max_epochs: int | None = arg(None, "P-head epoch cap (default: TrainConfig's)")
    keep: str | None = arg(None, "keep the first seed's output directory here")
    json: str | None = arg(None, "write all numbers to this JSON file")

    def __post_init__(self) -> None:
        require_int("n", self.n, minimum=1)
        require_int("eval_n", self.eval_n, minimum=1)
        require_float("rule_g", self.rule_g, 0.0, strict=True)
        require_float("noise", self.noise, 0.0)
        if len(self.speed_kmh) != 2:
            raise ValueError(f"speed_kmh must be (low, high), got {self.speed_kmh!r}")


def _run_seed(args: Args, base, bench1, config, seed: int, tmp: str) -> dict:
    """One synthetic driver: records through the CSV schema, personalized, evaluated."""
    rule_a = args.rule_g * G
    rec = synthetic_driver(
        args.n, a_lim=rule_a, noise_std=args.noise, speed_kmh=tuple(args.speed_kmh), seed=seed
    )
    csv_path = Path(tmp) / f"driver{seed}.csv"
    rec.to_csv(csv_path)  # through the CSV schema, as a user would
    keep = args.keep is not None and seed == args.seeds[0]
    out = Path(args.keep) if keep else Path(tmp) / f"out{seed}"
    train = TrainConfig() if args.max_epochs is None else TrainConfig(max_epochs=args.max_epochs)
    t0 = time.perf_counter()
    res = personalize_from_records(
        csv_path, out, base=base, config=config, train_config=train, seed=seed
    )
    return {
        "seed": seed,
        "seconds": time.perf_counter() - t0,
        "tau": res.planner.tau,
        "held_out": {h: m["rmse"] for h, m in res.report["held_out"].items()},
        "bands": evaluate(res.planner, bench1, rule_a, args.eval_n, 1000 + seed),
    }


def _print_row(row: dict) -> None:
    print(
        f"seed {row['seed']} tau={row['tau']:.2f} "
        + " | ".join(
            f"{band}: P {m['p_share']:.0%}, RMSE vs rule {m['rmse_vs_rule']:.1f} "
            f"(B1 {m['bench1_rmse_vs_rule']:.1f}), vs B1 {m['rmse_vs_bench1']:.1f}"
            for band, m in row["bands"].items()
        )
        + f" [{row['seconds']:.1f} s]",
        flush=True,
    )


def _summarise(args: Args, results: list[dict]) -> dict:
    summary = {}
    print()
    print(f"mean over seeds {list(args.seeds)} (m; P = share of scenarios planned by the P head):")
    print(
        f"{'band':20s} {'RMSE vs rule':>13s} {'B1':>7s} {'median':>7s} {'B1':>7s} "
        f"{'P':>6s} {'RMSE vs B1':>11s} {'= B1':>6s}"
    )
    for band in BANDS:
        keys = results[0]["bands"][band]
        m = {k: float(np.mean([r["bands"][band][k] for r in results])) for k in keys}
        summary[band] = m
        print(
            f"{band:20s} {m['rmse_vs_rule']:13.2f} {m['bench1_rmse_vs_rule']:7.2f} "
            f"{m['median_abs_vs_rule']:7.2f} {m['bench1_median_abs_vs_rule']:7.2f} "
            f"{m['p_share']:6.1%} {m['rmse_vs_bench1']:11.2f} {m['same_as_bench1']:6.1%}"
        )
    ho = {h: float(np.mean([r["held_out"][h] for r in results])) for h in ("P", "B", "gated")}
    summary["held_out"] = ho
    print(
        f"held-out records, RMSE vs observed S_x: P head {ho['P']:.2f}, B head {ho['B']:.2f}, "
        f"gated {ho['gated']:.2f}; tau " + ", ".join(f"{r['tau']:.2f}" for r in results)
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    base = resolve_planner(args.base)
    bench1 = benchmark_1(args.base, base)
    rows = int(args.baseline_rows) if args.baseline_rows.isdigit() else args.baseline_rows
    config = PersonalizeConfig(p_head=args.p_head, baseline_rows=rows)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            results.append(_run_seed(args, base, bench1, config, seed, tmp))
            _print_row(results[-1])
    summary = _summarise(args, results)
    if args.json:
        payload = {"args": args.__dict__, "runs": results, "summary": summary}
        atomic_write_text(args.json, json.dumps(payload, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
