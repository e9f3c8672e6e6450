"""Policies of the comparison study: oracles, the shipped planners, SB3 agents, any ``predict()``.

Every policy answers a whole batch of scenarios at once (:meth:`Policy.choose`), so the study
can batch predictions without changing results: each policy is a pure function of the
observation.

Policy names (DESIGN.md): ``oracle-baseline``, ``oracle-comfort``, ``oracle-mobility``, the
trivial ``always-longest`` (S_x,max, scored against comfort) and ``always-shortest`` (S_x,min,
against mobility; ``always-longest@baseline`` scores it against another profile), and (opt-in
with the ``commonroad`` extra) the CommonRoad reactive planner, ``commonroad-reactive`` and
``commonroad-reactive-<profile>`` (:mod:`planner.evaluation.commonroad_reactive`). Every other
spec is ``TARGET[@profile]``, TARGET one of:

- a model, through the one resolver :func:`planner.catalog.resolve`: a shipped or registered
  name (:data:`planner.catalog.SHIPPED`: ``benchmark-1..3``, ``planner-pcomf``,
  ``planner-pmobi``, ``planner-pcomf-plus``, ``planner-pmobi-plus``, ``sb3-<profile>``) or an
  artifact directory (a planner's, or an SB3 agent's safetensors + JSON; never a pickled
  ``model.zip``). It is scored against the profile it serves
  (:func:`planner.catalog.served_profile`: the catalog's, else what its artifact records, else
  ``baseline``);
- ``module:attribute``, imported: an object with SB3's ``predict(observation, state=None,
  episode_start=None, deterministic=True)``, or a class or zero-argument factory returning one,
  scored against ``baseline``.

``@profile`` scores it against another profile. :func:`make_policy` is the only place a spec
is read; the study (in its own process and in every worker) and ``lc-planner render`` call it.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.actions import action_to_sx
from lc_env.gap_acceptance import SurroundingVehicles
from lc_env.observation import to_observation
from lc_env.profiles import PROFILES, profile_limit
from planner.catalog import available_pretrained, resolve, served_profile
from planner.evaluation.commonroad_reactive import ReactivePolicy
from planner.evaluation.config import (
    DEFAULT_POLICIES,
    ORACLES,
    REACTIVE_POLICIES,
    TRIVIAL,
    own_profile,
)
from planner.evaluation.policy_base import Choice, Policy
from planner.evaluation.yardstick import policy_observation
from planner.oracle import optimal_sx

__all__ = [
    "Choice",
    "Policy",
    "OraclePolicy",
    "RangeEndPolicy",
    "PlannerPolicy",
    "PredictPolicy",
    "ORACLES",
    "TRIVIAL",
    "DEFAULT_POLICIES",
    "own_profile",
    "make_policy",
    "choose_in_scenario",
]


class OraclePolicy(Policy):
    """The profile's closed-form S_x* (DESIGN.md) for the trajectory ``family``."""

    def __init__(self, profile: str, lane_width: float, family: str = "cubic") -> None:
        self.name = f"oracle-{profile}"
        self.profile = profile
        self._a_lim = profile_limit(profile)
        self._sy = lane_width
        self._family = family

    def choose(self, X: np.ndarray, vehicles: list[SurroundingVehicles] | None = None) -> Choice:
        sx = optimal_sx(X[:, 0], X[:, 1], X[:, 2], self._a_lim, self._sy, family=self._family)
        n = len(sx)
        return Choice(sx, np.full(n, ""), np.zeros(n, dtype=bool))


class RangeEndPolicy(Policy):
    """A trivial policy: always S_x,max (``always-longest``) or always S_x,min
    (``always-shortest``)."""

    def __init__(self, name: str, profile: str) -> None:
        self.name, self.profile = name, profile
        self._column = 2 if name.partition("@")[0] == "always-longest" else 1

    def choose(self, X: np.ndarray, vehicles: list[SurroundingVehicles] | None = None) -> Choice:
        n = len(X)
        return Choice(X[:, self._column].copy(), np.full(n, ""), np.zeros(n, dtype=bool))


class PlannerPolicy(Policy):
    """A planner of :mod:`planner.inference` (``plan_details`` gives head used and clamping)."""

    def __init__(self, name: str, planner: Any, profile: str) -> None:
        self.name, self.profile, self.planner = name, profile, planner

    def choose(self, X: np.ndarray, vehicles: list[SurroundingVehicles] | None = None) -> Choice:
        d = self.planner.plan_details(X)
        return Choice(np.asarray(d.sx), np.asarray(d.head).astype(str), np.asarray(d.clamped))


