"""What the gate's reading changes: every shipped gated planner with its gate refitted several ways.

    .venv/bin/python benchmarks/research/gate_variants.py
    .venv/bin/python benchmarks/research/gate_variants.py --episodes 2000 --json out.json

For each shipped gated planner (its heads unchanged) the gate and τ are refitted with
:func:`planner.training.refit_gate` on the validation data its artifact records, under each
variant of :data:`VARIANTS`:

- ``literal``: the paper read literally, error-winner labels from the personal validation rows;
- ``both-sets``: labels from the personal and the baseline validation rows (before 0.2);
- ``error-weighted``: literal labels, each row weighted by |e_P − e_B| (the -plus planners');
- ``balanced``: literal labels with ``class_weight="balanced"``;
- ``density-ratio``: the domain classifier of personalization from records (τ = 0.2).

Each is scored on the comparison study's synthetic scenarios (seed 0) against the planner's own
profile: mean peak lateral acceleration and duration, mean |S_x − S_x*|, the mean reward's gap
to the own-profile oracle, the P head's share, τ, and S_x at the representative case.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from lc_env.constants import REPRESENTATIVE_CASE
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from lc_env.scoring import score
from lc_env.trajectory import duration, peak_lateral_accel
from lc_env.validation import require_int
from planner.arguments import arg, parse
from planner.catalog import SHIPPED, load_pretrained, shipped_names
from planner.evaluation.study import episode_seeds
from planner.io import atomic_write_text
from planner.oracle import optimal_sx
from planner.training import GateConfig, refit_gate

VARIANTS = {
    "literal": {},
    "both-sets": {"label_rows": "personal+baseline"},
    "error-weighted": {"weighting": "error"},
    "balanced": {"class_weight": "balanced"},
    "density-ratio": {"method": "density-ratio"},
}


@dataclass(frozen=True)
class Args:
    """The study's size and seed, and the variants."""

    episodes: int = arg(10_000, "scenarios")
    seed: int = arg(0, "seed of the episode seeds")
    variants: tuple[str, ...] = arg(tuple(VARIANTS), "gate variants", choices=tuple(VARIANTS))
    json: str | None = arg(None, "write every number to this JSON file")

    def __post_init__(self) -> None:
        require_int("episodes", self.episodes, minimum=1)
        require_int("seed", self.seed, minimum=0)


def measure(planner, profile: str, X: np.ndarray) -> dict:
    """The planner on scenarios X against ``profile``."""
    a = profile_limit(profile)
    d = planner.plan_details(X)
    star = optimal_sx(X[:, 0], X[:, 1], X[:, 2], a)
    reward = float(score(d.sx, X[:, 0], X[:, 1], X[:, 2], a).reward.mean())
    oracle = float(score(star, X[:, 0], X[:, 1], X[:, 2], a).reward.mean())
    return {
        "tau": planner.tau,
        "peak_lateral_accel": float(peak_lateral_accel(d.sx, X[:, 0]).mean()),
        "duration": float(duration(d.sx, X[:, 0]).mean()),
        "mean_abs_sx_error": float(np.mean(np.abs(d.sx - star))),
        "reward_gap": abs(reward / oracle - 1.0),
        "p_share": float(np.mean(d.head == "P")),
        "representative_sx": float(planner.plan_batch(np.array([REPRESENTATIVE_CASE]))[0]),
    }


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    X = synthetic_scenarios_for_seeds(episode_seeds(args.seed, args.episodes))
    rows = []
    for name in shipped_names("gated"):
        shipped = load_pretrained(name)
        base_cfg = GateConfig.from_dict(shipped.metadata.get("gate_config") or {}).to_dict()
        for variant in args.variants:
            # The literal reading: the paper's unweighted labels (the -plus planners ship the
            # error-weighted ones).
            cfg = {**base_cfg, "label_rows": "personal", "weighting": "none", "method": "error-winner",
                   "class_weight": None, **VARIANTS[variant]}  # fmt: skip
            planner = refit_gate(shipped, GateConfig(**cfg))
            m = measure(planner, SHIPPED[name].profile, X)
            rows.append({"planner": name, "variant": variant, **m})
            print(
                f"{name:20s} {variant:15s} tau {m['tau']:.2f}  peak {m['peak_lateral_accel']:.3f}"
                f" m/s²  T {m['duration']:.2f} s  |S_x − S_x*| {m['mean_abs_sx_error']:6.2f} m  "
                f"reward gap {100 * m['reward_gap']:5.2f} %  P {m['p_share']:6.1%}  "
                f"case {m['representative_sx']:.1f} m",
                flush=True,
            )
    if args.json:
        atomic_write_text(args.json, json.dumps({"args": args.__dict__, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
