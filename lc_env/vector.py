"""A native vector ``LaneChange-v0`` for synthetic traffic: N one-step episodes per numpy call.

``gym.make_vec("lc_env:LaneChange-v0", num_envs=N)`` (the registration's vector entry point, the
mode ``gym.make_vec`` picks by default; also ``vectorization_mode="vector_entry_point"``)
returns a :class:`LaneChangeVectorEnv`. It samples, scores and redraws all N scenarios with
numpy at once, with no Python loop over sub-environments, so it runs far faster than
``SyncVectorEnv`` / ``AsyncVectorEnv`` of single environments (measured in
docs/environment.md, "The native vector env", and docs/performance.md).

Autoreset. Every mode Gymnasium defines (``autoreset_mode=``, the enum or its name):
``NEXT_STEP`` (the default, as for ``SyncVectorEnv``), ``SAME_STEP`` (what SB3 needs, and the
fastest: no reset-only steps) and ``DISABLED`` (the caller resets finished sub-environments
with ``reset(options={"reset_mask": mask})``); :class:`LaneChangeVectorEnv` says what each
returns.

Seeding rule. Sub-environment i of ``reset(seed=s)`` is exactly ``LaneChangeEnv`` after
``reset(seed=s + i)`` — the rule of Gymnasium's own ``SyncVectorEnv`` — and every later episode
of sub-environment i is that environment's next unseeded ``reset()``. Each sub-environment keeps
its own generator (``default_rng(s + i)``) and the vector env consumes its uniforms in the same
order as :func:`lc_env.scenarios.synthetic.sample_synthetic` (three per attempt), drawn ahead in
blocks. So the episodes (observations, rewards, infos) are those of
``gym.make_vec(..., vectorization_mode="sync")`` with the same seed and autoreset mode. An
unseeded ``reset()`` continues each sub-environment's generator, as ``LaneChangeEnv.reset()``
does; a sub-environment never seeded draws its seed from the OS entropy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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

__all__ = ["AUTORESET_MODES", "LaneChangeVectorEnv", "as_autoreset_mode", "make_vector_env"]

AUTORESET_MODES = tuple(mode.name for mode in AutoresetMode)
"""Names of Gymnasium's autoreset modes: ``NEXT_STEP``, ``SAME_STEP``, ``DISABLED``."""

_BLOCK = 64
"""Attempts (3 uniforms each) drawn ahead per sub-environment; ~45 episodes at S_y = 3.5 m."""

_MAX_ROUNDS = 10_000

_LABELS = np.asarray(COMFORT_LABELS)


def as_autoreset_mode(value: object) -> AutoresetMode:
    """``value`` as an :class:`~gymnasium.vector.AutoresetMode`: the enum itself, its name
    (``"NEXT_STEP"``, ``"SAME_STEP"``, ``"DISABLED"``) or its value (``"NextStep"``, …), in
    any case; anything else raises ``ValueError`` listing the valid names."""
    if isinstance(value, AutoresetMode):
        return value
    if isinstance(value, str):
        key = value.strip().upper().replace("-", "_")
        for mode in AutoresetMode:
            if key in (mode.name, mode.value.upper()):
                return mode
    raise ValueError(
        f"autoreset_mode must be one of {', '.join(AUTORESET_MODES)} (or a "
        f"gymnasium.vector.AutoresetMode), got {value!r}"
    )


