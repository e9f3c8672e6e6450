"""Import paths that moved in the package layout of version 0.1.

They keep working for this release: importing one warns (``DeprecationWarning``, naming the
new path) and gives a module whose names are looked up, in order, in the modules that hold them
now (so a plan-time name never drags in torch when an earlier module already has it). The
aliases are served by a meta-path finder, installed when :mod:`planner` is imported, so no stub
files clutter the package.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from typing import Any

__all__ = ["MOVED", "install"]

MOVED: dict[str, tuple[str, ...]] = {
    "planner.artifacts": ("planner.catalog", "planner.inference.artifact"),
    "planner.gate": ("planner.inference.gate", "planner.training.gate"),
    "planner.scaling": ("planner.inference.scaling",),
    "planner.model": ("planner.training.model",),
    "planner.figures": ("planner.plotting",),
    "planner.recordings": ("planner.personalization.recordings",),
    "planner.highd": ("planner.personalization.highd",),
    "planner.personalize": ("planner.personalization.options", "planner.personalization.workflow"),
    "planner.personalize_report": ("planner.personalization.report", "planner.io"),
    "planner.synthetic_recordings": ("planner.personalization.synthetic",),
    "planner.commands": ("planner.cli",),
}
"""Old module → the modules that hold its names now, searched in order. The warning names the
first. ``planner.commands.<name>`` is served by ``planner.cli.<name>``."""

_PACKAGES = {"planner.commands": "planner.cli"}
"""Old packages whose submodules moved with them."""


def save_planner(planner: Any, path: Any) -> None:
    """``planner.save(path)``: what ``planner.artifacts.save`` did."""
    planner.save(path)


def head_layer_names(p_hidden: int) -> list[str]:
    """Prefixes of the P head's linear layers: what ``planner.model.head_layer_names`` gave."""
    return ["head_p.0", "head_p.2"] if p_hidden > 0 else ["head_p.0"]


def _pretrained_table() -> dict[str, str]:
    from planner.catalog import available_pretrained

    return {name: "planner.catalog:load_pretrained" for name in available_pretrained()}


_EXTRA: dict[tuple[str, str], Any] = {
    # Names an old module had whose replacement is not a same-named attribute.
    ("planner.artifacts", "save"): ("planner._deprecated", "save_planner"),
    ("planner.artifacts", "load_shipped"): ("planner.catalog", "load_pretrained"),
    ("planner.artifacts", "PRETRAINED"): _pretrained_table,
    ("planner.model", "head_layer_names"): ("planner._deprecated", "head_layer_names"),
}
"""(old module, name) → ``(module, attribute)`` of its replacement, or a callable making it."""


class _Alias(types.ModuleType):
    def __init__(self, old: str, targets: tuple[str, ...]) -> None:
        super().__init__(old, f"Deprecated: moved to {', '.join(targets)}.")
        self._targets = targets
        if old in _PACKAGES:
            self.__path__: list[str] = []  # a package, so its old submodules import too

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        extra = _EXTRA.get((self.__name__, name))
        if callable(extra):
            return extra()
        if extra is not None:
            return getattr(importlib.import_module(extra[0]), extra[1])
        for target in self._targets:
            module = importlib.import_module(target)
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    @property
    def __all__(self) -> list[str]:  # what "from old import *" gives: every target's names
        names = {n for (old, n) in _EXTRA if old == self.__name__}
        for target in self._targets:
            names.update(getattr(importlib.import_module(target), "__all__", ()))
        return sorted(names)

    def __dir__(self) -> list[str]:
        return self.__all__


def _new_name(old: str) -> tuple[str, ...] | None:
    if old in MOVED:
        return MOVED[old]
    parent, _, leaf = old.rpartition(".")
    if parent in _PACKAGES:
        return (f"{_PACKAGES[parent]}.{leaf}",)
    return None


class _Loader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        targets = _new_name(spec.name)
        warnings.warn(
            f"{spec.name} is deprecated; import {targets[0]} instead",
            DeprecationWarning,
            stacklevel=2,
        )
        return _Alias(spec.name, targets)

    def exec_module(self, module: types.ModuleType) -> None:
        pass


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Any = None, target: Any = None):
        if _new_name(fullname) is None:
            return None
        # An old submodule whose new module does not exist is not found, as before.
        if fullname not in MOVED and importlib.util.find_spec(_new_name(fullname)[0]) is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Loader(), is_package=fullname in _PACKAGES)


def install() -> None:
    """Serve the old paths (idempotent)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
