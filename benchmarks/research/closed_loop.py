"""How often constant-speed-safe lane changes collide in the closed loop.

    .venv/bin/python benchmarks/research/closed_loop.py --n 300 --json results/closed_loop.json

For seeds 0..n-1 of highway ``LaneChange-v0`` and fixed actions (−1 = S_x,min, 0 = mid-range,
+1 = S_x,max), count collisions and summarise the minimum gap under ``safety_check="predict"``
(the gap-acceptance model's own constant-speed prediction) and ``"simulate"`` (highway-env's
IDM/MOBIL vehicles react while the ego follows the plan). Prints a table.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from lc_env.env import LaneChangeEnv
from lc_env.validation import require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json


@dataclass(frozen=True)
class Args:
    """How collisions in the closed loop compare with the prediction."""

    n: int = arg(300, "episodes per cell (seeds 0..n-1)")
    profile: str = arg("baseline", "profile of the environment")
    json: str | None = arg(None, "write the outcomes to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        require_int("n", self.n, minimum=1)


def closed_loop_outcomes(
    safety_check: str, action: float, n: int = 300, profile: str = "baseline"
) -> dict[str, float]:
    """Collisions and minimum-gap percentiles over reset seeds 0..n-1 for a fixed action."""
    env = LaneChangeEnv(traffic="highway", profile=profile, safety_check=safety_check)
    a = np.array([action], dtype=np.float32)
    collisions, gaps = 0, []
    for seed in range(n):
        env.reset(seed=seed)
        info = env.step(a)[-1]
        collisions += bool(info["collision"])
        gaps.append(info["min_gap"])
    env.close()
    g = np.asarray(gaps)
    g = g[np.isfinite(g)]
    return {
        "collisions": collisions,
        "episodes": n,
        "min_gap_p1": float(np.percentile(g, 1)) if g.size else float("inf"),
        "min_gap_p50": float(np.percentile(g, 50)) if g.size else float("inf"),
        "below_2m": int((g < 2.0).sum()),
    }


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.splitlines()[0])
    if args.json:
        check_output_path("--json", args.json)
    rows = []
    print(
        f"{'safety_check':<13}{'action':>7}{'collisions':>12}{'gap p1 m':>10}{'gap p50 m':>11}"
        f"{'gap<2m':>8}"
    )
    for mode in ("predict", "simulate"):
        for action in (-1.0, 0.0, 1.0):
            r = closed_loop_outcomes(mode, action, args.n, args.profile)
            rows.append({"safety_check": mode, "action": action, **r})
            print(
                f"{mode:<13}{action:>7.0f}{r['collisions']:>8}/{r['episodes']:<3}"
                f"{r['min_gap_p1']:>10.2f}{r['min_gap_p50']:>11.2f}{r['below_2m']:>8}"
            )
    if args.json:
        write_json({"args": asdict(args), "rows": rows}, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
