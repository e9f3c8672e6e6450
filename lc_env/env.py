"""The Gymnasium environment ``LaneChange-v0``: one lane-change decision per episode."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.core import RenderFrame
from gymnasium.vector import AutoresetMode

from lc_env.actions import ACTION_HIGH, ACTION_LOW, action_to_sx_one, clip_action_one
from lc_env.bounds import LANE_WIDTH, LENGTH, SPEED
from lc_env.constants import (
    DEFAULT_LANE_WIDTH,
    SAFETY_CHECKS,
    TRAFFIC_SOURCES,
)
from lc_env.families import CUBIC
from lc_env.families import family as _family
from lc_env.gap_acceptance import (
    GapAcceptanceConfig,
    SurroundingVehicles,
    clearance_along,
    predicted_collision,
)
from lc_env.observation import OBSERVATIONS, observation_space, to_observation
from lc_env.optimum import optimal_sx_one
from lc_env.profiles import profile_limit
from lc_env.scenarios.base import Scenario
from lc_env.scenarios.synthetic import sample_synthetic
from lc_env.scoring import COMFORT_LABELS, RewardConfig, score_one
from lc_env.validation import (
    as_config,
    as_float_array,
    config_to_dict,
    require_choice,
    require_ordered_range,
)

if TYPE_CHECKING:  # imported when used (frames; highway traffic needs highway-env)
    from lc_env.rendering import HighwayRenderer, PlotRenderer
    from lc_env.scenarios.highway import HighwayScenarioSampler

__all__ = ["LaneChangeEnv", "SAFETY_CHECKS", "RESET_OPTIONS"]

RESET_OPTIONS = ("scenario",)
"""Valid keys of ``reset(options=...)``."""

_SI_SPACE = observation_space("si")

_CONFIG_KWARGS = ("reward_config", "gap_acceptance", "highway_config", "tracking")
"""Keywords that take a config dataclass or a mapping of its fields."""


def jsonable_spec(spec: Any) -> Any:
    """``spec`` with every config dataclass among its kwargs replaced by the dict of its
    fields, and the vector env's ``autoreset_mode`` enum by its name, so that
    ``spec.to_json()`` works and ``gym.make(EnvSpec.from_json(...))`` (or ``gym.make_vec``)
    rebuilds the same environment (the keywords take either form)."""
    if spec is None or not isinstance(getattr(spec, "kwargs", None), Mapping):
        return spec
    kwargs = dict(spec.kwargs)
    changed = False
    for key in _CONFIG_KWARGS:
        value = kwargs.get(key)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            kwargs[key] = config_to_dict(value)
            changed = True
    if isinstance(kwargs.get("autoreset_mode"), AutoresetMode):
        kwargs["autoreset_mode"] = kwargs["autoreset_mode"].name
        changed = True
    return dataclasses.replace(spec, kwargs=kwargs) if changed else spec


def _reset_options(options: object) -> Mapping[str, Any]:
    """``options`` as a dict, refusing anything but a mapping with known keys (a misspelt key
    would otherwise be ignored silently and the episode drawn from the wrong source)."""
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict or None, got {options!r}")
    unknown = [k for k in options if k not in RESET_OPTIONS]
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {', '.join(map(repr, unknown))}; "
            f"valid: {', '.join(map(repr, RESET_OPTIONS))}"
        )
    return options


class LaneChangeEnv(gym.Env):
    """Choose the longitudinal length S_x of one cubic lane change (paper §II–III).

    ## Description

    The ego vehicle at speed V_s must change to the adjacent lane. The traffic leaves a feasible
    range [S_x,min, S_x,max] of longitudinal lengths; the agent picks S_x in it. The lane change
    follows the cubic y(x) = S_y (3 (x/S_x)² − 2 (x/S_x)³) at constant speed, so S_x sets both
    the duration T = S_x / V_s and the peak lateral acceleration 6 S_y V_s² / S_x². A driver
    profile (a peak lateral-acceleration limit) says what "best" means: the shortest lane change
    that respects the limit. One step ends the episode.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: a ∈ [-1, 1] maps linearly onto the range,
    S_x = S_x,min + (a + 1)/2 · (S_x,max − S_x,min) (:mod:`lc_env.actions`); a = −1 is the
    shortest lane change. Actions outside [-1, 1] are **clipped**. A NaN or infinite action, or
    one whose shape is not (1,), raises ``ValueError``.

    ## Observation Space

    ``Box(3,)`` float32 ``[V_s, S_x,min, S_x,max]``:

    | index | observation | unit | min | max |
    |---|---|---|---|---|
    | 0 | ego speed V_s | m/s | 5.556 (20 km/h) | 33.333 (120 km/h) |
    | 1 | S_x,min | m | 5 | 250 |
    | 2 | S_x,max | m | 5 | 250 |

    The observation is the float32 rounding of the scenario; scoring uses the float64 values.
    With ``observation="scaled"`` it is ``Box(-1, 1, (3,), float32)`` instead: the same three
    values mapped linearly from the bounds above onto [-1, 1] (:mod:`lc_env.observation`), which
    networks with SB3's default settings learn from. The planners' and agents' ``predict``
    accept either.

    ## Rewards

    r = −T/T_ref − λ·max(0, ln(peak |a_y| / a_lim)) − c·collision with T_ref = sqrt(6 S_y / a_lim)
    (10/√3 in place of 6 for ``family="quintic"``),
    λ = 2, c = 50 (:mod:`lc_env.scoring`, ``reward_config``). It is maximised exactly by the
    profile's oracle S_x* = clip(V_s T_ref, S_x,min, S_x,max) in every collision-free scenario
    (returned as ``info["sx_star"]``; ``info["regret"]`` = r(S_x*) − r ≥ 0). The reward is a
    Python float.

    ## Starting State

    ``reset`` samples a scenario from the ``traffic`` source:

    - ``"synthetic"`` (default): the paper's Monte Carlo setting
      (:mod:`lc_env.scenarios.synthetic`).
    - ``"highway"``: a two-lane highway-env road with lanes ``lane_width`` wide, the ego at a
      speed drawn across 20–120 km/h, vehicles ahead of and behind it in its lane and the target
      lane; IDM/MOBIL traffic runs a few seconds, then the gap-acceptance model
      (:mod:`lc_env.gap_acceptance`) derives [S_x,min, S_x,max] (:mod:`lc_env.scenarios.highway`;
      needs the ``highway`` extra).

    Scenarios with no feasible range (or where 0.30 g cannot be met, for synthetic) are redrawn;
    ``info["resamples"]`` counts the rejected draws. ``options={"scenario": [V_s, S_x,min,
    S_x,max]}`` sets a scenario directly (source ``"given"``, no surrounding traffic); any other
    option key raises ``ValueError`` (:data:`RESET_OPTIONS`). A seeded reset reproduces the
    scenario exactly, in any process.

    ## Episode End

    Every episode terminates after its single step (``terminated=True``, ``truncated=False``, as
    Python bools). Stepping again, or before ``reset``, raises ``gymnasium.error.ResetNeeded``.

    ## Info

    After ``reset``: ``source``, ``resamples``, ``sx_star``, ``limit_reachable``, ``a_lim``,
    ``family``. After ``step``, also: ``action`` (clipped), ``sx``, ``duration`` (s),
    ``peak_lateral_accel`` (m/s²), ``lateral_jerk`` (peak |jerk|, m/s³: the cubic's interior
    jerk), ``endpoint_accel_step`` (m/s², the cubic's a_y step at each end; 0 for the quintic),
    ``rms_lateral_jerk`` (m/s³),
    ``meets_limit``, ``comfort`` (verbal class) and ``comfort_level`` (0–4), ``mobility``
    (S_x,min / S_x), ``collision``, ``min_gap`` (m, smallest bumper-to-bumper gap to a laterally
    overlapping vehicle; inf if none), ``min_ttc`` (s; inf if never closing), ``safety_check``
    (``"predict"``, ``"simulate"`` or ``"none"`` without traffic), ``regret``. Both also carry
    highway-env's names: ``speed`` (V_s, m/s) and ``crashed`` (= ``collision``).

    ## Defaults

    The default task is the one every entry point uses (``gym.make``, ``gym.make_vec`` in every
    mode, ``lc-planner train-agent``, the study, the shipped agents and RL Zoo modules):
    synthetic traffic, the paper's Monte Carlo setting, which needs no highway-env; and the SI
    observation, in the units of the paper, the planners' ``plan`` and the study. Learners
    whose network has no input normalisation take ``observation="scaled"`` (the shipped RL Zoo
    modules do; the shipped SB3 agents normalise inside their policy); the planners' and
    agents' ``predict`` accept either (docs/environment.md, "The default task").

    ## Vector environments

    ``gym.make_vec("lc_env:LaneChange-v0", num_envs=N)`` (the registration's vector entry point,
    also ``vectorization_mode="vector_entry_point"``) gives
    :class:`lc_env.vector.LaneChangeVectorEnv` for synthetic traffic: all N episodes in one
    numpy call, the same episodes as N of these environments seeded ``seed + i`` under
    ``SyncVectorEnv``, in every autoreset mode (``autoreset_mode=``: ``NEXT_STEP``, the
    default, ``SAME_STEP`` or ``DISABLED``).

    ## Arguments

    ```python
    import gymnasium as gym
    env = gym.make("lc_env:LaneChange-v0", traffic="synthetic", profile="baseline",
                   lane_width=3.5, safety_check="predict", render_mode=None)
    ```

    - ``traffic``: ``"synthetic"`` (default) | ``"highway"``.
    - ``profile``: ``"baseline"`` (0.12 g) | ``"comfort"`` (0.03 g) | ``"mobility"`` (0.30 g), or a
      custom peak lateral-acceleration limit in m/s².
    - ``lane_width``: S_y, m (default 3.5).
    - ``safety_check``: ``"predict"`` (constant-speed prediction of the surrounding vehicles, fast)
      or ``"simulate"`` (closed loop: highway-env's IDM/MOBIL vehicles react while the ego follows
      the planned trajectory; collisions come from highway-env's collision test).
    - ``render_mode``: ``None`` | ``"rgb_array"`` | ``"rgb_array_list"`` | ``"human"``. Highway
      frames (960×360) carry a text overlay, a stretched overview with the path and the feasible
      range, and a true-scale close-up (:mod:`lc_env.rendering`); synthetic frames are a plot of
      y(x) and a_y(x). ``"rgb_array_list"`` returns every frame since the last ``reset`` or
      ``render``: the decision, then with ``safety_check="simulate"`` one frame per step of the
      closed loop (an animation of the executed lane change), else the outcome.
    - ``observation``: ``"si"`` (default) | ``"scaled"`` (above).
    - ``family``: ``"cubic"`` (default, the paper's eq. 6) | ``"quintic"`` (zero a_y at both ends,
      finite jerk; :mod:`lc_env.families`). It shapes the lane change that is scored, checked
      for collisions and drawn; the scenarios themselves (and their feasible ranges, which the
      gap-acceptance model derives for the cubic) are the same for both families, seed by seed,
      so the two can be compared on identical scenarios.
    - ``reward_config``: :class:`lc_env.scoring.RewardConfig`.
    - ``gap_acceptance``: :class:`lc_env.gap_acceptance.GapAcceptanceConfig` (highway).
    - ``highway_config``: :class:`lc_env.scenarios.highway.HighwayConfig` (highway).

    Each config keyword takes the dataclass or a plain mapping of its fields (unknown keys are
    refused, listing the valid ones), as JSON specs and RL Zoo's ``env_kwargs`` give them:
    ``gym.make("lc_env:LaneChange-v0", reward_config={"collision_penalty": 10.0})``.
    """

    metadata = {"render_modes": ["human", "rgb_array", "rgb_array_list"], "render_fps": 2}
    _spec = None

    @property
    def spec(self) -> Any:
        """The ``EnvSpec`` ``gym.make`` made this from, with config dataclasses among its kwargs
        stored as dicts of their fields, so that it survives a JSON round trip."""
        return self._spec

    @spec.setter
    def spec(self, value: Any) -> None:
        self._spec = jsonable_spec(value)

    def __getstate__(self) -> dict[str, Any]:
        # A renderer holds pygame surfaces or a matplotlib figure: not picklable, and cheap to
        # make again on the next render().
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def __init__(
        self,
        traffic: str = "synthetic",
        profile: str | float = "baseline",
        lane_width: float = DEFAULT_LANE_WIDTH,
        safety_check: str = "predict",
        render_mode: str | None = None,
        reward_config: RewardConfig | Mapping[str, Any] | None = None,
        gap_acceptance: GapAcceptanceConfig | Mapping[str, Any] | None = None,
        highway_config: Any = None,
        observation: str = "si",
        family: str = "cubic",
        tracking: Any = None,
    ) -> None:
        super().__init__()
        self.traffic = require_choice("traffic", traffic, TRAFFIC_SOURCES)
        self.safety_check = require_choice("safety_check", safety_check, SAFETY_CHECKS)
        if render_mode is not None:
            require_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.profile = profile
        self.a_lim = profile_limit(profile)
        self.lane_width = float(LANE_WIDTH.check("lane_width", lane_width))
        self.reward_config = as_config("reward_config", reward_config, RewardConfig)
        self.gap_acceptance = as_config("gap_acceptance", gap_acceptance, GapAcceptanceConfig)
        self.observation = require_choice("observation", observation, OBSERVATIONS)
        self.family = _family(family)
        # The scalar fast paths take None for the cubic: the paper's formulas, bit for bit.
        self._fam_one = None if self.family is CUBIC else self.family
        self.tracking: Any = None  # None: the planned curve is scored (the paper's setting)
        if tracking is not None:
            from lc_env.tracking.simulate import tracking_config

            self.tracking = tracking_config(tracking)

        self._sampler: HighwayScenarioSampler | None = None
        if self.traffic == "highway":
            from lc_env.scenarios.highway import HighwayConfig, HighwayScenarioSampler

            self._sampler = HighwayScenarioSampler(
                lane_width=self.lane_width,
                config=as_config("highway_config", highway_config, HighwayConfig),
                gap_acceptance=self.gap_acceptance,
            )
        elif highway_config is not None:
            raise ValueError("highway_config applies only to traffic='highway'")

        self.observation_space = observation_space(self.observation)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, shape=(1,), dtype=np.float32)

        self._scenario: Scenario | None = None
        self._obs: np.ndarray | None = None
        self._done = True
        self._last: dict[str, Any] | None = None  # what render() draws after a step
        self._renderer: PlotRenderer | HighwayRenderer | None = None
        # render_mode="rgb_array_list": frames not yet returned
        self._frames: list[RenderFrame] = []

    # ------------------------------------------------------------------ episode
    @property
    def scenario(self) -> Scenario | None:
        """The current scenario (None before the first reset)."""
        return self._scenario

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        given = None if options is None else _reset_options(options).get("scenario")
        if given is not None:
            self._scenario = self._given_scenario(given)
        elif self._sampler is None:  # traffic="synthetic"
            self._scenario = sample_synthetic(self.np_random, self.lane_width)
        else:
            self._scenario = self._sampler.sample(self.np_random)
        sc = self._scenario
        self._obs = (
            sc.observation
            if self.observation == "si"
            else to_observation(np.array([sc.speed, sc.sx_min, sc.sx_max]), self.observation)
        )
        self._done = False
        self._last = None
        sx_star, reachable = optimal_sx_one(
            sc.speed, sc.sx_min, sc.sx_max, self.a_lim, self.lane_width, self._fam_one
        )
        info = {
            "source": sc.source,
            "resamples": sc.resamples,
            "sx_star": sx_star,
            "limit_reachable": reachable,
            "a_lim": self.a_lim,
            "family": self.family.name,
            "speed": sc.speed,
            "crashed": False,
        }
        if self.render_mode == "human":
            self.render()
        elif self.render_mode == "rgb_array_list":
            self._frames = [self._frame()]
        return self._obs.copy(), info

    def _given_scenario(self, given: object) -> Scenario:
        arr = as_float_array("options['scenario']", given)
        if arr.shape != (3,):
            raise ValueError(
                f"options['scenario'] must be [speed m/s, sx_min m, sx_max m], got shape {arr.shape}"
            )
        speed, lo, hi = (float(x) for x in arr)
        SPEED.check("speed", speed)
        require_ordered_range("sx_min", lo, "sx_max", hi)
        LENGTH.check("sx_min", lo)
        LENGTH.check("sx_max", hi)
        bounds = _SI_SPACE
        if not bounds.contains(arr.astype(np.float32)):
            raise ValueError(
                f"options['scenario'] {arr.tolist()} is outside the observation bounds "
                f"{bounds.low.tolist()} .. {bounds.high.tolist()}"
            )
        return Scenario(
            speed, lo, hi, self.lane_width, "given", vehicles=SurroundingVehicles.empty()
        )

    def _action_to_sx(self, action: object) -> tuple[float, float]:
        """(clipped action, S_x m) for a step's action; ValueError for a bad one."""
        if isinstance(action, np.ndarray) and action.shape == (1,) and action.dtype.kind == "f":
            # What agents pass: skip as_float_array's conversion, keep its check and message.
            x = float(action[0])
            if not math.isfinite(x):
                as_float_array("action", action)  # raises, naming the value
        else:
            arr = as_float_array("action", action)
            if arr.shape != (1,):
                raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
            x = float(arr[0])
        a = clip_action_one(x)
        sc = self._scenario
        assert sc is not None  # step() checked it
        return a, action_to_sx_one(a, sc.sx_min, sc.sx_max)

    def step(self, action: object) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._scenario is None:
            raise gym.error.ResetNeeded("LaneChange-v0: call reset() before step()")
        if self._done:
            raise gym.error.ResetNeeded(
                "LaneChange-v0: the episode has ended (one lane change per episode); call reset()"
            )
        a, sx = self._action_to_sx(action)
        sc = self._scenario
        closed_loop_frames = self.render_mode == "rgb_array_list" and sc.scene is not None
        reward, info, safety = self._outcome(sc, sx, record_frames=closed_loop_frames)
        self._done = True
        info = {"action": a, **info}
        self._last = {"sx": sx, **safety}
        if self.render_mode == "human":
            self.render()
        elif self.render_mode == "rgb_array_list" and not (
            closed_loop_frames and safety["safety_check"] == "simulate"
        ):
            self._frames.append(self._frame())
        assert self._obs is not None  # set by reset(), with the scenario
        return self._obs.copy(), reward, True, False, info

    def evaluate(self, sx: float) -> tuple[float, dict[str, Any]]:
        """What-if: reward and ``info`` of a lane change of length ``sx`` (m) on the current
        scenario, without ending the episode.

        This is what :meth:`step` would return for the action that maps onto ``sx``, so several
        candidate plans (or several policies, as in the comparison study) can be scored on exactly
        the same scenario. With ``safety_check="simulate"`` the closed loop runs on a copy of the
        scene, which stays untouched for the real step. ``sx`` is clipped into
        [S_x,min, S_x,max] like an action.
        """
        if self._scenario is None:
            raise gym.error.ResetNeeded("LaneChange-v0: call reset() before evaluate()")
        sc = self._scenario
        sx_f = float(as_float_array("sx", sx))
        sx_f = min(max(sx_f, sc.sx_min), sc.sx_max)
        if self.safety_check == "simulate" and sc.scene is not None:
            sc = dataclasses.replace(sc, scene=copy.deepcopy(sc.scene))
        reward, info, _ = self._outcome(sc, sx_f)
        return reward, info

    def _outcome(
        self, sc: Scenario, sx: float, record_frames: bool = False
    ) -> tuple[float, dict[str, Any], dict[str, Any]]:
        """Reward, step info and the safety record of lane change ``sx`` in scenario ``sc``
        (``record_frames``: collect a frame per closed-loop step for ``rgb_array_list``)."""
        safety = self._safety(sc, sx, record_frames)
        s = score_one(
            sx,
            sc.speed,
            sc.sx_min,
            sc.sx_max,
            self.a_lim,
            self.lane_width,
            safety["collision"],
            self.reward_config,
            self._fam_one,
        )
        info = {
            "source": sc.source,
            "resamples": sc.resamples,
            "family": self.family.name,
            **s,
            "comfort": COMFORT_LABELS[int(s["comfort_level"])],
            **safety,
            # highway-env's names, for code written against its environments.
            "speed": sc.speed,
            "crashed": safety["collision"],
        }
        if self.tracking is not None:
            return self._driven(sc, sx, safety, info)
        return float(s["reward"]), info, safety

    def _driven(
        self, sc: Scenario, sx: float, safety: dict[str, Any], info: dict[str, Any]
    ) -> tuple[float, dict[str, Any], dict[str, Any]]:
        """The lane change driven on the vehicle model (:mod:`lc_env.tracking.scores`): the
        driven figures join ``info`` and the reward scores them."""
        from lc_env.tracking.scores import driven_info, driven_reward
        from lc_env.tracking.simulate import track

        sy = sc.direction * sc.lane_width
        d, trace = track([sc.speed], [sx], [sy], self.family, self.tracking, trace=True)
        # What render() draws beside the plan: the driven path of the tracked point, in the
        # lane-change frame (x from its start, y from the old lane's centre), m.
        safety = {**safety, "driven_path": (trace.x[:, 0].copy(), trace.y[:, 0].copy())}
        reward = driven_reward(
            d, self.a_lim, self.lane_width, safety["collision"], self.reward_config, self.family
        )
        extra = {k: v[0].item() for k, v in driven_info(d, self.a_lim).items()}
        info = {**info, "planned_reward": info["reward"], **extra, "reward": float(reward[0])}
        return float(reward[0]), info, safety

    def _safety(self, sc: Scenario, sx: float, record_frames: bool = False) -> dict[str, Any]:
        if sc.vehicles is None or (len(sc.vehicles) == 0 and sc.scene is None):
            return {
                "collision": False,
                "min_gap": math.inf,
                "min_ttc": math.inf,
                "safety_check": "none",
            }
        if self.safety_check == "simulate" and sc.scene is not None:
            from lc_env.scenarios.highway import simulate_lane_change

            def record(t: float, crashed: bool) -> None:
                self._frames.append(self._frame({"sx": sx, "collision": crashed}, t))

            out = simulate_lane_change(
                sc,
                sx,
                self.gap_acceptance,
                on_step=record if record_frames else None,
                family=self.family,
                tracking=self.tracking,
            )
            return {**out, "safety_check": "simulate"}
        sy = sc.direction * sc.lane_width
        gap, ttc = clearance_along(
            sx, sc.speed, sc.vehicles, sy, self.gap_acceptance, family=self.family
        )
        collision = predicted_collision(
            sx, sc.speed, sc.vehicles, sy, self.gap_acceptance, family=self.family
        )
        return {"collision": collision, "min_gap": gap, "min_ttc": ttc, "safety_check": "predict"}

    # ---------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | list[RenderFrame] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "LaneChange-v0: render() called without a render_mode; "
                'pass render_mode="rgb_array" or "human" to gym.make'
            )
            return None
        if self._scenario is None:
            raise gym.error.ResetNeeded("LaneChange-v0: call reset() before render()")
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        return self._renderer_for_scenario().render(self._scenario, self._last)

    def _renderer_for_scenario(self) -> PlotRenderer | HighwayRenderer:
        from lc_env import rendering

        self._renderer = rendering.make_renderer(self, self._scenario, self._renderer)
        return self._renderer

    def _frame(self, last: dict[str, Any] | None = None, t: float | None = None) -> np.ndarray:
        """One rgb frame of the current scenario (for ``rgb_array_list``): ``last`` None draws
        the decision; ``t`` is the closed loop's time (s), shown by highway frames."""
        renderer = self._renderer_for_scenario()
        sc = self._scenario
        assert sc is not None  # reset() drew it
        if t is not None:  # a moment of the closed loop, which only highway scenarios have
            return cast("HighwayRenderer", renderer).frame(sc, last, t)
        frame = renderer.render(sc, last if last is not None else self._last)
        assert frame is not None  # rgb_array_list renders in rgb_array mode
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
