"""Stable-Baselines3 agents as lane-change policies: the observation layer and the algorithms.

The environment's observation is raw SI ([V_s m/s, S_x,min m, S_x,max m]: values from ~5 to
250), which a tanh/ReLU network learns poorly from. Rather than a ``VecNormalize`` wrapper whose
statistics live outside the model (and must be shipped and re-applied by hand), every agent's
policy starts with :class:`ObservationAffine`, a fixed per-feature affine map kept in the
policy's own ``state_dict``. So the saved model is self-contained: ``model.predict(obs)`` on
raw environment observations gives the right actions, exactly like any other SB3 model.

- ``mode="bounds"`` (the default): map the observation space's bounds onto [-1, 1].
- ``mode="identity"``: pass through (used while a ``VecNormalize`` wrapper normalises during
  training; :func:`fold_vecnormalize` then writes the wrapper's final mean/std/clip into the
  layer, so the shipped model needs no wrapper either).

:data:`SAC`, :data:`TD3` and :data:`PPO` are SB3's classes with two additions that make them a
:class:`planner.catalog.Policy`: ``predict`` is deterministic by default, and ``plan`` /
``plan_batch`` give S_x in metres like the MLP planners.
"""

from __future__ import annotations

from typing import Any, TypeVar, cast

import gymnasium as gym
import numpy as np

from lc_env.actions import sx_from_predict
from lc_env.extras import requires
from lc_env.observation import OBSERVATIONS, is_scaled, observation_to_si, scale_observation
from lc_env.validation import require_choice
from planner.agents.config import ALGORITHMS
from planner.inference import validate_inputs
from planner.inference.inputs import validated_scenario

with requires("agents", "an SB3 agent"):
    import stable_baselines3 as sb3
    import torch as th
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

__all__ = [
    "ALGORITHMS",
    "OBSERVATION_MODES",
    "ObservationAffine",
    "PPO",
    "SAC",
    "TD3",
    "algorithm_class",
    "fold_vecnormalize",
]

OBSERVATION_MODES = ("bounds", "identity")

_PUBLIC_MODULE = "planner.agents"
"""The module the classes here say they belong to. SB3 pickles the features-extractor class
into every ``model.zip`` by module path, so that path must stay importable: the public package
(which re-exports them), not this file's own name, which a later move could change."""


def _as_model_observation(model: Any, observation: Any) -> Any:
    """``observation`` in the kind the model was trained on: either of ``LaneChange-v0``'s
    observations (SI or ``"scaled"``, recognised by their values) is converted to the kind of
    ``model.observation_space``, so an agent plans on whichever the environment emits."""
    if getattr(model, "_vec_normalize_env", None) is not None:
        return observation  # training behind VecNormalize: these are its normalised values
    obs = np.asarray(observation)
    if obs.dtype.kind != "f" or obs.shape[-1:] != (3,) or obs.ndim not in (1, 2):
        return observation  # not a lane-change observation: SB3 reports the problem
    if not np.isfinite(obs).all():
        return observation
    model_scaled = _space_kind(model.observation_space) == "scaled"
    try:
        obs_scaled = is_scaled(obs.reshape(-1, 3))
    except ValueError:
        return observation  # neither kind throughout: passed on as given
    if obs_scaled == model_scaled:
        return observation
    si = observation_to_si(obs)
    out = scale_observation(si) if model_scaled else si
    return out.reshape(obs.shape).astype(np.float32)


def _space_kind(space: Any) -> str:
    """``"scaled"`` for an observation space inside [-1, 1], else ``"si"`` (the rule
    :func:`_as_model_observation` converts by)."""
    return "scaled" if bool(np.all(space.low >= -1.0) and np.all(space.high <= 1.0)) else "si"


_Algorithm = TypeVar("_Algorithm", bound="BaseAlgorithm")


