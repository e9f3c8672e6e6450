"""Render the docs' example frames of ``LaneChange-v0`` (``render_mode="rgb_array"``).

    .venv/bin/python benchmarks/research/render_frames.py --out results/frames

Writes ``highway_frame.png`` (highway traffic, ``safety_check="simulate"``, action −1: the
shortest lane change of the range, drawn at the end of the closed loop) and
``synthetic_frame.png``. Without ``--highway-seed`` the first seed (from 0) whose closed loop
collides is used, to show what ``simulate`` catches that ``predict`` does not.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lc_env.env import LaneChangeEnv
from planner.arguments import arg, parse
from planner.io import atomic_path, check_output_path


@dataclass(frozen=True)
class Args:
    """Where the frames go and which scenarios they show."""

    out: str = arg("results/frames", "output directory for the PNGs")
    highway_seed: int | None = arg(None, "highway reset seed (default: the first that collides)")
    synthetic_seed: int = arg(0, "synthetic reset seed")


def _save_png(frame: np.ndarray, path: Path) -> None:
    import matplotlib.image

    with atomic_path(path) as tmp:
        matplotlib.image.imsave(tmp, frame, format="png")


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.splitlines()[0])
    out = Path(args.out)
    for name in ("highway_frame.png", "synthetic_frame.png"):
        check_output_path("--out", out / name, "file")
    action = np.array([-1.0], dtype=np.float32)
    env = LaneChangeEnv(traffic="highway", safety_check="simulate", render_mode="rgb_array")
    seeds = [args.highway_seed] if args.highway_seed is not None else range(1000)
    for seed in seeds:
        env.reset(seed=seed)
        info = env.step(action)[-1]
        if info["collision"] or args.highway_seed is not None:
            break
    _save_png(env.render(), out / "highway_frame.png")
    print(
        f"highway seed {seed}: collision {info['collision']}, S_x {info['sx']:.1f} m -> "
        f"{out / 'highway_frame.png'}"
    )
    env.close()

    env = LaneChangeEnv(traffic="synthetic", render_mode="rgb_array")
    env.reset(seed=args.synthetic_seed)
    env.step(np.array([0.0], dtype=np.float32))
    _save_png(env.render(), out / "synthetic_frame.png")
    print(f"synthetic seed {args.synthetic_seed} -> {out / 'synthetic_frame.png'}")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
