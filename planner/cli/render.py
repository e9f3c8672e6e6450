"""``lc-planner render``: an animated GIF of one lane change in highway traffic, in closed loop."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.validation import require_choice, require_int, require_positive
from planner.arguments import add_arguments, arg, from_namespace
from planner.tracking import checked_lag, tracking_settings

TRACKING = ("none", "ks", "st")
"""``--tracking`` values: no tracking, or the kinematic or dynamic single-track model
(:mod:`lc_env.tracking`)."""


@dataclass(frozen=True)
class Args:
    """The flags of ``lc-planner render``; validated on construction (messages name the flags).

    Attributes:
        policy: the policy choosing S_x, named as in ``lc-planner benchmark --policies``: a
            policy name, an artifact directory (a planner's or an SB3 agent's) or
            ``module:attribute`` (:func:`planner.evaluation.policies.make_policy`).
        seed: the scenario's reset seed.
        out: the GIF file to write (``.gif``).
        fps: GIF frames per second, in [1, 100]; the closed loop steps at 5 Hz.
        lane_width: lateral displacement S_y, m.
        tracking: ``"none"`` (the ego is placed on the planned curve) or the vehicle model the
            lane change is driven on by the tracking controller, ``"ks"`` or ``"st"``
            (``LaneChange-v0``'s ``tracking=``); the GIF then draws the driven path too.
        actuator_lag: first-order steering lag of that vehicle, s (0 with ``"none"``).
    """

    policy: str = arg(
        "planner-pcomf",
        "policy name or artifact directory, as in `lc-planner benchmark --policies`",
        metavar="NAME|DIR",
    )
    seed: int = arg(0, "scenario reset seed")
    out: str | None = arg(None, "the GIF file to write", required=True)
    fps: float = arg(
        10.0,
        "GIF frames per second; the closed loop steps at 5 Hz, so 10 is twice real time",
    )
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "lateral displacement S_y, m")
    tracking: str = arg(
        "none",
        "drive the lane change on a vehicle model (kinematic or dynamic single-track) with the "
        "tracking controller, and draw the driven path beside the plan",
        choices=TRACKING,
    )
    actuator_lag: float = arg(0.0, "first-order steering lag of the tracked vehicle, s")

    def __post_init__(self) -> None:
        if not isinstance(self.out, str) or Path(self.out).suffix.lower() != ".gif":
            raise ValueError(f"--out must name a .gif file, got {self.out!r}")
        require_int("--seed", self.seed, minimum=0)
        require_positive("--fps", self.fps)
        if not 1.0 <= self.fps <= 100.0:
            raise ValueError(f"--fps must be in [1, 100], got {self.fps!r}")
        require_positive("--lane-width", self.lane_width)
        require_choice("--tracking", self.tracking, TRACKING)
        object.__setattr__(self, "actuator_lag", checked_lag(self.tracking, self.actuator_lag))


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``render`` and its flags (:class:`Args`) to the subcommands ``sub``."""
    p = sub.add_parser(
        "render",
        help="animate one closed-loop lane change in highway traffic as a GIF",
        description=(
            "Draw a highway scenario of LaneChange-v0 with --seed, let --policy choose S_x, run "
            "the closed loop (the ego follows the cubic while highway-env's vehicles react; with "
            "--tracking ks|st it drives the lane change on that vehicle model instead) and "
            "write one frame per simulation step to an animated GIF: text overlay, overview "
            "with the path (planned and driven) and the feasible range, true-scale close-up."
        ),
    )
    add_arguments(p, Args)
    p.set_defaults(func=run)


def run(ns: argparse.Namespace) -> int:
    """Run the closed loop, write the GIF and print what the policy chose (S_x in m)."""
    from planner.animation import closed_loop_episode, describe, write_gif
    from planner.cli import CommandError
    from planner.io import claim_output

    args = from_namespace(Args, ns)
    out = claim_output("--out", args.out, "file")  # held until the command ends
    try:
        episode = closed_loop_episode(
            args.policy,
            args.seed,
            args.lane_width,
            tracking=tracking_settings(args.tracking, args.actuator_lag),
        )
    except LookupError as exc:  # a shipped model that is not installed
        raise CommandError(str(exc)) from None
    write_gif(episode.frames, out, fps=args.fps)
    d = describe(episode)
    driven = ""
    if "driven_peak_lateral_accel" in d:
        driven = (
            f"; driven on {args.tracking.upper()}"
            + (f" (steering lag {args.actuator_lag:g} s)" if args.actuator_lag else "")
            + f": T {d['driven_duration']:.2f} s, peak |a_y| "
            f"{d['driven_peak_lateral_accel']:.3f} m/s² "
            f"({'meets' if d['driven_meets_limit'] else 'exceeds'} the limit), max tracking "
            f"error {d['max_lateral_tracking_error']:.3f} m"
            + ("" if d["tracking_ok"] else " (tracking did NOT settle or diverged)")
        )
    print(
        f"seed {d['seed']}: {d['policy']} ({d['profile']}) at {d['speed'] * 3.6:.1f} km/h chose "
        f"S_x {d['sx']:.1f} m (optimum {d['sx_star']:.1f} m), T {d['duration']:.2f} s, "
        f"peak |a_y| {d['peak_lateral_accel']:.3f} m/s² "
        f"({'meets' if d['meets_limit'] else 'exceeds'} the limit){driven}, "
        f"collision: {'yes' if d['collision'] else 'no'}; {d['frames']} frames -> {out}"
    )
    return 0
