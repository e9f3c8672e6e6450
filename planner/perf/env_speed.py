"""Speed of ``LaneChange-v0``: episodes (reset + step) per second, and its reference.

Each function returns a :class:`~planner.perf.timing.Timing` of ``n`` operations, measured on the
unwrapped environment after a warm-up; the harness (:mod:`planner.perf.harness`) reports them
against raw highway-env ``highway-fast-v0`` resets measured in the same run.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.extras import requires
from planner.perf.timing import Timing, measure

__all__ = [
    "episode_runner",
    "synthetic_timing",
    "native_vector_timing",
    "highway_timing",
    "highway_fast_reset_timing",
]


def episode_runner(env: gym.Env) -> Callable[[int], None]:
    """``run(n)``: n episodes (reset + one step with action 0) on ``env``."""
    action = np.zeros(1, dtype=np.float32)

    def run(n: int) -> None:
        for _ in range(n):
            env.reset()
            env.step(action)

    return run


def synthetic_timing(n: int = 20_000, repeat: int = 3, profile: str = "baseline") -> Timing:
    """Timing of ``n`` synthetic episodes (reset + step) on the unwrapped environment."""
    env = gym.make("lc_env:LaneChange-v0", traffic="synthetic", profile=profile).unwrapped
    env.reset(seed=0)
    return measure(episode_runner(env), n, repeat)


def highway_timing(safety_check: str = "predict", n: int = 300, repeat: int = 3) -> Timing:
    """Timing of ``n`` highway episodes (reset + step, resamples included), unwrapped env."""
    env = gym.make("lc_env:LaneChange-v0", traffic="highway", safety_check=safety_check).unwrapped
    env.reset(seed=0)
    return measure(episode_runner(env), n, repeat)


def highway_fast_reset_timing(n: int = 300, repeat: int = 3) -> Timing:
    """Timing of ``n`` resets of raw highway-env ``highway-fast-v0`` (the reference)."""
    with requires("highway", "measuring highway-env"):
        import highway_env  # noqa: F401  (registers the envs)

    env = gym.make("highway-fast-v0").unwrapped
    env.reset(seed=0)

    def run(k: int) -> None:
        for _ in range(k):
            env.reset()

    return measure(run, n, repeat)


def native_vector_timing(num_envs: int = 4096, steps: int = 200, repeat: int = 3) -> Timing:
    """Timing of ``steps`` steps of the native vector env (synthetic, ``num_envs``
    sub-environments, action 0) in same-step autoreset: each step is ``num_envs`` complete
    episodes, so episodes/s is ``num_envs`` × the step rate. (The default, next-step mode, would
    spend every other step on reset-only transitions.)"""
    venv = gym.make_vec(
        "lc_env:LaneChange-v0",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        traffic="synthetic",
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    venv.reset(seed=0)
    actions = np.zeros((num_envs, 1), dtype=np.float32)

    def run(n: int) -> None:
        for _ in range(n):
            venv.step(actions)

    return measure(run, steps, repeat)
