"""Import paths that moved in the package layout of version 0.1.

They keep working for this release: importing one warns (``DeprecationWarning``, naming the
new path) and gives a module whose attributes are looked up in the new one. The aliases are
served by a meta-path finder, installed when :mod:`planner` is imported, so no stub files
clutter the package.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from typing import Any

__all__ = ["MOVED", "install"]

MOVED = {
    "planner.artifacts": "planner.catalog",
    "planner.gate": "planner.training.gate",
    "planner.scaling": "planner.inference.scaling",
    "planner.model": "planner.training.model",
    "planner.figures": "planner.plotting",
    "planner.recordings": "planner.personalization.recordings",
    "planner.highd": "planner.personalization.highd",
    "planner.personalize": "planner.personalization.workflow",
    "planner.personalize_report": "planner.personalization.report",
    "planner.synthetic_recordings": "planner.personalization.synthetic",
}
"""Old module → the module that holds its names now."""

_RENAMED = {
    # planner.artifacts had these; their replacements live elsewhere.
    ("planner.artifacts", "save"): ("planner._deprecated", "save_planner"),
    ("planner.artifacts", "load_shipped"): ("planner.catalog", "load_pretrained"),
}


def save_planner(planner: Any, path: Any) -> None:
    """``planner.save(path)``: what ``planner.artifacts.save`` did."""
    planner.save(path)


class _Alias(types.ModuleType):
    def __init__(self, old: str, new: str) -> None:
        super().__init__(old, f"Deprecated: moved to {new}.")
        self._new = new

    def __getattr__(self, name: str) -> Any:
        moved = _RENAMED.get((self.__name__, name))
        if moved is not None:
            module, attr = moved
            return getattr(importlib.import_module(module), attr)
        return getattr(importlib.import_module(self._new), name)

    def __dir__(self) -> list[str]:
        return dir(importlib.import_module(self._new))


class _Loader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = MOVED[spec.name]
        warnings.warn(
            f"{spec.name} is deprecated; import {new} instead", DeprecationWarning, stacklevel=2
        )
        return _Alias(spec.name, new)

    def exec_module(self, module: types.ModuleType) -> None:
        pass


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Any = None, target: Any = None):
        if fullname in MOVED:
            return importlib.machinery.ModuleSpec(fullname, _Loader())
        return None


def install() -> None:
    """Serve the old paths (idempotent)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
