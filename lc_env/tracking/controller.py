"""The lateral tracking controller: feedforward from the path's curvature plus a discrete LQR
with the steering angle as a state and the steering rate as the input.

Why this design
---------------
A steering system turns at a bounded rate (the BMW 320i's: 0.4 rad/s). The cubic lane change's
curvature steps at both ends, so a controller whose input is the steering *angle* commands a
jump the vehicle cannot make, overshoots once the rate limit has held it back, and its driven
peak |a_y| ends far above the plan. Making the steering angle a state and its rate the input
puts the limit inside the design: the LQR trades tracking error against steering rate, and
what it commands is clamped to the limit the vehicle set has (never above it, so the model's
own clamp never has to act and the applied input is known).

The state, for the single-track model (``"st"``), is the deviation from the steady state that
the path's curvature κ asks for at speed V:

    z = [e_y, e_ψ, ψ̇ − ψ̇_ss, β − β_ss, δ − δ_ss]    (+ δ_c − δ_ss with an actuator lag)

with e_y the signed lateral distance of the reference point from the path (m, positive left),
e_ψ = ψ − θ_path the heading error (rad), and (ψ̇_ss, β_ss, δ_ss) = κ · g(V) the yaw rate, slip
angle and steering angle of steady cornering on curvature κ, from the same linear model (the
heading error there is −β_ss: the velocity, not the body, is tangent to the path). The linear
lateral dynamics are the single-track model's own: its yaw and slip equations are linear in
(ψ̇, β, δ) at constant speed, and :func:`lateral_model` reads their coefficients off
:func:`lc_env.tracking.vehicles.st_dynamics` itself, so the design model is the plant's. For
the kinematic model (``"ks"``, reference point the rear axle): z = [e_y, e_ψ, δ − δ_ss] with
δ_ss = atan(l κ).

The input is u = u_ff − K(V) z: the feedforward u_ff is the rate that moves δ_ss to its value
one step ahead (finite for the quintic; at the cubic's curvature steps it asks for a jump, which
the clamp holds to the rate limit, and the feedback absorbs the rest); K(V) is the discrete LQR
gain (zero-order hold at the control step), scheduled on speed by linear interpolation over a
grid of design speeds. With an actuator lag τ > 0 the commanded angle δ_c is a state, the
steering follows δ̇ = (δ_c − δ)/τ, and u is δ̇_c; τ = 0 (the default) is the ideal actuator.
The simulation steps the lag exactly with δ_c held over the step (the applied steering rate
moves δ by 1 − e^(−dt/τ) of its distance to δ_c, within the rate limit, which then counts as
saturated), so a lag shorter than the step tends to the ideal actuator instead of chattering.

Tuning (Bryson's rule: each weight is 1 / (acceptable value)²): e_y 0.05 m, e_ψ 0.5°, the
steering angle 0.02 rad, the steering rate 0.1 rad/s. The yaw-rate and slip deviations carry
no weight of their own: they follow from the steering. Measured in
``benchmarks/research/tracking_targets.py`` (docs/environment.md, "Driving the lane change"):
with these weights the quintic on the baseline and comfort profiles' optimum is driven within
5 % of its planned peak |a_y| and 0.05 m of its path on the BMW 320i at 20–120 km/h (issue
28's targets); the mobility profile's reaches the steering-rate limit at the lowest speeds,
where its driven peak is well above plan.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from lc_env.tracking.vehicles import VehicleParameters, st_dynamics, vehicle_parameters
from lc_env.validation import as_config, require_choice, require_float

__all__ = [
    "MODELS",
    "DT_RANGE",
    "check_preview",
    "ControllerConfig",
    "Gains",
    "gains",
    "lateral_model",
]

MODELS = ("ks", "st")
"""The vehicle models a lane change can be tracked on: kinematic and dynamic single-track."""

DT_RANGE = (1e-4, 0.05)
"""Control steps accepted, s: beyond 50 ms RK4 on the single-track model's fast lateral modes
at low speed is unstable or inaccurate (the convergence test in tests/test_tracking.py; the
lowest speed a step integrates stably is checked per lane change by
:func:`lc_env.tracking.simulate.track`)."""

_SPEED_GRID = np.arange(1.0, 60.0 + 1e-9, 0.25)
"""Design speeds of the gain schedule, m/s (the environment's lane changes are at 5.6–33.3)."""


@dataclass(frozen=True)
class ControllerConfig:
    """The tracking controller's settings (module docstring for the design and its tuning).

    Attributes:
        lateral_error: acceptable lateral error, m (Bryson weight of e_y).
        heading_error: acceptable heading error, rad.
        steering_angle: acceptable steering deviation from the feedforward, rad.
        steering_rate: acceptable steering rate, rad/s (the weight of the input).
        actuator_lag: first-order steering lag τ, s (0: the ideal actuator).
        preview: the horizon of the optimal preview feedforward, s: how far ahead (at the
            vehicle's speed) it reads the path's curvature.
        speed_gain: longitudinal P gain holding V_s, 1/s (a = gain · (V_s − v)).
    """

    lateral_error: float = 0.05
    heading_error: float = math.radians(0.5)
    steering_angle: float = 0.02
    steering_rate: float = 0.1
    actuator_lag: float = 0.0
    preview: float = 1.0
    speed_gain: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("actuator_lag", "speed_gain"):  # 0 allowed: no lag, no speed hold
                value = require_float(f.name, value, 0.0, 1.0 if f.name == "actuator_lag" else None)
            elif f.name == "preview":
                value = require_float(f.name, value, 0.05, 5.0)
            else:
                value = require_float(f.name, value, 0.0, strict=True)
            object.__setattr__(self, f.name, value + 0.0)  # a float, never -0.0


def lateral_model(
    model: str, p: VehicleParameters, speed: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The linear lateral model at ``speed`` (m/s) on a straight path, and its steady state per
    unit curvature.

    Returns:
        ``(A, B, g)``: ``A`` (n, n) and ``B`` (n, 1) of ż = A z + B δ̇ (continuous time, the
        ideal actuator) for z = [e_y, e_ψ, ψ̇, β, δ] (``"st"``) or [e_y, e_ψ, δ] (``"ks"``),
        and ``g`` (n,): the steady state on curvature κ is κ · g (linearised; the KS steering's
        exact atan is applied by the caller).
    """
    require_choice("model", model, MODELS)
    v = require_float("speed", speed, 0.0, strict=True)
    if model == "ks":
        lwb = p.a + p.b
        A = np.array([[0.0, v, 0.0], [0.0, 0.0, v / lwb], [0.0, 0.0, 0.0]])
        B = np.array([[0.0], [0.0], [1.0]])
        return A, B, np.array([0.0, 0.0, lwb])
    # The ST model's yaw and slip equations are linear in (ψ̇, β, δ) at constant speed and zero
    # longitudinal acceleration: their coefficients are the responses to unit values.
    base = np.zeros((4, 7))
    base[:, 3] = v
    base[1, 5], base[2, 6], base[3, 2] = 1.0, 1.0, 1.0  # unit ψ̇, β, δ
    f = st_dynamics(base, np.zeros((4, 2)), p)
    col = {name: f[i, 5:7] - f[0, 5:7] for i, name in ((1, "r"), (2, "beta"), (3, "delta"))}
    (a_rr, a_br), (a_rb, a_bb), (b_r, b_b) = col["r"], col["beta"], col["delta"]
    A = np.array(
        [
            [0.0, v, 0.0, v, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, a_rr, a_rb, b_r],
            [0.0, 0.0, a_br, a_bb, b_b],
            [0.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [0.0], [1.0]])
    # Steady cornering on κ: ψ̇ = V κ, and (β, δ) make ψ̈ = β̇ = 0.
    rhs = -np.array([a_rr, a_br]) * v
    beta, delta = np.linalg.solve(np.array([[a_rb, b_r], [a_bb, b_b]]), rhs)
    return A, B, np.array([0.0, -beta, v, beta, delta])


def _with_lag(A: np.ndarray, B: np.ndarray, g: np.ndarray, tau: float) -> tuple:
    """The model with a first-order actuator: δ̇ = (δ_c − δ)/τ, input δ̇_c (one more state)."""
    n = A.shape[0]
    A2 = np.zeros((n + 1, n + 1))
    A2[:n, :n] = A
    A2[n - 1, n - 1] = -1.0 / tau
    A2[n - 1, n] = 1.0 / tau
    B2 = np.zeros((n + 1, 1))
    B2[n, 0] = 1.0
    del B  # the input now drives the commanded angle
    return A2, B2, np.append(g, g[-1])


def _discrete(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation at step ``dt`` (s)."""
    from scipy.linalg import expm

    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def preview_nodes(dt: float, horizon: float) -> np.ndarray:
    """The times ahead (s) at which the feedforward reads the path's curvature: every step for
    the first three, then a grid that widens where the preview gains have decayed, strictly
    increasing (``horizon`` > 2 ``dt``: :func:`check_preview`)."""
    check_preview(dt, horizon)
    coarse = np.array([0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0])
    nodes = np.concatenate([[0.0, dt, 2 * dt], coarse[(coarse > 2 * dt) & (coarse < horizon)]])
    return np.append(nodes, horizon)


def check_preview(dt: float, horizon: float) -> None:
    """``ValueError`` unless the preview horizon (s) is longer than two control steps ``dt``
    (s): the feedforward reads the curvature now, one and two steps ahead, and at the horizon."""
    if not horizon > 2.0 * dt:
        raise ValueError(
            f"preview must be longer than two control steps: preview={horizon!r} s with "
            f"dt={dt!r} s; lengthen preview or shorten dt"
        )


@dataclass(frozen=True)
class Gains:
    """A gain schedule: at design speeds ``speeds`` (S,) m/s, the LQR gains ``K`` (S, n), the
    steady state per unit curvature ``g`` (S, n) and the preview gains ``C`` (S, M) on the
    curvatures at :func:`preview_nodes` ``nodes`` (M,) s ahead; :meth:`at` interpolates them."""

    speeds: np.ndarray
    K: np.ndarray
    g: np.ndarray
    C: np.ndarray
    nodes: np.ndarray

    def at(self, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K (N, n), g (N, n), C (N, M)) at ``speed`` (N,) m/s, linearly interpolated
        (clamped to the grid's ends)."""
        v = np.clip(np.asarray(speed, dtype=np.float64), self.speeds[0], self.speeds[-1])
        i = np.clip(np.searchsorted(self.speeds, v) - 1, 0, len(self.speeds) - 2)
        w = ((v - self.speeds[i]) / (self.speeds[i + 1] - self.speeds[i]))[:, None]
        K, g, C = ((1.0 - w) * a[i] + w * a[i + 1] for a in (self.K, self.g, self.C))
        return K, g, C


def _preview_gains(
    Ad: np.ndarray, Bd: np.ndarray, P: np.ndarray, K: np.ndarray, R: np.ndarray, g: np.ndarray,
    dt: float, nodes: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """The optimal preview feedforward (Tomizuka's preview control) on the curvature ahead.

    The deviation z = x − g κ obeys z_{k+1} = A z_k + B u_k − g (κ_{k+1} − κ_k), so with the
    curvature known ahead the LQR-optimal input adds −Σ_j K_j (κ_{k+j+1} − κ_{k+j}), with
    K_j = (R + BᵀPB)⁻¹ Bᵀ (A_cᵀ)^j P (−g), A_c = A − BK. Summed by parts that is Σ_j c_j κ_{k+j}
    (the c_j sum to zero: a steady curvature needs no feedforward), and the c_j are gathered onto
    ``nodes`` (s ahead) by linear interpolation of κ between them. Returns (M,)."""
    Ac = Ad - Bd @ K
    S = np.linalg.inv(R + Bd.T @ P @ Bd) @ Bd.T  # (1, n)
    steps = int(round(nodes[-1] / dt))
    v = P @ (-g)
    Kj = np.empty(steps)
    for j in range(steps):
        Kj[j] = float((S @ v)[0])
        v = Ac.T @ v
    c = np.zeros(steps + 1)  # coefficient of κ_{k+j} in −Σ K_j (κ_{k+j+1} − κ_{k+j})
    c[:steps] += Kj
    c[1:] -= Kj
    C = np.zeros(len(nodes))
    t = np.arange(steps + 1) * dt
    m = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, len(nodes) - 2)
    w = np.clip((t - nodes[m]) / (nodes[m + 1] - nodes[m]), 0.0, 1.0)
    np.add.at(C, m, (1.0 - w) * c)
    np.add.at(C, m + 1, w * c)
    return C


def gains(
    model: str,
    vehicle: str | VehicleParameters | Mapping[str, Any],
    dt: float,
    config: ControllerConfig | Mapping[str, Any] | None = None,
) -> Gains:
    """The discrete LQR gain schedule of ``model`` on ``vehicle`` at control step ``dt`` (s,
    within :data:`DT_RANGE`)."""
    require_choice("model", model, MODELS)
    cfg = as_config("controller", config, ControllerConfig)
    p = vehicle_parameters(vehicle)
    step = require_float("dt", dt, *DT_RANGE)
    check_preview(step, cfg.preview)
    return _gains(model, p, step, cfg)


@functools.lru_cache(maxsize=64)
def _gains(model: str, p: VehicleParameters, dt: float, cfg: ControllerConfig) -> Gains:
    from scipy.linalg import solve_discrete_are

    Ks, gs, Cs = [], [], []
    nodes = preview_nodes(dt, cfg.preview)
    for v in _SPEED_GRID:
        A, B, g = lateral_model(model, p, float(v))
        weights = [1 / cfg.lateral_error**2, 1 / cfg.heading_error**2]
        weights += [0.0, 0.0] if model == "st" else []
        weights += [1 / cfg.steering_angle**2]
        if cfg.actuator_lag > 0:
            A, B, g = _with_lag(A, B, g, cfg.actuator_lag)
            weights += [0.0]
        Q = np.diag(weights)
        R = np.array([[1 / cfg.steering_rate**2]])
        Ad, Bd = _discrete(A, B, dt)
        P = solve_discrete_are(Ad, Bd, Q, R)
        K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
        Ks.append(K[0])
        gs.append(g)
        Cs.append(_preview_gains(Ad, Bd, P, K, R, g, dt, nodes))
    return Gains(_SPEED_GRID.copy(), np.array(Ks), np.array(gs), np.array(Cs), nodes)


def controller_config(value: ControllerConfig | Mapping[str, Any] | None) -> ControllerConfig:
    """``value`` as a :class:`ControllerConfig` (a mapping of its fields, or None: defaults)."""
    return as_config("controller", value, ControllerConfig)
