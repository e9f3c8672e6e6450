"""Fitting the head-gated statistical switch of paper §III.D (eqs. 21, 22 and 25).

- Features u = [V_s (m/s), width = S_x,max − S_x,min (m)] (eq. 20).
- On validation data of both domains, each row against its own domain's labels, the squared
  errors e_B, e_P of the two heads (eq. 21) give the error-winner label z = 1[e_P < e_B] (eq. 22).
- A logistic regression (scikit-learn's ``LogisticRegression``, on u standardised by the
  validation rows' mean and standard deviation so that its L2 penalty does not depend on units)
  fitted on (u, z) gives P_P(u) (eq. 23). It is evaluated with numpy at plan time.
- The P head is used where P_P(u) > τ (eq. 24). τ is the grid value (0.20 to 0.80 in steps of
  0.02) minimising J(τ) = r_P(τ) + ϖ max(0, r_B(τ) − r_B^S1 − Δ), ϖ = 0.8, Δ = 12 m (eq. 25),
  where r_P, r_B are the gated planner's RMSE on the personalised and baseline validation sets
  and r_B^S1 is the stage-1 (B head alone) RMSE on the baseline validation set. When several τ
  reach the minimum (the validation rows cannot tell them apart) the largest is taken: it sends
  the fewest unseen inputs to the P head, the conservative choice.

Degenerate labels: a logistic regression needs both classes in z. If every validation row has
the same winner the gate becomes the constant P_P = 1 (P always wins) or 0 (B always wins), and
is flagged ``degenerate``; τ is still chosen by J (which then cannot change with τ). Fitting
needs at least :data:`MIN_GATE_RECORDS` validation rows of each domain.

The fitted gate is a :class:`planner.inference.gate.LogisticGate`, evaluated with numpy at plan
time; this module (scikit-learn) is training code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from sklearn.linear_model import LogisticRegression

from lc_env.validation import as_float_array, require_int
from planner.inference.gate import LogisticGate, gate_features
from planner.training.limits import MIN_GATE_RECORDS

__all__ = [
    "GateConfig",
    "GateFit",
    "MIN_GATE_RECORDS",
    "fit_logistic_gate",
    "tau_grid",
    "fit_gate",
]


@dataclass(frozen=True)
class GateConfig:
    """Settings of the gate and of the τ search (paper §IV.A defaults).

    Attributes:
        tau_min, tau_max, tau_step: the τ grid (inclusive), probabilities.
        varpi: ϖ > 0, weight of the baseline-protection term of J.
        delta: Δ ≥ 0, tolerated rise of the baseline validation RMSE, m.
        C: inverse L2 regularisation strength of the logistic regression (> 0).
        class_weight: ``None`` or ``"balanced"`` (scikit-learn's meaning).
        max_iter: iteration cap of the lbfgs solver.
    """

    tau_min: float = 0.20
    tau_max: float = 0.80
    tau_step: float = 0.02
    varpi: float = 0.8
    delta: float = 12.0
    C: float = 1.0
    class_weight: str | None = None
    max_iter: int = 1000

    def __post_init__(self) -> None:
        for name in ("tau_min", "tau_max", "tau_step", "varpi", "delta", "C"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if not 0.0 <= self.tau_min <= self.tau_max <= 1.0:
            raise ValueError(
                f"need 0 <= tau_min <= tau_max <= 1, got tau_min={self.tau_min!r}, "
                f"tau_max={self.tau_max!r}"
            )
        if self.tau_step <= 0:
            raise ValueError(f"tau_step must be > 0, got {self.tau_step!r}")
        if self.varpi <= 0:
            raise ValueError(f"varpi must be > 0, got {self.varpi!r}")
        if self.delta < 0:
            raise ValueError(f"delta must be >= 0 m, got {self.delta!r}")
        if self.C <= 0:
            raise ValueError(f"C must be > 0, got {self.C!r}")
        if self.class_weight not in (None, "balanced"):
            raise ValueError(f"class_weight must be None or 'balanced', got {self.class_weight!r}")
        require_int("max_iter", self.max_iter, minimum=1)

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict (recorded in every planner's metadata)."""
        return asdict(self)


def tau_grid(config: GateConfig) -> np.ndarray:
    """The candidate thresholds, rounded to 1e-9 so that 0.70 is exactly 0.7."""
    n = int(np.floor((config.tau_max - config.tau_min) / config.tau_step + 1e-9)) + 1
    return np.round(config.tau_min + config.tau_step * np.arange(n), 9)


def fit_logistic_gate(u: np.ndarray, z: np.ndarray, config: GateConfig) -> LogisticGate:
    """The logistic gate of eq. (23) fitted on features u (N, 2) and labels z (N,) in {0, 1}.

    u is standardised by its own mean and standard deviation first, so that the L2 penalty of
    scikit-learn's ``LogisticRegression`` does not depend on units. With one class only the gate
    is the constant P_P = 1 (P always won) or 0 (B always won), flagged ``degenerate``.
    """
    u = as_float_array("u", u)
    z = np.asarray(z).astype(bool)
    mean = u.mean(axis=0)
    scale = u.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    if z.all() or not z.any():
        return LogisticGate(mean, scale, np.zeros(2), 0.0, constant_=float(z.all()))
    lr = LogisticRegression(
        C=config.C, class_weight=config.class_weight, max_iter=config.max_iter
    ).fit((u - mean) / scale, z.astype(np.int64))
    return LogisticGate(mean, scale, lr.coef_[0].copy(), float(lr.intercept_[0]))


@dataclass(frozen=True, eq=False)
class GateFit:
    """Result of :func:`fit_gate`: the gate, τ and the numbers behind the choice.

    Attributes:
        gate: the fitted :class:`LogisticGate`.
        tau: the chosen threshold.
        taus, J, r_P, r_B: (T,) the grid and, per τ, the objective and the gated RMSEs (m) on
            the personalised and baseline validation sets.
        r_B_S1: stage-1 baseline validation RMSE, m.
        n_P_wins: rows with z = 1, per domain ``{"personal": k, "baseline": k}``.
    """

    gate: LogisticGate
    tau: float
    taus: np.ndarray
    J: np.ndarray
    r_P: np.ndarray
    r_B: np.ndarray
    r_B_S1: float
    n_P_wins: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        i = int(np.flatnonzero(self.taus == self.tau)[0])
        return {
            "tau": self.tau,
            "J": float(self.J[i]),
            "r_P": float(self.r_P[i]),
            "r_B": float(self.r_B[i]),
            "r_B_S1": self.r_B_S1,
            "n_P_wins": dict(self.n_P_wins),
            "degenerate": self.gate.degenerate,
            "grid": {
                "tau": self.taus.tolist(),
                "J": self.J.tolist(),
                "r_P": self.r_P.tolist(),
                "r_B": self.r_B.tolist(),
            },
        }


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def fit_gate(
    personal: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    baseline: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    config: GateConfig | None = None,
) -> GateFit:
    """Fit the error-winner gate and choose τ.

    Args:
        personal, baseline: per validation domain, ``(X, y, pred_B, pred_P)``: inputs (N, 3)
            [speed m/s, sx_min m, sx_max m], that domain's labels S_x (N,) in m, and the B and P
            heads' predictions (N,) in m (already clamped into the range).
        config: gate settings, :class:`GateConfig` defaults when None.
    """
    config = GateConfig() if config is None else config
    arrays = {}
    for domain, (X, y, pb, pp) in (("personal", personal), ("baseline", baseline)):
        X = as_float_array(f"{domain} X", X)
        y = as_float_array(f"{domain} y", y)
        pb = as_float_array(f"{domain} pred_B", pb)
        pp = as_float_array(f"{domain} pred_P", pp)
        if X.ndim != 2 or X.shape[1] != 3 or not (y.shape == pb.shape == pp.shape == X[:, 0].shape):
            raise ValueError(
                f"{domain}: need X (N, 3) and y, pred_B, pred_P (N,), got {X.shape}, {y.shape}, "
                f"{pb.shape}, {pp.shape}"
            )
        if len(y) < MIN_GATE_RECORDS:
            raise ValueError(
                f"{domain} validation data has {len(y)} rows; the gate needs at least "
                f"{MIN_GATE_RECORDS}"
            )
        arrays[domain] = (X, y, pb, pp)
    Xp, yp, pbp, ppp = arrays["personal"]
    Xb, yb, pbb, ppb = arrays["baseline"]
    # eq. (22): each domain's rows judged against their own labels.
    zp = (ppp - yp) ** 2 < (pbp - yp) ** 2
    zb = (ppb - yb) ** 2 < (pbb - yb) ** 2
    u = np.vstack([gate_features(Xp), gate_features(Xb)])
    gate = fit_logistic_gate(u, np.concatenate([zp, zb]), config)
    prob_p = gate.probability(gate_features(Xp))
    prob_b = gate.probability(gate_features(Xb))
    taus = tau_grid(config)
    r_B_S1 = _rmse(pbb, yb)
    r_P = np.array([_rmse(np.where(prob_p > t, ppp, pbp), yp) for t in taus])
    r_B = np.array([_rmse(np.where(prob_b > t, ppb, pbb), yb) for t in taus])
    J = r_P + config.varpi * np.maximum(0.0, r_B - r_B_S1 - config.delta)
    best = np.flatnonzero(J <= J.min() + 1e-12)
    tau = float(taus[best[-1]])
    return GateFit(
        gate=gate,
        tau=tau,
        taus=taus,
        J=J,
        r_P=r_P,
        r_B=r_B,
        r_B_S1=r_B_S1,
        n_P_wins={"personal": int(zp.sum()), "baseline": int(zb.sum())},
    )
