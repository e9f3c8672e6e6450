"""One executed lane change in highway traffic, animated: what ``lc-planner render`` writes.

:func:`closed_loop_episode` draws a highway scenario from ``LaneChange-v0`` with a reset seed,
lets a policy (any name of :func:`planner.evaluation.policies.make_policy`: an oracle, a
trivial policy, a shipped planner or agent, or ``module:attribute``) choose S_x, and runs the
closed loop (``safety_check="simulate"``: the ego follows the cubic while highway-env's IDM/MOBIL
vehicles react), with ``render_mode="rgb_array_list"`` collecting one frame per simulation step
(:class:`lc_env.rendering.HighwayRenderer`). With ``tracking="ks"`` or ``"st"`` the lane change
is driven on that vehicle model by the tracking controller (``LaneChange-v0``'s ``tracking=``):
the ego drives the tracked trajectory among the reacting traffic, and every frame draws the
driven path beside the plan. :func:`write_gif` writes the frames as an animated GIF with
Pillow, atomically.

Usage::

    from planner.animation import closed_loop_episode, write_gif
    episode = closed_loop_episode("planner-pcomf", seed=3)
    write_gif(episode.frames, "lane_change.gif", fps=10)
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from lc_env.actions import sx_to_action
from lc_env.bounds import LANE_WIDTH
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.extras import requires
from lc_env.validation import require_int, require_positive

if TYPE_CHECKING:
    from lc_env.env import LaneChangeEnv

__all__ = ["AnimatedEpisode", "closed_loop_episode", "write_gif"]


@dataclass(frozen=True, eq=False)
class AnimatedEpisode:
    """One closed-loop lane change and its frames.

    Attributes:
        policy: the policy's name.
        profile: the profile it is scored against (the environment's).
        seed: the environment's reset seed.
        frames: the decision, then one frame per simulation step; each (H, W, 3) uint8.
        info: the environment's step ``info`` (``sx`` m, ``peak_lateral_accel`` m/s²,
            ``collision``, ``regret``, …; with tracking also the ``driven_`` figures).
        frequency: simulation steps per second of the closed loop, Hz (frame k + 1 is at k / f s).
    """

    policy: str
    profile: str
    seed: int
    frames: list[np.ndarray]
    info: dict[str, Any]
    frequency: float


def closed_loop_episode(
    policy: str,
    seed: int = 0,
    lane_width: float = DEFAULT_LANE_WIDTH,
    highway_config: Any = None,
    gap_acceptance: Any = None,
    tracking: Any = None,
) -> AnimatedEpisode:
    """Run one highway episode of ``policy`` in closed loop and collect its frames.

    Args:
        policy: a policy name (:func:`planner.evaluation.policies.make_policy`); the environment
            uses the profile the policy serves.
        seed: reset seed of the scenario (≥ 0); the same seed gives the same frames.
        lane_width: S_y, m.
        highway_config, gap_acceptance: the environment's keywords (typed config or mapping).
        tracking: the environment's ``tracking`` keyword: None or ``"none"`` (the ego on the
            planned curve), ``"ks"``, ``"st"``, a ``TrackingConfig`` or a mapping of its fields.
    """
    import gymnasium as gym

    import lc_env  # noqa: F401  (registers LaneChange-v0)
    from planner.evaluation.policies import choose_in_scenario, make_policy

    seed = require_int("seed", seed, minimum=0)
    LANE_WIDTH.check("lane_width", lane_width)
    chosen = make_policy(policy, lane_width, argument="--policy")
    kw: dict[str, Any] = {}
    if highway_config is not None:
        kw["highway_config"] = highway_config
    if gap_acceptance is not None:
        kw["gap_acceptance"] = gap_acceptance
    if tracking is not None and not (isinstance(tracking, str) and tracking == "none"):
        kw["tracking"] = tracking
    env = gym.make(
        "lc_env:LaneChange-v0",
        traffic="highway",
        family=chosen.family or "cubic",  # a peer planner flies its own (quintic) lane change
        profile=chosen.profile,
        lane_width=lane_width,
        safety_check="simulate",
        render_mode="rgb_array_list",
        **kw,
    )
    try:
        env.reset(seed=seed)
        raw = cast("LaneChangeEnv", env.unwrapped)
        sc = raw.scenario
        assert sc is not None  # reset() drew it
        X = np.array([[sc.speed, sc.sx_min, sc.sx_max]])
        choice = choose_in_scenario(chosen, sc)
        if not choice.planned[0]:
            raise ValueError(f"--policy: {policy} plans no lane change in seed {seed}'s scenario")
        sx = choice.sx
        # float64, not the action space's float32: a float32 action can move S_x by centimetres,
        # enough to put an S_x* that sits on the limit just over it.
        action = sx_to_action(sx, X[:, 1], X[:, 2])
        info = env.step(action)[-1]
        frames = cast("list[np.ndarray]", env.render())  # render_mode="rgb_array_list"
        frequency = float(sc.scene.frequency)
    finally:
        env.close()
    return AnimatedEpisode(chosen.name, chosen.profile, seed, frames, dict(info), frequency)


def write_gif(
    frames: Sequence[np.ndarray],
    path: str | os.PathLike[str],
    fps: float = 10.0,
    hold_last_s: float = 1.5,
) -> None:
    """Write ``frames`` ((H, W, 3) uint8 each) to ``path`` as a looping animated GIF, atomically.

    Args:
        frames: at least one frame, all of one shape.
        path: the GIF file (written via a temporary file and a rename).
        fps: frames per second (GIF delays are whole centiseconds, so 1–100).
        hold_last_s: how long the last frame stays before the loop restarts, s (≥ 0).
    """
    from planner.io import atomic_path

    with requires("figures", "writing a GIF"):
        from PIL import Image

    rate = require_positive("fps", fps)  # a 0-d array
    if not 1.0 <= rate <= 100.0:
        raise ValueError(f"fps must be in [1, 100] frames per second, got {rate!r}")
    if not (isinstance(hold_last_s, (int, float)) and 0.0 <= hold_last_s < 60.0):
        raise ValueError(f"hold_last_s must be in [0, 60) s, got {hold_last_s!r}")
    if len(frames) == 0:
        raise ValueError("frames: nothing to write (no frames)")
    shape = np.shape(frames[0])
    if len(shape) != 3 or shape[2] != 3 or any(np.shape(f) != shape for f in frames):
        raise ValueError(f"frames must all have one shape (H, W, 3), got first {shape}")
    delay = round(1000.0 / rate)
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    durations = [delay] * len(images)
    durations[-1] = delay + round(1000.0 * hold_last_s)
    with atomic_path(path) as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=durations,
            loop=0,
            optimize=True,
        )


def describe(episode: AnimatedEpisode) -> Mapping[str, Any]:
    """The figures ``lc-planner render`` prints for ``episode`` (SI units)."""
    i = episode.info
    return {
        "policy": episode.policy,
        "profile": episode.profile,
        "seed": episode.seed,
        "speed": i["speed"],
        "sx": i["sx"],
        "sx_star": i["sx_star"],
        "duration": i["duration"],
        "peak_lateral_accel": i["peak_lateral_accel"],
        "meets_limit": i["meets_limit"],
        "collision": i["collision"],
        "frames": len(episode.frames),
        **{k: i[k] for k in _DRIVEN_SHOWN if k in i},
    }


_DRIVEN_SHOWN = (
    "driven_peak_lateral_accel",
    "driven_duration",
    "driven_meets_limit",
    "max_lateral_tracking_error",
    "tracking_ok",
)
"""The driven figures :func:`describe` passes on when the lane change was tracked."""
