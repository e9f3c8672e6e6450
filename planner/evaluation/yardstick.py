"""The shared yardstick: 2,000 seeded synthetic scenarios every policy is measured on.

Scenario ``i`` is exactly what ``gym.make("LaneChange-v0", traffic="synthetic").reset(seed=
YARDSTICK_SEED + i)`` gives (DESIGN.md "synthetic" source), so the set is reproducible from the
environment alone and disjoint from the training streams (training envs are seeded once with
small seeds and then continue their own random stream).

:func:`yardstick_metrics` scores any policy with SB3's ``predict`` (SB3 agents, planners) on
those scenarios, for one profile, with :func:`lc_env.scoring.score` (the environment's reward):

- ``mean_abs_sx_error``: mean |S_x − S_x*| in metres against the profile's oracle (also the
  median and 95th percentile);
- ``mean_reward`` against ``oracle_mean_reward`` (and their gap, the mean regret);
- ``violation_rate``: share of scenarios where the lane change exceeds the profile's peak
  lateral-acceleration limit although S_x* meets it (the avoidable violations; a policy that
  lands a centimetre short of an S_x* sitting on the limit counts). ``violation_rate_5pct``
  counts only peaks above 1.05 × the limit. ``unreachable_rate`` is the share where no S_x in
  range can meet the limit (the oracle "violates" too).

Usage::

    from planner.evaluation.yardstick import yardstick_scenarios, yardstick_metrics
    X = yardstick_scenarios()                      # (2000, 3) float64 [V_s, S_x,min, S_x,max]
    m = yardstick_metrics(policy, "comfort", X)    # dict of floats
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.actions import sx_from_predict
from lc_env.bounds import LANE_WIDTH, MAX_SCENARIOS
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from lc_env.scoring import score
from lc_env.validation import require_int

__all__ = ["YARDSTICK_SEED", "YARDSTICK_SIZE", "yardstick_scenarios", "yardstick_metrics"]

YARDSTICK_SEED = 20_000
"""Seed of scenario 0; scenario i uses seed YARDSTICK_SEED + i."""

YARDSTICK_SIZE = 2_000

VIOLATION_TOLERANCE = 1.05
"""``violation_rate_5pct`` counts peaks above this multiple of the limit."""


def yardstick_scenarios(
    n: int = YARDSTICK_SIZE, seed: int = YARDSTICK_SEED, lane_width: float = DEFAULT_LANE_WIDTH
) -> np.ndarray:
    """The yardstick scenarios, shape (n, 3) float64 [V_s m/s, S_x,min m, S_x,max m].

    Args:
        n: number of scenarios (default 2,000).
        seed: seed of the first scenario; scenario i is ``env.reset(seed=seed + i)``.
        lane_width: S_y, m (the acceptance test of the synthetic source depends on it).
    """
    n = require_int("n", n, minimum=1, maximum=MAX_SCENARIOS)
    seed = require_int("seed", seed, minimum=0)
    LANE_WIDTH.check("lane_width", lane_width)
    return synthetic_scenarios_for_seeds(range(seed, seed + n), lane_width)


def yardstick_metrics(
    policy: Any,
    profile: str | float,
    X: np.ndarray | None = None,
    lane_width: float = DEFAULT_LANE_WIDTH,
) -> dict[str, float]:
    """Figures of ``policy`` (anything with SB3's ``predict``) for ``profile`` on scenarios X.

    Args:
        policy: an SB3 model or a planner; called once on the whole (N, 3) batch.
        profile: profile name or peak lateral-acceleration limit (m/s²).
        X: scenarios (N, 3) [V_s m/s, S_x,min m, S_x,max m]; default :func:`yardstick_scenarios`.
        lane_width: S_y, m.

    Returns:
        dict with ``n``, ``mean_abs_sx_error``, ``median_abs_sx_error``, ``p95_abs_sx_error`` (m),
        ``mean_reward``, ``oracle_mean_reward``, ``mean_regret``, ``violation_rate``,
        ``violation_rate_5pct``, ``unreachable_rate``.
    """
    a_lim = profile_limit(profile)
    X = yardstick_scenarios(lane_width=lane_width) if X is None else np.asarray(X, np.float64)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"X must have shape (N, 3), got {X.shape}")
    sx = sx_from_predict(policy, X)
    s = score(sx, X[:, 0], X[:, 1], X[:, 2], a_lim, lane_width)
    err = np.abs(s.sx - s.sx_star)
    oracle_reward = s.reward + s.regret
    return {
        "n": int(len(X)),
        "mean_abs_sx_error": float(err.mean()),
        "median_abs_sx_error": float(np.median(err)),
        "p95_abs_sx_error": float(np.percentile(err, 95)),
        "mean_reward": float(s.reward.mean()),
        "oracle_mean_reward": float(oracle_reward.mean()),
        "mean_regret": float(s.regret.mean()),
        "violation_rate": float(np.mean(~s.meets_limit & s.limit_reachable)),
        "violation_rate_5pct": float(
            np.mean((s.peak_lateral_accel > VIOLATION_TOLERANCE * a_lim) & s.limit_reachable)
        ),
        "unreachable_rate": float(np.mean(~s.limit_reachable)),
    }
