"""Fitting the ``physics`` P head: a driver's speed law S_x = V_s · exp θ(ln V_s), censoring-aware.

Under constant speed the optimum of a lateral-acceleration limit a is S_x* = V_s·√(6 S_y / a)
(DESIGN.md), so a driver who keeps to a limit a(V_s) that varies smoothly with speed has
ln(S_x / V_s) = θ(V_s), a low-order function: a constant for one fixed limit, linear in ln V_s
for a power law a ∝ V_s^k. :class:`planner.inference.heads.SpeedLaw` holds θ as a polynomial of
degree d in ℓ = (ln V_s − mean) / std, the mean and standard deviation of the training speeds.

**Censoring.** A driver's planned S_x is the law clamped into the range, clip(V_s·e^θ,
S_x,min, S_x,max), and the records are noisy observations of that plan. A record on a bound of
its range therefore says less than the others: a driver who took S_x,max may have wanted any
longer lane change, one who took S_x,min any shorter one. The fit compares each record with the
*clamped* law, which makes such records one-sided (Tobit-style): a record at S_x,max costs
nothing while the law predicts ≥ S_x,max and the shortfall otherwise, one at S_x,min
symmetrically, and a record just inside a bound (the plan was the bound, the noise moved it)
is a small residual rather than a pull towards short lane changes. A first version that
compared the unclamped law with every record not exactly on a bound left 28–32 m RMSE residuals
on issue 8's driver (0.06 g, 2 m noise), whose records the clamped fit explains to the noise.

**Estimator.** The clamped law is flat in θ wherever it sits beyond a bound, so the fit starts
from the best constant θ on a grid of lane-change times (0.3 s to 60 s) and refines all
coefficients with ``scipy.optimize.least_squares`` (residuals in metres): first least squares,
then a Huber loss whose scale is 1.345 × the robust (MAD) standard deviation of the first fit's
residuals where its law lies strictly inside the range (the usual 95 %-efficiency choice), so a few
mislabelled records do not bend the law.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from lc_env.validation import as_float_array, require_int
from planner.inference.heads import SpeedLaw
from planner.inference.planners import validate_inputs

__all__ = ["BOUND_TOL", "PhysicsFit", "censoring", "fit_speed_law"]

BOUND_TOL = 0.01
"""A record within this distance (m) of S_x,min or S_x,max is treated as sitting on it."""


@dataclass(frozen=True)
class PhysicsFit:
    """How :func:`fit_speed_law` went (recorded in a planner's metadata as its stage 2).

    Attributes:
        rows: records fitted; upper, lower: how many sat on S_x,max / S_x,min (one-sided).
        degree: the polynomial degree of θ.
        huber_scale: the Huber loss scale of the second pass, m (None if it was not run).
        nfev: residual evaluations, both passes; cost: the final loss value.
        rmse: root mean squared residual of the clamped law against the records, m.
        seconds: wall time.
    """

    rows: int
    upper: int
    lower: int
    degree: int
    huber_scale: float | None
    nfev: int
    cost: float
    rmse: float
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"method": "least_squares", **asdict(self)}


def censoring(
    X: np.ndarray, y: np.ndarray, tol: float = BOUND_TOL
) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks (N,) of the records on S_x,max (``upper``) and on S_x,min (``lower``)."""
    upper = y >= X[:, 2] - tol
    lower = (y <= X[:, 1] + tol) & ~upper
    return upper, lower


def _residuals(
    coef: np.ndarray, V: np.ndarray, ell: np.ndarray, y: np.ndarray, lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:  # fmt: skip
    pred = V * np.exp(np.polynomial.polynomial.polyval(ell, coef))
    return np.clip(pred, lo, hi) - y


_GRID_TIMES = np.geomspace(0.3, 60.0, 400)
"""Lane-change times (s) of the constant-θ grid the fit starts from."""


def fit_speed_law(X: Any, y: Any, degree: int = 1) -> tuple[SpeedLaw, PhysicsFit]:
    """Fit S_x = V_s·exp θ(ℓ) to records X (N, 3) [speed m/s, sx_min m, sx_max m], y (N,) m.

    Needs at least ``degree + 1`` records (more than that for a meaningful fit; the callers ask
    for :data:`planner.training.limits.MIN_TRAIN_RECORDS`).
    """
    start = time.perf_counter()
    X = as_float_array("X", X)
    y = as_float_array("y", y)
    degree = require_int("degree", degree, minimum=0)
    if X.ndim != 2 or X.shape[1] != 3 or y.shape != (X.shape[0],):
        raise ValueError(f"need X (N, 3) and y (N,), got {X.shape} and {y.shape}")
    X = validate_inputs(X)  # speed > 0, 0 < sx_min < sx_max, each named
    if len(y) < degree + 1:
        raise ValueError(f"a degree-{degree} speed law needs >= {degree + 1} records, got {len(y)}")
    bad = np.flatnonzero(y <= 0)
    if bad.size:
        raise ValueError(f"y must be > 0, got {float(y[bad[0]])!r} at row {int(bad[0])}")
    V, lo, hi = X[:, 0], X[:, 1], X[:, 2]
    logv = np.log(V)
    center = float(logv.mean())
    spread = float(logv.std())
    scale = spread if spread > 1e-9 else 1.0
    ell = (logv - center) / scale
    upper, lower = censoring(X, y)
    # Best constant θ = ln T on the grid, then all coefficients from there.
    grid_cost = np.sum((np.clip(V * _GRID_TIMES[:, None], lo, hi) - y) ** 2, axis=1)
    coef0 = np.zeros(degree + 1)
    coef0[0] = np.log(_GRID_TIMES[int(np.argmin(grid_cost))])
    args = (V, ell, y, lo, hi)
    first = least_squares(_residuals, coef0, args=args, method="trf")
    nfev = int(first.nfev)
    result, huber_scale = first, None
    pred = V * np.exp(np.polynomial.polynomial.polyval(ell, first.x))
    inside = (pred > lo) & (pred < hi)
    r_inside = first.fun[inside]
    if r_inside.size > degree + 1:
        mad = 1.4826 * float(np.median(np.abs(r_inside - np.median(r_inside))))
        if mad > 1e-9:
            huber_scale = 1.345 * mad
            result = least_squares(
                _residuals, first.x, args=args, loss="huber", f_scale=huber_scale, method="trf"
            )
            nfev += int(result.nfev)
    law = SpeedLaw(result.x, center, scale)
    r = _residuals(result.x, *args)
    fit = PhysicsFit(
        rows=int(len(y)),
        upper=int(upper.sum()),
        lower=int(lower.sum()),
        degree=degree,
        huber_scale=huber_scale,
        nfev=nfev,
        cost=float(result.cost),
        rmse=float(np.sqrt(np.mean(r**2))),
        seconds=time.perf_counter() - start,
    )
    return law, fit
