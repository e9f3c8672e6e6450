"""The vectorized KS and ST models (lc_env.tracking.vehicles) equal commonroad-vehicle-models'.

The library (``vehiclemodels``, the ``commonroad`` extra) is the reference: on 10⁴ seeded
random states and inputs per vehicle and model, every derivative equals the library's
per-vehicle function to 1e-9 relative, one RK4 step equals a per-vehicle RK4 on the library's
function, and the parameter literals equal the library's sets. Those tests are skipped without
the library; the rest (its own unit-test values, the accelerations, bad input) run anyway.

A library call takes about 2.5 µs (3–5 µs with the list conversion), so the 6 × 10⁴ reference
calls cost about 0.3 s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lc_env.tracking import (
    KS_STATE,
    ST_STATE,
    VEHICLES,
    VehicleParameters,
    acceleration_constraints,
    clamp_inputs,
    ks_dynamics,
    lateral_acceleration,
    normal_acceleration,
    rk4_step,
    st_dynamics,
    steering_constraints,
    vehicle_parameters,
)

LIBRARY_ID = {"ford_escort": 1, "bmw320i": 2, "vw_vanagon": 3}
"""Our names → the library's ``parameters_vehicle{id}``."""

N = 10_000
RTOL = 1e-9


@pytest.fixture(scope="module")
def lib():
    """The library's modules, or a skip."""
    pytest.importorskip("vehiclemodels")
    from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    params = {name: setup_vehicle_parameters(vehicle_id=i) for name, i in LIBRARY_ID.items()}
    return {"ks": vehicle_dynamics_ks, "st": vehicle_dynamics_st, "params": params}


