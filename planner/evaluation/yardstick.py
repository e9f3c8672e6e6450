"""The shared yardstick: 2,000 seeded synthetic scenarios every policy is measured on.

Scenario ``i`` is exactly what ``gym.make("LaneChange-v0", traffic="synthetic").reset(seed=
YARDSTICK_SEED + i)`` gives (DESIGN.md "synthetic" source), so the set is reproducible from the
environment alone and disjoint from the training streams (training envs are seeded once with
small seeds and then continue their own random stream).

:func:`yardstick_metrics` scores any policy with SB3's ``predict`` (SB3 agents, planners) on
those scenarios, for one profile, with :func:`lc_env.scoring.score` (the environment's reward),
feeding it the observation it takes (:func:`policy_observation`: SI or ``"scaled"``, read from
the policy or told, never guessed):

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
    m = yardstick_metrics(wrapper, "comfort", observation="scaled")  # a wrapper that says nothing
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.actions import action_to_sx
from lc_env.bounds import LANE_WIDTH, MAX_SCENARIOS
from lc_env.constants import DEFAULT_LANE_WIDTH
from lc_env.observation import OBSERVATIONS, to_observation
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from lc_env.scoring import score
from lc_env.validation import require_choice, require_int
from planner.inference import GatedPlanner, SingleHeadPlanner

__all__ = [
    "YARDSTICK_SEED",
    "YARDSTICK_SIZE",
    "declared_observations",
    "policy_observation",
    "space_observation",
    "yardstick_scenarios",
    "yardstick_metrics",
]

YARDSTICK_SEED = 20_000
"""Seed of scenario 0; scenario i uses seed YARDSTICK_SEED + i."""

YARDSTICK_SIZE = 2_000

VIOLATION_TOLERANCE = 1.05
"""``violation_rate_5pct`` counts peaks above this multiple of the limit."""

AGREEMENT_M = 1e-3
"""How far apart (m) a policy that declares no observation may plan a scenario when fed the SI
and the scaled observation of it and still count as taking either (:func:`policy_observation`)."""


def space_observation(space: Any) -> str | None:
    """Which ``LaneChange-v0`` observation an observation space is: ``"si"`` or ``"scaled"``
    (:func:`lc_env.observation.observation_space`; bounds equal to float32 rounding), or None
    for any other space."""
    from lc_env.observation import observation_space

    low, high = getattr(space, "low", None), getattr(space, "high", None)
    if low is None or high is None or np.shape(low) != (3,) or np.shape(high) != (3,):
        return None
    for kind in OBSERVATIONS:
        ref = observation_space(kind)
        if np.allclose(low, ref.low, rtol=1e-6, atol=0) and np.allclose(
            high, ref.high, rtol=1e-6, atol=0
        ):
            return kind
    return None


def declared_observations(policy: Any) -> tuple[str, ...] | None:
    """The observations ``policy.predict`` takes, as the policy declares them, or None when it
    declares nothing:

    - the MLP planners (:mod:`planner.inference`) take either (recognised by their values);
    - an object with ``observations`` (a tuple of :data:`lc_env.observation.OBSERVATIONS`, as
      the SB3 agents of :mod:`planner.agents` have) takes those;
    - an object with an ``observation_space`` (any SB3 model: ``model.observation_space``)
      takes the observation of that space. A space that is neither of ``LaneChange-v0``'s,
      or an SB3 model (ours too) with a ``VecNormalize`` attached (whose ``predict`` wants
      normalised values), raises ``ValueError``: what the policy wants cannot be given. A model
      loaded without its ``VecNormalize`` (SB3 keeps the statistics in a separate pickle)
      cannot be told apart from one trained without: fold them into it first.
    """
    if isinstance(policy, (GatedPlanner, SingleHeadPlanner)):
        return OBSERVATIONS
    normalizer = getattr(policy, "get_vec_normalize_env", None)
    if callable(normalizer) and normalizer() is not None:  # SB3's predict does not apply it
        raise ValueError(
            "policy: it trains behind VecNormalize, so its predict takes VecNormalize's "
            "normalised observations, which neither LaneChange-v0 observation is; fold the "
            "statistics into the policy (planner.agents.fold_vecnormalize) or wrap it"
        )
    takes = getattr(policy, "observations", None)
    if takes is not None:
        if (
            not isinstance(takes, (tuple, list))
            or not takes
            or not all(isinstance(k, str) and k in OBSERVATIONS for k in takes)
        ):
            raise ValueError(
                f"policy: observations must be a tuple of {OBSERVATIONS}, got {takes!r}"
            )
        return tuple(takes)
    space = getattr(policy, "observation_space", None)
    if space is None:
        return None
    kind = space_observation(space)
    if kind is None:
        raise ValueError(
            f"policy: its observation_space {space!r} is neither LaneChange-v0's SI observation "
            "space nor its scaled one (lc_env.observation.observation_space); it cannot be fed "
            "either"
        )
    return (kind,)


def policy_observation(policy: Any, observation: str | None = None) -> str | None:
    """The observation to feed ``policy``: ``"si"``, ``"scaled"``, or None when the policy
    declares none and none was given (:func:`yardstick_metrics` then asks it on both).

    Args:
        policy: anything with SB3's ``predict`` (see :func:`declared_observations`).
        observation: the observation it takes, if known (``"si"`` or ``"scaled"``); must agree
            with what the policy declares.

    Raises:
        ValueError: ``observation`` is not one of :data:`lc_env.observation.OBSERVATIONS`, or
            is one the policy does not take, or the policy declares a space that is neither.
    """
    if observation is not None:
        require_choice("observation", observation, OBSERVATIONS)
    takes = declared_observations(policy)
    if observation is not None:
        if takes is not None and observation not in takes:
            space = getattr(policy, "observation_space", None)
            raise ValueError(
                f"observation: {observation!r}, but the policy takes {' or '.join(takes)}"
                + (f" (its observation_space is {space!r})" if space is not None else "")
            )
        return observation
    if takes is None:
        return None
    return "si" if "si" in takes else takes[0]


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


def _sx_fed(policy: Any, X: np.ndarray, observation: str) -> np.ndarray:
    """S_x (m), shape (N,), that ``policy.predict`` chooses on the ``observation`` of the
    scenarios X (N, 3): float32, deterministic, actions clipped and mapped onto the float64
    ranges exactly as the environment maps them."""
    action, _ = policy.predict(to_observation(X, observation), deterministic=True)
    a = np.asarray(action, dtype=np.float64).reshape(len(X), -1)
    if a.shape[1] != 1:
        raise ValueError(f"policy actions must have shape (N, 1), got {a.shape}")
    return action_to_sx(a[:, 0], X[:, 1], X[:, 2])


def _sx_of(policy: Any, X: np.ndarray, observation: str | None) -> np.ndarray:
    """S_x of ``policy`` on X fed the observation it takes; a policy that declares none is fed
    both, and refused unless it plans every scenario alike (within :data:`AGREEMENT_M`)."""
    kind = policy_observation(policy, observation)
    if kind is not None:
        return _sx_fed(policy, X, kind)
    sx = _sx_fed(policy, X, "si")
    gap = float(np.max(np.abs(sx - _sx_fed(policy, X, "scaled")))) if len(X) else 0.0
    if not gap <= AGREEMENT_M:
        raise ValueError(
            f"observation: the policy ({type(policy).__name__}) declares no observation space "
            f"and plans differently on the SI and the scaled observation (by up to {gap:.3g} m): "
            "pass observation='si' or 'scaled', or give it an observation_space"
        )
    return sx


def yardstick_metrics(
    policy: Any,
    profile: str | float,
    X: np.ndarray | None = None,
    lane_width: float = DEFAULT_LANE_WIDTH,
    *,
    observation: str | None = None,
) -> dict[str, float]:
    """Figures of ``policy`` (anything with SB3's ``predict``) for ``profile`` on scenarios X.

    The policy is fed the observation it takes (:func:`policy_observation`), never a guess:

    - an SB3 model gets the observation of its ``model.observation_space`` (``"scaled"`` for a
      model trained on ``observation="scaled"``, SI for one trained on SI); a space that is
      neither of ``LaneChange-v0``'s is refused (``ValueError``);
    - the MLP planners and the agents of :mod:`planner.agents` take either (SI is fed);
    - ``observation`` says it for a policy that declares nothing (a wrapper) and must agree
      with what a policy declares (``ValueError`` naming ``observation`` otherwise);
    - a policy that declares nothing and is not told is asked on both observations, and
      refused (``ValueError`` naming ``observation``) unless its S_x agree within 1 mm on every
      scenario (a policy that ignores the observation's kind, or converts it, passes).

    Args:
        policy: an SB3 model or a planner; called once on the whole (N, 3) batch (twice when it
            declares no observation and is not told one).
        profile: profile name or peak lateral-acceleration limit (m/s²).
        X: scenarios (N, 3) [V_s m/s, S_x,min m, S_x,max m]; default :func:`yardstick_scenarios`.
        lane_width: S_y, m.
        observation: ``"si"`` or ``"scaled"``, the observation ``policy`` takes; None (default)
            reads it from the policy.

    Returns:
        dict with ``n``, ``mean_abs_sx_error``, ``median_abs_sx_error``, ``p95_abs_sx_error`` (m),
        ``mean_reward``, ``oracle_mean_reward``, ``mean_regret``, ``violation_rate``,
        ``violation_rate_5pct``, ``unreachable_rate``.
    """
    a_lim = profile_limit(profile)
    X = yardstick_scenarios(lane_width=lane_width) if X is None else np.asarray(X, np.float64)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"X must have shape (N, 3), got {X.shape}")
    sx = _sx_of(policy, X, observation)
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
