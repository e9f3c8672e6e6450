"""Lazy package exports (PEP 562): a name loads its module on first use.

Lets a package list its public names without importing what they need (torch, SB3,
scikit-learn) until a caller uses one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["exports"]


def exports(
    package: str, table: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting ``table`` (name → the
    module that defines it, or ``"module:attribute"`` for a name defined under another one,
    or ``"package.name"`` itself for a subpackage reachable as an attribute: importing it runs
    its ``__init__`` only). Assign them at the package's top level."""
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name: str) -> Any:
        where = table.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attr = where.partition(":")
        imported = importlib.import_module(module)
        if module == f"{package}.{name}" and not attr:
            value: Any = imported  # the subpackage itself
        else:
            value = getattr(imported, attr or name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__, sorted(table)
