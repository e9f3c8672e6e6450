"""``lc-planner render``: an animated GIF of one lane change in highway traffic, in closed loop."""

from __future__ import annotations

import argparse

from lc_env.constants import DEFAULT_LANE_WIDTH


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render",
        help="animate one closed-loop lane change in highway traffic as a GIF",
        description=(
            "Draw a highway scenario of LaneChange-v0 with --seed, let --policy choose S_x, run "
            "the closed loop (the ego follows the cubic while highway-env's vehicles react) and "
            "write one frame per simulation step to an animated GIF: text overlay, overview "
            "with the path and the feasible range, true-scale close-up."
        ),
    )
    p.add_argument(
        "--policy",
        default="planner-pcomf",
        help="policy name as in `lc-planner benchmark --policies` (default: %(default)s)",
    )
    p.add_argument("--seed", type=int, default=0, help="scenario reset seed (default: %(default)s)")
    p.add_argument("--out", required=True, help="the GIF file to write")
    p.add_argument(
        "--fps",
        type=float,
        default=10.0,
        help="GIF frames per second; the closed loop steps at 5 Hz, so 10 is twice real time "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--lane-width",
        type=float,
        default=DEFAULT_LANE_WIDTH,
        help="lateral displacement S_y, m (default: %(default)s)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from lc_env.validation import require_int, require_positive
    from planner.animation import closed_loop_episode, describe, write_gif
    from planner.cli import CommandError
    from planner.io import claim_output

    out = claim_output("--out", args.out, "file")  # held until the command ends
    if Path(out).suffix.lower() != ".gif":
        raise ValueError(f"--out must name a .gif file, got {args.out!r}")
    require_int("--seed", args.seed, minimum=0)
    require_positive("--fps", args.fps)
    if not 1.0 <= args.fps <= 100.0:
        raise ValueError(f"--fps must be in [1, 100], got {args.fps!r}")
    require_positive("--lane-width", args.lane_width)
    try:
        episode = closed_loop_episode(args.policy, args.seed, args.lane_width)
    except LookupError as exc:  # a shipped model that is not installed
        raise CommandError(str(exc)) from None
    write_gif(episode.frames, out, fps=args.fps)
    d = describe(episode)
    print(
        f"seed {d['seed']}: {d['policy']} ({d['profile']}) at {d['speed'] * 3.6:.1f} km/h chose "
        f"S_x {d['sx']:.1f} m (optimum {d['sx_star']:.1f} m), T {d['duration']:.2f} s, "
        f"peak |a_y| {d['peak_lateral_accel']:.3f} m/s² "
        f"({'meets' if d['meets_limit'] else 'exceeds'} the limit), "
        f"collision: {'yes' if d['collision'] else 'no'}; {d['frames']} frames -> {out}"
    )
    return 0
