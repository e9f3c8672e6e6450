"""Driving planned lane changes: N vehicles at once on a CommonRoad model, tracked by
:mod:`lc_env.tracking.controller`, and the figures of what the vehicles did.

Each lane change starts on the old lane's centre line (y = 0), heading along the road at V_s
with the steering straight, and follows the planned path y(x) = S_y s(x / S_x) (the family's
shape; y = 0 before the start and S_y after the end) with the model's reference point: the
centre of gravity for the single-track model (``"st"``), the rear axle for the kinematic one
(``"ks"``, as CommonRoad defines them). The speed is held at V_s. Every vehicle is integrated
with classic RK4 at the control step ``dt`` (inputs held over the step) for the planned duration
T = S_x / V_s plus ``settle_window``; the batch is sorted by T and run in chunks, so short lane
changes do not wait for long ones.

The figures, per lane change (:class:`Driven`):

- ``peak_lateral_accel``, ``rms_lateral_accel``: the lateral acceleration of the centre of
  gravity along the body's lateral axis (what a passenger's lateral accelerometer reads),
  :func:`lc_env.tracking.vehicles.lateral_acceleration`: a_y = v̇ sin β + v cos β (β̇ + ψ̇) for
  ``"st"``; for ``"ks"`` the tracked rear axle's, v ψ̇ (the kinematic model's CoG would add
  b ψ̈, which jumps with every steering rate), m/s²; the RMS over the driven duration;
- ``lateral_jerk``: peak |Δa_y / Δt| of a_y sampled at 10 Hz (the stated filter: at the
  integration step the cubic's a_y steps give a jerk of the step over ``dt``, which says more
  about ``dt`` than about the vehicle), m/s³;
- ``settle_time``: from the start until the reference point is within 0.1 m and 0.5° of the
  target lane's centre line for good, s; ``duration``: max(T, settle_time), the driven duration
  (for a lane change that is not ``ok``, both are the whole simulated window: it had not
  ended);
- ``max_lateral_tracking_error`` (m), ``max_steering_angle`` (rad), ``max_steering_rate``
  (rad/s, as applied), ``steering_saturated`` (the controller asked for more than the vehicle's
  steering angle or rate limit);
- ``ok``: settled inside the window and never diverged (lateral error above
  ``lateral_bound``, a lateral acceleration above :data:`RUNAWAY_ACCEL`, or a non-finite
  state). A diverged lane change is frozen where it diverged and flagged; its figures are those
  up to there, never NaN or infinite.

Refused with a ``ValueError``: a speed the step cannot integrate stably on the single-track
model (:func:`stable_speed`: 0.86 m/s at 10 ms for the BMW 320i), a speed above the vehicle's
``v_max``, and a planned duration above :data:`MAX_DURATION`.
- ``physical``: the driven peak is at most 0.8 g. The models' tyres are linear with no
  friction limit, so anything above that is not what a car would do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal, overload

import numpy as np

from lc_env.constants import G
from lc_env.families import Family
from lc_env.families import family as _family
from lc_env.tracking.controller import (
    DT_RANGE,
    MODELS,
    ControllerConfig,
    check_preview,
    controller_config,
    gains,
)
from lc_env.tracking.vehicles import (
    VEHICLES,
    ks_dynamics,
    lateral_acceleration,
    st_dynamics,
    vehicle_parameters,
)
from lc_env.validation import as_float_array, config_to_dict, require_choice, require_float

__all__ = [
    "TrackingConfig",
    "Driven",
    "Trace",
    "tracking_config",
    "track",
    "SETTLE_LATERAL",
    "SETTLE_HEADING",
    "PHYSICAL_LIMIT",
    "JERK_SAMPLE",
    "RUNAWAY_ACCEL",
    "MAX_DURATION",
    "stable_speed",
]

SETTLE_LATERAL = 0.1
"""Settled: within this distance of the target lane's centre line, m."""
SETTLE_HEADING = math.radians(0.5)
"""Settled: within this heading of the road's, rad."""
PHYSICAL_LIMIT = 0.8 * G
"""Driven peaks above this (m/s²) are beyond what linear tyres with no friction limit say."""
SETTLED_FOR = 1.0
"""A lane change is over (frozen, its figures final) once it has been settled this long, s."""
JERK_SAMPLE = 0.1
"""The jerk is the difference quotient of a_y sampled every this many seconds (every
round(JERK_SAMPLE / dt) steps: exactly 0.1 s where dt divides it, as the default 10 ms does)."""
RUNAWAY_ACCEL = 100.0 * G
"""A lateral acceleration above this (m/s²) is no car and no extrapolation of linear tyres: the
integration has run away, and the lane change is flagged diverged before it enters a figure."""
MAX_DURATION = 300.0
"""Longest planned duration S_x / V_s a lane change may have, s."""
_STABLE_RK4 = 2.5
"""|λ| dt below which classic RK4 is stable on a real negative eigenvalue λ (its bound is
2.785), with a margin."""
_CHUNK = 4096


