"""Measure the planners' accuracy targets on trained models (the shipped ones by default).

    .venv/bin/python benchmarks/research/planner_targets.py                 # planner/pretrained
    .venv/bin/python benchmarks/research/planner_targets.py --models DIR --compare DIR2 --json out.json

Targets (all RMSE in metres on outputs clamped into [sx_min, sx_max]):

1. baseline (B) head test RMSE <= 0.5 m (baseline grid test split);
2. Benchmark 1 RMSE <= 1 m against the baseline oracle on random off-grid inputs: V_s uniform in
   20-120 km/h and (sx_min, sx_max) an ordered pair uniform in [5, 250] m (continuous, so off the
   5 km/h / 5 m grid); reported on all draws and on the DESIGN.md ``synthetic`` subset (kept when
   0.30 g can be met);
3. Benchmarks 2 and 3 RMSE <= 2 m on a fresh draw of their dataset (another LHS seed);
4. each gated planner (the paper's and the -plus ones) beats Benchmark 1 on a fresh draw of its
   own profile's data, and stays within Delta = 12 m of Benchmark 1 on baseline data (test split
   and off-grid draws);
5. honest Delta (eq. 25): for each gated planner, r_B (its RMSE against the baseline labels on
   the baseline validation split, what J sees) against r_B^S1 + Delta, and the same restricted to
   the baseline inputs *outside the personal data's support*: where the personal training
   inputs' density is below a quarter of the baseline's, estimated by the density-ratio
   classifier of :func:`planner.training.gate.fit_density_gate` (P < 0.2);
6. training time of every model (per stage, epochs), read from the artifacts' metadata.

``--compare DIR2`` evaluates targets 4 and 5 for the gated planners in DIR2 too (e.g. a
hidden-layer P head: ``lc-planner train --p-hidden 16 --models planner-pcomf planner-pmobi
--stage1 planner/pretrained/benchmark-1 --out DIR2``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lc_env.profiles import profile_limit
from lc_env.validation import require_int
from planner.arguments import arg, parse
from planner.catalog import PRETRAINED_DIR, SHIPPED_PLANNERS, load, shipped_names
from planner.datasets import make_dataset, off_grid_scenarios
from planner.datasets import splits_from_source as regenerate_splits
from planner.io import atomic_write_text
from planner.metrics import head_metrics
from planner.oracle import optimal_sx_with_feasibility

DELTA = 12.0
GATED = shipped_names("gated")


def rmse(pred: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((pred - y) ** 2)))


def evaluate(models_dir: Path, n_random: int, fresh_seed: int) -> dict:
    models = {n: load(models_dir / n) for n in SHIPPED_PLANNERS if (models_dir / n).is_dir()}
    missing = [n for n in SHIPPED_PLANNERS if n not in models]
    if missing:
        raise SystemExit(f"missing models in {models_dir}: {', '.join(missing)}")
    b1 = models["benchmark-1"]
    res: dict = {"models_dir": str(models_dir), "fresh_seed": fresh_seed, "n_random": n_random}

    # 1. baseline head on the baseline test split.
    base_test = regenerate_splits(b1.metadata["source"])[2]
    res["baseline_head_test_rmse"] = {
        n: head_metrics(models[n], base_test)["B"]["rmse"] for n in GATED
    }
    res["benchmark1_test_rmse"] = head_metrics(b1, base_test)["single"]["rmse"]

    # 2. Benchmark 1 against the baseline oracle off the grid.
    X = off_grid_scenarios(n_random, fresh_seed)
    y_base, _ = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], profile_limit("baseline"))
    _, synth = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], profile_limit("mobility"))
    pred_b1 = b1.plan_batch(X)
    res["benchmark1_offgrid"] = {
        "rmse_all": rmse(pred_b1, y_base),
        "n_all": int(len(X)),
        "rmse_synthetic": rmse(pred_b1[synth], y_base[synth]),
        "n_synthetic": int(synth.sum()),
        "clamped": int(b1.plan_details(X).clamped.sum()),
    }

    # 3. Benchmarks 2 and 3 on a fresh draw of their own dataset.
    fresh = {p: make_dataset(p, seed=fresh_seed) for p in ("comfort", "mobility")}
    res["benchmark_fresh"] = {
        name: {
            "profile": p,
            "rmse": rmse(models[name].plan_batch(fresh[p].X), fresh[p].y),
            "n": len(fresh[p]),
        }
        for name, p in (("benchmark-2", "comfort"), ("benchmark-3", "mobility"))
    }

    # 4. personalised planners against Benchmark 1.
    res["personalized"] = personalized_targets(
        {n: models[n] for n in GATED}, b1, fresh, base_test, X, y_base
    )

    # 5. training time.
    stages = []
    s1 = b1.metadata["stages"]["stage1"]
    stages.append(("stage 1 = benchmark-1 (backbone + B head, baseline)", s1))
    for n in GATED:
        stages.append((f"stage 2 {n} (P head)", models[n].metadata["stages"]["stage2"]))
    for n in ("benchmark-2", "benchmark-3"):
        stages.append((f"{n} (backbone + head)", models[n].metadata["stages"]["stage1"]))
    res["training"] = [
        {
            "stage": s,
            "epochs": d["epochs"],
            "best_epoch": d["best_epoch"],
            "seconds": d["seconds"],
            "stopped_early": d["stopped_early"],
        }
        for s, d in stages
    ]
    res["training_seconds_total"] = float(sum(d["seconds"] for _, d in stages))
    res["tau"] = {n: models[n].tau for n in GATED}
    return res


def personalized_targets(planners: dict, b1, fresh: dict, base_test, X, y_base) -> dict:
    out = {}
    b1_base_test = rmse(b1.plan_batch(base_test.X), base_test.y)
    b1_offgrid = rmse(b1.plan_batch(X), y_base)
    for name, p in planners.items():
        prof = p.metadata["source"]["profile"]
        ds = fresh[prof]
        d = p.plan_details(ds.X)
        gated_base = rmse(p.plan_batch(base_test.X), base_test.y)
        gated_offgrid = rmse(p.plan_batch(X), y_base)
        out[name] = {
            "profile": prof,
            "p_head": p.p_head,
            "p_hidden": int(p.metadata["config"]["p_hidden"]),
            "tau": p.tau,
            "own_rmse": rmse(d.sx, ds.y),
            "own_p_head_rmse": rmse(
                np.clip(p.head_predictions(ds.X)[1], ds.sx_min, ds.sx_max), ds.y
            ),
            "own_p_share": float(np.mean(d.head == "P")),
            "own_clamped": int(d.clamped.sum()),
            "benchmark1_own_rmse": rmse(b1.plan_batch(ds.X), ds.y),
            "baseline_test_rmse": gated_base,
            "benchmark1_baseline_test_rmse": b1_base_test,
            "baseline_offgrid_rmse": gated_offgrid,
            "benchmark1_baseline_offgrid_rmse": b1_offgrid,
        }
        o = out[name]
        o["beats_benchmark1_on_own"] = o["own_rmse"] < o["benchmark1_own_rmse"]
        o["within_delta_on_baseline"] = (
            gated_base <= b1_base_test + DELTA and gated_offgrid <= b1_offgrid + DELTA
        )
        o["delta"] = honest_delta(p)
    return out


def honest_delta(p) -> dict:
    """r_B against r_B^S1 + Δ on the baseline validation split, on all of it and on the inputs
    outside the personal data's support (module notes, target 5)."""
    from planner.training import GateConfig
    from planner.training.gate import SUPPORT_PROBABILITY, fit_density_gate

    personal_train = regenerate_splits(p.metadata["source"])[0]
    base_train, base_val, _ = regenerate_splits(p.metadata["baseline_source"])
    support = fit_density_gate(personal_train.X, base_train.X, GateConfig())
    outside = support.probability_of(base_val.X) < SUPPORT_PROBABILITY
    gated = p.plan_batch(base_val.X)
    b_head = np.clip(p.head_predictions(base_val.X)[0], base_val.sx_min, base_val.sx_max)
    out = {"n": len(base_val), "n_outside": int(outside.sum())}
    for key, rows in (("all", np.ones(len(base_val), bool)), ("outside", outside)):
        r_b = rmse(gated[rows], base_val.y[rows]) if rows.any() else float("nan")
        r_s1 = rmse(b_head[rows], base_val.y[rows]) if rows.any() else float("nan")
        out[key] = {
            "r_B": r_b,
            "r_B_S1": r_s1,
            "bound": r_s1 + DELTA,
            "met": bool(r_b <= r_s1 + DELTA),
        }
    return out


