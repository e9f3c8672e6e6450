"""Optional dependencies: which extra of ``lc-planner`` brings each, and the error naming it.

The base install (``pip install lc-planner``) plans with the shipped planners and runs
``LaneChange-v0`` on synthetic traffic. Everything else comes with an extra
(``docs/architecture.md``, "Installing"); code that needs one imports it inside
:func:`requires`, so a missing extra is one line naming what to install::

    with requires("train", "planner training"):
        import torch

raises ``MissingExtra: planner training needs torch: pip install 'lc-planner[train]'`` when
torch is missing. The ``lc-planner`` command prints that line and exits with status 2.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = ["EXTRAS", "MissingExtra", "requires"]

EXTRAS: dict[str, tuple[str, ...]] = {
    "train": ("torch", "sklearn", "tqdm", "matplotlib", "PIL"),
    "agents": ("stable_baselines3", "torch", "tqdm", "rich"),
    "highway": ("highway_env", "pygame"),
    "figures": ("matplotlib", "PIL"),
    "study": ("tqdm", "matplotlib", "PIL"),
}
"""Extra → the top-level modules it makes importable (``pyproject.toml`` lists their
distributions; ``tests/test_layers.py`` holds the two equal)."""

DISTRIBUTIONS = {
    "sklearn": "scikit-learn",
    "stable_baselines3": "stable-baselines3",
    "highway_env": "highway-env",
    "pygame": "pygame-ce",
    "PIL": "pillow",
    "commonroad": "commonroad-io",
}
"""Module → the distribution that installs it, where the names differ."""


class MissingExtra(ModuleNotFoundError):
    """An optional dependency is not installed; the message names the extra that brings it."""

    def __init__(self, module: str, extra: str, what: str) -> None:
        dist = DISTRIBUTIONS.get(module, module)
        super().__init__(f"{what} needs {dist}: pip install 'lc-planner[{extra}]'", name=module)
        self.extra = extra


@contextlib.contextmanager
def requires(extra: str, what: str) -> Iterator[None]:
    """Import the block's modules, or raise :class:`MissingExtra` naming ``extra`` when one of
    the packages it brings is not installed (``what`` says what needs it). Anything else, such
    as a missing submodule of an installed package (another version) or a missing dependency
    of one, is raised unchanged."""
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; extras: {', '.join(EXTRAS)}")
    try:
        yield
    except MissingExtra:
        raise
    except ModuleNotFoundError as exc:
        if exc.name not in EXTRAS[extra]:
            raise
        raise MissingExtra(exc.name, extra, what) from None