def _lane_change_policy(base: type[_Algorithm]) -> type[_Algorithm]:
    """``base`` (an SB3 algorithm) as a lane-change policy.

    - ``predict`` defaults to ``deterministic=True``, the project's policy convention
      (DESIGN.md); SB3's own default, ``False``, would sample SAC's and PPO's stochastic
      policies (for SAC about ±0.1 in action units, ~10 m of S_x). TD3's ``predict`` is
      deterministic either way: SB3's TD3 policy ignores ``deterministic``, and its exploration
      noise is added by the training loop, not by ``predict``.
    - ``plan(speed, sx_min, sx_max)`` and ``plan_batch(X)`` give S_x in metres through the
      environment's action map; ``name`` is the agent's name from its artifact.
    - ``observations`` says which ``LaneChange-v0`` observations ``predict`` takes (both;
      :func:`planner.evaluation.yardstick.yardstick_metrics` reads it).

    Nothing else changes: the class is the SB3 algorithm, saves and loads SB3's format, and
    passes ``isinstance(model, stable_baselines3.TD3)``.
    """

    # self: an instance of the subclass made below (of base).
    def predict(
        self: Any,
        observation: Any,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        return base.predict(
            self, _as_model_observation(self, observation), state, episode_start, deterministic
        )

    def plan_batch(self: Any, X: Any) -> np.ndarray:
        """S_x (m), shape (N,), for X of shape (N, 3) [speed m/s, sx_min m, sx_max m]."""
        X = validate_inputs(X)
        return sx_from_predict(self, X) if len(X) else np.empty(0)

    def plan(self: Any, speed: float, sx_min: float, sx_max: float) -> float:
        """S_x (m) for one scenario: speed m/s, feasible range [sx_min, sx_max] m."""
        row = validated_scenario(speed, sx_min, sx_max)  # named errors, as the planners give
        return float(self.plan_batch(np.array([row], dtype=np.float64))[0])

    def name(self: Any) -> str:
        return str(getattr(self, "lc_name", None) or type(self).__name__)

    def excluded(self: Any) -> list[str]:
        return [*base._excluded_save_params(self), "lc_name", "lc_profile"]

    def observations(self: Any) -> tuple[str, ...]:
        if getattr(self, "_vec_normalize_env", None) is not None:
            # Behind VecNormalize, predict passes observations on as they are (its own).
            return (_space_kind(self.observation_space),)
        return OBSERVATIONS

    predict.__doc__ = base.predict.__doc__
    namespace = {
        "predict": predict,
        "plan": plan,
        "plan_batch": plan_batch,
        "name": property(name, doc="The agent's name (``sb3-<profile>`` for the shipped ones)."),
        "observations": property(
            observations,
            doc="The ``LaneChange-v0`` observations ``predict`` takes (:data:`lc_env.observation."
            "OBSERVATIONS`): both, each converted to the kind of ``observation_space``, unless "
            "the model trains behind ``VecNormalize``.",
        ),
        "_excluded_save_params": excluded,
        "__module__": _PUBLIC_MODULE,
    }
    return cast("type[_Algorithm]", type(base.__name__, (base,), namespace))


SAC = _lane_change_policy(sb3.SAC)
TD3 = _lane_change_policy(sb3.TD3)
PPO = _lane_change_policy(sb3.PPO)
_CLASSES = {"sac": SAC, "td3": TD3, "ppo": PPO}


def algorithm_class(algo: str) -> type[Any]:
    """The lane-change policy class for ``algo`` (one of :data:`ALGORITHMS`)."""
    # type[Any]: its constructor's keywords depend on algo (SAC, TD3 and PPO are typed each).
    return _CLASSES[require_choice("algo", algo, ALGORITHMS)]


class ObservationAffine(BaseFeaturesExtractor):
    """Features = clamp((obs − offset) / scale, −clip, clip), per feature; no learned weights.

    Args:
        observation_space: a 1-D ``Box`` with finite bounds (for ``mode="bounds"``).
        mode: ``"bounds"`` maps [low, high] onto [-1, 1]; ``"identity"`` passes through.

    ``offset``, ``scale`` and ``clip`` are buffers, so they are saved and loaded with the policy.
    """

    offset: th.Tensor  # the buffers (registered in __init__)
    scale: th.Tensor
    clip: th.Tensor

    def __init__(self, observation_space: gym.spaces.Box, mode: str = "bounds") -> None:
        if not isinstance(observation_space, gym.spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"observation_space must be a 1-D Box, got {observation_space!r}")
        require_choice("mode", mode, OBSERVATION_MODES)
        n = observation_space.shape[0]
        super().__init__(observation_space, features_dim=n)
        if mode == "bounds":
            low = np.asarray(observation_space.low, dtype=np.float64)
            high = np.asarray(observation_space.high, dtype=np.float64)
            if not (np.isfinite(low).all() and np.isfinite(high).all() and (high > low).all()):
                raise ValueError("mode='bounds' needs finite bounds with high > low")
            offset, scale = 0.5 * (high + low), 0.5 * (high - low)
        else:
            offset, scale = np.zeros(n), np.ones(n)
        self.register_buffer("offset", th.as_tensor(offset, dtype=th.float32))
        self.register_buffer("scale", th.as_tensor(scale, dtype=th.float32))
        self.register_buffer("clip", th.tensor(float("inf"), dtype=th.float32))

    def set_affine(self, offset: np.ndarray, scale: np.ndarray, clip: float) -> None:
        """Replace the map (``scale`` > 0, ``clip`` > 0 or inf)."""
        scale = np.asarray(scale, dtype=np.float64)
        if scale.shape != tuple(self.offset.shape) or not (scale > 0).all():
            raise ValueError(f"scale must be positive with shape {tuple(self.offset.shape)}")
        if not clip > 0:
            raise ValueError(f"clip must be > 0, got {clip!r}")
        with th.no_grad():
            self.offset.copy_(th.as_tensor(np.asarray(offset, dtype=np.float64)))
            self.scale.copy_(th.as_tensor(scale))
            self.clip.fill_(float(clip))

    def forward(self, observations: th.Tensor) -> th.Tensor:
        z = (observations.float() - self.offset) / self.scale
        return th.clamp(z, -self.clip, self.clip)


ObservationAffine.__module__ = _PUBLIC_MODULE


def fold_vecnormalize(policy: th.nn.Module, obs_rms: Any, epsilon: float, clip_obs: float) -> None:
    """Write VecNormalize's observation statistics into every :class:`ObservationAffine` of
    ``policy`` (actor, critics and targets), reproducing ``VecNormalize.normalize_obs``."""
    found = False
    for module in policy.modules():
        if isinstance(module, ObservationAffine):
            module.set_affine(obs_rms.mean, np.sqrt(obs_rms.var + epsilon), clip_obs)
            found = True
    if not found:
        raise ValueError("the policy has no ObservationAffine layer to fold the statistics into")
