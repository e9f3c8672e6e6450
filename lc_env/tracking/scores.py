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
from lc_env.families import family as _family
from lc_env.optimum import within_limit
from lc_env.scoring import RewardConfig, reference_duration
from lc_env.tracking.simulate import JERK_SAMPLE, Driven
from lc_env.validation import as_float_array

__all__ = ["DRIVEN_KEYS", "driven_info", "driven_reward", "sampled_planned_jerk"]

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


def sampled_planned_jerk(
    speed: object, sx: object, sy: object, family: str | Family = "cubic"
) -> np.ndarray:
    """The driven jerk's filter applied to the plan, m/s³, (N,): peak |Δa_y / Δt| of the planned
    lateral acceleration a_y(t) = V_s² y''(V_s t) sampled every
    :data:`~lc_env.tracking.simulate.JERK_SAMPLE` s from the start, 0 before and after the lane
    change as the driven a_y is. Set beside ``driven_lateral_jerk`` it compares like with like:
    the closed-form jerk between the ends (the study's ``lateral_jerk``) leaves out the cubic's
    steps of a_y at both ends, which this filter turns into a jerk of the step over 0.1 s.

    Args:
        speed: V_s, m/s, (N,) (> 0).
        sx: S_x, m, (N,) or one value (> 0).
        sy: S_y, m, (N,) or one value.
        family: ``"cubic"`` or ``"quintic"``.
    """
    fam = _family(family)
    v = np.asarray(as_float_array("speed", speed), dtype=np.float64).reshape(-1)
    sx_a, sy_a = (np.asarray(as_float_array(n, x), dtype=np.float64) for n, x in (("sx", sx),
                                                                                ("sy", sy)))  # fmt: skip
    if not {sx_a.size, sy_a.size} <= {1, v.size}:
        raise ValueError(f"sx and sy must have speed's {v.size} values or one, got "
                         f"{sx_a.size} and {sy_a.size}")  # fmt: skip
    sx_a, sy_a = (np.broadcast_to(x.reshape(-1), v.shape) for x in (sx_a, sy_a))
    for name, arr in (("speed", v), ("sx", sx_a)):
        if not (np.isfinite(arr).all() and (arr > 0).all()):
            raise ValueError(f"{name} must be finite and > 0, got {arr!r}")
    if not np.isfinite(sy_a).all():
        raise ValueError(f"sy must be finite, got {sy_a!r}")
    out = np.empty(v.size)
    order = np.argsort(sx_a / v, kind="stable")
    for start in range(0, v.size, 1024):  # sorted by duration: similar grid lengths per block
        i = order[start : start + 1024]
        # Samples k · JERK_SAMPLE up to one past the end: later ones are 0 like the last.
        k = np.arange(int(np.ceil(float((sx_a[i] / v[i]).max()) / JERK_SAMPLE)) + 2)
        r = v[i, None] * (k * JERK_SAMPLE)[None, :] / sx_a[i, None]
        inside = (r > 0.0) & (r < 1.0)
        curve = fam.shape(np.clip(r, 0.0, 1.0), 2)
        a = np.where(inside, (v[i] ** 2 * sy_a[i] / sx_a[i] ** 2)[:, None] * curve, 0.0)
        out[i] = np.abs(np.diff(a, axis=1)).max(axis=1) / JERK_SAMPLE
    return out