@dataclass(frozen=True)
class TrackingConfig:
    """How a planned lane change is driven.

    Attributes:
        model: ``"st"`` (dynamic single-track, the default) or ``"ks"`` (kinematic).
        vehicle: a parameter set's name (``"bmw320i"``, ``"ford_escort"``, ``"vw_vanagon"``:
            :data:`lc_env.tracking.vehicles.VEHICLES`), a
            :class:`~lc_env.tracking.vehicles.VehicleParameters` or a mapping of its fields.
        dt: control and integration step, s.
        settle_window: time simulated after the planned end, s.
        lateral_bound: a lateral tracking error above this (m) is a diverged lane change.
        controller: :class:`~lc_env.tracking.controller.ControllerConfig` (or a mapping).
    """

    model: str = "st"
    vehicle: Any = "bmw320i"
    dt: float = 0.01
    settle_window: float = 3.0
    lateral_bound: float = 2.0
    controller: Any = field(default_factory=ControllerConfig)

    def __post_init__(self) -> None:
        require_choice("model", self.model, MODELS)
        object.__setattr__(self, "vehicle", vehicle_parameters(self.vehicle))
        object.__setattr__(self, "controller", controller_config(self.controller))
        for name, lo, hi in (
            ("dt", *DT_RANGE),
            ("settle_window", 0.5, 60.0),
            ("lateral_bound", 0.1, 100.0),
        ):
            object.__setattr__(self, name, require_float(name, getattr(self, name), lo, hi))
        check_preview(self.dt, self.controller.preview)

    @property
    def name(self) -> str:
        """A short label: model, vehicle and, with an actuator lag, its time constant."""
        lag = self.controller.actuator_lag
        return f"{self.model}/{self.vehicle.name}" + (f"/lag {lag:g} s" if lag else "")

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain JSON values (the vehicle by name when it is a named set)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "vehicle":
                value = value.name if VEHICLES.get(value.name) == value else config_to_dict(value)
            elif f.name == "controller":
                value = config_to_dict(value)
            out[f.name] = value
        return out


def tracking_config(value: object) -> TrackingConfig | None:
    """``value`` as the environments take it: None or ``"none"`` (no tracking: the CLI's
    spelling too), ``"ks"`` or ``"st"`` (the default settings on that model), a
    :class:`TrackingConfig`, or a mapping of its fields."""
    if value is None or (isinstance(value, str) and value == "none"):
        return None
    if isinstance(value, TrackingConfig):
        return value
    if isinstance(value, str):
        require_choice("tracking", value, MODELS)
        return TrackingConfig(model=value)
    if isinstance(value, Mapping):
        names = {f.name for f in fields(TrackingConfig)}
        unknown = sorted(set(value) - names)
        if unknown:
            raise ValueError(
                f"tracking: unknown key(s) {', '.join(map(repr, unknown))}; valid: "
                f"{', '.join(sorted(names))}"
            )
        return TrackingConfig(**value)
    raise ValueError(
        f"tracking must be None, 'none', 'ks', 'st', a TrackingConfig or a mapping of its "
        "fields, "
        f"got {value!r}"
    )