def random_batch(p: VehicleParameters, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n ST states and inputs (KS takes the first five columns), physically meaningful but
    reaching every branch of the library: speeds 0.05–40 m/s with a tenth in 0.05–0.15 (around
    the ST's switch at 0.1, some exactly 0.1), steering angles to 1.2× the limits (some exactly
    at them), steering rates to 2.5× the limits (some 0), accelerations to ±15 m/s² (beyond
    a_max = 11.5 and the power limit above v_switch), |beta| <= 0.2 rad, |psi_dot| <= 1 rad/s."""
    rng = np.random.default_rng(seed)
    x = np.empty((n, 7))
    x[:, :2] = rng.uniform(-200.0, 200.0, (n, 2))
    x[:, 2] = rng.uniform(-1.2, 1.2, n) * p.steering_max
    x[:, 3] = rng.uniform(0.15, 40.0, n)
    slow = rng.random(n) < 0.1
    x[slow, 3] = rng.uniform(0.05, 0.15, slow.sum())
    x[:, 4] = rng.uniform(-math.pi, math.pi, n)
    x[:, 5] = rng.uniform(-1.0, 1.0, n)
    x[:, 6] = rng.uniform(-0.2, 0.2, n)
    u = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-15.0, 15.0, n)])
    edge = rng.choice(n, 60, replace=False)
    x[edge[:10], 2] = p.steering_max
    x[edge[10:20], 2] = p.steering_min
    u[edge[20:30], 0] = 0.0
    x[edge[30:40], 3] = 0.1
    u[edge[40:50], 1] = 0.0
    x[edge[50:], 3] = p.v_switch
    return x, u


def library_derivatives(fun, x: np.ndarray, u: np.ndarray, p) -> np.ndarray:
    return np.array([fun(xi, ui, p) for xi, ui in zip(x.tolist(), u.tolist())], dtype=float)


def relative_error(mine: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max pure relative error per component, max error against the tolerance's scale).

    The scale is max(|ref|, typical) with typical the component's median |ref| over the
    batch: psi_ddot and beta_dot are sums of terms of both signs (the front and rear tyres'
    forces, the yaw-rate and slip feedbacks), whose rounding, about 1e-16 of the terms (which
    reach 1e4 for beta_dot at 0.1 m/s), both implementations carry. Where the terms nearly
    cancel the result is ~0 and its relative error measures that rounding, not a difference
    of model, so there the error is taken relative to the component's typical size instead."""
    diff = np.abs(mine - ref)
    with np.errstate(divide="ignore", invalid="ignore"):
        pure = np.where(diff == 0, 0.0, diff / np.abs(ref)).max(axis=0)
    typical = np.maximum(np.median(np.abs(ref), axis=0), 1e-300)
    return pure, (diff / np.maximum(np.abs(ref), typical)).max(axis=0)


@pytest.mark.parametrize("name", list(LIBRARY_ID))
@pytest.mark.parametrize("model", ["ks", "st"])
def test_derivatives_equal_the_librarys(lib, model, name):
    p = VEHICLES[name]
    x, u = random_batch(p, N, seed=LIBRARY_ID[name] + (10 if model == "st" else 0))
    if model == "ks":
        x = np.ascontiguousarray(x[:, :5])
    mine = (ks_dynamics if model == "ks" else st_dynamics)(x, u, p)
    ref = library_derivatives(lib[model], x, u, lib["params"][name])
    pure, scaled = relative_error(mine, ref)
    names = KS_STATE if model == "ks" else ST_STATE
    assert scaled.max() <= RTOL, dict(zip(names, scaled))
    # What the check found (measured, seeded): KS bitwise equal; ST equal but psi_ddot and
    # beta_dot, whose worst pure relative error is ~2e-12 (a near-cancelling sum).
    assert pure.max() <= 1e-10, dict(zip(names, pure))


@pytest.mark.parametrize("name", list(LIBRARY_ID))
def test_the_clamped_inputs_are_the_librarys(lib, name):
    from vehiclemodels.utils.acceleration_constraints import acceleration_constraints as lib_acc
    from vehiclemodels.utils.steering_constraints import steering_constraints as lib_steer

    p, lp = VEHICLES[name], lib["params"][name]
    x, u = random_batch(p, 2_000, seed=20 + LIBRARY_ID[name])
    # The speed limits too: at, beyond and below v_min and v_max, with a of both signs and 0.
    x[:12, 3] = [p.v_min, p.v_min - 1, p.v_max, p.v_max + 1] * 3
    u[:12, 1] = [-1.0] * 4 + [1.0] * 4 + [0.0] * 4
    got = clamp_inputs(x, u, p)
    want = [
        (lib_steer(d, r, lp.steering), lib_acc(v, a, lp.longitudinal))
        for d, v, r, a in zip(
            x[:, 2].tolist(), x[:, 3].tolist(), u[:, 0].tolist(), u[:, 1].tolist()
        )
    ]
    np.testing.assert_array_equal(got, np.array(want, dtype=float))
    np.testing.assert_array_equal(steering_constraints(x[:, 2], u[:, 0], p), got[:, 0])
    np.testing.assert_array_equal(acceleration_constraints(x[:, 3], u[:, 1], p), got[:, 1])
    assert (got[:, 0] == 0).sum() > 10 and (np.abs(got[:, 0]) == 0.4).sum() > 500
    assert (got[:12, 1] == 0).sum() == 8  # pointing beyond a limit, or zero already


def library_rk4(fun, x: list[float], u: list[float], p, dt: float) -> list[float]:
    """A per-vehicle classic RK4 on the library's function, inputs held over the step."""
    k1 = fun(x, u, p)
    k2 = fun([a + dt / 2 * k for a, k in zip(x, k1)], u, p)
    k3 = fun([a + dt / 2 * k for a, k in zip(x, k2)], u, p)
    k4 = fun([a + dt * k for a, k in zip(x, k3)], u, p)
    return [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]


@pytest.mark.parametrize("name", list(LIBRARY_ID))
@pytest.mark.parametrize("model", ["ks", "st"])
def test_an_rk4_step_equals_a_per_vehicle_rk4_on_the_library(lib, model, name):
    p, dt, n = VEHICLES[name], 0.01, 2_000
    x, u = random_batch(p, n, seed=30 + LIBRARY_ID[name])
    if model == "ks":
        x = np.ascontiguousarray(x[:, :5])
    mine = rk4_step(ks_dynamics if model == "ks" else st_dynamics, x, u, p, dt)
    ref = np.array(
        [
            library_rk4(lib[model], xi, ui, lib["params"][name], dt)
            for xi, ui in zip(x.tolist(), u.tolist())
        ]
    )
    # The step's increment, not the state (whose x, y of up to 200 m would hide it).
    _, scaled = relative_error((mine - x) / dt, (ref - x) / dt)
    assert scaled.max() <= RTOL


def test_the_parameter_literals_are_the_librarys(lib):
    for name, ours in VEHICLES.items():
        theirs = lib["params"][name]
        s, lon, tire = theirs.steering, theirs.longitudinal, theirs.tire
        want = {
            "a": theirs.a, "b": theirs.b, "m": theirs.m, "I_z": theirs.I_z,
            "h_cg": theirs.h_cg, "h_s": theirs.h_s, "mu": tire.p_dy1,
            "C_Sf": -tire.p_ky1 / tire.p_dy1, "C_Sr": -tire.p_ky1 / tire.p_dy1,
            "steering_min": s.min, "steering_max": s.max,
            "steering_rate_min": s.v_min, "steering_rate_max": s.v_max,
            "v_min": lon.v_min, "v_max": lon.v_max, "v_switch": lon.v_switch,
            "a_max": lon.a_max, "length": theirs.l, "width": theirs.w,
        }  # fmt: skip
        got = {k: getattr(ours, k) for k in want}
        assert got == want, name  # exactly: the same floats
        assert ours.name == name and vehicle_parameters(name) is ours
    assert set(VEHICLES) == {"ford_escort", "bmw320i", "vw_vanagon"}  # not the truck (KST)


# ------------------------------------------------------------- without the library


def test_the_librarys_own_unit_test_values():
    # vehiclemodels/unit_tests/test_derivatives.py (3.0.2): BMW 320i, u = [0.15, 0.63 g].
    p, u = VEHICLES["bmw320i"], [0.15, 0.63 * 9.81]
    x_ks = [3.9579422297936526, 0.0391650102771405, 0.0378491427211811, 16.3546957860883566,
            0.0294717351052816]  # fmt: skip
    f_ks = [16.3475935934250209, 0.4819314886013121, 0.1500000000000000, 5.1464424102339752,
            0.2401426578627629]  # fmt: skip
    x_st = [2.0233348142065677, 0.0041907137716636, 0.0197545248559617, 15.7216236334290116,
            0.0025857914776859, 0.0529001056654038, 0.0033012170610298]  # fmt: skip
    f_st = [15.7213512030862397, 0.0925527979719355, 0.1500000000000000, 5.3536773276413925,
            0.0529001056654038, 0.6435589397748606, 0.0313297971641291]  # fmt: skip
    np.testing.assert_allclose(ks_dynamics(x_ks, u, p), f_ks, rtol=0, atol=1e-14)
    np.testing.assert_allclose(st_dynamics(x_st, u, "bmw320i"), f_st, rtol=0, atol=1e-14)


def test_one_vehicle_a_batch_and_odd_layouts_agree():
    p = VEHICLES["bmw320i"]
    x, u = random_batch(p, 64, seed=5)
    batch = st_dynamics(x, u, p)
    np.testing.assert_array_equal(st_dynamics(x[3], u[3], p), batch[3])
    np.testing.assert_array_equal(st_dynamics(x[::2], u[::2], p), batch[::2])  # strided
    np.testing.assert_array_equal(st_dynamics(np.asfortranarray(x), u, p), batch)
    np.testing.assert_array_equal(clamp_inputs(x[3], u[3], p), clamp_inputs(x, u, p)[3])
    step = rk4_step(st_dynamics, x, u, p, 0.01)
    np.testing.assert_array_equal(rk4_step(st_dynamics, x[3], u[3], p, 0.01), step[3])
    # A user's vectorized model takes the same path as the known one.
    generic = rk4_step(lambda s, c, q: st_dynamics(s, c, q), x, u, p, 0.01)
    np.testing.assert_allclose(generic, step, rtol=1e-15, atol=1e-15)
    # In place, and with the kept buffers of another size used in between.
    rk4_step(ks_dynamics, x[:10, :5], u[:10], p, 0.01)
    inplace = x.copy()
    assert rk4_step(st_dynamics, inplace, u, p, 0.01, out=inplace) is inplace
    np.testing.assert_array_equal(inplace, step)
    row = np.zeros((2, 7))[0]
    rk4_step(st_dynamics, x[3], u[3], p, 0.01, out=row)
    np.testing.assert_array_equal(row, step[3])


def test_the_kinematic_form_holds_below_0_1_m_per_s_only():
    # Both branches at the switch, in the steady state of a small steering angle.
    p = VEHICLES["bmw320i"]
    delta = 0.05
    beta = math.atan(math.tan(delta) * p.b / p.wheelbase)
    psi_dot = 0.1 * math.cos(beta) * math.tan(delta) / p.wheelbase
    below = st_dynamics([0, 0, delta, 0.1 - 1e-12, 0, psi_dot, beta], [0.0, 0.0], p)
    at = st_dynamics([0, 0, delta, 0.1, 0, psi_dot, beta], [0.0, 0.0], p)
    np.testing.assert_allclose(below[:5], at[:5], rtol=1e-6)  # positions and yaw agree
    assert below[5] == 0 and below[6] == 0  # kinematic: held steering, constant speed
    assert at[5] != 0  # the tyre model at 0.1 m/s is not in equilibrium there


def st_velocity(x: np.ndarray) -> np.ndarray:
    return x[:, 3:4] * np.column_stack([np.cos(x[:, 4] + x[:, 6]), np.sin(x[:, 4] + x[:, 6])])


def ks_cog_velocity(x: np.ndarray, p: VehicleParameters) -> np.ndarray:
    yaw = x[:, 3] * np.tan(x[:, 2]) / p.wheelbase
    e = np.column_stack([np.cos(x[:, 4]), np.sin(x[:, 4])])
    n = np.column_stack([-e[:, 1], e[:, 0]])
    return x[:, 3:4] * e + (p.b * yaw)[:, None] * n


def test_the_accelerations_are_the_cogs_from_its_velocity():
    # d/dt of the CoG's velocity over the ground (a central difference of RK4 steps of 1e-5 s
    # forward and backward), on the body's left axis and on the velocity's left normal.
    p, h = VEHICLES["bmw320i"], 1e-5
    rng = np.random.default_rng(7)
    n = 200
    x = np.column_stack([rng.uniform(-50, 50, (n, 2)), rng.uniform(-0.3, 0.3, n),
                         rng.uniform(3, 40, n), rng.uniform(-3, 3, n), rng.uniform(-0.5, 0.5, n),
                         rng.uniform(-0.1, 0.1, n)])  # fmt: skip
    u = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n)])
    for model, f, speed in [("st", st_dynamics, st_velocity),
                            ("ks", ks_dynamics, lambda s: ks_cog_velocity(s, p))]:  # fmt: skip
        x0 = x if model == "st" else x[:, :5].copy()
        ahead = rk4_step(f, x0, u, p, h)
        behind = rk4_step(lambda s, c, q, f=f: -f(s, c, q), x0, u, p, h)
        acc = (speed(ahead) - speed(behind)) / (2 * h)
        heading = x0[:, 4]
        left = np.column_stack([-np.sin(heading), np.cos(heading)])
        vel = speed(x0)
        normal = np.column_stack([-vel[:, 1], vel[:, 0]]) / np.hypot(vel[:, 0], vel[:, 1])[:, None]
        xdot = f(x0, u, p)
        np.testing.assert_allclose(
            lateral_acceleration(x0, xdot, p), (acc * left).sum(1), rtol=1e-6, atol=1e-6
        )
        np.testing.assert_allclose(
            normal_acceleration(x0, xdot, p), (acc * normal).sum(1), rtol=1e-6, atol=1e-6
        )
    # ST: a_y = cos(beta) a_n + sin(beta) v̇.
    xdot = st_dynamics(x, u, p)
    np.testing.assert_allclose(
        lateral_acceleration(x, xdot),
        np.cos(x[:, 6]) * normal_acceleration(x, xdot) + np.sin(x[:, 6]) * xdot[:, 3],
        rtol=1e-12,
        atol=1e-12,
    )
    assert lateral_acceleration(x[0], xdot[0]).shape == ()


