"""Every name a user can load, what it is, and how it is loaded: one table for the package.

:data:`SHIPPED` lists the models shipped in ``planner/pretrained/<name>/`` with their kind
(``gated``, ``single`` or ``sb3``), the profile each serves (its reward and regret are measured
against that profile's limit) and the command that reproduces it. Each MLP planner has a driven
twin, ``NAME-driven`` (:data:`SHIPPED_DRIVEN`), trained on the optimum of the lane change driven
on a vehicle (:data:`DRIVEN_TRACKING`) rather than the planned curve's. :func:`load_pretrained` and
:func:`load` are the two loaders; both return a :class:`Policy`. :func:`resolve` is the one
resolver every option that names a model goes through (``lc-planner plan --model``,
``personalize --base``, ``benchmark --policies``, ``render --policy``): a shipped or registered
name, or an artifact directory, alike.

Artifacts are read by their format: a directory with ``planner.json`` is an MLP planner
(:func:`planner.inference.load_planner`, numpy only); one with ``agent.json`` is a
Stable-Baselines3 agent, whose loader (:mod:`planner.agents`) imports torch and SB3 only when
such an agent is loaded. :func:`register_pretrained` adds names of your own.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np

from lc_env.profiles import PROFILES
from planner.inference import GatedPlanner, SingleHeadPlanner, load_planner
from planner.io import UnsupportedFormatVersion

__all__ = [
    "KINDS",
    "PRETRAINED_DIR",
    "Policy",
    "CatalogEntry",
    "SHIPPED",
    "SHIPPED_PLANNERS",
    "SHIPPED_AGENTS",
    "SHIPPED_DRIVEN",
    "DRIVEN_SUFFIX",
    "DRIVEN_TRACKING",
    "entry",
    "shipped_names",
    "available_pretrained",
    "register_pretrained",
    "unregister_pretrained",
    "load_pretrained",
    "load",
    "resolve",
    "resolve_planner",
    "served_profile",
    "UnknownModel",
    "ModelNotInstalled",
]

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
"""Where the shipped models live (package data ``planner/pretrained/<name>/``)."""

KINDS = ("gated", "single", "sb3")
"""Kinds of shipped model: the paper's dual-head gated planner, a single-head MLP planner
(Benchmarks 1–3), and a Stable-Baselines3 agent."""


class UnknownModel(LookupError, ValueError):
    """A model name that is neither shipped nor registered (:func:`entry`,
    :func:`load_pretrained`). A ``ValueError`` too, as it was before it had a class."""


class ModelNotInstalled(LookupError, ValueError):
    """A shipped model whose directory is absent from this install (:func:`load_pretrained`);
    the message says how to rebuild it. A ``ValueError`` too, as it was before it had a class."""


_AGENT_LOADER = "planner.agents.artifact:load_agent"
"""Imported only when an agent is loaded (it imports torch and Stable-Baselines3)."""


@runtime_checkable
class Policy(Protocol):
    """What every loaded model offers: S_x for scenarios, and SB3's ``predict``.

    ``plan`` and ``plan_batch`` take SI inputs ([speed m/s, sx_min m, sx_max m]) and return S_x
    in metres inside [sx_min, sx_max]; ``predict`` takes ``LaneChange-v0`` observations and
    returns actions in [-1, 1] (SB3's protocol, deterministic by default).
    """

    @property
    def name(self) -> str: ...

    def plan(self, speed: float, sx_min: float, sx_max: float) -> float: ...

    def plan_batch(self, X: Any) -> np.ndarray: ...

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


@dataclass(frozen=True)
class CatalogEntry:
    """One shipped model.

    Attributes:
        name: the name :func:`load_pretrained` takes (also its directory and its policy name in
            the comparison study).
        kind: one of :data:`KINDS`.
        profile: the profile it serves (``baseline``, ``comfort`` or ``mobility``).
        reproduce: the command that retrains it.
        description: one line for listings.
        tracking: ``"none"`` for a planner of the planned curve's optimum (the paper's), or the
            vehicle model (``"ks"``, ``"st"``; the BMW 320i, the default controller) whose driven
            lane change's optimum labelled its data: score it with ``--tracking`` this and
            ``--actuator-lag`` ``actuator_lag``.
        actuator_lag: the steering lag of that vehicle, s (0 with ``tracking="none"``).
    """

    name: str
    kind: str
    profile: str
    reproduce: str
    description: str
    tracking: str = "none"
    actuator_lag: float = 0.0

    @property
    def driven(self) -> bool:
        """Whether it was trained on the driven lane change's optimum (``tracking`` not none)."""
        return self.tracking != "none"

    @property
    def path(self) -> Path:
        """Its directory under :data:`PRETRAINED_DIR`."""
        return PRETRAINED_DIR / self.name


