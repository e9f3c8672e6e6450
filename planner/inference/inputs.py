"""The planners' inputs X = [V_s m/s, S_x,min m, S_x,max m], checked once for every plan-time path.

:func:`validate_inputs` words the error for anything that is not a finite, valid scenario;
:func:`validated_columns` gives the rows (3, N) that the prepared path of
:mod:`planner.inference.compiled` reads, checking the common, valid case in a few passes first.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_env.bounds import LENGTH, SPEED
from lc_env.validation import as_float_array, as_real_array, require_ordered_range

__all__ = ["validate_inputs", "validated_columns", "validated_scenario"]


def validate_inputs(X: Any) -> np.ndarray:
    """X as float64 (N, 3) [speed m/s, sx_min m, sx_max m]; a (3,) row becomes (1, 3).

    Raises ``ValueError`` naming the field for a dtype that is not real numbers, NaN/inf, a
    value outside its bound (:mod:`lc_env.bounds`: speed in [1, 100] m/s, sx_min and sx_max in
    [1, 10,000] m) or sx_min ≥ sx_max.
    """
    arr = as_real_array("X", X)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(
            f"X must have shape (3,) or (N, 3) = [speed, sx_min, sx_max], got {np.shape(X)}"
        )
    # Fast path for the common, valid case (this runs on every plan() call); the named checks
    # below only run to word the error.
    if (
        np.isfinite(arr).all()
        and ((arr[:, 0] >= SPEED.minimum) & (arr[:, 0] <= SPEED.maximum)).all()
        and ((arr[:, 1:] >= LENGTH.minimum) & (arr[:, 1:] <= LENGTH.maximum)).all()
        and (arr[:, 1] < arr[:, 2]).all()
    ):
        return arr
    for j, name in enumerate(("speed", "sx_min", "sx_max")):
        as_float_array(name, arr[:, j])
    SPEED.check("speed", arr[:, 0])
    LENGTH.check("sx_min", arr[:, 1])
    LENGTH.check("sx_max", arr[:, 2])
    require_ordered_range("sx_min", arr[:, 1], "sx_max", arr[:, 2])
    return arr


def validated_columns(X: Any) -> np.ndarray:
    """Planner inputs X (N, 3) or (3,) [V_s m/s, S_x,min m, S_x,max m] as contiguous float64
    rows (3, N) [V; lo; hi], the layout every plan-time step reads.

    The common, valid case is checked on the rows in a few passes (min and max of each row: a
    NaN or ±inf fails them); anything else goes to :func:`validate_inputs`, which words the
    error (or accepts)."""
    # float64, float32 or float16 only (not a masked array, not a long double that may overflow)
    arr = X if type(X) is np.ndarray and X.dtype.kind == "f" and X.dtype.itemsize <= 8 else None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == 3 and arr.shape[0] > 0:
        XT = np.ascontiguousarray(arr.T, dtype=np.float64)
        low, high = XT.min(axis=1), XT.max(axis=1)  # a NaN makes both NaN, failing the test
        if (
            SPEED.minimum <= low[0]
            and high[0] <= SPEED.maximum
            and LENGTH.minimum <= low[1]
            and high[2] <= LENGTH.maximum
            and (XT[1] < XT[2]).all()
        ):
            return XT
    return np.ascontiguousarray(validate_inputs(X).T)


def validated_scenario(speed: Any, sx_min: Any, sx_max: Any) -> tuple[float, float, float]:
    """One scenario's [V_s m/s, S_x,min m, S_x,max m] as floats, for ``plan``: each a single
    real number (:func:`lc_env.validation.as_real_array`: no bool, string, complex or masked
    value) in its bound (:mod:`lc_env.bounds`), and sx_min < sx_max; else a ``ValueError``
    naming the argument. An int too large for a float is named by its digit count."""
    row = []
    for name, value, bound in (("speed", speed, SPEED), ("sx_min", sx_min, LENGTH),
                               ("sx_max", sx_max, LENGTH)):  # fmt: skip
        if np.ndim(value) != 0:
            raise ValueError(
                f"{name} must be a single number, got shape {np.shape(value)}; "
                "use plan_batch for many scenarios"
            )
        if type(value) is int and not bound.minimum <= value <= bound.maximum:
            digits = str(abs(value))
            shown = value if len(digits) <= 20 else f"an integer of {len(digits)} digits"
            raise ValueError(f"{name} must be in {bound.text()}, got {shown}")
        row.append(bound.check_float(name, value))  # (as_real_array: no bool, str, masked...)
    require_ordered_range("sx_min", row[1], "sx_max", row[2])
    return row[0], row[1], row[2]
