"""The action convention of ``LaneChange-v0``, in one place for the environment and the planners.

An action a ∈ [-1, 1] maps linearly onto the scenario's feasible range:

    S_x = S_x,min + (a + 1) / 2 · (S_x,max − S_x,min),

so a = −1 is the shortest (fastest) lane change and a = +1 the longest (gentlest). Actions
outside [-1, 1] are clipped first. :func:`action_to_sx` and :func:`sx_to_action` are vectorised
(numpy broadcasting); :func:`clip_action_one` and :func:`action_to_sx_one` are the same formula on
plain Python floats for the environment's per-step hot path (a test checks they give the same bits).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.validation import as_float_array

__all__ = [
    "ACTION_LOW",
    "ACTION_HIGH",
    "action_to_sx",
    "sx_to_action",
    "clip_action_one",
    "action_to_sx_one",
    "sx_from_predict",
]

ACTION_LOW = -1.0
ACTION_HIGH = 1.0


def action_to_sx(action: object, sx_min: object, sx_max: object) -> np.ndarray:
    """S_x (m) for ``action`` (clipped to [-1, 1]) on the range [sx_min, sx_max] (m).

    Raises ``ValueError`` for a NaN or infinite action.
    """
    a = np.clip(as_float_array("action", action), ACTION_LOW, ACTION_HIGH)
    lo = np.asarray(sx_min, dtype=np.float64)
    hi = np.asarray(sx_max, dtype=np.float64)
    # The product can round one ulp past sx_max at a = +1: keep the result inside the range.
    return np.minimum(lo + 0.5 * (a + 1.0) * (hi - lo), hi)


def sx_to_action(sx: object, sx_min: object, sx_max: object) -> np.ndarray:
    """The action in [-1, 1] that :func:`action_to_sx` maps onto ``sx`` (clipped to the range)."""
    s = as_float_array("sx", sx)
    lo = np.asarray(sx_min, dtype=np.float64)
    hi = np.asarray(sx_max, dtype=np.float64)
    return np.clip(2.0 * (s - lo) / (hi - lo) - 1.0, ACTION_LOW, ACTION_HIGH)


def clip_action_one(action: float) -> float:
    """One action clipped to [-1, 1], as a Python float; the caller has checked it is finite."""
    return min(max(action, ACTION_LOW), ACTION_HIGH)


def action_to_sx_one(action: float, sx_min: float, sx_max: float) -> float:
    """:func:`action_to_sx` for one finite action and range (m), in plain Python floats.

    The environment's fast path: no validation and no numpy allocation, so the caller must pass
    a finite action (``LaneChangeEnv.step`` checks it).
    """
    # clip_action_one inlined: this runs on every environment step, where calls add up.
    a = min(max(action, ACTION_LOW), ACTION_HIGH)
    return min(sx_min + 0.5 * (a + 1.0) * (sx_max - sx_min), sx_max)


def sx_from_predict(policy: Any, X: object) -> np.ndarray:
    """S_x (m), shape (N,), that ``policy.predict`` chooses on scenarios X (N, 3) m/s, m, m.

    ``policy`` is anything with Stable-Baselines3's ``predict(observation, ...)`` (an SB3 model,
    a planner, an RL Zoo agent). It sees the environment's float32 observations, is asked for
    deterministic actions, and its actions are mapped onto the float64 ranges exactly as the
    environment maps them (clipped to [-1, 1], then :func:`action_to_sx`). A non-finite action
    or one of another shape than (N, 1) raises ``ValueError``.
    """
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    action, _ = policy.predict(X.astype(np.float32), deterministic=True)
    a = np.asarray(action, dtype=np.float64).reshape(len(X), -1)
    if a.shape[1] != 1:
        raise ValueError(f"policy actions must have shape (N, 1), got {a.shape}")
    return action_to_sx(a[:, 0], X[:, 1], X[:, 2])