_TRAIN = "lc-planner train --out planner/pretrained"


def _agent(profile: str) -> CatalogEntry:
    return CatalogEntry(
        f"sb3-{profile}",
        "sb3",
        profile,
        f"lc-planner train-agent --profile {profile} --out planner/pretrained/sb3-{profile}",
        f"Stable-Baselines3 TD3 agent trained for the {profile} profile",
    )


DRIVEN_SUFFIX = "-driven"
"""What the name of a shipped planner trained on the driven lane change's optimum appends to the
name of its planned-curve twin."""

DRIVEN_TRACKING = ("st", 0.1)
"""The vehicle model and steering lag (s) the shipped driven planners were trained for: the
paper's cubic, where that optimum leaves the closed form most (docs/results.md, "Planners for
the driven lane change")."""

_TRAIN_DRIVEN = (
    f"lc-planner train --tracking {DRIVEN_TRACKING[0]} --actuator-lag {DRIVEN_TRACKING[1]:g} "
    f"--workers 2 --suffix={DRIVEN_SUFFIX} --out planner/pretrained"
)


def _driven(e: CatalogEntry) -> CatalogEntry:
    """The driven twin of the planned-curve planner ``e``."""
    return CatalogEntry(
        e.name + DRIVEN_SUFFIX,
        e.kind,
        e.profile,
        _TRAIN_DRIVEN,
        f"{e.description}; trained on the optimum of the lane change driven on the ST model, "
        f"steering lag {DRIVEN_TRACKING[1]:g} s",
        *DRIVEN_TRACKING,
    )


_PLANNERS = (
    CatalogEntry(
        "planner-pcomf",
        "gated",
        "comfort",
        _TRAIN,
        "the paper's Planner-Pcomf: linear P head, error-winner gate",
    ),
    CatalogEntry(
        "planner-pmobi",
        "gated",
        "mobility",
        _TRAIN,
        "the paper's Planner-Pmobi: linear P head, error-winner gate",
    ),
    CatalogEntry(
        "planner-pcomf-plus",
        "gated",
        "comfort",
        _TRAIN,
        "Planner-Pcomf's stage 1 with a residual P head that can learn the comfort profile",
    ),
    CatalogEntry(
        "planner-pmobi-plus",
        "gated",
        "mobility",
        _TRAIN,
        "Planner-Pmobi's stage 1 with a residual P head that can learn the mobility profile",
    ),
    CatalogEntry(
        "benchmark-1", "single", "baseline", _TRAIN, "MLP on the baseline grid (= stage 1)"
    ),
    CatalogEntry("benchmark-2", "single", "comfort", _TRAIN, "MLP on the comfort data"),
    CatalogEntry("benchmark-3", "single", "mobility", _TRAIN, "MLP on the mobility data"),
)

SHIPPED = MappingProxyType(
    {e.name: e for e in (*_PLANNERS, *(_agent(p) for p in PROFILES), *map(_driven, _PLANNERS))}
)
"""Name → :class:`CatalogEntry` of every shipped model: the planners in training order, the
agents, then the planners' driven twins."""

SHIPPED_PLANNERS = tuple(n for n, e in SHIPPED.items() if e.kind != "sb3" and not e.driven)
"""The MLP planners ``lc-planner train`` ships, in training order: also the names it trains
(the driven twins are the same names trained with ``--tracking`` and ``--suffix``)."""

SHIPPED_DRIVEN = tuple(n for n, e in SHIPPED.items() if e.driven)
"""The planners trained on the driven lane change's optimum, in training order (the study's
default policies leave them out: score them with ``--tracking``)."""

SHIPPED_AGENTS = tuple(n for n, e in SHIPPED.items() if e.kind == "sb3")
"""The Stable-Baselines3 agents ``lc-planner train-agent`` ships."""

Loader = Callable[[str], Any]

_REGISTERED: dict[str, str | Loader] = {}
"""Names added with :func:`register_pretrained`: name → callable(name) or "module:function"."""


