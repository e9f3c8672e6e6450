"""The P heads a gated planner can carry, and the speed law of the ``physics`` head (numpy).

Every P head maps an input X = [V_s (m/s), S_x,min (m), S_x,max (m)] to S_x (m) before the
planner's clamp into [S_x,min, S_x,max]:

- ``linear`` (the paper, eq. 16): ŷ_P = w_Pᵀ h_K + b_P on the frozen backbone's features h_K,
  mapped back by the P domain's Yeo–Johnson inverse (eq. 19).
- ``hidden``: one hidden ReLU layer of its own between h_K and ŷ_P.
- ``residual``: an MLP on [h_K, x̃] (x̃ the robustly scaled input of eq. 13) that predicts a
  correction to the clamped B output in the P domain's transformed scale,
  ŷ_P = T_P(clip(Ŝ_B, S_x,min, S_x,max)) + r(h_K, x̃). Starting from the B head's answer, it
  only has to learn how the other profile differs, which a linear head on h_K cannot express
  (docs/planner.md, "P heads").
- ``physics``: no network. S_x = V_s · exp θ(ℓ) with θ a polynomial in ℓ = (ln V_s − c)/s
  (:class:`SpeedLaw`). Under constant speed the optimum of a limit a is S_x* = V_s·√(6 S_y/a),
  so θ is the driver's effective limit as a function of speed; degree 1 is a power law
  a ∝ V_s^k. Fitted to a driver's records (:mod:`planner.training.physics`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lc_env.bounds import LANE_WIDTH, SPEED
from lc_env.validation import as_float_array
from planner.io.checked import json_number, json_numbers

__all__ = ["P_HEAD_KINDS", "NETWORK_HEADS", "SpeedLaw"]

P_HEAD_KINDS = ("linear", "hidden", "residual", "physics")
"""The kinds of P head (see the module notes)."""

NETWORK_HEADS = ("linear", "hidden", "residual")
"""The P heads that are networks (stored as ``head_p.*`` tensors)."""


def _scalar(name: str, value: Any) -> float:
    arr = as_float_array(name, value)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a number, got shape {arr.shape}")
    return float(arr)


@dataclass(frozen=True, eq=False)
class SpeedLaw:
    """S_x = V_s · exp(θ(ℓ)), ℓ = (ln V_s − center_) / scale_, θ(ℓ) = Σ_k coef_[k] ℓ^k.

    Attributes:
        coef_: (degree + 1,) polynomial coefficients, constant term first (θ is dimensionless;
            exp θ is a time in s).
        center_, scale_: standardisation of ln V_s (V_s in m/s); scale_ > 0.
    """

    coef_: np.ndarray
    center_: float
    scale_: float

    def __post_init__(self) -> None:
        coef = as_float_array("coef_", self.coef_)
        if coef.ndim != 1 or coef.size < 1:
            raise ValueError(f"coef_ must be a non-empty vector, got shape {coef.shape}")
        object.__setattr__(self, "coef_", coef)
        object.__setattr__(self, "center_", _scalar("center_", self.center_))
        scale = _scalar("scale_", self.scale_)
        if scale <= 0:
            raise ValueError(f"scale_ must be > 0, got {scale!r}")
        object.__setattr__(self, "scale_", scale)

    @property
    def degree(self) -> int:
        return int(self.coef_.size - 1)

    def theta(self, speed: Any) -> np.ndarray:
        """θ at ``speed`` (m/s, array): ln(S_x / V_s), i.e. the log of the lane-change time in s."""
        ell = (np.log(SPEED.check("speed", speed)) - self.center_) / self.scale_
        return np.polynomial.polynomial.polyval(ell, self.coef_)

    def sx(self, speed: Any) -> np.ndarray:
        """The law's S_x (m) at ``speed`` (m/s), before any clamping."""
        speed = SPEED.check("speed", speed)
        return speed * np.exp(self.theta(speed))

    def accel_limit(self, speed: Any, sy: float = 3.5) -> np.ndarray:
        """The effective peak lateral-acceleration limit (m/s²) the law implies at ``speed``
        (m/s) for lateral displacement ``sy`` (m): a = 6 S_y V_s² / S_x² = 6 S_y e^(−2θ)."""
        LANE_WIDTH.check("sy", sy)
        return 6.0 * float(sy) * np.exp(-2.0 * self.theta(speed))

    def to_dict(self) -> dict[str, Any]:
        return {"coef": self.coef_.tolist(), "center": self.center_, "scale": self.scale_}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SpeedLaw:
        return cls(
            np.array(json_numbers("p_head.law.coef", d["coef"])),
            json_number("p_head.law.center", d["center"]),
            json_number("p_head.law.scale", d["scale"], positive=True),
        )
