"""Lane-change trajectory model and the Gymnasium environment ``LaneChange-v0``.

Importing this package registers ``LaneChange-v0`` with Gymnasium (idempotently, so repeated
imports or ``gym.make("lc_env:LaneChange-v0")`` are safe): ``gym.make`` gives
:class:`lc_env.env.LaneChangeEnv`, ``gym.make_vec`` the native vector env
:class:`lc_env.vector.LaneChangeVectorEnv` (or, with ``vectorization_mode="sync"`` /
``"async"``, Gymnasium's own vector envs of ``LaneChangeEnv``). Both default to the same task,
synthetic traffic with the SI observation (docs/environment.md, "The default task"). The
environment modules are imported only when an environment is made, and highway-env only for
``traffic="highway"``.
"""

from __future__ import annotations

from lc_env.constants import DEFAULT_LANE_WIDTH, G
from lc_env.profiles import PROFILE_LIMITS, PROFILES, profile_limit
from lc_env.trajectory import (
    duration,
    lateral_offset,
    peak_lateral_accel,
    sample_trajectory,
)

__all__ = [
    "ENV_ID",
    "G",
    "PROFILES",
    "PROFILE_LIMITS",
    "DEFAULT_LANE_WIDTH",
    "duration",
    "lateral_offset",
    "peak_lateral_accel",
    "profile_limit",
    "register_envs",
    "sample_trajectory",
]

__version__ = "0.2.0"

ENV_ID = "LaneChange-v0"


def register_envs() -> None:
    """Register ``LaneChange-v0`` with Gymnasium unless it is registered already."""
    import gymnasium as gym

    # No max_episode_steps: every episode terminates after its one step by itself, and a
    # TimeLimit wrapper would also flag that step as truncated.
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="lc_env.env:LaneChangeEnv",
            vector_entry_point="lc_env.vector:make_vector_env",
        )


register_envs()
