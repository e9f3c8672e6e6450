"""What the environments report when a lane change is driven: the ``driven_`` info keys and the
reward on the driven figures.

With ``tracking`` on, ``LaneChange-v0`` and its native vector env drive the chosen lane change on
the vehicle model (:func:`lc_env.tracking.simulate.track`) and add to ``info`` (every value a
Python float or bool in the single env, an (N,) array in the vector env):

- ``driven_peak_lateral_accel``, ``driven_rms_lateral_accel`` (m/s²),
  ``driven_lateral_jerk`` (m/s³, of a_y sampled at 10 Hz), ``driven_duration`` (s, until the
  vehicle has settled in the target lane, at least the planned T), ``driven_meets_limit``;
- ``max_lateral_tracking_error`` (m), ``max_steering_angle`` (rad), ``max_steering_rate``
  (rad/s), ``steering_saturated``, ``settle_time`` (s, within 0.1 m and 0.5° of the target
  lane's centre line for good), ``tracking_ok`` (settled, never diverged) and
  ``tracking_physical`` (driven peak ≤ 0.8 g: the models' tyres have no friction limit);
- ``planned_reward``: the reward of the planned curve, as without tracking.

The reward is then the same formula on the driven figures: r = −T_driven / T_ref −
λ·max(0, ln(driven peak / a_lim)) − c·(collision or not ``tracking_ok``) (:mod:`lc_env.scoring`):
a lane change the vehicle could not complete counts as a collision does, and its driven duration
is the whole simulated window. ``regret`` and
``sx_star`` stay those of the planned curve (the optimum of the driven lane change has no closed
form).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.families import Family
from lc_env.optimum import within_limit
from lc_env.scoring import RewardConfig, reference_duration
from lc_env.tracking.simulate import Driven

__all__ = ["DRIVEN_KEYS", "driven_info", "driven_reward"]

DRIVEN_KEYS = {
    "driven_peak_lateral_accel": "peak_lateral_accel",
    "driven_rms_lateral_accel": "rms_lateral_accel",
    "driven_lateral_jerk": "lateral_jerk",
    "driven_duration": "duration",
    "max_lateral_tracking_error": "max_lateral_tracking_error",
    "max_steering_angle": "max_steering_angle",
    "max_steering_rate": "max_steering_rate",
    "steering_saturated": "steering_saturated",
    "settle_time": "settle_time",
    "tracking_ok": "ok",
    "tracking_physical": "physical",
}
"""``info`` key → the :class:`~lc_env.tracking.simulate.Driven` field it holds."""


def driven_reward(
    d: Driven,
    a_lim: float,
    lane_width: float,
    collision: Any,
    config: RewardConfig,
    family: Family,
) -> np.ndarray:
    """The reward (N,) on the driven duration and peak |a_y| (module docstring)."""
    t_ref = float(reference_duration(a_lim, lane_width, family=family))
    excess = np.maximum(0.0, np.log(d.peak_lateral_accel / a_lim))
    # A lane change the vehicle could not complete (it diverged or never settled) is a failure
    # as a collision is: without the penalty a hopeless plan that diverges at once would score
    # better than its plan.
    failed = np.asarray(collision, dtype=bool) | ~d.ok
    return (
        -d.duration / t_ref
        - config.excess_weight * excess
        - config.collision_penalty * failed.astype(np.float64)
    )


def driven_info(d: Driven, a_lim: float) -> dict[str, np.ndarray]:
    """The ``driven_`` info arrays (N,) of :data:`DRIVEN_KEYS`, and ``driven_meets_limit``."""
    info = {key: getattr(d, name) for key, name in DRIVEN_KEYS.items()}
    info["driven_meets_limit"] = np.asarray(within_limit(d.peak_lateral_accel, a_lim))
    return info
