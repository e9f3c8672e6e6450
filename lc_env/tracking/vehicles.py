"""CommonRoad's kinematic single-track (KS) and single-track (ST) models, for N vehicles at once.

The reference is ``commonroad-vehicle-models`` (the ``vehiclemodels`` package, 3.0.2):
``vehicle_dynamics_ks`` and ``vehicle_dynamics_st``, with the input clamping of its
``steering_constraints`` and ``acceleration_constraints``. Each function here gives the same
numbers for a whole batch of vehicles in a few numpy passes (``tests/test_vehicle_models.py``
holds them equal to the library's, vehicle by vehicle, to 1e-9 relative), and needs numpy alone:
the library is not needed to run them.

## States and inputs

Arrays are float64, one row per vehicle, SI units:

- KS, :data:`KS_STATE`: ``[x, y, delta, v, psi]``, shape (N, 5). The reference point is the
  **rear axle**: (x, y) is its position (m), v its speed (m/s, along the heading), delta the
  front wheels' steering angle (rad), psi the heading (yaw angle, rad).
- ST, :data:`ST_STATE`: ``[x, y, delta, v, psi, psi_dot, beta]``, shape (N, 7). The reference
  point is the **centre of gravity** (CoG): (x, y) its position, v its speed (the magnitude of its
  velocity, not the longitudinal component), psi_dot the yaw rate (rad/s), beta the slip angle
  at the CoG (rad, the velocity's angle to the heading).
- Inputs, shape (N, 2): ``[v_delta, a]``, the steering rate (rad/s) and the longitudinal
  acceleration (m/s²).

A single vehicle may be given as 1-D arrays ((5,) or (7,), and (2,)); the result is 1-D then.

## What the library does that a caller must know

- **The inputs are clamped inside the model**, from the state (:func:`clamp_inputs`): the
  steering rate to the set's [steering_rate_min, steering_rate_max], and to 0 when the steering
  angle is at a limit and the rate points beyond it (the angle itself is never clipped); the
  acceleration to [-a_max, a_max], above v_switch to a_max · v_switch / v (the engine's power
  limit), and to 0 at v_min or v_max when it points beyond. A controller that wants to know
  what was applied calls :func:`clamp_inputs` on its commands (in an RK4 step the clamp is
  applied at each stage's state).
- **Below |v| < 0.1 m/s** (:data:`KINEMATIC_SPEED`) the ST model switches to a kinematic form
  about the CoG: the position moves along the kinematic slip angle atan(tan(delta) · b / l), not
  the state's beta, the heading turns at the kinematic yaw rate, not the state's psi_dot, and
  psi_dot and beta follow the derivatives of their kinematic values. The library's slip-rate
  denominator there is ``1 + (tan(delta)² · b / l)²`` where the exact derivative of
  atan(tan(delta) · b / l) has ``1 + (tan(delta) · b / l)²``; it is kept, to stay the library.
- **ST's constants**: g = 9.81 m/s² (:data:`GRAVITY`); the friction coefficient mu is the tyre
  set's ``p_dy1`` and both cornering stiffnesses C_Sf = C_Sr = ``-p_ky1 / p_dy1`` (1/rad, per
  unit of normal load), the same tyres for every vehicle; the load transfer uses ``h_s``, the
  sprung mass's CoG height, not ``h_cg``. The tyres are linear with no friction limit (mu
  scales the stiffness, it caps no force): the model holds while the slip angles stay small,
  and a lateral acceleration near mu · g ≈ 10 m/s² or above is not physical.
- The KS model's (x, y) and v are the rear axle's, the ST model's the CoG's: the same numbers
  are not the same state in the two models.

## Lateral acceleration

Neither library model returns one. With the CoG's velocity v·(cos(psi + beta), sin(psi + beta)),
its acceleration over the ground is

    v̇ · e(psi + beta) + v (psi_dot + beta_dot) · n(psi + beta),

e(θ) = (cos θ, sin θ), n(θ) = (−sin θ, cos θ). Its component along the body's lateral axis
n(psi) (left, perpendicular to the heading) is :func:`lateral_acceleration`,

    a_y = v̇ sin beta + v cos beta (beta_dot + psi_dot),

what a lateral accelerometer at the CoG reads (no roll, no gravity); its component normal to the
velocity is :func:`normal_acceleration`, ``v (psi_dot + beta_dot)`` = V² κ of the CoG's path.
They differ by the slip: a_y = cos beta · a_n + sin beta · v̇. For KS the same two figures are
given at the CoG, b ahead of the rear axle, from the rigid body's kinematics (see the functions).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from lc_env.validation import as_config, as_real_array, require_float

__all__ = [
    "GRAVITY",
    "KINEMATIC_SPEED",
    "KS_STATE",
    "MODELS",
    "ST_STATE",
    "VEHICLES",
    "VehicleParameters",
    "acceleration_constraints",
    "clamp_inputs",
    "ks_dynamics",
    "lateral_acceleration",
    "normal_acceleration",
    "rk4_step",
    "st_dynamics",
    "steering_constraints",
    "vehicle_parameters",
]

GRAVITY = 9.81
"""Gravity in the ST model, m/s² (the library's own value, ``vehicle_dynamics_st``)."""

KINEMATIC_SPEED = 0.1
"""Below this |v| (m/s) the ST model uses its kinematic form (the library's switch)."""

KS_STATE = ("x", "y", "delta", "v", "psi")
"""The KS state's components, in order (reference point: the rear axle)."""

ST_STATE = ("x", "y", "delta", "v", "psi", "psi_dot", "beta")
"""The ST state's components, in order (reference point: the centre of gravity)."""

_POSITIVE = ("a", "b", "m", "I_z", "mu", "C_Sf", "C_Sr", "v_switch", "a_max", "length", "width")
_NON_NEGATIVE = ("h_cg", "h_s")


@dataclass(frozen=True)
class VehicleParameters:
    """What the KS and ST models need of a vehicle, in SI units (the library's names in brackets).

    Validated on construction: every number finite, lengths, masses, inertia, friction,
    stiffnesses, v_switch and a_max > 0, heights >= 0, the steering limits on both sides of 0
    and inside ±π/2, the rate limits on both sides of 0, v_min < v_max and v_max > 0. A
    ``ValueError`` names the field and the bad value. Build a variant of a named set with
    ``dataclasses.replace(VEHICLES["bmw320i"], name="heavy", m=1500.0)``.

    Attributes:
        name: the set's name (a key of :data:`VEHICLES` for the library's sets).
        a: distance from the centre of gravity to the front axle, m [``a``].
        b: distance from the centre of gravity to the rear axle, m [``b``].
        m: total mass, kg [``m``].
        I_z: moment of inertia in yaw, kg m² [``I_z``].
        h_cg: height of the total mass's centre of gravity, m [``h_cg``]; informative, no model
            here uses it.
        h_s: height of the sprung mass's centre of gravity, m [``h_s``]; the ST model's load
            transfer uses this one.
        mu: tyre-road friction coefficient [``tire.p_dy1``].
        C_Sf, C_Sr: front and rear cornering stiffness per unit of normal load, 1/rad
            [``-tire.p_ky1 / tire.p_dy1``, both].
        steering_min, steering_max: steering angle limits of the front wheels, rad
            [``steering.min``, ``steering.max``].
        steering_rate_min, steering_rate_max: steering rate limits, rad/s
            [``steering.v_min``, ``steering.v_max``].
        v_min, v_max: speed limits, m/s [``longitudinal.v_min``, ``.v_max``]; v_min < 0 allows
            reversing.
        v_switch: speed above which the positive acceleration is limited to
            a_max · v_switch / v, m/s [``longitudinal.v_switch``].
        a_max: largest absolute acceleration, m/s² [``longitudinal.a_max``].
        length, width: the car's body, m [``l``, ``w``].
    """

    name: str
    a: float
    b: float
    m: float
    I_z: float
    h_cg: float
    h_s: float
    mu: float
    C_Sf: float
    C_Sr: float
    steering_min: float
    steering_max: float
    steering_rate_min: float
    steering_rate_max: float
    v_min: float
    v_max: float
    v_switch: float
    a_max: float
    length: float
    width: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        for field in dataclasses.fields(self):
            if field.name == "name":
                continue
            value = getattr(self, field.name)
            if field.name in _POSITIVE:
                value = require_float(field.name, value, minimum=0.0, strict=True)
            elif field.name in _NON_NEGATIVE:
                value = require_float(field.name, value, minimum=0.0)
            else:
                value = require_float(field.name, value)
            object.__setattr__(self, field.name, value)
        half_pi = math.pi / 2
        if not -half_pi < self.steering_min < 0.0:
            raise ValueError(f"steering_min must be in (-π/2, 0) rad, got {self.steering_min!r}")
        if not 0.0 < self.steering_max < half_pi:
            raise ValueError(f"steering_max must be in (0, π/2) rad, got {self.steering_max!r}")
        if not self.steering_rate_min < 0.0:
            raise ValueError(f"steering_rate_min must be < 0, got {self.steering_rate_min!r}")
        if not self.steering_rate_max > 0.0:
            raise ValueError(f"steering_rate_max must be > 0, got {self.steering_rate_max!r}")
        if not self.v_max > 0.0:
            raise ValueError(f"v_max must be > 0, got {self.v_max!r}")
        if not self.v_min < self.v_max:
            raise ValueError(
                f"v_min must be < v_max, got v_min={self.v_min!r}, v_max={self.v_max!r}"
            )

    @property
    def wheelbase(self) -> float:
        """a + b, m."""
        return self.a + self.b


# The tyre set every vehicle shares (vehiclemodels/parameters/parameters_tire.yaml): the ST
# model's mu = p_dy1 and C_Sf = C_Sr = -p_ky1 / p_dy1, with p_dy1 = 1.0489, p_ky1 = -21.92.
_MU = 1.0489
_C_S = 20.898083706740398  # -(-21.92) / 1.0489, the float the library computes

VEHICLES: Mapping[str, VehicleParameters] = MappingProxyType(
    {
        # Copied from commonroad-vehicle-models 3.0.2 (vehiclemodels), the files
        # vehiclemodels/parameters/parameters_vehicle{1,2,3}.yaml that parameters_vehicle1/2/3()
        # load, and parameters_tire.yaml. parameters_vehicle4 (a truck with a trailer) has only
        # the kinematic single-track model with trailer (KST) and is left out.
        "ford_escort": VehicleParameters(  # parameters_vehicle1
            name="ford_escort",
            a=0.88392,
            b=1.50876,
            m=1225.8878467253344,
            I_z=1538.8533713561394,
            h_cg=0.5577840000000001,
            h_s=0.59436,
            mu=_MU,
            C_Sf=_C_S,
            C_Sr=_C_S,
            steering_min=-0.91,
            steering_max=0.91,
            steering_rate_min=-0.4,
            steering_rate_max=0.4,
            v_min=-13.9,
            v_max=45.8,
            v_switch=4.755,
            a_max=11.5,
            length=4.298,
            width=1.674,
        ),
        "bmw320i": VehicleParameters(  # parameters_vehicle2
            name="bmw320i",
            a=1.1561957064,
            b=1.4227170936,
            m=1093.2952334674046,
            I_z=1791.5995300122856,
            h_cg=0.5748689544000001,
            h_s=0.61373004,
            mu=_MU,
            C_Sf=_C_S,
            C_Sr=_C_S,
            steering_min=-1.066,
            steering_max=1.066,
            steering_rate_min=-0.4,
            steering_rate_max=0.4,
            v_min=-13.9,
            v_max=50.8,
            v_switch=7.319,
            a_max=11.5,
            length=4.508,
            width=1.61,
        ),
        "vw_vanagon": VehicleParameters(  # parameters_vehicle3
            name="vw_vanagon",
            a=1.1507916024,
            b=1.3211363976000001,
            m=1478.8979637767998,
            I_z=2473.1176915564442,
            h_cg=0.7478167416,
            h_s=0.804490644,
            mu=_MU,
            C_Sf=_C_S,
            C_Sr=_C_S,
            steering_min=-1.023,
            steering_max=1.023,
            steering_rate_min=-0.4,
            steering_rate_max=0.4,
            v_min=-11.2,
            v_max=41.7,
            v_switch=7.824,
            a_max=11.5,
            length=4.569,
            width=1.844,
        ),
    }
)
"""The library's passenger-car parameter sets by name: ``"ford_escort"`` (``parameters_vehicle1``),
``"bmw320i"`` (``parameters_vehicle2``) and ``"vw_vanagon"`` (``parameters_vehicle3``)."""

VehicleSpec = str | VehicleParameters | Mapping[str, Any]


def vehicle_parameters(vehicle: VehicleSpec) -> VehicleParameters:
    """The parameter set ``vehicle`` names: a key of :data:`VEHICLES`, a
    :class:`VehicleParameters` (returned as is) or a mapping of all its fields (a custom set).

    Raises ``ValueError`` for an unknown name (listing the valid ones), a mapping with unknown or
    missing keys (naming them) or a bad value (naming the field).
    """
    if isinstance(vehicle, VehicleParameters):
        return vehicle
    if isinstance(vehicle, str):
        try:
            return VEHICLES[vehicle]
        except KeyError:
            raise ValueError(
                f"vehicle must be one of {', '.join(map(repr, VEHICLES))} (or a "
                f"VehicleParameters, or a mapping of its fields), got {vehicle!r}"
            ) from None
    if isinstance(vehicle, Mapping):
        missing = [f.name for f in dataclasses.fields(VehicleParameters) if f.name not in vehicle]
        if missing:
            raise ValueError(
                f"vehicle: missing key(s) {', '.join(map(repr, missing))} for VehicleParameters "
                "(a custom set gives every field; dataclasses.replace varies a named one)"
            )
        return as_config("vehicle", vehicle, VehicleParameters)
    raise ValueError(
        f"vehicle must be one of {', '.join(map(repr, VEHICLES))}, a VehicleParameters or a "
        f"mapping of its fields, got {vehicle!r}"
    )


class _Coefficients(NamedTuple):
    """Parameter combinations of the models, computed once per parameter set."""

    delta_min: float
    delta_max: float
    rate_min: float
    rate_max: float
    v_min: float
    v_max: float
    v_switch: float
    a_max: float
    neg_a_max: float
    a_max_v_switch: float  # a_max * v_switch, as the library multiplies it before dividing by v
    b: float
    wheelbase: float
    b_over_l: float
    # ST above KINEMATIC_SPEED, linear in the applied acceleration a:
    #   psi_ddot = (A0 + A1 a) psi_dot / v + (B0 + B1 a) beta + (C0 + C1 a) delta
    #   beta_dot = ((D0 + D1 a) / v² - 1) psi_dot + ((F0 + F1 a) delta - (E0 + E1 a) beta) / v
    A0: float
    A1: float
    B0: float
    B1: float
    C0: float
    C1: float
    D0: float
    D1: float
    E0: float
    E1: float
    F0: float
    F1: float


@functools.lru_cache(maxsize=64)
def _coefficients(p: VehicleParameters) -> _Coefficients:
    lf, lr, h, g = p.a, p.b, p.h_s, GRAVITY
    cf, cr, lwb = p.C_Sf, p.C_Sr, p.a + p.b
    # The library's normal loads per unit mass: front g lr - a h, rear g lf + a h.
    k = p.mu * p.m / (p.I_z * lwb)
    kb = p.mu / lwb
    return _Coefficients(
        delta_min=p.steering_min,
        delta_max=p.steering_max,
        rate_min=p.steering_rate_min,
        rate_max=p.steering_rate_max,
        v_min=p.v_min,
        v_max=p.v_max,
        v_switch=p.v_switch,
        a_max=p.a_max,
        neg_a_max=-p.a_max,
        a_max_v_switch=p.a_max * p.v_switch,
        b=lr,
        wheelbase=lwb,
        b_over_l=lr / lwb,
        A0=-k * (lf**2 * cf * g * lr + lr**2 * cr * g * lf),
        A1=-k * h * (lr**2 * cr - lf**2 * cf),
        B0=k * (lr * cr * g * lf - lf * cf * g * lr),
        B1=k * h * (lr * cr + lf * cf),
        C0=k * lf * cf * g * lr,
        C1=-k * lf * cf * h,
        D0=kb * (cr * g * lf * lr - cf * g * lr * lf),
        D1=kb * h * (cr * lr + cf * lf),
        E0=kb * (cr * g * lf + cf * g * lr),
        E1=kb * h * (cr - cf),
        F0=kb * cf * g * lr,
        F1=-kb * cf * h,
    )


def _floats(name: str, value: object) -> np.ndarray:
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        return value
    return as_real_array(name, value)


def _batch(
    x: object, u: object, widths: tuple[int, ...] | None
) -> tuple[np.ndarray, np.ndarray, bool]:
    """(x as (N, n_x), u as (N, 2), whether they were one vehicle's 1-D arrays), with n_x one of
    ``widths`` (any if None), or a ValueError naming the shapes."""
    xs, us = _floats("x", x), _floats("u", u)
    if xs.ndim == 1 and (widths is None or xs.shape[0] in widths):
        if us.shape != (2,):
            raise ValueError(f"u must have shape (2,) for one state x, got {us.shape}")
        return xs[None, :], us[None, :], True
    if xs.ndim != 2 or (widths is not None and xs.shape[1] not in widths):
        want = " or ".join(f"(N, {w})" for w in widths) if widths else "(N, n_x)"
        raise ValueError(f"x must have shape {want} (1-D for one vehicle), got {xs.shape}")
    if us.shape != (xs.shape[0], 2):
        raise ValueError(
            f"u must have shape ({xs.shape[0]}, 2) for x of shape {xs.shape}, got {us.shape}"
        )
    return xs, us, False


# The cores work on the transposed layout: x (n_x, N), u (2, N), the derivative f (n_x, N) and a
# scratch block work (WORK_ROWS, N), one row per component. The public functions pass
# transposed views of their (N, n_x) arrays; rk4_step copies the batch once into contiguous
# rows (which the ufuncs read several times faster than a column) and reuses its buffers
# between calls (fresh memory costs page faults, up to as much as the arithmetic).

_WORK_ROWS = 3


def _steer(delta: np.ndarray, v_delta: np.ndarray, c: _Coefficients, out: np.ndarray) -> None:
    """The library's steering_constraints into ``out``: the rate clipped to its limits, and 0
    where the angle is at a limit and the rate points beyond it."""
    np.maximum(v_delta, c.rate_min, out=out)
    np.minimum(out, c.rate_max, out=out)
    at_limit = (delta <= c.delta_min) | (delta >= c.delta_max)
    if at_limit.any():
        blocked = ((delta <= c.delta_min) & (v_delta <= 0)) | (
            (delta >= c.delta_max) & (v_delta >= 0)
        )
        out[blocked] = 0.0


def _accel(
    v: np.ndarray, a: np.ndarray, c: _Coefficients, out: np.ndarray, work: np.ndarray
) -> None:
    """The library's acceleration_constraints into ``out`` (``work``: a scratch row):
    [-a_max, a_max], at most a_max v_switch / v above v_switch (below a_max there, so one more
    minimum is the library's elif chain), and 0 at v_min or v_max when ``a`` points beyond."""
    np.maximum(a, c.neg_a_max, out=out)
    np.minimum(out, c.a_max, out=out)
    fast = v > c.v_switch
    if fast.any():
        work.fill(np.inf)
        np.divide(c.a_max_v_switch, v, out=work, where=fast)
        np.minimum(out, work, out=out)
    at_limit = (v <= c.v_min) | (v >= c.v_max)
    if at_limit.any():
        blocked = ((v <= c.v_min) & (a <= 0)) | ((v >= c.v_max) & (a >= 0))
        out[blocked] = 0.0


def _ks(x: np.ndarray, u: np.ndarray, c: _Coefficients, f: np.ndarray, work: np.ndarray) -> None:
    """KS: f = [v cos psi, v sin psi, v_delta, a, v / l tan delta] (rows), inputs clamped."""
    v = x[3]
    _steer(x[2], u[0], c, f[2])
    _accel(v, u[1], c, f[3], work[0])
    np.cos(x[4], out=f[0])
    f[0] *= v
    np.sin(x[4], out=f[1])
    f[1] *= v
    np.divide(v, c.wheelbase, out=f[4])
    f[4] *= np.tan(x[2], out=work[0])


def _st(x: np.ndarray, u: np.ndarray, c: _Coefficients, f: np.ndarray, work: np.ndarray) -> None:
    """ST (rows), inputs clamped; the library's kinematic form where |v| < KINEMATIC_SPEED."""
    delta, v, psi_dot, beta = x[2], x[3], x[5], x[6]
    rate, acc = f[2], f[3]
    inv_v, term, side = work[0], work[1], work[2]
    _steer(delta, u[0], c, rate)
    _accel(v, u[1], c, acc, inv_v)
    np.copyto(f[4], psi_dot)
    angle = np.add(beta, x[4], out=side)
    np.cos(angle, out=f[0])
    f[0] *= v
    np.sin(angle, out=f[1])
    f[1] *= v
    slow = np.abs(v, out=inv_v) < KINEMATIC_SPEED
    any_slow = bool(slow.any())
    np.copyto(inv_v, v)
    if any_slow:
        inv_v[slow] = 1.0  # those take the kinematic form below
    np.divide(1.0, inv_v, out=inv_v)
    # psi_ddot = (A0 + A1 a) psi_dot / v + (B0 + B1 a) beta + (C0 + C1 a) delta
    out = f[5]
    np.multiply(acc, c.A1, out=out)
    out += c.A0
    out *= inv_v
    out *= psi_dot
    np.multiply(acc, c.B1, out=term)
    term += c.B0
    term *= beta
    out += term
    np.multiply(acc, c.C1, out=term)
    term += c.C0
    term *= delta
    out += term
    # beta_dot = ((D0 + D1 a) / v² - 1) psi_dot + ((F0 + F1 a) delta - (E0 + E1 a) beta) / v
    out = f[6]
    np.multiply(acc, c.D1, out=out)
    out += c.D0
    out *= inv_v
    out *= inv_v
    out -= 1.0
    out *= psi_dot
    np.multiply(acc, c.F1, out=term)
    term += c.F0
    term *= delta
    np.multiply(acc, c.E1, out=side)
    side += c.E0
    side *= beta
    term -= side
    term *= inv_v
    out += term
    if any_slow:
        cols = np.flatnonzero(slow)
        f[:, cols] = _st_kinematic(x[:, cols], rate[cols], acc[cols], c)


def _st_kinematic(x: np.ndarray, rate: np.ndarray, acc: np.ndarray, c: _Coefficients) -> np.ndarray:
    """The library's ST below KINEMATIC_SPEED (rows): ``vehicle_dynamics_ks_cog`` and the
    derivatives of the kinematic yaw rate and slip angle, with the library's slip-rate
    denominator, in the library's order of operations."""
    delta, v, psi, beta = x[2], x[3], x[4], x[6]
    lwb = c.wheelbase
    tan_d = np.tan(delta)
    beta_ks = np.arctan(tan_d * c.b / lwb)
    cos_d2 = np.cos(delta) ** 2
    d_beta = (c.b * rate) / (lwb * cos_d2 * (1 + (tan_d**2 * c.b / lwb) ** 2))
    dd_psi = (
        1
        / lwb
        * (
            acc * np.cos(beta) * tan_d
            - v * np.sin(beta) * d_beta * tan_d
            + v * np.cos(beta) * rate / cos_d2
        )
    )
    return np.stack(
        [
            v * np.cos(beta_ks + psi),
            v * np.sin(beta_ks + psi),
            rate,
            acc,
            v * np.cos(beta_ks) * tan_d / lwb,
            dd_psi,
            d_beta,
        ]
    )


def _shaped(f: np.ndarray, single: bool) -> np.ndarray:
    """One vehicle's row (a 0-d array for a per-vehicle figure), or the batch as it is."""
    return f.reshape(f.shape[1:]) if single else f


def steering_constraints(delta: object, v_delta: object, p: VehicleSpec) -> np.ndarray:
    """The steering rate the library applies (its ``steering_constraints``, vectorized).

    Args:
        delta: steering angles, rad, any shape.
        v_delta: commanded steering rates, rad/s, the same shape (or broadcastable).
        p: the vehicle (:func:`vehicle_parameters`).

    Returns:
        The rates clipped to [steering_rate_min, steering_rate_max], and 0 where the angle is at
        or beyond a limit with the rate pointing further out (delta <= steering_min and
        v_delta <= 0, or delta >= steering_max and v_delta >= 0). Float64, the broadcast shape.
    """
    c = _coefficients(vehicle_parameters(p))
    d, r = np.broadcast_arrays(_floats("delta", delta), _floats("v_delta", v_delta))
    out = np.empty(d.shape)
    _steer(d, r, c, out)
    return out


def acceleration_constraints(v: object, a: object, p: VehicleSpec) -> np.ndarray:
    """The longitudinal acceleration the library applies (its ``acceleration_constraints``,
    vectorized).

    Args:
        v: speeds, m/s, any shape.
        a: commanded accelerations, m/s², the same shape (or broadcastable).
        p: the vehicle (:func:`vehicle_parameters`).

    Returns:
        ``a`` clipped to [-a_max, a_max], above v_switch to at most a_max · v_switch / v, and 0
        where v <= v_min with a <= 0 or v >= v_max with a >= 0. Float64, the broadcast shape.
    """
    c = _coefficients(vehicle_parameters(p))
    vv, aa = np.broadcast_arrays(_floats("v", v), _floats("a", a))
    out = np.empty(vv.shape)
    _accel(vv, aa, c, out, np.empty(vv.shape))
    return out


def clamp_inputs(x: object, u: object, p: VehicleSpec) -> np.ndarray:
    """The inputs the KS or ST model applies at states ``x`` for commands ``u``.

    Both models clamp their inputs inside (the library's ``steering_constraints`` and
    ``acceleration_constraints``); call this to know what was applied.

    Args:
        x: KS states (N, 5) or ST states (N, 7), or one state (5,) / (7,); only delta
            (column 2) and v (column 3) matter.
        u: commands (N, 2) (or (2,)): steering rate, rad/s, and acceleration, m/s².
        p: the vehicle (:func:`vehicle_parameters`).

    Returns:
        The applied [steering rate, acceleration], float64, the shape of ``u``.
    """
    xs, us, single = _batch(x, u, (5, 7))
    c = _coefficients(vehicle_parameters(p))
    out = np.empty(us.shape)
    _steer(xs[:, 2], us[:, 0], c, out[:, 0])
    _accel(xs[:, 3], us[:, 1], c, out[:, 1], np.empty(len(xs)))
    return _shaped(out, single)


def ks_dynamics(x: object, u: object, p: VehicleSpec) -> np.ndarray:
    """The kinematic single-track model's state derivative (the library's ``vehicle_dynamics_ks``).

    Args:
        x: states (N, 5) (or (5,)): [x (m), y (m), steering angle delta (rad), speed v (m/s),
            heading psi (rad)], the rear axle as reference point.
        u: commands (N, 2) (or (2,)): [steering rate (rad/s), acceleration (m/s²)], clamped as the
            library does (:func:`clamp_inputs`).
        p: the vehicle (:func:`vehicle_parameters`).

    Returns:
        dx/dt, the shape of ``x``: [v cos psi, v sin psi, v_delta, a, v tan(delta) / l], with l
        the wheelbase and (v_delta, a) the clamped inputs.
    """
    xs, us, single = _batch(x, u, (5,))
    f = np.empty(xs.shape)
    _ks(xs.T, us.T, _coefficients(vehicle_parameters(p)), f.T, np.empty((1, len(xs))))
    return _shaped(f, single)


def st_dynamics(x: object, u: object, p: VehicleSpec) -> np.ndarray:
    """The single-track model's state derivative (the library's ``vehicle_dynamics_st``).

    Linear tyres (cornering stiffness times normal load, with the load transfer of the
    acceleration), about the centre of gravity; below |v| < :data:`KINEMATIC_SPEED` the
    library's kinematic form (module docstring).

    Args:
        x: states (N, 7) (or (7,)): [x (m), y (m), steering angle delta (rad), CoG speed v (m/s),
            heading psi (rad), yaw rate psi_dot (rad/s), slip angle beta (rad)].
        u: commands (N, 2) (or (2,)): [steering rate (rad/s), acceleration (m/s²)], clamped as the
            library does (:func:`clamp_inputs`).
        p: the vehicle (:func:`vehicle_parameters`).

    Returns:
        dx/dt, the shape of ``x``: [v cos(psi + beta), v sin(psi + beta), v_delta, a, psi_dot,
        psi_ddot (rad/s²), beta_dot (rad/s)].
    """
    xs, us, single = _batch(x, u, (7,))
    f = np.empty(xs.shape)
    work = np.empty((_WORK_ROWS, len(xs)))
    _st(xs.T, us.T, _coefficients(vehicle_parameters(p)), f.T, work)
    return _shaped(f, single)


MODELS: Mapping[str, Callable[[Any, Any, VehicleSpec], np.ndarray]] = MappingProxyType(
    {"ks": ks_dynamics, "st": st_dynamics}
)
"""The models by name: ``"ks"`` → :func:`ks_dynamics`, ``"st"`` → :func:`st_dynamics`."""

_Core = Callable[[np.ndarray, np.ndarray, _Coefficients, np.ndarray, np.ndarray], None]
_CORES: dict[object, tuple[_Core, int]] = {ks_dynamics: (_ks, 5), st_dynamics: (_st, 7)}

_BUFFERS = threading.local()
_BUFFER_SIZES = 4
_BUFFER_BYTES = 32 * 2**20


def _rk4_buffers(n_x: int, n: int, reuse: bool) -> np.ndarray:
    """A (4 n_x + 2 + _WORK_ROWS, n) block: sum, stage state, slope, x and u as rows, scratch.
    For the known models it is kept per thread for the next call of the same size (at most
    _BUFFER_SIZES sizes of at most _BUFFER_BYTES each); a user's model, which could call
    rk4_step itself, gets a fresh one."""
    rows = 4 * n_x + 2 + _WORK_ROWS
    if not reuse or rows * n * 8 > _BUFFER_BYTES:
        return np.empty((rows, n))
    kept: dict[tuple[int, int], np.ndarray] | None = getattr(_BUFFERS, "blocks", None)
    if kept is None:
        kept = _BUFFERS.blocks = {}
    block = kept.pop((n_x, n), None)
    if block is None:
        block = np.empty((rows, n))
        while len(kept) >= _BUFFER_SIZES:
            kept.pop(next(iter(kept)))
    kept[(n_x, n)] = block  # the most recent last
    return block


def rk4_step(
    f: Callable[[np.ndarray, np.ndarray, VehicleParameters], Any],
    x: object,
    u: object,
    p: VehicleSpec,
    dt: float,
    *,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """One classic Runge–Kutta (RK4) step of ``dx/dt = f(x, u, p)``, the inputs held over it.

    ``x + dt/6 (k1 + 2 k2 + 2 k3 + k4)`` with k1 = f(x), k2 = f(x + dt/2 k1),
    k3 = f(x + dt/2 k2), k4 = f(x + dt k3). With :func:`ks_dynamics` or :func:`st_dynamics` the
    inputs are clamped at each stage's state, as a per-vehicle RK4 on the library's function
    does, and the step runs on contiguous buffers kept between calls (per thread, for the four
    batch sizes used last, each (4 n_x + 5) × N floats up to 32 MB): fresh memory for every
    step would cost as much again in page faults at N = 10,000.

    Args:
        f: the model: :func:`ks_dynamics`, :func:`st_dynamics` or any vectorized ``f(x, u, p)``
            returning an array of the shape of ``x``.
        x: states (N, n_x) (or (n_x,)).
        u: commands (N, 2) (or (2,)), held over the step.
        p: the vehicle (:func:`vehicle_parameters`).
        dt: the step, s (> 0).
        out: a float64 array of the shape of ``x`` to write the result into (``x`` itself
            steps in place); a new array if None.

    Returns:
        The states after ``dt``, the shape of ``x`` (``out`` if given).
    """
    params = vehicle_parameters(p)
    h = require_float("dt", dt, minimum=0.0, strict=True)
    c = _coefficients(params)
    known = _CORES.get(f)
    core: _Core
    if known is not None:
        core = known[0]
        xs, us, single = _batch(x, u, (known[1],))
    else:
        xs, us, single = _batch(x, u, None)

        def core(
            state: np.ndarray, _u: np.ndarray, _c: _Coefficients, slope: np.ndarray, _w: np.ndarray
        ) -> None:
            value = np.asarray(f(state.T, us, params), dtype=np.float64)
            if value.shape != xs.shape:
                raise ValueError(f"f returned shape {value.shape} for states of shape {xs.shape}")
            slope[...] = value.T

    result = _output(out, xs.shape, single)
    n, n_x = xs.shape
    block = _rk4_buffers(n_x, n, reuse=known is not None)
    total, state, slope = block[:n_x], block[n_x : 2 * n_x], block[2 * n_x : 3 * n_x]
    xt, ut, work = block[3 * n_x : 4 * n_x], block[4 * n_x : 4 * n_x + 2], block[4 * n_x + 2 :]
    np.copyto(xt, xs.T)
    np.copyto(ut, us.T)
    core(xt, ut, c, total, work)  # k1
    np.multiply(total, h / 2, out=state)
    state += xt
    core(state, ut, c, slope, work)  # k2
    np.multiply(slope, h / 2, out=state)
    state += xt
    slope *= 2.0
    total += slope
    core(state, ut, c, slope, work)  # k3
    np.multiply(slope, h, out=state)
    state += xt
    slope *= 2.0
    total += slope
    core(state, ut, c, slope, work)  # k4
    total += slope
    total *= h / 6
    np.add(xt, total, out=result.T)
    return out if out is not None else _shaped(result, single)


def _output(out: np.ndarray | None, shape: tuple[int, ...], single: bool) -> np.ndarray:
    """``out`` as the (N, n_x) array to write into (a new one if None), or a ValueError."""
    if out is None:
        return np.empty(shape)
    want = shape[1:] if single else shape
    if not isinstance(out, np.ndarray) or out.dtype != np.float64 or out.shape != want:
        what = f"{type(out).__name__} {getattr(out, 'dtype', '')} {np.shape(out)}"
        raise ValueError(f"out must be a float64 array of shape {want}, got {what}")
    if not out.flags.writeable:
        raise ValueError("out must be writeable")
    return out[None, :] if single else out  # a view, whatever out's strides


def _model_of(x: np.ndarray) -> str:
    if x.ndim == 2 and x.shape[1] == 7:
        return "st"
    if x.ndim == 2 and x.shape[1] == 5:
        return "ks"
    raise ValueError(f"x must be KS states (N, 5) or ST states (N, 7), got shape {x.shape}")


def _states_and_rates(x: object, xdot: object) -> tuple[np.ndarray, np.ndarray, bool]:
    xs, ds = _floats("x", x), _floats("xdot", xdot)
    single = xs.ndim == 1
    if single:
        xs, ds = xs[None, :], ds[None, :] if ds.ndim == 1 else ds
    _model_of(xs)
    if ds.shape != xs.shape:
        raise ValueError(f"xdot must have the shape of x, {xs.shape}, got {ds.shape}")
    return xs, ds, single


def _ks_cog(x: np.ndarray, xdot: np.ndarray, p: VehicleSpec | None) -> tuple[np.ndarray, ...]:
    """The KS CoG's speed, slip-free body-frame velocity and acceleration components:
    (v, b psi_dot, a_lon, a_lat), from the rear axle's motion and the rigid body."""
    if p is None:
        raise ValueError(
            "a KS state's acceleration at the centre of gravity needs the vehicle p "
            "(b ahead of the rear axle, the KS reference point)"
        )
    params = vehicle_parameters(p)
    b, lwb = params.b, params.wheelbase
    v, delta = x[:, 3], x[:, 2]
    v_dot, delta_dot, psi_dot = xdot[:, 3], xdot[:, 2], xdot[:, 4]
    tan_d = np.tan(delta)
    psi_ddot = (v_dot * tan_d + v * delta_dot * (1.0 + tan_d**2)) / lwb
    a_lon = v_dot - b * psi_dot**2
    a_lat = v * psi_dot + b * psi_ddot
    return v, b * psi_dot, a_lon, a_lat


def lateral_acceleration(x: object, xdot: object, p: VehicleSpec | None = None) -> np.ndarray:
    """The centre of gravity's acceleration along the body's lateral axis, m/s².

    The lateral axis is perpendicular to the heading psi, positive to the left: the reading of a
    lateral accelerometer at the CoG (no roll, no gravity), over the ground (inertial).

    - ST: ``v̇ sin beta + v cos beta (beta_dot + psi_dot)``, with v̇ and beta_dot from ``xdot``
      and v, beta, psi_dot from ``x`` (module docstring for the derivation).
    - KS: the CoG is b ahead of the rear axle, whose velocity v lies along the heading, so
      (rigid body) the CoG's lateral acceleration is ``v psi_dot + b psi_ddot``, with
      psi_dot = v tan(delta) / l and psi_ddot = (v̇ tan(delta) + v delta_dot / cos²(delta)) / l.
      The rear axle's own is ``v psi_dot``. Needs ``p``.

    Args:
        x: states, KS (N, 5) or ST (N, 7) (or one, 1-D).
        xdot: their derivatives (:func:`ks_dynamics`, :func:`st_dynamics`), the same shape.
        p: the vehicle; needed for KS only.

    Returns:
        a_y, shape (N,) (a 0-d array for one state).
    """
    xs, ds, single = _states_and_rates(x, xdot)
    if _model_of(xs) == "st":
        if p is not None:
            vehicle_parameters(p)  # refused if bad, though ST needs none
        v, beta = xs[:, 3], xs[:, 6]
        out = ds[:, 3] * np.sin(beta) + v * np.cos(beta) * (ds[:, 6] + xs[:, 5])
    else:
        out = _ks_cog(xs, ds, p)[3]
    return _shaped(out, single)


def normal_acceleration(x: object, xdot: object, p: VehicleSpec | None = None) -> np.ndarray:
    """The centre of gravity's acceleration normal to its velocity, m/s²: V² κ of the CoG's path,
    positive to the left of the direction of travel.

    - ST: ``|v| (psi_dot + beta_dot)``: the velocity's direction psi + beta turns at
      psi_dot + beta_dot. It differs from :func:`lateral_acceleration` by the slip:
      a_y = cos beta · a_n + sin beta · v̇ (for v > 0).
    - KS: the CoG's velocity is (v, b psi_dot) in the body frame, so
      a_n = (v a_lat - b psi_dot a_lon) / sqrt(v² + b² psi_dot²) with a_lat the CoG's
      :func:`lateral_acceleration` and a_lon = v̇ - b psi_dot²; 0 at rest. Needs ``p``.

    Args:
        x: states, KS (N, 5) or ST (N, 7) (or one, 1-D).
        xdot: their derivatives, the same shape.
        p: the vehicle; needed for KS only.

    Returns:
        a_n, shape (N,) (a 0-d array for one state).
    """
    xs, ds, single = _states_and_rates(x, xdot)
    if _model_of(xs) == "st":
        if p is not None:
            vehicle_parameters(p)
        out = np.abs(xs[:, 3]) * (xs[:, 5] + ds[:, 6])
    else:
        v, w, a_lon, a_lat = _ks_cog(xs, ds, p)
        speed = np.hypot(v, w)
        out = np.zeros_like(speed)
        np.divide(v * a_lat - w * a_lon, speed, out=out, where=speed > 0)
    return _shaped(out, single)
