"""A native vector ``LaneChange-v0`` for synthetic traffic: N one-step episodes per numpy call.

``gym.make_vec("lc_env:LaneChange-v0", num_envs=N, vectorization_mode="vector_entry_point",
traffic="synthetic", ...)`` returns a :class:`LaneChangeVectorEnv`. It samples, scores and
redraws all N scenarios with numpy at once, with no Python loop over sub-environments, so it
runs far faster than ``SyncVectorEnv`` / ``AsyncVectorEnv`` of single environments (measured in
docs/environment.md, "The native vector env", and docs/performance.md).

Seeding rule. Sub-environment i of ``reset(seed=s)`` is exactly ``LaneChangeEnv`` after
``reset(seed=s + i)`` — the rule of Gymnasium's own ``SyncVectorEnv`` — and every later episode
of sub-environment i is that environment's next unseeded ``reset()``. Each sub-environment keeps
its own generator (``default_rng(s + i)``) and the vector env consumes its uniforms in the same
order as :func:`lc_env.scenarios.synthetic.sample_synthetic` (three per attempt), drawn ahead in
blocks. So the episodes (observations, rewards, infos) are those of
``gym.make_vec(..., vectorization_mode="sync")`` with the same seed, without its reset-only
steps. ``reset()`` without a seed draws the N generators' seeds from the OS entropy.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from lc_env.actions import ACTION_HIGH, ACTION_LOW
from lc_env.bounds import LANE_WIDTH, MAX_SCENARIOS
from lc_env.constants import DEFAULT_LANE_WIDTH, SAFETY_CHECKS, SPEED_RANGE, SX_BOUNDS
from lc_env.env import jsonable_spec
from lc_env.families import CUBIC
from lc_env.families import family as _family
from lc_env.gap_acceptance import GapAcceptanceConfig
from lc_env.observation import OBSERVATIONS, observation_space, to_observation
from lc_env.optimum import LIMIT_RTOL
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import shortest_sx_per_speed
from lc_env.scoring import COMFORT_LABELS, RewardConfig, score_trusted
from lc_env.validation import (
    as_config,
    as_float_array,
    require_choice,
    require_int,
)

__all__ = ["LaneChangeVectorEnv", "make_vector_env"]

_BLOCK = 64
"""Attempts (3 uniforms each) drawn ahead per sub-environment; ~45 episodes at S_y = 3.5 m."""

_MAX_ROUNDS = 10_000

_LABELS = np.asarray(COMFORT_LABELS)


class LaneChangeVectorEnv(gym.vector.VectorEnv):
    """N synthetic ``LaneChange-v0`` episodes per call (module notes for the seeding rule).

    ## Autoreset

    ``AutoresetMode.SAME_STEP`` (``metadata["autoreset_mode"]``). Every episode of
    ``LaneChange-v0`` ends after its one step, so with Gymnasium's default next-step mode half of
    all vector steps would be reset-only steps with reward 0. Here each :meth:`step` completes one
    real episode in every sub-environment and starts the next one: it returns the new
    episodes' observations, the finished episodes' rewards (``terminated`` all True,
    ``truncated`` all False) and, as Gymnasium's same-step convention has it, the finished
    episodes' observations and step infos in ``info["final_obs"]`` ((N, 3), the observations
    acted on) and ``info["final_info"]`` (a dict of (N,) arrays), beside the new episodes'
    reset infos. Every key ``k`` has its Gymnasium mask ``info["_k"]`` (all True).

    ## Spaces

    ``single_observation_space`` and ``single_action_space`` are those of ``LaneChangeEnv`` with
    the same arguments; ``observation_space`` and ``action_space`` are their (N, ·) batches.

    ## Arguments

    ``num_envs`` (≥ 1), then the keywords of ``LaneChangeEnv`` for ``traffic="synthetic"``:
    ``profile``, ``lane_width``, ``observation``, ``reward_config`` (a
    :class:`~lc_env.scoring.RewardConfig` or a mapping of its fields), ``safety_check`` and
    ``gap_acceptance`` (accepted for parity; synthetic scenarios have no traffic to check).
    ``traffic="highway"`` raises ``ValueError``: highway-env scenes are Python objects stepped
    one at a time; use ``vectorization_mode="sync"`` or ``"async"`` there.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}
    _spec = None

    @property
    def spec(self) -> Any:
        """The ``EnvSpec`` of ``gym.make_vec``, config dataclasses among its kwargs stored as
        dicts of their fields (as ``LaneChangeEnv.spec``), so it survives a JSON round trip."""
        return self._spec

    @spec.setter
    def spec(self, value: Any) -> None:
        self._spec = jsonable_spec(value)

    def __init__(
        self,
        num_envs: int = 1,
        traffic: str = "synthetic",
        profile: str | float = "baseline",
        lane_width: float = DEFAULT_LANE_WIDTH,
        safety_check: str = "predict",
        render_mode: str | None = None,
        reward_config: Any = None,
        gap_acceptance: Any = None,
        highway_config: Any = None,
        observation: str = "si",
        family: str = "cubic",
    ) -> None:
        self.num_envs = require_int("num_envs", num_envs, minimum=1, maximum=MAX_SCENARIOS)
        if traffic == "highway":
            raise ValueError(
                "the native vector env (vectorization_mode='vector_entry_point') runs "
                "traffic='synthetic' only; for highway traffic use "
                "gym.make_vec(..., vectorization_mode='sync') or 'async'"
            )
        require_choice("traffic", traffic, ("synthetic",))
        self.traffic = traffic
        self.safety_check = require_choice("safety_check", safety_check, SAFETY_CHECKS)
        if render_mode is not None:
            raise ValueError(
                f"render_mode must be None for the native vector env, got {render_mode!r}; "
                "render a single LaneChangeEnv instead"
            )
        if highway_config is not None:
            raise ValueError("highway_config applies only to traffic='highway'")
        self.render_mode = None
        self.profile = profile
        self.a_lim = profile_limit(profile)
        self.lane_width = float(LANE_WIDTH.check("lane_width", lane_width))
        self.reward_config = as_config("reward_config", reward_config, RewardConfig)
        self.gap_acceptance = as_config("gap_acceptance", gap_acceptance, GapAcceptanceConfig)
        self.observation = require_choice("observation", observation, OBSERVATIONS)
        self.family = _family(family)
        self._fam_one = None if self.family is CUBIC else self.family

        self.single_observation_space = observation_space(observation)
        self.single_action_space = gym.spaces.Box(
            ACTION_LOW, ACTION_HIGH, shape=(1,), dtype=np.float32
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        self._k = shortest_sx_per_speed(self.lane_width)
        self._t_ref = math.sqrt(self.family.peak_accel * self.lane_width / self.a_lim)
        # S_x* and whether the limit is reachable, per sub-environment (set by reset).
        self._sx_star: np.ndarray = np.empty(0)
        self._reachable: np.ndarray = np.empty(0, dtype=bool)
        self._rngs: list[np.random.Generator] = []
        self._buf = np.empty((self.num_envs, _BLOCK, 3))
        self._pos = np.full(self.num_envs, _BLOCK, dtype=np.int64)
        self._X: np.ndarray | None = None  # (N, 3) float64 scenarios of the current episodes
        self._resamples = np.zeros(self.num_envs, dtype=np.int64)
        self._mask = np.ones(self.num_envs, dtype=bool)
        self._mask.flags.writeable = False

    # ------------------------------------------------------------------ sampling
    def _refill(self, rows: np.ndarray) -> None:
        for r in rows.tolist():
            self._buf[r] = self._rngs[r].random(3 * _BLOCK).reshape(_BLOCK, 3)
        self._pos[rows] = 0

    def _sample(self) -> np.ndarray:
        """Draw the next scenario of every sub-environment (``sample_synthetic``'s rule); returns
        the (N, 3) array it keeps (not a copy)."""
        n = self.num_envs
        lo_v, hi_v = SPEED_RANGE
        lo_s, hi_s = SX_BOUNDS
        X = np.empty((n, 3))
        resamples = np.zeros(n, dtype=np.int64)
        todo = np.arange(n)
        for _ in range(_MAX_ROUNDS):
            empty = todo[self._pos[todo] >= _BLOCK]
            if empty.size:
                self._refill(empty)
            u = self._buf[todo, self._pos[todo]]
            self._pos[todo] += 1
            # The same float64 operations as sample_synthetic, element by element.
            speed = lo_v + (hi_v - lo_v) * u[:, 0]
            a = lo_s + (hi_s - lo_s) * u[:, 1]
            b = lo_s + (hi_s - lo_s) * u[:, 2]
            sx_min, sx_max = np.minimum(a, b), np.maximum(a, b)
            ok = (sx_min < sx_max) & (speed * self._k <= sx_max)
            done = todo[ok]
            X[done, 0], X[done, 1], X[done, 2] = speed[ok], sx_min[ok], sx_max[ok]
            todo = todo[~ok]
            if not todo.size:
                break
            resamples[todo] += 1
        else:  # pragma: no cover - only with an absurd lane_width
            raise ValueError(
                f"no synthetic scenario can meet 0.30 g with lane_width={self.lane_width!r} m"
            )
        self._X, self._resamples = X, resamples
        return X

    def _observations(self, X: np.ndarray) -> np.ndarray:
        return to_observation(X, self.observation)

    def _reset_info(self, X: np.ndarray) -> dict[str, Any]:
        # optimal_sx_one's operations, vectorised (the same bits).
        unconstrained = X[:, 0] * self._t_ref
        self._sx_star = np.minimum(np.maximum(unconstrained, X[:, 1]), X[:, 2])
        self._reachable = unconstrained <= X[:, 2] * (1.0 + LIMIT_RTOL)
        info = {
            "source": np.full(self.num_envs, "synthetic"),
            "resamples": self._resamples.copy(),
            "sx_star": self._sx_star.copy(),
            "limit_reachable": self._reachable.copy(),
            "a_lim": np.full(self.num_envs, self.a_lim),
            "family": np.full(self.num_envs, self.family.name),
            "speed": X[:, 0].copy(),
            "crashed": np.zeros(self.num_envs, dtype=bool),
        }
        return self._masked(info)

    def _masked(self, info: dict[str, Any]) -> dict[str, Any]:
        for key in list(info):
            info[f"_{key}"] = self._mask
        return info

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in every sub-environment; sub-environment i uses ``seed + i`` (or
        ``seed[i]`` for a list of N seeds, None among them drawing a fresh one)."""
        if options:
            raise ValueError(
                f"the native vector env takes no reset options, got {options!r}; pass given "
                "scenarios to a single LaneChangeEnv"
            )
        seeds: np.ndarray | list[int]
        if seed is None:
            seeds = np.random.SeedSequence().generate_state(self.num_envs, dtype=np.uint32)
            self._np_random_seed = None
        elif isinstance(seed, (list, tuple)):
            # Gymnasium's and SB3's other form: one seed per sub-environment (None: fresh).
            if len(seed) != self.num_envs:
                raise ValueError(f"seed must list {self.num_envs} seeds, got {len(seed)}")
            fresh = np.random.SeedSequence().generate_state(self.num_envs, dtype=np.uint32)
            seeds = [
                int(fresh[i]) if s is None else require_int(f"seed[{i}]", s, minimum=0)
                for i, s in enumerate(seed)
            ]
            self._np_random_seed = None
        else:
            base = require_int("seed", seed, minimum=0)
            seeds = base + np.arange(self.num_envs)
            self._np_random_seed = base
        self._rngs = [np.random.default_rng(int(s)) for s in seeds]
        self._pos[:] = _BLOCK
        X = self._sample()
        return self._observations(X), self._reset_info(X)

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Finish every sub-environment's episode with ``actions`` (N, 1) in [-1, 1] (clipped,
        as ``LaneChangeEnv`` does) and start the next ones (same-step autoreset)."""
        if self._X is None:
            raise gym.error.ResetNeeded("LaneChange-v0 vector env: call reset() before step()")
        a = as_float_array("actions", actions)
        if a.shape not in ((self.num_envs, 1), (self.num_envs,)):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        a = np.clip(a.reshape(self.num_envs), ACTION_LOW, ACTION_HIGH)
        X = self._X
        final_obs = self._observations(X)
        # action_to_sx_one's operations, vectorised.
        sx = np.minimum(X[:, 1] + 0.5 * (a + 1.0) * (X[:, 2] - X[:, 1]), X[:, 2])
        s = score_trusted(
            sx, X[:, 0], X[:, 1], X[:, 2], self.a_lim, self.lane_width, self.reward_config,
            self._sx_star, self._fam_one,
        )  # fmt: skip
        n = self.num_envs
        no_gap = np.full(n, np.inf)
        final_info = {
            "action": a,
            "source": np.full(n, "synthetic"),
            "family": np.full(n, self.family.name),
            "resamples": self._resamples,
            **s,
            "limit_reachable": self._reachable,
            "comfort": _LABELS[s["comfort_level"]],
            "min_gap": no_gap,
            "min_ttc": no_gap,
            "safety_check": np.full(n, "none"),
            "speed": X[:, 0],
            "crashed": s["collision"],
        }
        reward = s["reward"]
        X = self._sample()
        info = self._reset_info(X)
        info["final_obs"], info["_final_obs"] = final_obs, self._mask
        info["final_info"], info["_final_info"] = self._masked(final_info), self._mask
        terminated = np.ones(n, dtype=bool)
        return self._observations(X), reward, terminated, np.zeros(n, dtype=bool), info

    def scenarios(self) -> np.ndarray:
        """The current episodes' scenarios, (N, 3) float64 [V_s m/s, S_x,min m, S_x,max m]."""
        if self._X is None:
            raise gym.error.ResetNeeded("LaneChange-v0 vector env: call reset() first")
        return self._X.copy()

    # Gymnasium's attribute access of SyncVectorEnv/AsyncVectorEnv (SB3 adapters use it): the
    # sub-environments share every attribute, so each value is this env's, N times.
    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``(getattr(self, name),) * num_envs``."""
        return (getattr(self, name),) * self.num_envs

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """The attribute ``name`` (called with the arguments if callable), once per
        sub-environment."""
        value = getattr(self, name)
        return tuple(
            value(*args, **kwargs) if callable(value) else value for _ in range(self.num_envs)
        )

    def set_attr(self, name: str, values: Any) -> None:
        raise ValueError(
            "the native vector env's sub-environments share their settings; make a new env "
            f"instead of setting {name!r}"
        )

    def close_extras(self, **kwargs: Any) -> None:
        self._X = None


def make_vector_env(num_envs: int = 1, **kwargs: Any) -> LaneChangeVectorEnv:
    """The ``vector_entry_point`` of ``LaneChange-v0``: ``LaneChangeVectorEnv(num_envs, **kwargs)``."""
    return LaneChangeVectorEnv(num_envs, **kwargs)
