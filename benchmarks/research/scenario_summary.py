"""The scenario sources of ``LaneChange-v0`` side by side (docs/environment.md#scenario-sources):
speeds, ranges, open bounds, where each profile's limit cannot be met, and the distribution
figure.

    .venv/bin/python benchmarks/research/scenario_summary.py --json results/scenario_summary.json --plot results/highway_scenarios.png

Draws scenarios exactly as ``reset(seed=SEED+i)`` does (``lc-planner scenarios``' own sampler,
``planner.evaluation.scenarios.sample_scenarios``).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass

import numpy as np

from lc_env.constants import TRAFFIC_SOURCES
from lc_env.validation import require_choice, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

PROFILES = ("comfort", "baseline", "mobility")
BANDS_KMH = (20, 40, 60, 80, 100, 120)


@dataclass(frozen=True)
class Args:
    """How many scenarios of which sources, and where the numbers go."""

    n: int = arg(2000, "scenarios per source (seeds SEED..SEED+n-1)")
    seed: int = arg(0, "first reset seed")
    traffic: tuple[str, ...] = arg(TRAFFIC_SOURCES, "scenario sources", metavar="SOURCE")
    json: str | None = arg(None, "write the summary to this JSON file", metavar="FILE")
    plot: str | None = arg(None, "draw the distribution figure to this PNG file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("n", self.n, minimum=1, maximum=1_000_000)
        require_int("seed", self.seed, minimum=0)
        for t in self.traffic:
            require_choice("traffic", t, TRAFFIC_SOURCES)


def _quantiles(x: np.ndarray, qs: tuple[float, ...]) -> list[float]:
    return [float(v) for v in np.quantile(x, qs)]


def summarise(s) -> dict:
    """The figures of one source's sample (speeds in km/h, lengths in m)."""
    from lc_env.optimum import optimal_sx_with_feasibility
    from lc_env.profiles import profile_limit

    kmh = s.speed * 3.6
    at_min, at_max = s.sx_min <= 5.0 + 1e-9, s.sx_max >= 250.0 - 1e-9
    unreachable = {}
    for p in PROFILES:
        _, feasible = optimal_sx_with_feasibility(s.speed, s.sx_min, s.sx_max, profile_limit(p))
        unreachable[p] = float(np.mean(~feasible))
    return {
        "n": len(s),
        "rejected_per_scenario": float(np.mean(s.resamples)),
        "speed_kmh_p5_p50_p95": _quantiles(kmh, (0.05, 0.5, 0.95)),
        "sx_min_quartiles": _quantiles(s.sx_min, (0.25, 0.5, 0.75)),
        "sx_max_quartiles": _quantiles(s.sx_max, (0.25, 0.5, 0.75)),
        "width_median": float(np.median(s.sx_max - s.sx_min)),
        "at_sx_min_bound": float(np.mean(at_min)),
        "at_sx_max_bound": float(np.mean(at_max)),
        "interior_sx_min_quartiles": _quantiles(s.sx_min[~at_min], (0.25, 0.5, 0.75))
        if (~at_min).any() else None,
        "interior_sx_max_quartiles": _quantiles(s.sx_max[~at_max], (0.25, 0.5, 0.75))
        if (~at_max).any() else None,
        "unreachable": unreachable,
        "speed_band_counts": [int(np.sum((kmh >= lo) & (kmh < hi))) for lo, hi in
                              zip(BANDS_KMH, BANDS_KMH[1:])],
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    from planner.evaluation.scenarios import sample_scenarios, summary_lines

    args = parse(Args, argv, __doc__.split("\n\n")[0])
    for option in ("json", "plot"):
        if getattr(args, option):
            check_output_path(f"--{option}", getattr(args, option))
    sets = {t: sample_scenarios(t, args.n, args.seed) for t in dict.fromkeys(args.traffic)}
    for t, s in sets.items():
        print("\n".join(summary_lines(t, s)))
    if args.plot:
        from planner.plotting import plot_scenarios

        plot_scenarios(sets, args.plot)
    if args.json:
        write_json({"args": asdict(args), "sources": {t: summarise(s) for t, s in sets.items()}},
                   args.json)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