class LaneChangeVectorEnv(gym.vector.VectorEnv):
    """N synthetic ``LaneChange-v0`` episodes per call (module notes for the seeding rule).

    ## Autoreset

    ``autoreset_mode`` (``metadata["autoreset_mode"]`` says which, per instance). Every
    episode of ``LaneChange-v0`` ends after its one step, so:

    - ``NEXT_STEP`` (default, Gymnasium's and ``SyncVectorEnv``'s): a step of a live episode
      returns its observation (the one acted on), reward and ``terminated`` True with the step
      infos; the next step of that sub-environment ignores its action and only resets it:
      the new episode's observation, reward 0, ``terminated`` and ``truncated`` False, the
      reset infos. Half of all steps are these reset-only transitions; learners must leave
      them out (``RecordEpisodeStatistics``, ``NormalizeReward`` and ``NormalizeObservation``
      do).
    - ``SAME_STEP``: every step completes one real episode in every sub-environment and starts
      the next: the new episodes' observations and reset infos, the finished episodes'
      rewards (``terminated`` all True), and their observations and step infos in
      ``info["final_obs"]`` ((N, 3), the observations acted on) and ``info["final_info"]`` (a
      dict of (N,) arrays). No reset-only steps: the SB3 adapter
      (:mod:`planner.agents.envs`) and the speed figures use it.
    - ``DISABLED``: as ``NEXT_STEP`` without the automatic reset: finished sub-environments
      must be reset with ``reset(options={"reset_mask": mask})`` (mask: (N,) bool), and a
      step while any is finished raises ``gymnasium.error.ResetNeeded``.

    ``reset(options={"reset_mask": mask})`` works in every mode: only the sub-environments
    where ``mask`` is True start a new episode (the others keep theirs), and the infos carry
    only theirs (``info["_k"]`` False elsewhere). Every info key ``k`` has its Gymnasium mask
    ``info["_k"]``. String infos are numpy string arrays where ``SyncVectorEnv`` gives object
    arrays of the same strings.

    ## Spaces

    ``single_observation_space`` and ``single_action_space`` are those of ``LaneChangeEnv`` with
    the same arguments; ``observation_space`` and ``action_space`` are their (N, ·) batches.

    ## Arguments

    ``num_envs`` (≥ 1), then the keywords of ``LaneChangeEnv`` for ``traffic="synthetic"``:
    ``profile``, ``lane_width``, ``observation``, ``reward_config`` (a
    :class:`~lc_env.scoring.RewardConfig` or a mapping of its fields), ``family``,
    ``safety_check`` and ``gap_acceptance`` (accepted for parity; synthetic scenarios have no
    traffic to check); and ``autoreset_mode`` (above: an ``AutoresetMode`` or its name;
    Gymnasium refuses ``vector_kwargs`` for a vector entry point, so it is a keyword here:
    ``gym.make_vec(id, num_envs=8, autoreset_mode="SAME_STEP")``). ``traffic="highway"`` raises
    ``ValueError``: highway-env scenes are Python objects stepped one at a time; use
    ``vectorization_mode="sync"`` or ``"async"`` there.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    _spec = None

    @property
    def spec(self) -> Any:
        """The ``EnvSpec`` of ``gym.make_vec``, config dataclasses among its kwargs stored as
        dicts of their fields and the autoreset mode as its name (as ``LaneChangeEnv.spec``),
        so it survives a JSON round trip."""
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
        tracking: Any = None,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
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
        self.autoreset_mode = as_autoreset_mode(autoreset_mode)
        # Per instance (the class's dict is the default's), as SyncVectorEnv does it.
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.profile = profile
        self.a_lim = profile_limit(profile)
        self.lane_width = float(LANE_WIDTH.check("lane_width", lane_width))
        self.reward_config = as_config("reward_config", reward_config, RewardConfig)
        self.gap_acceptance = as_config("gap_acceptance", gap_acceptance, GapAcceptanceConfig)
        self.observation = require_choice("observation", observation, OBSERVATIONS)
        self.family = _family(family)
        self._fam_one = None if self.family is CUBIC else self.family
        self.tracking: Any = None  # as LaneChangeEnv's: None scores the planned curve
        if tracking is not None:
            from lc_env.tracking.simulate import tracking_config

            self.tracking = tracking_config(tracking)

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
        # One generator per sub-environment (None: never seeded), read ahead into _buf.
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._buf = np.empty((self.num_envs, _BLOCK, 3))
        self._pos = np.full(self.num_envs, _BLOCK, dtype=np.int64)
        self._X: np.ndarray | None = None  # (N, 3) float64 scenarios of the current episodes
        self._resamples = np.zeros(self.num_envs, dtype=np.int64)
        # Sub-environments whose episode has ended and that have not been reset since
        # (NEXT_STEP: reset by their next step; DISABLED: by the caller; SAME_STEP: never).
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self._mask = np.ones(self.num_envs, dtype=bool)
        self._mask.flags.writeable = False

    # ------------------------------------------------------------------ sampling
    def _refill(self, rows: np.ndarray) -> None:
        for r in rows.tolist():
            rng = self._rngs[r]
            assert rng is not None  # reset() gave every sub-environment a generator
            self._buf[r] = rng.random(3 * _BLOCK).reshape(_BLOCK, 3)
        self._pos[rows] = 0

    def _sample(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Draw the next scenario of every sub-environment, or of ``rows`` (indices) only,
        by ``sample_synthetic``'s rule; returns the new (N, 3) array it keeps (not a copy;
        the previous one is left untouched)."""
        n = self.num_envs
        lo_v, hi_v = SPEED_RANGE
        lo_s, hi_s = SX_BOUNDS
        if rows is None:
            X = np.empty((n, 3))
            resamples = np.zeros(n, dtype=np.int64)
            todo = np.arange(n)
        else:
            assert self._X is not None  # a partial draw follows a full one
            X, resamples = self._X.copy(), self._resamples.copy()
            resamples[rows] = 0
            todo = rows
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

    def _reset_info(self, X: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
        """The reset infos of scenarios X (N, 3); ``mask`` (N,) bool: the sub-environments
        that were reset (None: all)."""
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
        return self._masked(info, mask)

    def _masked(self, info: dict[str, Any], mask: np.ndarray | None = None) -> dict[str, Any]:
        """``info`` with Gymnasium's ``_key`` mask beside every key (all True for None)."""
        shown = self._mask if mask is None else mask
        for key in list(info):
            info[f"_{key}"] = shown
        return info

    def _outcome(
        self, X: np.ndarray, a: np.ndarray, rows: np.ndarray | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Rewards (n,) and step infos (dict of (n,) arrays, no masks) of the lane changes of
        clipped actions ``a`` (n,) in scenarios X (n, 3): every sub-environment, or ``rows``
        (indices; X and ``a`` are then those rows')."""
        sx_star = self._sx_star if rows is None else self._sx_star[rows]
        reachable = self._reachable if rows is None else self._reachable[rows]
        resamples = self._resamples if rows is None else self._resamples[rows]
        # action_to_sx_one's operations, vectorised.
        sx = np.minimum(X[:, 1] + 0.5 * (a + 1.0) * (X[:, 2] - X[:, 1]), X[:, 2])
        s = score_trusted(
            sx, X[:, 0], X[:, 1], X[:, 2], self.a_lim, self.lane_width, self.reward_config,
            sx_star, self._fam_one,
        )  # fmt: skip
        n = len(a)
        no_gap = np.full(n, np.inf)
        info = {
            "action": a,
            "source": np.full(n, "synthetic"),
            "family": np.full(n, self.family.name),
            "resamples": resamples,
            **s,
            "limit_reachable": reachable,
            "comfort": _LABELS[s["comfort_level"]],
            "min_gap": no_gap,
            "min_ttc": no_gap,
            "safety_check": np.full(n, "none"),
            "speed": X[:, 0],
            "crashed": s["collision"],
        }
        if self.tracking is None:
            return s["reward"], info
        # Driven on the vehicle model, all n lane changes at once (lc_env.tracking.scores).
        from lc_env.tracking.scores import driven_info, driven_reward
        from lc_env.tracking.simulate import track

        d = track(X[:, 0], sx, self.lane_width, self.family, self.tracking)
        assert not isinstance(d, tuple)  # no trace asked for
        reward = driven_reward(
            d, self.a_lim, self.lane_width, s["collision"], self.reward_config, self.family
        )
        info = {**info, "planned_reward": s["reward"], **driven_info(d, self.a_lim)}
        info["reward"] = reward
        return reward, info

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in every sub-environment (or in those of
        ``options["reset_mask"]``, an (N,) bool array); sub-environment i uses ``seed + i``, or
        ``seed[i]`` for a list of N seeds; None (or a None in the list) continues its
        generator, as ``LaneChangeEnv.reset()`` does. Returns the (N, 3) observations (those
        not reset are unchanged) and the reset infos."""
        seeds = self._seeds(seed)
        mask = self._reset_mask(options)
        rows = None if mask is None else np.flatnonzero(mask)
        for i in range(self.num_envs) if rows is None else rows.tolist():
            if seeds[i] is not None or self._rngs[i] is None:
                s = seeds[i]
                if s is None:  # never seeded: fresh entropy, as an unseeded LaneChangeEnv
                    s = int(np.random.SeedSequence().generate_state(1, dtype=np.uint32)[0])
                self._rngs[i] = np.random.default_rng(s)
                self._pos[i] = _BLOCK  # the read-ahead belonged to the old generator
        if mask is None:
            self._np_random_seed = (
                None if seed is None or isinstance(seed, (list, tuple)) else seeds[0]
            )
            self._ended[:] = False
        else:
            self._ended[mask] = False
        X = self._sample(rows if self._X is not None else None)
        return self._observations(X), self._reset_info(X, mask)

    def _reset_mask(self, options: object) -> np.ndarray | None:
        """``options["reset_mask"]`` checked (None when absent); any other option is refused.
        The key is taken out of the caller's dict, as ``SyncVectorEnv`` and ``AsyncVectorEnv``
        take it: Gymnasium's wrappers expect that (``RecordEpisodeStatistics`` would otherwise
        clear the ``info["_episode"]`` mask it has just returned)."""
        if options is None:
            return None
        if not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict or None, got {options!r}")
        unknown = [k for k in options if k != "reset_mask"]
        if unknown:
            raise ValueError(
                f"the native vector env takes no reset option but 'reset_mask', got "
                f"{', '.join(map(repr, unknown))}; pass given scenarios to a single "
                "LaneChangeEnv"
            )
        if "reset_mask" not in options:
            return None
        mask = options["reset_mask"]
        if (
            not isinstance(mask, np.ndarray)
            or mask.dtype != np.bool_
            or mask.shape != (self.num_envs,)
        ):
            got = (
                f"dtype {mask.dtype}, shape {mask.shape}"
                if isinstance(mask, np.ndarray)
                else type(mask).__name__
            )
            raise ValueError(
                f"options['reset_mask'] must be a numpy bool array of shape ({self.num_envs},), "
                f"got {got}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must be True for at least one sub-environment")
        if self._X is None and not mask.all():
            raise ValueError("options['reset_mask'] needs a first reset() of every sub-environment")
        if isinstance(options, dict):
            del options["reset_mask"]
        return mask.copy()

    def _seeds(self, seed: object) -> list[int | None]:
        """One seed (or None: continue) per sub-environment."""
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (list, tuple)):
            # Gymnasium's and SB3's other form: one seed per sub-environment.
            if len(seed) != self.num_envs:
                raise ValueError(f"seed must list {self.num_envs} seeds, got {len(seed)}")
            return [
                None if s is None else require_int(f"seed[{i}]", s, minimum=0)
                for i, s in enumerate(seed)
            ]
        base = require_int("seed", seed, minimum=0)
        return [base + i for i in range(self.num_envs)]

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Act on every sub-environment with ``actions`` (N, 1) in [-1, 1] (clipped, as
        ``LaneChangeEnv`` does): finish the live episodes and, by the autoreset mode, start
        the next ones (class notes). Returns observations (N, 3), rewards (N,) float64,
        ``terminated`` and ``truncated`` (N,) bool and the infos."""
        if self._X is None:
            raise gym.error.ResetNeeded("LaneChange-v0 vector env: call reset() before step()")
        a = as_float_array("actions", actions)
        if a.shape not in ((self.num_envs, 1), (self.num_envs,)):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        a = np.clip(a.reshape(self.num_envs), ACTION_LOW, ACTION_HIGH)
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            return self._step_same(a)
        ended = self._ended
        if self.autoreset_mode is AutoresetMode.DISABLED and ended.any():
            raise gym.error.ResetNeeded(
                "LaneChange-v0 vector env (autoreset_mode=DISABLED): sub-environment(s) "
                f"{np.flatnonzero(ended).tolist()} have ended; reset them with "
                "reset(options={'reset_mask': mask}) before step()"
            )
        if not ended.any():
            return self._step_live(a)
        if ended.all():
            return self._step_reset_only()
        return self._step_mixed(a, ended)

    def _step_same(
        self, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """SAME_STEP: finish every episode and start the next ones in one step."""
        assert self._X is not None
        X = self._X
        final_obs = self._observations(X)
        reward, final_info = self._outcome(X, a)
        X = self._sample()
        info = self._reset_info(X)
        info["final_obs"], info["_final_obs"] = final_obs, self._mask
        info["final_info"], info["_final_info"] = self._masked(final_info), self._mask
        n = self.num_envs
        terminated = np.ones(n, dtype=bool)
        return self._observations(X), reward, terminated, np.zeros(n, dtype=bool), info

    def _step_live(
        self, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """NEXT_STEP or DISABLED, every episode live: finish them all."""
        assert self._X is not None
        X = self._X
        reward, info = self._outcome(X, a)
        self._ended[:] = True
        n = self.num_envs
        obs = self._observations(X)  # LaneChangeEnv's step returns the observation acted on
        return obs, reward, np.ones(n, dtype=bool), np.zeros(n, dtype=bool), self._masked(info)

    def _step_reset_only(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """NEXT_STEP, every episode ended: reset them all (the actions are ignored)."""
        X = self._sample()
        self._ended[:] = False
        n = self.num_envs
        obs, info = self._observations(X), self._reset_info(X)
        return obs, np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool), info

    def _step_mixed(
        self, a: np.ndarray, ended: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """NEXT_STEP after a partial ``reset_mask`` reset: finish the live episodes, reset the
        ended sub-environments, as SyncVectorEnv does it sub-environment by sub-environment."""
        assert self._X is not None
        n = self.num_envs
        live, gone = np.flatnonzero(~ended), np.flatnonzero(ended)
        live_mask = ~ended
        old = self._X
        reward = np.zeros(n)
        reward[live], step_info = self._outcome(old[live], a[live], live)
        X = self._sample(gone)
        reset_info = self._reset_info(X, ended.copy())
        obs = self._observations(X)  # the live rows' scenarios are unchanged: their last ones
        info: dict[str, Any] = {}
        for key, values in step_info.items():
            column = np.zeros(n, dtype=values.dtype)
            column[live] = values
            info[key], info[f"_{key}"] = column, live_mask.copy()
        for key in (k for k in list(reset_info) if not k.startswith("_")):
            if key in info:
                info[key][gone] = reset_info[key][gone]
                info[f"_{key}"] = self._mask.copy()
            else:
                info[key], info[f"_{key}"] = reset_info[key], ended.copy()
        self._ended = live_mask
        return obs, reward, live_mask.copy(), np.zeros(n, dtype=bool), info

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