def refit_gate(p, class_weight: str | None):
    """``p`` with its gate and τ refitted on its own validation data under another weighting."""
    from planner.training import GateConfig, refit_gate

    cfg = GateConfig.from_dict(p.metadata.get("gate_config") or {}).to_dict()
    cfg["class_weight"] = class_weight
    return refit_gate(p, GateConfig(**cfg), name=f"{p.name} (gate {class_weight})")


def ok(flag: bool) -> str:
    return "met" if flag else "**missed**"


def report(res: dict, compare: dict | None) -> str:
    L = [f"Models: `{res['models_dir']}`; fresh draws seed {res['fresh_seed']}.", ""]
    L += ["| target | measured | goal | |", "|---|---|---|---|"]
    for n, v in res["baseline_head_test_rmse"].items():
        L.append(f"| B head test RMSE ({n}) | {v:.3f} m | <= 0.5 m | {ok(v <= 0.5)} |")
    og = res["benchmark1_offgrid"]
    L.append(
        f"| Benchmark 1 vs oracle, off-grid (n = {og['n_all']}) | {og['rmse_all']:.3f} m | <= 1 m "
        f"| {ok(og['rmse_all'] <= 1)} |"
    )
    L.append(
        f"| Benchmark 1 vs oracle, off-grid synthetic subset (n = {og['n_synthetic']}) | "
        f"{og['rmse_synthetic']:.3f} m | <= 1 m | {ok(og['rmse_synthetic'] <= 1)} |"
    )
    for n, v in res["benchmark_fresh"].items():
        L.append(
            f"| {n} on a fresh {v['profile']} draw (n = {v['n']}) | {v['rmse']:.3f} m | <= 2 m | "
            f"{ok(v['rmse'] <= 2)} |"
        )
    for n, v in res["personalized"].items():
        L.append(
            f"| {n} vs Benchmark 1 on fresh {v['profile']} | {v['own_rmse']:.2f} vs "
            f"{v['benchmark1_own_rmse']:.2f} m | lower | {ok(v['beats_benchmark1_on_own'])} |"
        )
        L.append(
            f"| {n} vs Benchmark 1 on baseline test / off-grid | {v['baseline_test_rmse']:.2f} vs "
            f"{v['benchmark1_baseline_test_rmse']:.2f} m / {v['baseline_offgrid_rmse']:.2f} vs "
            f"{v['benchmark1_baseline_offgrid_rmse']:.2f} m | within 12 m | "
            f"{ok(v['within_delta_on_baseline'])} |"
        )
    for n, v in res["personalized"].items():
        d = v["delta"]
        for key, label in (
            ("all", "all baseline validation rows"),
            ("outside", "outside the personal support"),
        ):
            e = d[key]
            n_rows = d["n"] if key == "all" else d["n_outside"]
            L.append(
                f"| {n}: r_B, {label} (n = {n_rows}) | {e['r_B']:.2f} m | <= r_B^S1 + Δ = "
                f"{e['bound']:.2f} m | {ok(e['met'])} |"
            )
    t = res["training_seconds_total"]
    L.append(f"| training time, every model | {t:.0f} s | <= 600 s | {ok(t <= 600)} |")
    L += ["", "| stage | epochs | best epoch | early stop | wall time |", "|---|---|---|---|---|"]
    for r in res["training"]:
        L.append(
            f"| {r['stage']} | {r['epochs']} | {r['best_epoch']} | {'yes' if r['stopped_early'] else 'no (cap)'} "
            f"| {r['seconds']:.1f} s |"
        )
    L += [
        "",
        "τ found: " + ", ".join(f"{n} {v:.2f}" for n, v in res["tau"].items()) + " (paper: 0.7).",
    ]
    rows = [("", res["personalized"])] + ([("compare", compare["personalized"])] if compare else [])
    L += [
        "",
        "| planner | P head | τ | RMSE own (gated) | RMSE own (P head) | P share | RMSE baseline test |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, block in rows:
        for n, v in block.items():
            head = v["p_head"] + (f" {v['p_hidden']}" if v["p_hidden"] else "")
            L.append(
                f"| {n} | {head} | {v['tau']:.2f} | {v['own_rmse']:.2f} m | {v['own_p_head_rmse']:.2f} m "
                f"| {v['own_p_share']:.0%} | {v['baseline_test_rmse']:.2f} m |"
            )
    return "\n".join(L)


def _reference_data(args: Args) -> tuple:
    """(Benchmark 1, fresh comfort/mobility draws, baseline test split, off-grid X, y_base)."""
    X = off_grid_scenarios(args.n_random, args.fresh_seed)
    y_base, _ = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], profile_limit("baseline"))
    fresh = {p: make_dataset(p, seed=args.fresh_seed) for p in ("comfort", "mobility")}
    b1 = load(Path(args.models) / "benchmark-1")
    base_test = regenerate_splits(b1.metadata["source"])[2]
    return b1, fresh, base_test, X, y_base