class PredictPolicy(Policy):
    """Anything with SB3's ``predict``: actions in [-1, 1] mapped onto the range.

    Observations are passed as float32 (N, 3), as a vectorised ``LaneChange-v0`` gives them, of
    the kind the model declares (:func:`planner.evaluation.yardstick.policy_observation`: an SB3
    model trained on ``observation="scaled"`` gets the scaled one), SI for a model that declares
    none; actions outside [-1, 1] are clipped like the environment does, and counted as clamped.
    """

    def __init__(self, name: str, model: Any, profile: str) -> None:
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"policy {name!r}: object has no predict() method")
        self.name, self.profile, self.model = name, profile, model
        try:
            self.observation = policy_observation(model) or "si"
        except ValueError as exc:  # a space that is neither of LaneChange-v0's observations
            raise ValueError(f"policy {name!r}: {str(exc).removeprefix('policy: ')}") from None

    def choose(self, X: np.ndarray, vehicles: list[SurroundingVehicles] | None = None) -> Choice:
        obs = to_observation(X, self.observation)
        action, _ = self.model.predict(obs, deterministic=True)
        a = np.asarray(action, dtype=np.float64).reshape(len(X), -1)[:, 0]
        if not np.isfinite(a).all():
            raise ValueError(f"policy {self.name!r} returned a non-finite action")
        sx = action_to_sx(a, X[:, 1], X[:, 2])
        return Choice(sx, np.full(len(X), ""), np.abs(a) > 1.0)


def choose_in_scenario(p: Policy, sc: Any) -> Choice:
    """``p``'s choice for one scenario (an :class:`lc_env.scenarios.Scenario`), with its
    surrounding vehicles for a policy that ``needs_traffic``.

    Such a policy sees the vehicles in the lane change's frame, the target lane at +S_y: the
    scenario's lateral positions are signed like its displacement (``direction``·S_y), so they
    are multiplied by ``direction``.
    """
    X = np.array([[sc.speed, sc.sx_min, sc.sx_max]], dtype=np.float64)
    if not p.needs_traffic:
        return p.choose(X)
    v = sc.vehicles if sc.vehicles is not None else SurroundingVehicles.empty()
    frame = SurroundingVehicles(v.x, sc.direction * v.y, v.speed, v.length, v.width)
    return p.choose(X, vehicles=[frame])


def _import_object(path: str, argument: str) -> Any:
    module, _, attr = path.partition(":")
    if not module or not attr:
        raise ValueError(f"{argument}: {path!r} is not a policy name or 'module:attribute'")
    try:
        obj = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"{argument}: cannot import {module!r} ({exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"{argument}: {module!r} has no attribute {attr!r}") from None
    # A class or a factory function is called once, with no arguments; an instance is used as
    # it is. Whatever comes out must have SB3's predict().
    if isinstance(obj, type) or (not hasattr(obj, "predict") and callable(obj)):
        what = "class" if isinstance(obj, type) else "function"
        try:
            obj = obj()
        except Exception as exc:  # a class or function that is no policy factory
            raise ValueError(
                f"{argument}: {path!r} is a {what} that cannot be called without arguments "
                f"({type(exc).__name__}: {str(exc)[:120]}); give a policy object or a factory"
            ) from None
    if not callable(getattr(obj, "predict", None)):
        raise ValueError(
            f"{argument}: {path!r} gives a {type(obj).__name__}, which has no predict(); give an "
            "object with SB3's predict(observation, ...)"
        )
    return obj


def _split_profile(spec: str, argument: str) -> tuple[str, str | None]:
    """``TARGET@profile`` → (TARGET, profile), the profile checked; a spec that is itself a
    name or an existing path is TARGET whole (a directory may have an ``@`` in its name)."""
    if spec in available_pretrained() or Path(spec).exists():
        return spec, None
    target, at, profile = spec.rpartition("@")
    if not at:
        return spec, None
    if profile not in PROFILES:
        raise ValueError(f"{argument}: {spec!r}: profile must be one of {', '.join(PROFILES)}")
    return target, profile


_STUDY_NAMES = (*ORACLES, *TRIVIAL, *REACTIVE_POLICIES)


def _model(target: str, argument: str) -> tuple[Any, str | None]:
    """The model TARGET names and the profile it serves (None: not known): a name or an
    artifact directory through :func:`planner.catalog.resolve`, else ``module:attribute``."""
    if ":" in target and target not in available_pretrained() and not Path(target).exists():
        return _import_object(target, argument), None
    model = resolve(target, argument, also=_STUDY_NAMES, other=("module:attribute[@profile]",))
    return model, served_profile(model, target)


def make_policy(
    spec: str, lane_width: float, argument: str = "--policies", family: str = "cubic"
) -> Policy:
    """Build the policy named by ``spec`` (see the module notes); an oracle is the optimum of
    the trajectory ``family`` (a learned policy plans the S_x it was trained to).

    ``argument`` is the option named in error messages. Raises ``ValueError`` for a bad
    profile or a ``module:attribute`` that gives no policy, :class:`planner.catalog.UnknownModel`
    (a ``ValueError``) for a spec that is no name, path or ``module:attribute``,
    :class:`planner.catalog.ModelNotInstalled` (a ``LookupError``) when a shipped model is not
    installed (the study skips the optional SB3 agents then), and ``LookupError`` when an
    optional extra a policy needs (``commonroad``) is not installed.
    """
    if spec in ORACLES:
        return OraclePolicy(spec.removeprefix("oracle-"), lane_width, family)
    if spec in REACTIVE_POLICIES:
        return ReactivePolicy(spec, lane_width)  # LookupError with the install hint if absent
    target, scored = _split_profile(spec, argument)
    if target in TRIVIAL:
        return RangeEndPolicy(spec, scored or TRIVIAL[target])
    model, served = _model(target, argument)
    profile = scored or served or "baseline"
    if hasattr(model, "plan_details"):
        return PlannerPolicy(spec, model, profile)
    return PredictPolicy(spec, model, profile)
