"""What ``summary.json`` holds: each policy's statistics over its episodes, and the study's meta.

Every number is computed from the spooled summary columns
(:func:`~planner.evaluation.shards.summary_columns` of :mod:`planner.evaluation.shards`) of one
policy at a time; with tracking, ``meta.tracking`` holds the tracking settings and each policy
its driven figures beside the planned ones.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.constants import mps_to_kmh
from lc_env.optimum import within_limit
from lc_env.profiles import PROFILE_LIMITS, PROFILES
from planner.evaluation.config import StudyArgs
from planner.evaluation.policies import Policy

__all__ = ["stats", "policy_summary", "study_summary"]


def stats(x: np.ndarray) -> dict[str, float] | None:
    """Mean, standard deviation and 5th/50th/95th percentiles of ``x``; None when empty."""
    if not len(x):
        return None  # a policy that planned no episode
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {
        "mean": float(x.mean()),
        "std": float(x.std()),
        "p5": float(p5),
        "p50": float(p50),
        "p95": float(p95),
    }


def policy_summary(p: Policy, rec: dict[str, np.ndarray], family: str = "cubic") -> dict:
    """One policy's summary. Trajectory statistics are over the episodes it planned (all of
    them but a peer planner's failures, counted in ``failure_rate``); collisions over all. A
    study with tracking adds the driven figures (:func:`_driven_summary`): keys
    ``driven_peak_lateral_accel``, ``driven_duration``, ``driven_lateral_jerk``,
    ``max_lateral_tracking_error`` (statistics), ``mean_driven_reward``, and the rates
    ``driven_exceeds_rate``, ``steering_saturated_rate``, ``tracking_failed_rate``,
    ``tracking_unphysical_rate``."""
    episodes = len(rec["planned"])
    collision_rate = float(np.mean(rec["collision"]))
    ok = rec["planned"]
    if not ok.all():
        rec = {k: v[ok] for k, v in rec.items()}
    peak = rec["peak_lateral_accel"]

    def mean(x: np.ndarray) -> float | None:
        return float(np.mean(x)) if len(x) else None

    out = {
        "profile": p.profile,
        "episodes": int(episodes),
        "family": p.family or family,
        "failure_rate": float(1.0 - len(peak) / episodes),
        "duration": stats(rec["duration"]),
        "peak_lateral_accel": stats(peak),
        "violation_rate": {
            prof: mean(~within_limit(peak, PROFILE_LIMITS[prof])) for prof in PROFILES
        },
        "own_violation_rate": mean(~rec["meets_limit"]),
        # A learned planner that lands 1 cm short of S_x* "violates" by a hair; this one counts
        # only violations by more than 5 % of the limit.
        "own_violation_rate_5pct": mean(peak > 1.05 * PROFILE_LIMITS.get(p.profile, np.inf)),
        "collision_rate": collision_rate,
        "mean_reward": mean(rec["reward"]),
        "mean_oracle_reward": mean(rec["oracle_reward"]),
        "mean_abs_sx_error": mean(rec["abs_sx_error"]),
        "clamped_rate": mean(rec["clamped"]),
        # peak |jerk| (the cubic's interior jerk; its ends are impulses) and RMS jerk, m/s³
        "lateral_jerk": stats(rec["lateral_jerk"]),
        "rms_lateral_jerk": stats(rec["rms_lateral_jerk"]),
    }
    if "driven_peak_lateral_accel" in rec:  # the study drove its lane changes
        out |= _driven_summary(rec)
    if rec["head_bp"].any():
        out["p_head_rate"] = float(np.mean(rec["head_p"]))
    return out


def _driven_summary(rec: dict[str, np.ndarray]) -> dict[str, Any]:
    """The driven figures of a policy's planned episodes ``rec`` (a study with tracking): the
    statistics of the driven peak |a_y|, duration, jerk and the max lateral tracking error,
    the mean driven reward, and the shares that exceed the profile's limit by more than 5 %,
    saturated the steering, did not settle (or diverged) and were beyond linear tyres."""

    def share(x: np.ndarray) -> float | None:
        return float(np.mean(x)) if len(x) else None

    return {
        "driven_peak_lateral_accel": stats(rec["driven_peak_lateral_accel"]),
        "driven_duration": stats(rec["driven_duration"]),
        "driven_lateral_jerk": stats(rec["driven_lateral_jerk"]),
        "max_lateral_tracking_error": stats(rec["max_lateral_tracking_error"]),
        "mean_driven_reward": share(rec["driven_reward"]),
        "driven_exceeds_rate": share(rec["driven_exceeds"]),
        "steering_saturated_rate": share(rec["steering_saturated"]),
        "tracking_failed_rate": share(~rec["tracking_ok"]),
        "tracking_unphysical_rate": share(~rec["tracking_physical"]),
    }


def study_summary(
    args: StudyArgs, scenario: dict[str, np.ndarray], policies: dict[str, Any]
) -> dict:
    """``summary.json``: the policies' summaries (:func:`policy_summary`) and the study's meta,
    with statistics of its scenarios (``scenario``: the ``speed``, ``sx_min`` and ``sx_max``
    columns)."""
    return {
        "policies": policies,
        "meta": {
            "episodes": args.episodes,
            "traffic": args.traffic,
            "seed": args.seed,
            "lane_width": args.lane_width,
            "safety_check": args.safety_check,
            "family": args.family,
            **({"tracking": args.tracking_config} if args.tracking != "none" else {}),
            "scenarios": {
                "speed_kmh": stats(mps_to_kmh(scenario["speed"])),
                "sx_min": stats(scenario["sx_min"]),
                "sx_max": stats(scenario["sx_max"]),
                "width": stats(scenario["sx_max"] - scenario["sx_min"]),
            },
        },
    }