@dataclass(frozen=True)
class Args:
    """Which models to measure, on how many fresh scenarios."""

    models: str = arg(str(PRETRAINED_DIR), "directory holding the seven planners")
    compare: str | None = arg(None, "another model directory (its gated planners)")
    n_random: int = arg(20_000, "off-grid scenarios")
    fresh_seed: int = arg(12345, "seed of the fresh draws")
    json: str | None = arg(None, "write every number to this JSON file")
    gate_class_weight: str | None = arg(
        None,
        "also refit the planners' gates with this LogisticRegression class_weight",
        choices=("balanced",),
    )

    def __post_init__(self) -> None:
        require_int("n_random", self.n_random, minimum=1)
        require_int("fresh_seed", self.fresh_seed, minimum=0)


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    res = evaluate(Path(args.models), args.n_random, args.fresh_seed)
    cmp = None
    # The fresh draws and the baseline test split, shared by --compare and --gate-class-weight.
    shared = _reference_data(args) if args.compare or args.gate_class_weight else None
    if args.compare is not None:
        cmp_models = {
            n: load(Path(args.compare) / n) for n in GATED if (Path(args.compare) / n).is_dir()
        }
        cmp = {
            "models_dir": str(args.compare),
            "personalized": personalized_targets(cmp_models, *shared),
        }
        res["compare"] = cmp
    if args.gate_class_weight is not None:
        dirs = [Path(args.models)] + ([Path(args.compare)] if args.compare is not None else [])
        refit = {}
        for d in dirs:
            ps = {
                n: refit_gate(load(d / n), args.gate_class_weight)
                for n in GATED
                if (d / n).is_dir()
            }
            refit[str(d)] = personalized_targets(ps, *shared)
        res["gate_refit"] = {"class_weight": args.gate_class_weight, "results": refit}
    print(report(res, cmp))
    if "gate_refit" in res:
        print()
        print(f"Gates refitted with class_weight={args.gate_class_weight!r}:")
        print()
        print(
            "| models | planner | P head | τ | RMSE own (gated) | P share | RMSE baseline test | beats B1 on own | within Δ on baseline |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for d, block in res["gate_refit"]["results"].items():
            for n, v in block.items():
                head = v["p_head"] + (f" {v['p_hidden']}" if v["p_hidden"] else "")
                print(
                    f"| `{d}` | {n} | {head} | {v['tau']:.2f} | {v['own_rmse']:.2f} m | {v['own_p_share']:.0%} "
                    f"| {v['baseline_test_rmse']:.2f} m | {ok(v['beats_benchmark1_on_own'])} "
                    f"| {ok(v['within_delta_on_baseline'])} |"
                )
    if args.json is not None:
        atomic_write_text(args.json, json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