def entry(name: str) -> CatalogEntry:
    """The shipped model ``name``; :class:`UnknownModel` listing the shipped names otherwise."""
    if not isinstance(name, str) or name not in SHIPPED:
        raise UnknownModel(f"unknown shipped model {name!r}; shipped: {', '.join(SHIPPED)}")
    return SHIPPED[name]


def shipped_names(kind: str | None = None, *, driven: bool | None = False) -> tuple[str, ...]:
    """Shipped names, all of them or those of one ``kind``: by default those of the planned
    curve (the paper's), with ``driven=True`` the driven twins, with ``driven=None`` both."""
    return tuple(
        n
        for n, e in SHIPPED.items()
        if (kind is None or e.kind == kind) and (driven is None or e.driven == driven)
    )


def available_pretrained() -> list[str]:
    """Names :func:`load_pretrained` accepts: the shipped models, then registered ones."""
    return [*SHIPPED, *(n for n in _REGISTERED if n not in SHIPPED)]


def register_pretrained(name: str, loader: str | Loader, *, replace: bool = False) -> None:
    """Make ``load_pretrained(name)`` call ``loader(name)`` (a callable, or a
    ``"module:function"`` string imported on first use)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if not (callable(loader) or (isinstance(loader, str) and ":" in loader)):
        raise ValueError(f"loader must be callable or 'module:function', got {loader!r}")
    if (name in _REGISTERED or name in SHIPPED) and not replace:
        raise ValueError(f"pretrained name {name!r} is registered already (pass replace=True)")
    _REGISTERED[name] = loader


def unregister_pretrained(name: str) -> None:
    """Forget a name added with :func:`register_pretrained` (shipped names stay)."""
    _REGISTERED.pop(name, None)


def _import(spec: str) -> Any:
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr)


def load_pretrained(name: str) -> Policy:
    """Load a shipped (or registered) model by name; see :data:`SHIPPED`.

    Raises :class:`UnknownModel` for a name neither shipped nor registered, and
    :class:`ModelNotInstalled` for a shipped model absent from this install.
    """
    loader = _REGISTERED.get(name) if isinstance(name, str) else None
    if loader is not None:
        return (_import(loader) if isinstance(loader, str) else loader)(name)
    if not isinstance(name, str) or name not in SHIPPED:
        raise UnknownModel(
            f"unknown pretrained model {name!r}; available: {', '.join(available_pretrained())}"
        )
    e = SHIPPED[name]
    if not e.path.is_dir():
        raise ModelNotInstalled(
            f"pretrained model {name!r} is not installed at {str(e.path)!r}; reproduce it with "
            f"`{e.reproduce}`"
        )
    model = load(e.path)
    if e.kind != "sb3":
        _check_labels(e, getattr(model, "metadata", {}))
    return model


def _check_labels(e: CatalogEntry, metadata: Any) -> None:
    """Refuse a shipped planner whose artifact was labelled otherwise than its entry says (a
    ``-driven`` directory overwritten by a planned-curve model, or one for another vehicle)."""
    source = metadata.get("source") if isinstance(metadata, dict) else None
    tracking = source.get("tracking") if isinstance(source, dict) else None
    recorded: tuple[Any, Any] = ("none", 0.0)
    if tracking is not None:
        recorded = (tracking.get("model"), (tracking.get("controller") or {}).get("actuator_lag"))
    if recorded != (e.tracking, e.actuator_lag):
        raise ValueError(
            f"pretrained model {e.name!r} at {str(e.path)!r} was trained for tracking "
            f"{recorded[0]!r} with a {recorded[1]} s steering lag, not {e.tracking!r} with "
            f"{e.actuator_lag:g} s as the catalog says; reproduce it with `{e.reproduce}`"
        )


_ARTIFACT_FILES = ("planner.json", "agent.json", "policy.safetensors", "model.zip")
"""Files that name their artifact directory when given instead of it."""

_ZIP_IMPORT = (
    "an SB3 .zip is pickle and is never loaded implicitly (unpickling runs code from the file); "
    "if you trust it, convert it into an artifact directory with "
    "planner.agents.import_sb3_zip_executing_its_code"
)


def _artifact_dir(path: str | os.PathLike[str]) -> Path:
    """The directory ``path`` names: itself, or the directory of one of its artifact files."""
    p = Path(path)
    return p.parent if p.is_file() and p.name in _ARTIFACT_FILES else p


def load(path: str | os.PathLike[str]) -> Policy:
    """Load the artifact at ``path``: a directory written by ``planner.save`` / ``lc-planner
    train`` (``planner.json``) or by ``lc-planner train-agent`` (``agent.json``), or its
    ``planner.json``, ``agent.json`` or ``policy.safetensors``. Nothing is unpickled: an agent
    directory of format version 1 (SB3's ``model.zip``) and a ``.zip`` file are refused with a
    ``ValueError`` that names the explicit import."""
    p = _artifact_dir(path)
    if not p.exists():
        raise ValueError(f"path: no planner artifact at {str(p)!r}")
    if not p.is_dir():
        if p.suffix.lower() == ".zip":
            raise ValueError(f"{str(p)!r} is not a planner artifact directory: {_ZIP_IMPORT}")
        raise ValueError(f"{str(p)!r} is not a planner artifact directory")
    if (p / "planner.json").is_file():
        return load_planner(p)
    if (p / "agent.json").is_file():
        return _import(_AGENT_LOADER)(p)  # the checked safetensors + JSON loader
    if (p / "model.zip").exists():
        raise ValueError(
            f"{str(p)!r} is not a planner artifact (no planner.json or agent.json), it holds a "
            f"model.zip: {_ZIP_IMPORT}"
        )
    raise ValueError(
        f"{str(p)!r} is not a planner artifact: planner.json is missing (nor is it an agent: "
        "agent.json is missing)"
    )


_PLANNER_KINDS = ("gated", "single")
_KIND_WORDS = {
    "gated": "a gated planner",
    "single": "a single-head planner",
    "sb3": "an SB3 agent",
    "planner": "an MLP planner",  # planner.json, kind not read yet
}


def _kind_words(kinds: Collection[str]) -> str:
    if set(kinds) == set(_PLANNER_KINDS):
        return "an MLP planner"
    return " or ".join(_KIND_WORDS[k] for k in KINDS if k in kinds) or "any model"


def _kind_of(model: Any) -> str | None:
    """The :data:`KINDS` entry of a loaded model (None for an object of a registered loader
    that is neither a planner nor one of :mod:`planner.agents`' classes)."""
    if isinstance(model, GatedPlanner):
        return "gated"
    if isinstance(model, SingleHeadPlanner):
        return "single"
    # planner.agents' SAC / TD3 / PPO say they belong to the public package (not imported here:
    # a lower layer knows the agents by that name only).
    return "sb3" if getattr(type(model), "__module__", None) == "planner.agents" else None


def _refuse_kind(argument: str, spec: Any, kind: str | None, kinds: Collection[str]) -> None:
    if kind is not None and kind not in kinds:
        raise ValueError(
            f"{argument}: {str(spec)!r} is {_KIND_WORDS[kind]}, not {_kind_words(kinds)}"
        )


def resolve(
    spec: Any,
    argument: str = "model",
    *,
    kinds: Collection[str] = KINDS,
    also: Sequence[str] = (),
    other: Sequence[str] = (),
) -> Policy:
    """The model ``spec`` names, loaded: the one resolver of every option that names a model.

    ``spec`` is, in this order:

    1. a model already loaded (a :class:`Policy`): returned as it is;
    2. a shipped or registered name (:func:`available_pretrained`): :func:`load_pretrained`;
    3. an artifact directory, or its ``planner.json``, ``agent.json`` or
       ``policy.safetensors``: :func:`load` (a planner, numpy only; an SB3 agent through the
       checked safetensors + JSON loader of :mod:`planner.agents.artifact`, never SB3's
       pickled ``model.zip``). A name wins over a directory of the same name: write
       ``./planner-pcomf`` for the directory.

    Args:
        spec: the name, path or model.
        argument: the option or parameter named in error messages (``"--model"``).
        kinds: the :data:`KINDS` accepted; a model of another kind is refused, before it is
            loaded when its catalog entry or its artifact's JSON file tells (so refusing an
            SB3 agent imports no torch).
        also: other names the option takes (``"oracle"``), listed in the unknown-name error.
        other: other forms the option takes, for that error (``"module:attribute"``).

    Raises:
        UnknownModel: ``spec`` is neither a known name nor an existing path.
        ModelNotInstalled: a shipped model whose directory is absent from this install.
        UnsupportedFormatVersion: an artifact of a format version this code does not read.
        ValueError: a path that holds no artifact (an SB3 ``.zip`` among them), an artifact that
            fails its checks, a model of a kind not in ``kinds``, or a ``spec`` of another type.
    """
    if not kinds or not set(kinds) <= set(KINDS):
        raise ValueError(f"kinds must name some of {KINDS}, got {kinds!r}")
    if not isinstance(spec, (str, os.PathLike)):
        if isinstance(spec, Policy):
            _refuse_kind(argument, getattr(spec, "name", spec), _kind_of(spec), kinds)
            return spec
        noun = "planner" if set(kinds) <= set(_PLANNER_KINDS) else "model"
        raise ValueError(
            f"{argument} must be a {noun} name, a path or a {noun}, got {type(spec).__name__}"
        )
    if isinstance(spec, str) and spec in available_pretrained():
        if spec in SHIPPED:  # said before the model (torch, for an agent) is loaded
            _refuse_kind(argument, spec, SHIPPED[spec].kind, kinds)
        model = _naming(argument, load_pretrained, spec)
    elif str(spec) and Path(spec).exists():
        p = _artifact_dir(spec)
        if (p / "agent.json").is_file() and not (p / "planner.json").is_file():
            _refuse_kind(argument, spec, "sb3", kinds)
        elif (p / "planner.json").is_file() and not set(kinds) & set(_PLANNER_KINDS):
            _refuse_kind(argument, spec, "planner", kinds)
        model = _naming(argument, load, spec)
    else:
        raise _unknown(argument, str(spec), kinds, also, other)
    _refuse_kind(argument, spec, _kind_of(model), kinds)
    return model


def _naming(argument: str, loader: Callable[[Any], Policy], spec: Any) -> Policy:
    """``loader(spec)``, its plain ``ValueError`` (an artifact that fails a check, a path that
    holds none) and :class:`UnsupportedFormatVersion` prefixed with ``argument``; the lookup
    errors, which the callers tell apart by type, unchanged."""
    try:
        return loader(spec)
    except UnsupportedFormatVersion as exc:
        raise UnsupportedFormatVersion(f"{argument}: {exc}", exc.found) from None
    except ValueError as exc:
        if type(exc) is not ValueError or str(exc).startswith(f"{argument}:"):
            raise
        raise ValueError(f"{argument}: {exc}") from None


def _unknown(
    argument: str, spec: str, kinds: Collection[str], also: Sequence[str], other: Sequence[str]
) -> UnknownModel:
    """The error for a ``spec`` that is neither a name nor an existing path: a path is told so
    (no list of names), a name gets the names the option takes."""
    if os.sep in spec or "/" in spec or spec.startswith((".", "~")):
        return UnknownModel(f"{argument}: no artifact directory at {spec!r} (no such path)")
    shipped = [n for n in available_pretrained() if n not in SHIPPED or SHIPPED[n].kind in kinds]
    if set(kinds) <= set(_PLANNER_KINDS) and not also and not other:
        return UnknownModel(
            f"{argument}: {spec!r} is neither a shipped planner ({', '.join(shipped)}) nor a "
            "planner directory"
        )
    alternatives = [f"a policy name ({', '.join([*also, *shipped])})", "an artifact directory"]
    alternatives += other
    return UnknownModel(
        f"{argument}: {spec!r} is not {', '.join(alternatives[:-1])} or {alternatives[-1]}"
    )


def served_profile(model: Any, name: str | None = None) -> str | None:
    """The profile a model serves (its reward and regret are measured against that profile):
    the catalog's for a shipped ``name``, else what its artifact records (an agent's
    ``profile``, a planner's data ``source``), else None (a planner personalised from a
    driver's records serves that driver, no named profile)."""
    if name is not None and name in SHIPPED:
        return SHIPPED[name].profile
    recorded = getattr(model, "lc_profile", None)  # an agent: agent.json's profile
    if recorded is None:
        metadata = getattr(model, "metadata", None)
        source = metadata.get("source") if isinstance(metadata, dict) else None
        recorded = source.get("profile") if isinstance(source, dict) else None
    return recorded if isinstance(recorded, str) and recorded in PROFILES else None


def resolve_planner(spec: Any, what: str = "base") -> GatedPlanner | SingleHeadPlanner:
    """An MLP planner from a planner object, a shipped or registered name, or a directory:
    :func:`resolve` restricted to the planners.

    Raises ``ValueError`` naming ``what`` when ``spec`` is none of these, or is an SB3 agent.
    """
    model = resolve(spec, what, kinds=_PLANNER_KINDS)
    if not isinstance(model, (GatedPlanner, SingleHeadPlanner)):  # a registered loader's object
        raise ValueError(f"{what}: {str(spec)!r} is not an MLP planner")
    return model