@dataclass(frozen=True)
class Driven:
    """What the vehicles did; every array has shape (N,), in the order of the inputs (module
    docstring for each figure)."""

    peak_lateral_accel: np.ndarray
    rms_lateral_accel: np.ndarray
    lateral_jerk: np.ndarray
    duration: np.ndarray
    settle_time: np.ndarray
    max_lateral_tracking_error: np.ndarray
    max_steering_angle: np.ndarray
    max_steering_rate: np.ndarray
    steering_saturated: np.ndarray
    ok: np.ndarray
    physical: np.ndarray

    def row(self, i: int) -> dict[str, float | bool]:
        """Lane change ``i``'s figures as Python floats and bools."""
        out: dict[str, float | bool] = {}
        for f in fields(self):
            v = getattr(self, f.name)[i]
            out[f.name] = bool(v) if v.dtype == np.bool_ else float(v)
        return out


@dataclass(frozen=True)
class Trace:
    """Time series of one chunk's lane changes (for drawing and tests): ``t`` (T,) s, and
    (T, N) arrays ``x``, ``y`` (reference point, m), ``heading`` (rad), ``steering`` (rad),
    ``lateral_accel`` (m/s²), ``lateral_error`` (m)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    steering: np.ndarray
    lateral_accel: np.ndarray
    lateral_error: np.ndarray


class _Path:
    """The planned paths y(x) of a chunk, vectorised: ``sx``, ``sy`` (n,)."""

    def __init__(self, fam: Family, sx: np.ndarray, sy: np.ndarray) -> None:
        self.fam, self.sx, self.sy = fam, sx, sy

    def eval(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, y', y'') at x, (n,) or (n, M) (row i on path i): the shape inside [0, S_x],
        straight lines outside."""
        sx, sy = (self.sx, self.sy) if x.ndim == 1 else (self.sx[:, None], self.sy[:, None])
        rc = np.clip(x / sx, 0.0, 1.0)
        return (sy * self.fam.shape(rc, 0), *self._slopes(x, sx, sy, rc))

    def _slopes(
        self, x: np.ndarray, sx: np.ndarray, sy: np.ndarray, rc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(y', y'') at x, given x / S_x clipped to [0, 1] (``rc``)."""
        r = x / sx
        inside = (r > 0.0) & (r < 1.0)
        dy = np.where(inside, sy / sx * self.fam.shape(rc, 1), 0.0)
        ddy = np.where(inside, sy / sx**2 * self.fam.shape(rc, 2), 0.0)
        return dy, ddy

    def curvature(self, x: np.ndarray) -> np.ndarray:
        """κ (1/m, positive to the left) of the paths at x (n, M) (row i on path i)."""
        sx, sy = self.sx[:, None], self.sy[:, None]
        # The preview evaluates M points a step: y itself is not needed there.
        dy, ddy = self._slopes(x, sx, sy, np.clip(x / sx, 0.0, 1.0))
        return ddy / (1.0 + dy * dy) ** 1.5

    def foot(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """x of the point of the path nearest (X, Y): two Newton steps from x = X."""
        xp = X.copy()
        for _ in range(2):
            y, dy, ddy = self.eval(xp)
            F = (xp - X) + (y - Y) * dy
            dF = 1.0 + dy * dy + (y - Y) * ddy
            xp = xp - F / np.where(np.abs(dF) > 1e-9, dF, 1.0)
        return xp


def stable_speed(vehicle: Any, dt: float) -> float:
    """The lowest speed (m/s) at which RK4 at step ``dt`` (s) integrates the single-track
    model of ``vehicle`` stably: its yaw and slip modes have real eigenvalues that grow as
    1 / V (about −216 / V 1/s for the BMW 320i), so it is V with |λ(V)| dt = 2.5."""
    from lc_env.tracking.controller import lateral_model

    A, _, _ = lateral_model("st", vehicle_parameters(vehicle), 1.0)
    return float(np.abs(np.linalg.eigvals(A[2:4, 2:4])).max()) * dt / _STABLE_RK4


def _lateral_accel(model: str, x: np.ndarray, xdot: np.ndarray, p: Any) -> np.ndarray:
    """The lateral acceleration of the tracked point, m/s² (module docstring): the CoG's for
    ST; for KS the rear axle's, v ψ̇ (its CoG's adds b ψ̈, in which the kinematic model turns
    every steering rate into an instant lateral jump that no tyre would give)."""
    if model == "st":
        return lateral_acceleration(x, xdot, p)
    return x[:, 3] * x[:, 3] * np.tan(x[:, 2]) / p.wheelbase


def _dynamics(model: str) -> Any:
    return st_dynamics if model == "st" else ks_dynamics


def _checked(name: str, value: object, n: int | None = None) -> np.ndarray:
    arr = np.asarray(as_float_array(name, value), dtype=np.float64).reshape(-1)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {value!r}")
    if n is not None and arr.size == 1 and n > 1:
        arr = np.full(n, float(arr[0]))
    return arr


@overload
def track(
    speed: object,
    sx: object,
    sy: object,
    family: str | Family = ...,
    config: TrackingConfig | Mapping[str, Any] | str | None = ...,
    *,
    trace: Literal[False] = ...,
) -> Driven: ...
@overload
def track(
    speed: object,
    sx: object,
    sy: object,
    family: str | Family = ...,
    config: TrackingConfig | Mapping[str, Any] | str | None = ...,
    *,
    trace: Literal[True],
) -> tuple[Driven, Trace]: ...
def track(
    speed: object,
    sx: object,
    sy: object,
    family: str | Family = "cubic",
    config: TrackingConfig | Mapping[str, Any] | str | None = None,
    *,
    trace: bool = False,
) -> Driven | tuple[Driven, Trace]:
    """Drive N planned lane changes (module docstring).

    Args:
        speed: V_s, m/s, (N,) (> 0.5, at least :func:`stable_speed` on the single-track
            model, at most the vehicle's ``v_max``).
        sx: S_x, m, (N,) or one value (> 0).
        sy: S_y, m, (N,) or one value (signed: positive is a change to the left).
        family: ``"cubic"`` or ``"quintic"``.
        config: a :class:`TrackingConfig`, a mapping of its fields, ``"st"`` / ``"ks"``, or
            None for the default (ST, BMW 320i).
        trace: also return the time series (one chunk only: N ≤ 4,096).

    Returns:
        :class:`Driven` (and :class:`Trace` with ``trace``).
    """
    cfg = tracking_config("st" if config is None else config)
    if cfg is None:
        raise ValueError("config must name a vehicle model to drive on ('st', 'ks', a "
                         f"TrackingConfig or a mapping), got {config!r}")  # fmt: skip
    fam = _family(family)
    v = _checked("speed", speed)
    n = v.size
    sx_a, sy_a = _checked("sx", sx, n), _checked("sy", sy, n)
    if not sx_a.size == sy_a.size == n:
        raise ValueError(f"speed, sx and sy must have one shape, got {n}, {sx_a.size}, {sy_a.size}")
    if (v <= 0.5).any():
        raise ValueError(f"speed must be > 0.5 m/s, got {float(v.min())!r}")
    if (v > cfg.vehicle.v_max).any():
        raise ValueError(f"speed must be at most the vehicle's v_max, {cfg.vehicle.v_max:g} m/s, "
                         f"got {float(v.max())!r}")  # fmt: skip
    if cfg.model == "st":
        slowest = stable_speed(cfg.vehicle, cfg.dt)
        if (v < slowest).any():
            raise ValueError(
                f"speed {float(v.min())!r} m/s cannot be integrated stably at dt={cfg.dt!r} s: "
                f"RK4 on the single-track model's yaw and slip modes needs speed >= "
                f"{slowest:.3g} m/s at this step (or dt <= {cfg.dt * float(v.min()) / slowest:.3g}"
                " s at this speed)"
            )
    if (sx_a <= 0).any():
        raise ValueError(f"sx must be > 0, got {float(sx_a.min())!r}")
    if (sx_a / v > MAX_DURATION).any():
        i = int(np.argmax(sx_a / v))
        raise ValueError(f"sx / speed must be at most {MAX_DURATION:g} s, got sx="
                         f"{float(sx_a[i])!r} m at speed={float(v[i])!r} m/s")  # fmt: skip
    if trace and n > _CHUNK:
        raise ValueError(f"trace: at most {_CHUNK} lane changes, got {n}")
    order = np.argsort(sx_a / v, kind="stable")
    parts: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    last_trace = None
    for start in range(0, n, _CHUNK):
        idx = order[start : start + _CHUNK]
        with np.errstate(over="ignore", invalid="ignore"):  # a run-away one is flagged instead
            out, tr = _run(cfg, fam, v[idx], sx_a[idx], sy_a[idx], trace)
        parts.append((idx, out))
        last_trace = tr
    result = {}
    for f in fields(Driven):
        dtype = bool if f.name in ("steering_saturated", "ok", "physical") else np.float64
        arr = np.empty(n, dtype=dtype)
        for idx, out in parts:
            arr[idx] = out[f.name]
        result[f.name] = arr
    driven = Driven(**result)
    if trace:
        assert last_trace is not None
        return driven, last_trace
    return driven


class _Law:
    """The control law of a chunk (module docstring of :mod:`lc_env.tracking.controller`): the
    gains and steady-state map at each vehicle's speed, and the limits it keeps to."""

    def __init__(self, cfg: TrackingConfig, speed: np.ndarray) -> None:
        p = cfg.vehicle
        self.model, self.dt = cfg.model, cfg.dt
        self.lag = cfg.controller.actuator_lag
        # The lag's exact step: with the command held over a step, δ moves this fraction of the
        # way to it (explicit Euler, dt/τ, would overshoot and chatter for τ < dt / 2).
        self.lag_step = -math.expm1(-self.dt / self.lag) if self.lag > 0 else 1.0
        sched = gains(cfg.model, p, cfg.dt, cfg.controller)
        self.K, self.g, self.C = sched.at(speed)
        self.nodes = sched.nodes
        self.steer = (p.steering_min, p.steering_max)
        self.rate = (p.steering_rate_min, p.steering_rate_max)

    def command(
        self,
        x: np.ndarray,
        e_y: np.ndarray,
        e_psi: np.ndarray,
        ahead: np.ndarray,
        delta_c: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(steering rate to apply (n,) rad/s, the new commanded angle (n,) rad, whether the
        controller asked for more than a limit (n,) bool) at states ``x`` with path errors
        ``e_y`` (m), ``e_psi`` (rad), and the path's curvature (1/m) at the preview nodes
        ``ahead`` (n, M), the first being now."""
        g, dt, lag = self.g, self.dt, self.lag
        kappa = ahead[:, 0]
        delta = x[:, 2]
        g_delta = g[:, -1]
        z = [e_y - kappa * g[:, 0], e_psi - kappa * g[:, 1]]
        if self.model == "st":
            z += [x[:, 5] - kappa * g[:, 2], x[:, 6] - kappa * g[:, 3]]
        z.append(delta - kappa * g_delta)
        if lag > 0:
            z.append(delta_c - kappa * g_delta)
        # Feedback on the deviation from steady cornering, and the optimal preview feedforward.
        u_cmd = np.einsum("ij,ij->i", self.C, ahead) - np.einsum("ij,ij->i", self.K, np.stack(z, 1))
        (s_min, s_max), (r_min, r_max) = self.steer, self.rate
        rate = np.clip(u_cmd, r_min, r_max)
        if lag > 0:
            target = delta_c + rate * dt
            sat = (u_cmd != rate) | (target > s_max) | (target < s_min)
            delta_c = np.clip(target, s_min, s_max)
            # The steering rate that ends the step where the lag takes δ, within its limit.
            follow = (delta_c - delta) * (self.lag_step / dt)
            applied = np.clip(follow, r_min, r_max)
            return applied, delta_c, sat | (applied != follow)
        target = delta + rate * dt
        step_to = np.clip(target, s_min, s_max)
        return (step_to - delta) / dt, step_to, (u_cmd != rate) | (step_to != target)


class _Figures:
    """The running figures of a chunk's lane changes (module docstring), updated each step for
    those still running."""

    def __init__(self, n: int, sy: np.ndarray, T: np.ndarray, jerk_every: int, dt: float) -> None:
        self.sy, self.T, self.jerk_every, self.dt = sy, T, jerk_every, dt
        self.peak, self.sq_sum, self.sq_at_settle = np.zeros(n), np.zeros(n), np.zeros(n)
        self.sq_at_T = np.full(n, np.nan)
        self.last_out, self.jerk, self.a_sample = np.zeros(n), np.zeros(n), np.zeros(n)
        self.max_err, self.max_delta, self.max_rate = np.zeros(n), np.zeros(n), np.zeros(n)
        self.saturated = np.zeros(n, dtype=bool)

    def update(
        self, k: int, live: np.ndarray, a_y: np.ndarray, e_y: np.ndarray, x: np.ndarray,
        rate: np.ndarray, sat: np.ndarray,
    ) -> None:  # fmt: skip
        """Step ``k``: lateral acceleration a_y, lateral error e_y, states x, applied rate."""
        dt, t = self.dt, k * self.dt
        self.peak = np.where(live, np.maximum(self.peak, np.abs(a_y)), self.peak)
        self.max_err = np.where(live, np.maximum(self.max_err, np.abs(e_y)), self.max_err)
        self.max_delta = np.where(live, np.maximum(self.max_delta, np.abs(x[:, 2])), self.max_delta)
        self.max_rate = np.where(live, np.maximum(self.max_rate, np.abs(rate)), self.max_rate)
        self.saturated |= live & sat
        if k % self.jerk_every == 0:
            if k > 0:
                j = np.abs(a_y - self.a_sample) / (self.jerk_every * dt)
                self.jerk = np.where(live, np.maximum(self.jerk, j), self.jerk)
            self.a_sample = a_y
        inside = (np.abs(x[:, 1] - self.sy) <= SETTLE_LATERAL) & (np.abs(x[:, 4]) <= SETTLE_HEADING)
        out_now = live & ~inside
        sq_next = self.sq_sum + a_y * a_y * dt
        self.last_out = np.where(out_now, t + dt, self.last_out)
        self.sq_at_settle = np.where(out_now, sq_next, self.sq_at_settle)
        first_past_T = live & np.isnan(self.sq_at_T) & (t + dt >= self.T)
        self.sq_at_T = np.where(first_past_T, sq_next, self.sq_at_T)
        self.sq_sum = np.where(live, sq_next, self.sq_sum)

    def result(self, t_end: np.ndarray, diverged: np.ndarray) -> dict[str, np.ndarray]:
        """The figures of :class:`Driven`, as arrays."""
        ok = ~diverged & (self.last_out < t_end - self.dt)
        # A lane change that never settled (or diverged) has not ended inside the window: its
        # duration is the whole window, a lower bound, never the moment it went wrong.
        duration = np.where(ok, np.maximum(self.T, self.last_out), t_end)
        at_T = np.where(np.isnan(self.sq_at_T), self.sq_sum, self.sq_at_T)
        sq = np.where(self.last_out > self.T, self.sq_at_settle, at_T)
        return {
            "peak_lateral_accel": self.peak,
            "rms_lateral_accel": np.sqrt(sq / duration),
            "lateral_jerk": self.jerk,
            "duration": duration,
            # Not settled (or diverged): the whole window, as the duration, never the moment
            # it went wrong.
            "settle_time": np.where(ok, self.last_out, t_end),
            "max_lateral_tracking_error": self.max_err,
            "max_steering_angle": self.max_delta,
            "max_steering_rate": self.max_rate,
            "steering_saturated": self.saturated,
            # Settled: inside the band for the last SETTLED_FOR before the run stopped (an early
            # stop needs that much), so a lane change still outside at its window's end is not.
            "ok": ok,
            "physical": self.peak <= PHYSICAL_LIMIT,
        }


_TRACE_KEYS = ("x", "y", "heading", "steering", "lateral_accel", "lateral_error")


def _path_errors(path: _Path, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(foot point's x (n,) m, lateral error e_y (n,) m, heading error e_ψ (n,) rad) of the
    reference points of states ``x`` against their paths."""
    X, Y = x[:, 0], x[:, 1]
    xp = path.foot(X, Y)
    yp, dyp, _ = path.eval(xp)
    theta = np.arctan(dyp)
    e_y = -(X - xp) * np.sin(theta) + (Y - yp) * np.cos(theta)
    return xp, e_y, x[:, 4] - theta


def _run(
    cfg: TrackingConfig,
    fam: Family,
    v0: np.ndarray,
    sx: np.ndarray,
    sy: np.ndarray,
    want_trace: bool,
) -> tuple[dict[str, np.ndarray], Trace | None]:
    """One chunk of lane changes: the vectorised control loop."""
    p, dt = cfg.vehicle, cfg.dt
    f = _dynamics(cfg.model)
    path = _Path(fam, sx, sy)
    n = v0.size
    law = _Law(cfg, v0)
    T = sx / v0
    t_end = T + cfg.settle_window
    steps = int(math.ceil(float(t_end.max()) / dt))
    figures = _Figures(n, sy, T, max(1, int(round(JERK_SAMPLE / dt))), dt)
    # State: ST [x, y, δ, v, ψ, ψ̇, β]; KS [x, y, δ, v, ψ]: on the old lane, straight, at V_s.
    x = np.zeros((n, 7 if cfg.model == "st" else 5))
    x[:, 3] = v0
    delta_c = np.zeros(n)  # commanded steering angle (the actuator's input, with a lag)
    u = np.zeros((n, 2))
    diverged = np.zeros(n, dtype=bool)
    rec: dict[str, list[np.ndarray]] = {key: [] for key in _TRACE_KEYS}
    for k in range(steps + 1):
        t = k * dt
        # A lane change is frozen once it has settled for good (or diverged, or its window is
        # over): its figures are its own, whatever else shares the chunk.
        settled = (t >= T) & (figures.last_out <= t - SETTLED_FOR)
        running = (t <= t_end) & ~diverged
        live = running & ~settled
        xp, e_y, e_psi = _path_errors(path, x)
        # The path's curvature now and at the preview nodes ahead (at the vehicle's speed).
        ahead = path.curvature(xp[:, None] + x[:, 3:4] * law.nodes[None, :])  # (n, M)
        rate, delta_c, sat = law.command(x, e_y, e_psi, ahead, delta_c)
        u[:, 0] = rate
        u[:, 1] = cfg.controller.speed_gain * (v0 - x[:, 3])
        # RK4, its first stage also giving this instant's lateral acceleration.
        k1 = f(x, u, p)
        a_y = _lateral_accel(cfg.model, x, k1, p)
        k2 = f(x + 0.5 * dt * k1, u, p)
        k3 = f(x + 0.5 * dt * k2, u, p)
        k4 = f(x + dt * k3, u, p)
        x_new = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        runaway = live & ~(np.abs(a_y) <= RUNAWAY_ACCEL)  # (NaN included)
        diverged |= runaway
        live &= ~runaway
        figures.update(k, live, a_y, e_y, x, rate, sat)
        if want_trace:
            for key, val in zip(_TRACE_KEYS, (x[:, 0], x[:, 1], x[:, 4], x[:, 2], a_y, e_y)):
                rec[key].append(val.copy())
        bad = live & ((np.abs(e_y) > cfg.lateral_bound) | ~np.isfinite(x_new).all(axis=1))
        diverged |= bad
        # A trace follows the vehicles to their window's end (to draw where they went); the
        # figures above are frozen once settled either way.
        moving = (running if want_trace else live) & ~bad
        x = np.where(moving[:, None], x_new, x)
        if k % 10 == 0 and not want_trace and not live.any():
            break  # every lane change has settled for good (or is over): nothing more to see
    tr = None
    if want_trace:
        tr = Trace(np.arange(steps + 1) * dt, *(np.array(rec[key]) for key in _TRACE_KEYS))
    return figures.result(t_end, diverged), tr
