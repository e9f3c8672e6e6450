import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lc_env import trajectory as tr

sx_s = st.floats(5.0, 250.0)
speed_s = st.floats(20 / 3.6, 120 / 3.6)
sy_s = st.floats(2.5, 4.5)


@settings(max_examples=200, deadline=None)
@given(sx=sx_s, sy=sy_s)
def test_boundary_conditions(sx, sy):
    assert tr.lateral_offset(0.0, sx, sy) == 0.0
    assert tr.lateral_offset(sx, sx, sy) == pytest.approx(sy, rel=1e-12)
    assert tr.lateral_slope(0.0, sx, sy) == 0.0
    assert abs(tr.lateral_slope(sx, sx, sy)) < 1e-12


@settings(max_examples=200, deadline=None)
@given(sx=sx_s, speed=speed_s, sy=sy_s)
def test_peak_matches_sampled_maximum(sx, speed, sy):
    x = np.linspace(0.0, sx, 2001)
    sampled = np.abs(tr.lateral_accel(x, sx, speed, sy)).max()
    assert tr.peak_lateral_accel(sx, speed, sy) == pytest.approx(sampled, rel=1e-12)


def test_coefficients_reproduce_offset():
    g0, g1, g2, g3 = tr.coefficients(80.0, 3.5)
    x = np.linspace(0, 80, 9)
    assert np.allclose(g0 + g1 * x + g2 * x**2 + g3 * x**3, tr.lateral_offset(x, 80.0, 3.5))
    assert g2 == pytest.approx(3 * 3.5 / 80**2) and g3 == pytest.approx(-2 * 3.5 / 80**3)


def test_derivatives_match_finite_differences():
    sx, sy, v = 100.0, 3.5, 25.0
    x = np.linspace(1.0, 99.0, 50)
    h = 1e-4
    fd1 = (tr.lateral_offset(x + h, sx, sy) - tr.lateral_offset(x - h, sx, sy)) / (2 * h)
    assert np.allclose(fd1, tr.lateral_slope(x, sx, sy), atol=1e-8)
    fd2 = (tr.lateral_slope(x + h, sx, sy) - tr.lateral_slope(x - h, sx, sy)) / (2 * h)
    assert np.allclose(fd2, tr.lateral_curvature(x, sx, sy), atol=1e-8)
    fd3 = (tr.lateral_accel(x + h, sx, v, sy) - tr.lateral_accel(x - h, sx, v, sy)) / (2 * h) * v
    assert np.allclose(fd3, tr.lateral_jerk(x, sx, v, sy), atol=1e-6)


def test_outside_manoeuvre_is_in_lane():
    assert tr.lateral_offset(-5.0, 50.0) == 0.0
    assert tr.lateral_offset(60.0, 50.0) == 3.5
    assert tr.lateral_accel(60.0, 50.0, 20.0) == 0.0
    assert tr.lateral_jerk(-1.0, 50.0, 20.0) == 0.0


def test_endpoint_step_equals_peak():
    assert tr.endpoint_accel_step(70.0, 27.0) == tr.peak_lateral_accel(70.0, 27.0)


@settings(max_examples=100, deadline=None)
@given(sx=sx_s, speed=speed_s, sy=sy_s)
def test_integrated_duration_with_constant_speed_is_sx_over_speed(sx, speed, sy):
    numeric = tr.duration(sx, speed, sy, longitudinal_speed=lambda x: np.full_like(x, speed))
    assert numeric == pytest.approx(sx / speed, rel=1e-12)
    assert tr.duration(sx, speed, sy) == sx / speed


def test_duration_with_speed_profile():
    # v_x(x) = v0 + k x gives T = ln(1 + k S_x / v0) / k exactly (dt = dx / v_x).
    v0, k, sx = 20.0, 0.05, 120.0
    T = tr.duration(sx, v0, longitudinal_speed=lambda x: v0 + k * x)
    assert T == pytest.approx(np.log(1 + k * sx / v0) / k, rel=1e-10)


def test_vectorised_broadcasting():
    sx = np.array([50.0, 100.0, 150.0])
    speed = np.array([[20.0], [30.0]])
    assert tr.peak_lateral_accel(sx, speed).shape == (2, 3)
    assert tr.duration(sx, speed).shape == (2, 3)
    T = tr.duration(sx, speed, longitudinal_speed=lambda x: np.full_like(x, 25.0))
    assert T.shape == (2, 3)


def test_sample_trajectory_is_consistent():
    traj = tr.sample_trajectory(100.0, 25.0, dt=0.1)
    assert traj.t[0] == 0 and traj.t[-1] == pytest.approx(4.0)
    assert traj.y[0] == 0 and traj.y[-1] == pytest.approx(3.5)
    assert np.all(traj.ax == 0) and np.allclose(traj.vx, 25.0)
    assert np.abs(traj.ay).max() == pytest.approx(tr.peak_lateral_accel(100.0, 25.0))
    assert np.allclose(np.gradient(traj.y, traj.t)[1:-1], traj.vy[1:-1], atol=0.01)
    assert traj.heading.shape == traj.t.shape


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: tr.lateral_offset(1.0, np.nan), "sx"),
        (lambda: tr.lateral_offset(1.0, 0.0), "sx"),
        (lambda: tr.lateral_offset(np.inf, 10.0), "x"),
        (lambda: tr.lateral_offset(1.0, 10.0, -3.5), "sy"),
        (lambda: tr.peak_lateral_accel(50.0, 0.0), "speed"),
        (lambda: tr.peak_lateral_accel(50.0, -1.0), "speed"),
        (lambda: tr.duration(50.0, np.inf), "speed"),
        (lambda: tr.duration(50.0, 20.0, longitudinal_speed=lambda x: -x), "longitudinal_speed"),
        (lambda: tr.sx_for_peak_accel(20.0, 0.0), "a_lim"),
        (lambda: tr.sample_trajectory(50.0, 20.0, n=1), "n"),
        (lambda: tr.peak_lateral_accel("abc", 20.0), "sx"),
    ],
)
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_sample_trajectory_refuses_more_samples_than_it_can_hold():
    MAX_SAMPLES = tr.MAX_SAMPLES

    with pytest.raises(ValueError, match="dt=1e-300 s gives more than MAX_SAMPLES"):
        tr.sample_trajectory(100.0, 25.0, 3.5, dt=1e-300)
    with pytest.raises(ValueError, match=r"n must be an integer in \[2, 10000000\]"):
        tr.sample_trajectory(100.0, 25.0, 3.5, n=MAX_SAMPLES + 1)
    assert len(tr.sample_trajectory(100.0, 25.0, 3.5, n=2).t) == 2
