"""Standard JSON out of the objects the package records (numpy values, tuples, NaN)."""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from planner.io.atomic import atomic_write_text

__all__ = ["jsonable", "dumps", "write_json"]


def jsonable(obj: Any) -> Any:
    """``obj`` as standard JSON values: numpy scalars and arrays converted, tuples and sets as
    lists, and NaN/inf (e.g. the unknown ``a_lim`` of recorded data) as ``null``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def dumps(obj: Any, indent: int = 1) -> str:
    """Strict JSON text of :func:`jsonable` ``(obj)``, with a final newline."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False) + "\n"


def write_json(obj: Any, path: str | os.PathLike[str], indent: int = 1) -> None:
    """Write :func:`dumps` ``(obj)`` to ``path`` atomically."""
    atomic_write_text(path, dumps(obj, indent))