def test_a_custom_vehicle_from_a_mapping():
    fields = dataclasses.asdict(VEHICLES["bmw320i"]) | {"name": "heavy", "m": 1500}
    heavy = vehicle_parameters(fields)
    assert heavy.m == 1500.0 and isinstance(heavy.m, float) and heavy.name == "heavy"
    assert vehicle_parameters(heavy) is heavy
    assert heavy.wheelbase == heavy.a + heavy.b


# ---------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "change, words",
    [
        ({"m": -1.0}, "m must be a finite number > 0, got -1.0"),
        ({"I_z": 0}, "I_z must be"),
        ({"a": math.nan}, "a must be a finite number"),
        ({"h_s": -0.1}, "h_s must be a finite number >= 0"),
        ({"mu": True}, "mu must be a finite number"),
        ({"C_Sf": "20"}, "C_Sf must be"),
        ({"steering_max": 1.6}, "steering_max must be in (0, π/2) rad, got 1.6"),
        ({"steering_min": 0.1}, "steering_min must be in (-π/2, 0)"),
        ({"steering_rate_min": 0.0}, "steering_rate_min must be < 0"),
        ({"steering_rate_max": -0.4}, "steering_rate_max must be > 0"),
        ({"v_min": 60.0}, "v_min must be < v_max, got v_min=60.0, v_max=50.8"),
        ({"name": ""}, "name must be a non-empty string"),
    ],
)
def test_bad_parameters_are_refused_by_name(change, words):
    with pytest.raises(ValueError) as err:
        dataclasses.replace(VEHICLES["bmw320i"], **change)
    assert words in str(err.value)


