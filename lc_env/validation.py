"""Input checks shared by every public function of ``lc_env`` and ``planner``.

Each check raises ``ValueError`` naming the argument and the offending value, so a user's
mistake never surfaces as a NaN, a bare ``assert`` or a traceback from deep inside numpy.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

import numpy as np

_C = TypeVar("_C")

__all__ = [
    "REAL_SCALAR_TYPES",
    "as_real_array",
    "as_float_array",
    "as_float_vector",
    "require_positive",
    "require_ordered_range",
    "require_int",
    "require_float",
    "require_choice",
    "require_bool",
    "as_config",
    "config_fields",
    "config_to_dict",
]


def _first_bad(arr: np.ndarray, bad: np.ndarray) -> str:
    idx = np.argwhere(bad)[0]
    value = (arr[tuple(idx)] if arr.ndim else arr[()]).item()
    where = "" if arr.ndim == 0 else f" at index {tuple(int(i) for i in idx)}"
    return f"{value!r}{where}"


def as_real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array, from real floating or integer data only.

    Booleans, dates, durations, strings, objects and masked arrays with masked entries (whose
    hidden values would be used) are refused by their dtype, before any conversion parses or
    guesses: numpy would read ``"25"`` as 25.0 and a ``timedelta64`` as its count of ticks.
    A Python int too large for a float (``10**400``) is refused too. NaN and inf pass (see
    :func:`as_float_array`)."""
    if isinstance(value, np.ma.MaskedArray):
        if np.ma.is_masked(value):
            raise ValueError(
                f"{name} must not have masked entries (their hidden values would be used); "
                "fill or drop them first"
            )
        value = value.data
    if not isinstance(value, (np.ndarray, np.generic, float, int)):
        _refuse_odd_elements(name, value)  # a list holding True, a masked value, a string...
    try:  # numpy's reading of the value's type, without converting yet
        dtype = (
            value.dtype if isinstance(value, (np.ndarray, np.generic)) else np.asarray(value).dtype
        )
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be numeric, got {_short(value)}") from None
    if isinstance(value, bool) or dtype.kind not in "fiu":
        what = _element_types(value) if dtype.kind == "O" else f"dtype {dtype}"
        raise ValueError(
            f"{name} must hold real numbers (a float or integer dtype), got {what}: {_short(value)}"
        )
    try:
        if dtype.itemsize <= 8:  # float64 or narrower, or an integer: exact or rounded, finite
            return np.asarray(value, dtype=np.float64)
        with np.errstate(over="raise"):  # a long double beyond float64's range
            return np.asarray(value, dtype=np.float64)
    except FloatingPointError:
        raise ValueError(f"{name} holds values beyond float64's range: {_short(value)}") from None
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be numeric, got {_short(value)}") from None


_REAL_TYPES = (float, int, np.floating, np.integer)

REAL_SCALAR_TYPES = frozenset(
    {float, int, np.float64, np.float32, np.float16}
    | {np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64}
)
"""The scalar types a fast path may take as they are (``type(x) in REAL_SCALAR_TYPES``: no bool,
no long double); anything else goes through :func:`as_real_array`."""


def _refuse_odd_elements(name: str, value: object) -> None:
    """Refuse a (nested) sequence holding anything but real numbers: numpy would read ``True``
    as 1.0 and a masked value as its hidden one, with no trace left in the dtype."""
    if isinstance(value, (list, tuple)) and any(
        isinstance(row, np.ma.MaskedArray) and np.ma.is_masked(row) for row in value
    ):
        raise ValueError(f"{name} must not have masked entries (their hidden values would be used)")
    try:
        flat = np.asarray(value, dtype=object).ravel()
    except (TypeError, ValueError):
        return  # ragged or odd: numpy's own reading words the error
    odd = {t for t in set(map(type, flat)) if t is bool or not issubclass(t, _REAL_TYPES)}
    if odd:
        names = ", ".join(sorted(t.__name__ for t in odd))
        raise ValueError(
            f"{name} must hold real numbers, got elements of type {names}: {_short(value)}"
        )


def _element_types(value: object) -> str:
    """The types in an object array, for the message (``"elements of type Fraction"``)."""
    try:
        types = {type(x).__name__ for x in np.asarray(value, dtype=object).ravel()}
    except (TypeError, ValueError):
        types = set()
    if not types:
        return "dtype object"
    if types == {"int"}:
        return "an integer too large for a float"
    return f"elements of type {', '.join(sorted(types))}"


def _short(value: object) -> str:
    """``repr(value)``, cut to 80 characters (an array of a million strings is one line)."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def as_float_array(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a float64 array of real numbers (:func:`as_real_array`), refusing
    NaN and inf entries."""
    arr = as_real_array(name, value)
    finite = np.isfinite(arr)
    if not finite.all():
        raise ValueError(f"{name} must be finite, got {_first_bad(arr, ~finite)}")
    return arr


def as_float_vector(name: str, value: object, n: int | None = None) -> np.ndarray:
    """:func:`as_float_array`, refusing anything but a 1-D array (of length ``n`` if given)."""
    arr = as_float_array(name, value)
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        want = f"({n},)" if n is not None else "1-D"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr


def require_positive(name: str, value: object) -> np.ndarray:
    """Finite and strictly positive."""
    arr = as_float_array(name, value)
    bad = arr <= 0
    if bad.any():
        raise ValueError(f"{name} must be > 0, got {_first_bad(arr, bad)}")
    return arr


def require_ordered_range(
    lo_name: str, lo: object, hi_name: str, hi: object
) -> tuple[np.ndarray, np.ndarray]:
    """Finite ``lo < hi`` elementwise (after broadcasting)."""
    lo_arr = as_float_array(lo_name, lo)
    hi_arr = as_float_array(hi_name, hi)
    try:
        lo_b, hi_b = np.broadcast_arrays(lo_arr, hi_arr)
    except ValueError:
        raise ValueError(
            f"{lo_name} and {hi_name} have incompatible shapes {lo_arr.shape} and {hi_arr.shape}"
        ) from None
    bad = lo_b >= hi_b
    if bad.any():
        idx = np.argwhere(bad)[0]
        at = "" if lo_b.ndim == 0 else f" at index {tuple(int(i) for i in idx)}"
        raise ValueError(
            f"{lo_name} must be < {hi_name}, got {lo_name}={lo_b[tuple(idx)].item()!r}, "
            f"{hi_name}={hi_b[tuple(idx)].item()!r}{at}"
        )
    return lo_arr, hi_arr


def require_int(
    name: str, value: object, minimum: int | None = None, maximum: int | None = None
) -> int:
    """A whole number (Python or numpy integer; ``bool`` is refused) in [minimum, maximum].

    Returns it as a Python ``int``. The message says what was expected, e.g.
    ``"n must be an integer >= 1, got 0"``.
    """
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        if (minimum is None or value >= minimum) and (maximum is None or value <= maximum):
            return int(value)
    if minimum is not None and maximum is not None:
        want = f"an integer in [{minimum}, {maximum}]"
    elif minimum is not None:
        want = f"an integer >= {minimum}"
    elif maximum is not None:
        want = f"an integer <= {maximum}"
    else:
        want = "an integer"
    raise ValueError(f"{name} must be {want}, got {value!r}")


def require_float(
    name: str,
    value: object,
    minimum: float | None = None,
    maximum: float | None = None,
    *,
    strict: bool = False,
) -> float:
    """A finite real number (Python or numpy; ``bool`` and strings are refused) with
    ``minimum <= value <= maximum`` (``<`` at the minimum when ``strict``). Returns a float.

    The message says what was expected, e.g. ``"lr_head must be a finite number > 0, got 0.0"``.
    """
    if (
        isinstance(value, (int, float, np.integer, np.floating))
        and not isinstance(value, (bool, np.bool_))
        and math.isfinite(value)
    ):
        above = minimum is None or (value > minimum if strict else value >= minimum)
        if above and (maximum is None or value <= maximum):
            return float(value)
    bounds = []
    if minimum is not None:
        bounds.append(f"{'>' if strict else '>='} {minimum:g}")
    if maximum is not None:
        bounds.append(f"<= {maximum:g}")
    want = "a finite number" + (" " + " and ".join(bounds) if bounds else "")
    raise ValueError(f"{name} must be {want}, got {value!r}")


def require_choice(name: str, value: object, valid: Iterable[str]) -> str:
    """One of the strings ``valid``; the message lists them."""
    valid = tuple(valid)
    if not isinstance(value, str) or value not in valid:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, valid))}, got {value!r}")
    return value


def require_bool(name: str, value: object) -> bool:
    """A Python or numpy bool (``0``/``1`` and strings are refused: they hide typos)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def config_fields(cls: type) -> tuple[str, ...]:
    """The constructor fields of the config dataclass ``cls``, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.init)


def as_config(name: str, value: object, cls: type[_C]) -> _C:
    """``value`` as a ``cls`` config: an instance as is, None as ``cls()``, or a mapping of its
    fields (as JSON specs, YAML files and RL Zoo's ``env_kwargs`` give them), each validated by
    ``cls`` itself. Unknown keys are refused with the list of valid ones, since a misspelt key
    would otherwise be a default silently kept."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        valid = config_fields(cls)
        unknown = [k for k in value if k not in valid]
        if unknown:
            raise ValueError(
                f"{name}: unknown key(s) {', '.join(map(repr, unknown))} for {cls.__name__}; "
                f"valid: {', '.join(valid)}"
            )
        try:
            return cls(**value)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
    raise ValueError(f"{name} must be a {cls.__name__} or a mapping of its fields, got {value!r}")


def config_to_dict(config: Any) -> dict[str, Any]:
    """A config dataclass as a JSON-ready dict of its constructor fields (tuples → lists, a
    nested config → its own dict)."""
    out = {}
    for key in config_fields(type(config)):
        value = getattr(config, key)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            value = config_to_dict(value)
        out[key] = list(value) if isinstance(value, tuple) else value
    return out
