"""The head-gated switch at plan time (paper §III.D, eqs. 20, 23 and 24), evaluated with numpy.

- Features u = [V_s (m/s), width = S_x,max − S_x,min (m)] (eq. 20): :func:`gate_features`.
- :class:`LogisticGate` holds the fitted error-winner logistic regression and evaluates P_P(u)
  (eq. 23); the planner uses the P head where P_P(u) > τ (eq. 24).

Fitting the gate and choosing τ (eqs. 21, 22 and 25, with scikit-learn) is training code:
:mod:`planner.training.gate`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.validation import as_float_array

__all__ = ["LogisticGate", "gate_features"]


def gate_features(X: np.ndarray) -> np.ndarray:
    """u = [V_s, S_x,max − S_x,min] (eq. 20), shape (N, 2), from X = [speed, sx_min, sx_max]."""
    X = np.asarray(X, dtype=np.float64)
    return np.column_stack([X[:, 0], X[:, 2] - X[:, 1]])


@dataclass(frozen=True, eq=False)
class LogisticGate:
    """P_P(u) = σ(coef_ · (u − mean_) / scale_ + intercept_), or a constant when degenerate.

    Attributes:
        mean_, scale_: (2,) standardisation of u = [speed m/s, width m].
        coef_: (2,) weights on the standardised features; intercept_: the bias.
        constant_: the fixed probability of a degenerate gate (one class only), else None.
    """

    mean_: np.ndarray
    scale_: np.ndarray
    coef_: np.ndarray
    intercept_: float
    constant_: float | None = None

    def __post_init__(self) -> None:
        for name in ("mean_", "scale_", "coef_"):
            arr = as_float_array(name, getattr(self, name))
            if arr.shape != (2,):
                raise ValueError(f"{name} must have shape (2,), got {arr.shape}")
            object.__setattr__(self, name, arr)
        if (self.scale_ <= 0).any():
            raise ValueError(f"scale_ must be > 0, got {self.scale_.tolist()!r}")
        object.__setattr__(self, "intercept_", float(as_float_array("intercept_", self.intercept_)))
        if self.constant_ is not None and not 0.0 <= float(self.constant_) <= 1.0:
            raise ValueError(f"constant_ must be in [0, 1] or None, got {self.constant_!r}")

    @property
    def degenerate(self) -> bool:
        """Whether the gate is a constant (every fitting row had the same winner)."""
        return self.constant_ is not None

    def probability(self, u: np.ndarray) -> np.ndarray:
        """P_P for u of shape (N, 2) = [speed m/s, width m]; shape (N,)."""
        u = np.asarray(u, dtype=np.float64)
        if self.constant_ is not None:
            return np.full(u.shape[0], float(self.constant_))
        logit = ((u - self.mean_) / self.scale_) @ self.coef_ + self.intercept_
        # σ written to avoid overflow in exp for large |logit|.
        e = np.exp(-np.abs(logit))
        return np.where(logit >= 0, 1.0 / (1.0 + e), e / (1.0 + e))

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean_.tolist(),
            "scale": self.scale_.tolist(),
            "coef": self.coef_.tolist(),
            "intercept": self.intercept_,
            "constant": self.constant_,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LogisticGate:
        return cls(
            np.asarray(d["mean"], dtype=np.float64),
            np.asarray(d["scale"], dtype=np.float64),
            np.asarray(d["coef"], dtype=np.float64),
            float(d["intercept"]),
            None if d.get("constant") is None else float(d["constant"]),
        )