def test_bad_vehicle_specs():
    with pytest.raises(ValueError, match="'ford_escort', 'bmw320i', 'vw_vanagon'.*got 'bmw'"):
        vehicle_parameters("bmw")
    with pytest.raises(ValueError, match="missing key"):
        vehicle_parameters({"m": 1000.0})
    fields = dataclasses.asdict(VEHICLES["bmw320i"])
    with pytest.raises(ValueError, match="unknown key.*'mass'"):
        vehicle_parameters(fields | {"mass": 1.0})
    with pytest.raises(ValueError, match="vehicle: m must be"):
        vehicle_parameters(fields | {"m": 0.0})
    with pytest.raises(ValueError, match="vehicle must be one of"):
        vehicle_parameters(2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="vehicle must be one of"):
        st_dynamics(np.zeros((1, 7)), np.zeros((1, 2)), "truck")


def test_bad_arrays_and_steps():
    p = VEHICLES["bmw320i"]
    x, u = np.zeros((3, 7)), np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"x must have shape \(N, 7\).*got \(3, 5\)"):
        st_dynamics(np.zeros((3, 5)), u, p)
    with pytest.raises(ValueError, match=r"x must have shape \(N, 5\)"):
        ks_dynamics(x, u, p)
    with pytest.raises(ValueError, match=r"u must have shape \(3, 2\).*got \(2, 2\)"):
        st_dynamics(x, u[:2], p)
    with pytest.raises(ValueError, match=r"u must have shape \(2,\) for one state"):
        st_dynamics(x[0], u, p)
    with pytest.raises(ValueError, match="x must hold real numbers"):
        st_dynamics(x.astype(str), u, p)
    with pytest.raises(ValueError, match="u must hold real numbers"):
        st_dynamics(x, u.astype(bool), p)
    for dt in (0.0, -0.01, math.nan, math.inf, True):
        with pytest.raises(ValueError, match="dt must be a finite number > 0"):
            rk4_step(st_dynamics, x, u, p, dt)
    with pytest.raises(ValueError, match=r"out must be a float64 array of shape \(3, 7\)"):
        rk4_step(st_dynamics, x, u, p, 0.01, out=np.zeros((3, 5)))
    with pytest.raises(ValueError, match=r"f returned shape \(3, 6\)"):
        rk4_step(lambda s, c, q: np.zeros((3, 6)), x, u, p, 0.01)
    with pytest.raises(ValueError, match="KS state's acceleration at the centre of gravity"):
        lateral_acceleration(x[:, :5], x[:, :5])
    with pytest.raises(ValueError, match="xdot must have the shape of x"):
        normal_acceleration(x, x[:, :5])
    with pytest.raises(ValueError, match=r"KS states \(N, 5\) or ST states \(N, 7\)"):
        lateral_acceleration(np.zeros((3, 6)), np.zeros((3, 6)))
