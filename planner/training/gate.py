"""Fitting the head-gated statistical switch of paper §III.D (eqs. 21, 22 and 25).

Two gates (``GateConfig.method``), both a scikit-learn ``LogisticRegression`` evaluated with
numpy at plan time (:class:`planner.inference.gate.LogisticGate`):

- ``"error-winner"`` (the paper's). Features u = [V_s (m/s), width = S_x,max − S_x,min (m)]
  (eq. 20). On validation data the squared errors e_B, e_P of the two heads (eq. 21) give the
  error-winner label z = 1[e_P < e_B] (eq. 22). ``label_rows`` says which validation rows:
  ``"personal"`` (the default, the paper read literally: eq. 21's e_P is "the comfort-priority
  squared error", so z is computed on the personal validation rows, against their labels) or
  ``"personal+baseline"`` (both validation sets, each row against its own domain's labels; what
  this package did before 0.2). On baseline rows the P head almost always loses, so with 2,572
  baseline against a few hundred personal rows the second reading keeps P_P low everywhere and
  the planner close to the baseline (docs/planner.md, "The gate's labels"). ``weighting``:
  ``"none"`` (eq. 23 as written: every labelled row counts once) or ``"error"`` (each row
  weighted by |e_P − e_B|, the squared error lost at that row by trusting the wrong head; the
  abstract calls the gate "error-weighted"). Unweighted, a row where the heads differ by a
  millimetre counts as much as one where they differ by 20 m, and where an accurate P head and
  the B head both sit on a range bound the gate learns from coin flips; the -plus planners use
  ``"error"`` (measured in docs/planner.md, "P heads").
- ``"density-ratio"`` (ours, for a driver's records). A domain classifier on the quadratic
  features of x = [V_s, S_x,min, S_x,max]: the personal inputs (training and validation rows)
  against the baseline validation inputs, with equal domain weights. Then P_P(x) =
  ρ_P / (ρ_P + ρ_B) (estimated: the quadratic logistic is smooth and spills a little past the
  data's edge), so P_P < 0.2 means the personal data's density is below a quarter of the
  baseline's. Its τ is that support threshold, 0.2, not searched: the P head plans wherever the
  driver has data and the B head everywhere else, whatever the P head would say there. (J's
  baseline term would measure how far the planner departs from the baseline profile *where the
  driver has data*, which is what personalizing is for; searched, τ rose to 0.4–0.7 and left up
  to 40 % of the driver's own speed band to the B head: docs/personalization.md.) J is still
  computed over the grid and recorded.

Features are standardised by the fitting rows' mean and standard deviation, so that the L2
penalty does not depend on units. The P head is used where P_P(u) > τ (eq. 24). For the
error-winner gate τ is the grid value (0.20 to 0.80 in steps of 0.02) minimising J(τ) = r_P(τ) + ϖ max(0, r_B(τ) − r_B^S1 − Δ),
ϖ = 0.8, Δ = 12 m (eq. 25), where r_P, r_B are the gated planner's RMSE on the personalised and
baseline validation sets and r_B^S1 is the stage-1 (B head alone) RMSE on the baseline
validation set. When several τ reach the minimum (the validation rows cannot tell them apart)
the largest is taken: it sends the fewest unseen inputs to the P head, the conservative choice.

Degenerate labels: a logistic regression needs both classes. If every labelled row has the
same winner the gate becomes the constant P_P = 1 (P always wins) or 0 (B always wins), and is
flagged ``degenerate``; τ is still chosen by J (which then cannot change with τ). Fitting needs
at least :data:`MIN_GATE_RECORDS` validation rows of each domain.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from lc_env.extras import requires
from lc_env.validation import as_config, as_float_array, require_choice, require_float, require_int
from planner.inference.gate import (
    GATE_METHODS,
    SUPPORT_PROBABILITY,
    LogisticGate,
    gate_features,
)
from planner.training.limits import (
    GATE_C_RANGE,
    MAX_DELTA,
    MAX_TAU_VALUES,
    MIN_GATE_RECORDS,
    VARPI_RANGE,
)

with requires("train", "planner training"):
    from sklearn.linear_model import LogisticRegression

__all__ = [
    "GATE_METHODS",
    "LABEL_ROWS",
    "WEIGHTINGS",
    "GateConfig",
    "GateFit",
    "MIN_GATE_RECORDS",
    "fit_logistic_gate",
    "fit_density_gate",
    "tau_grid",
    "fit_gate",
]


LABEL_ROWS = ("personal", "personal+baseline")
"""Validation rows whose error-winner labels train the gate (see the module notes)."""

WEIGHTINGS = ("none", "error")
"""How the error-winner gate weighs its rows (see the module notes)."""


@dataclass(frozen=True)
class GateConfig:
    """Settings of the gate and of the τ search (paper §IV.A defaults).

    Attributes:
        tau_min, tau_max, tau_step: the τ grid (inclusive), probabilities.
        varpi: ϖ > 0, weight of the baseline-protection term of J.
        delta: Δ ≥ 0, tolerated rise of the baseline validation RMSE, m.
        C: inverse L2 regularisation strength of the logistic regression (> 0).
        class_weight: ``None`` or ``"balanced"`` (scikit-learn's meaning) for the error-winner
            labels. (The density-ratio gate always weighs its two domains equally.)
        max_iter: iteration cap of the lbfgs solver.
        method: ``"error-winner"`` (the paper's) or ``"density-ratio"``.
        label_rows: error-winner only: ``"personal"`` (the paper, read literally) or
            ``"personal+baseline"`` (both validation sets, as before 0.2).
        weighting: error-winner only: ``"none"`` (the paper) or ``"error"`` (rows weighted by
            |e_P − e_B|).
    """

    tau_min: float = 0.20
    tau_max: float = 0.80
    tau_step: float = 0.02
    varpi: float = 0.8
    delta: float = 12.0
    C: float = 1.0
    class_weight: str | None = None
    max_iter: int = 1000
    method: str = "error-winner"
    label_rows: str = "personal"
    weighting: str = "none"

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
        if (self.tau_max - self.tau_min) / self.tau_step > MAX_TAU_VALUES:  # each τ: one pass
            raise ValueError(
                f"tau_step {self.tau_step!r} makes more than {MAX_TAU_VALUES} thresholds in "
                f"[{self.tau_min}, {self.tau_max}]; use a step of at least "
                f"{1.05 * (self.tau_max - self.tau_min) / MAX_TAU_VALUES:.2g}"
            )
        require_float("varpi", self.varpi, *VARPI_RANGE)
        require_float("delta", self.delta, 0.0, MAX_DELTA)  # m
        require_float("C", self.C, *GATE_C_RANGE)
        if self.class_weight not in (None, "balanced"):
            raise ValueError(f"class_weight must be None or 'balanced', got {self.class_weight!r}")
        require_int("max_iter", self.max_iter, minimum=1)
        require_choice("method", self.method, GATE_METHODS)
        require_choice("label_rows", self.label_rows, LABEL_ROWS)
        require_choice("weighting", self.weighting, WEIGHTINGS)
        if self.method == "density-ratio":
            # Settings of the error-winner labels have no meaning for a domain classifier;
            # refusing them beats ignoring them silently.
            unused = {
                "label_rows": (self.label_rows, "personal"),
                "weighting": (self.weighting, "none"),
                "class_weight": (self.class_weight, None),
            }
            for name, (value, default) in unused.items():
                if value != default:
                    raise ValueError(
                        f"{name}={value!r} applies to the error-winner gate only; the "
                        "density-ratio gate weighs its two domains equally"
                    )
            if not self.tau_min <= SUPPORT_PROBABILITY <= self.tau_max:
                raise ValueError(
                    f"the density-ratio gate's tau is the support threshold "
                    f"{SUPPORT_PROBABILITY}, outside tau_min={self.tau_min!r}, "
                    f"tau_max={self.tau_max!r}"
                )

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict (recorded in every planner's metadata)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GateConfig:
        """Inverse of :meth:`to_dict`. A dict recorded before 0.2 has no ``label_rows``: its
        gate was fitted on both validation sets, so it reads as ``"personal+baseline"`` (not
        today's default), and refitting it reproduces the recorded gate."""
        d = dict(d)
        d.setdefault("label_rows", "personal+baseline")
        return cls(**d)


def tau_grid(config: GateConfig) -> np.ndarray:
    """The candidate thresholds, rounded to 1e-9 so that 0.70 is exactly 0.7."""
    n = int(np.floor((config.tau_max - config.tau_min) / config.tau_step + 1e-9)) + 1
    return np.round(config.tau_min + config.tau_step * np.arange(n), 9)


def _standardised(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean = u.mean(axis=0)
    scale = u.std(axis=0)
    return mean, np.where(scale > 0, scale, 1.0)


def fit_logistic_gate(
    u: np.ndarray, z: np.ndarray, config: GateConfig, weights: np.ndarray | None = None
) -> LogisticGate:
    """The error-winner gate of eq. (23) fitted on features u (N, 2) = [V_s, width] and labels
    z (N,) in {0, 1}, each row weighted by ``weights`` (N,) ≥ 0 if given (rescaled to mean 1,
    so that ``config.C`` keeps its meaning; rows of weight 0 do not count).

    u is standardised by its own mean and standard deviation first, so that the L2 penalty of
    scikit-learn's ``LogisticRegression`` does not depend on units. With one class only (among
    the rows that count) the gate is the constant P_P = 1 (P always won) or 0 (B always won),
    flagged ``degenerate``.
    """
    u = as_float_array("u", u)
    z = np.asarray(z).astype(bool)
    mean, scale = _standardised(u)
    w = np.ones(len(z)) if weights is None else as_float_array("weights", weights)
    if w.shape != z.shape or (w < 0).any():
        raise ValueError(f"weights must be (N,) and >= 0, got shape {w.shape}")
    counts = w > 0
    if z[counts].all() or not z[counts].any():
        constant = float(counts.any() and z[counts].all())
        return LogisticGate(mean, scale, np.zeros(2), 0.0, constant_=constant)
    lr = LogisticRegression(
        C=config.C, class_weight=config.class_weight, max_iter=config.max_iter
    ).fit((u - mean) / scale, z.astype(np.int64), sample_weight=w / w.mean())
    return LogisticGate(mean, scale, lr.coef_[0].copy(), float(lr.intercept_[0]))


def fit_density_gate(
    personal_X: np.ndarray, baseline_X: np.ndarray, config: GateConfig
) -> LogisticGate:
    """The density-ratio gate: a logistic domain classifier, personal inputs (label 1) against
    baseline inputs (label 0), each (N, 3) [speed m/s, sx_min m, sx_max m], on quadratic
    features with equal domain weights, so that P_P(x) = ρ_P(x) / (ρ_P(x) + ρ_B(x))."""
    Xp = as_float_array("personal_X", personal_X)
    Xb = as_float_array("baseline_X", baseline_X)
    for name, X in (("personal_X", Xp), ("baseline_X", Xb)):
        if X.ndim != 2 or X.shape[1] != 3 or len(X) == 0:
            raise ValueError(f"{name} must have shape (N, 3) with N >= 1, got {X.shape}")
    u = np.vstack([gate_features(Xp, "quadratic"), gate_features(Xb, "quadratic")])
    z = np.concatenate([np.ones(len(Xp), np.int64), np.zeros(len(Xb), np.int64)])
    mean, scale = _standardised(u)
    lr = LogisticRegression(C=config.C, class_weight="balanced", max_iter=config.max_iter).fit(
        (u - mean) / scale, z
    )
    return LogisticGate(
        mean,
        scale,
        lr.coef_[0].copy(),
        float(lr.intercept_[0]),
        features="quadratic",
        method="density-ratio",
    )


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
    *,
    personal_inputs: np.ndarray | None = None,
) -> GateFit:
    """Fit the gate and choose τ.

    Args:
        personal, baseline: per validation domain, ``(X, y, pred_B, pred_P)``: inputs (N, 3)
            [speed m/s, sx_min m, sx_max m], that domain's labels S_x (N,) in m, and the B and P
            heads' predictions (N,) in m (already clamped into the range).
        config: gate settings, :class:`GateConfig` defaults when None.
        personal_inputs: density-ratio gate only: every personal input (M, 3) the P head was
            trained or validated on (default: the personal validation inputs).
    """
    config = as_config("config", config, GateConfig)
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
    # e_P and e_B (eq. 21) on the personal and on the baseline rows, each row against its
    # own domain's labels, and the error-winner labels z (eq. 22).
    e_p_pers, e_b_pers = (ppp - yp) ** 2, (pbp - yp) ** 2
    e_p_base, e_b_base = (ppb - yb) ** 2, (pbb - yb) ** 2
    zp, zb = e_p_pers < e_b_pers, e_p_base < e_b_base
    if config.method == "density-ratio":
        inputs = Xp if personal_inputs is None else personal_inputs
        gate = fit_density_gate(inputs, Xb, config)
    else:
        u, z, regret = gate_features(Xp), zp, np.abs(e_p_pers - e_b_pers)
        if config.label_rows == "personal+baseline":
            u = np.vstack([u, gate_features(Xb)])
            z = np.concatenate([zp, zb])
            regret = np.concatenate([regret, np.abs(e_p_base - e_b_base)])
        gate = fit_logistic_gate(u, z, config, regret if config.weighting == "error" else None)
    prob_p = gate.probability_of(Xp)
    prob_b = gate.probability_of(Xb)
    taus = tau_grid(config)
    density = config.method == "density-ratio"
    if density and not np.isclose(taus, SUPPORT_PROBABILITY).any():
        # τ is the support threshold (module notes); on the grid so that J records it.
        taus = np.sort(np.append(taus, SUPPORT_PROBABILITY))
    r_B_S1 = _rmse(pbb, yb)
    r_P = np.array([_rmse(np.where(prob_p > t, ppp, pbp), yp) for t in taus])
    r_B = np.array([_rmse(np.where(prob_b > t, ppb, pbb), yb) for t in taus])
    J = r_P + config.varpi * np.maximum(0.0, r_B - r_B_S1 - config.delta)
    if density:
        tau = float(taus[np.isclose(taus, SUPPORT_PROBABILITY)][0])
    else:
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
