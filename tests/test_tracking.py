"""Planned lane changes driven on the CommonRoad vehicle models by the tracking controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lc_env.families import family
from lc_env.optimum import optimal_sx
from lc_env.profiles import PROFILE_LIMITS
from lc_env.tracking.controller import ControllerConfig, gains, lateral_model
from lc_env.tracking.simulate import SETTLE_LATERAL, TrackingConfig, track, tracking_config
from lc_env.tracking.vehicles import st_dynamics, vehicle_parameters

KMH = np.array([20.0, 60.0, 120.0])
V = KMH / 3.6
SY = 3.5


def _optimum(fam: str, profile: str) -> np.ndarray:
    return optimal_sx(V, 5.0, 1e4, PROFILE_LIMITS[profile], SY, family=fam)


def _planned_peak(fam: str, sx: np.ndarray) -> np.ndarray:
    return family(fam).peak_accel * SY * V**2 / sx**2


@pytest.mark.parametrize("profile", ["baseline", "comfort"])
def test_the_quintic_is_driven_as_planned_on_the_bmw(profile):
    sx = _optimum("quintic", profile)
    d = track(V, sx, SY, "quintic", "st")
    excess = d.peak_lateral_accel / _planned_peak("quintic", sx) - 1.0
    assert np.all(np.abs(excess) < 0.05), excess
    assert np.all(d.max_lateral_tracking_error <= 0.05), d.max_lateral_tracking_error
    assert d.ok.all() and d.physical.all() and not d.steering_saturated.any()
    assert np.all(d.max_steering_rate < vehicle_parameters("bmw320i").steering_rate_max)
    # It settles in the target lane about when the plan ends, and the figures are finite.
    assert np.all(d.duration >= sx / V) and np.all(d.duration < sx / V + 1.0)
    for name in ("rms_lateral_accel", "lateral_jerk", "settle_time"):
        assert np.isfinite(getattr(d, name)).all(), name


def test_the_cubic_asks_more_of_the_steering_than_the_quintic():
    cubic = track(V, _optimum("cubic", "baseline"), SY, "cubic", "st")
    quintic = track(V, _optimum("quintic", "baseline"), SY, "quintic", "st")
    # Its curvature steps at both ends: the filtered jerk and the steering rate are higher.
    assert np.all(cubic.lateral_jerk > quintic.lateral_jerk)
    assert np.all(cubic.max_steering_rate > quintic.max_steering_rate)


@pytest.mark.slow
def test_the_step_converges():
    sx = _optimum("quintic", "baseline")
    fine = track(V, sx, SY, "quintic", {"dt": 0.005})
    coarse = track(V, sx, SY, "quintic", {"dt": 0.01})
    assert coarse.peak_lateral_accel == pytest.approx(fine.peak_lateral_accel, rel=0.01)
    assert coarse.duration == pytest.approx(fine.duration, abs=0.02)


@pytest.mark.slow
def test_kinematic_model_and_an_actuator_lag_track_too():
    sx = _optimum("quintic", "baseline")
    ks = track(V, sx, SY, "quintic", "ks")
    lag = track(V, sx, SY, "quintic", {"controller": {"actuator_lag": 0.1}})
    for d in (ks, lag):
        assert d.ok.all() and np.all(d.max_lateral_tracking_error < 0.2)
    planned = _planned_peak("quintic", sx)
    assert np.all(np.abs(ks.peak_lateral_accel / planned - 1.0) < 0.1)


def test_left_and_right_mirror_each_other_and_runs_repeat():
    sx = _optimum("cubic", "baseline")
    left = track(V, sx, SY, "cubic")
    right = track(V, sx, -SY, "cubic")
    np.testing.assert_allclose(left.peak_lateral_accel, right.peak_lateral_accel, rtol=1e-9)
    again = track(V, sx, SY, "cubic")
    assert np.array_equal(left.peak_lateral_accel, again.peak_lateral_accel)


def test_order_and_chunks_do_not_change_a_lane_change():
    rng = np.random.default_rng(0)
    v = rng.uniform(15.0, 33.0, 50)
    sx = rng.uniform(40.0, 120.0, 50)
    all_at_once = track(v, sx, SY, "quintic")
    one = track(v[17:18], sx[17:18], SY, "quintic")
    assert all_at_once.row(17) == pytest.approx(one.row(0), rel=1e-9)


def test_an_impossible_lane_change_is_flagged_not_nan():
    # 5 m at 120 km/h: far beyond the steering rate and any tyre
    d = track([33.3], [5.0], SY, "cubic")
    row = d.row(0)
    assert row["steering_saturated"] and not row["physical"] or not row["ok"]
    assert all(math.isfinite(v) for k, v in row.items() if isinstance(v, float))


def test_trace_follows_the_path():
    sx = _optimum("quintic", "baseline")[1:2]
    d, tr = track(V[1:2], sx, SY, "quintic", trace=True)
    assert tr.y.shape == (len(tr.t), 1)
    assert abs(tr.y[-1, 0] - SY) <= SETTLE_LATERAL
    assert np.max(np.abs(tr.lateral_error)) == pytest.approx(d.max_lateral_tracking_error[0])


def test_the_design_model_is_the_plants_own():
    p = vehicle_parameters("bmw320i")
    A, B, g = lateral_model("st", p, 20.0)
    z = np.array([0.0, 0.0, 0.05, 0.01, 0.02])  # ψ̇, β, δ
    x = np.array([[0.0, 0.0, z[4], 20.0, 0.0, z[2], z[3]]])
    f = st_dynamics(x, np.zeros((1, 2)), p)[0]
    np.testing.assert_allclose((A @ z)[2:4], f[5:7], rtol=1e-9)
    # Steady cornering: the steady state per unit curvature makes ψ̈ = β̇ = 0.
    kappa = 0.01
    xs = np.array([[0.0, 0.0, kappa * g[4], 20.0, 0.0, kappa * g[2], kappa * g[3]]])
    np.testing.assert_allclose(st_dynamics(xs, np.zeros((1, 2)), p)[0, 5:7], 0.0, atol=1e-9)
    sched = gains("st", p, 0.01)
    K, _, C = sched.at(np.array([20.0]))
    assert K.shape == (1, 5) and abs(C.sum()) < 1e-9  # a steady curvature needs no feedforward


def test_bad_settings_are_refused():
    for value, needle in (
        ("mb", "tracking must be one of"),
        ({"vehicle": "tesla"}, "vehicle"),
        ({"dt": 0.2}, "dt must be a finite number >= 0.0001 and <= 0.05"),
        ({"bogus": 1}, "unknown key"),
        ({"controller": {"actuator_lag": -0.1}}, "actuator_lag"),
        (3, "tracking must be None"),
    ):
        with pytest.raises(ValueError, match=needle):
            tracking_config(value)
    assert tracking_config(None) is None
    assert tracking_config("ks") == TrackingConfig(model="ks")
    with pytest.raises(ValueError, match="preview"):
        ControllerConfig(preview=10.0)
    with pytest.raises(ValueError, match="speed must be > 0.5"):
        track([0.1], [50.0], SY)
    with pytest.raises(ValueError, match="sx must be finite"):
        track([20.0], [np.nan], SY)


def test_the_plan_under_the_driven_jerks_filter():
    from lc_env.tracking.scores import sampled_planned_jerk
    from lc_env.tracking.simulate import JERK_SAMPLE

    rng = np.random.default_rng(3)
    v, sx = rng.uniform(5.0, 34.0, 300), rng.uniform(5.0, 250.0, 300)
    for name in ("cubic", "quintic"):
        fam = family(name)
        got = sampled_planned_jerk(v, sx, 3.5, name)
        for i in range(0, 300, 37):  # a per-lane-change loop on its own time grid
            t = np.arange(0.0, sx[i] / v[i] + 1.0, JERK_SAMPLE)
            r = v[i] * t / sx[i]
            a = np.where((r > 0) & (r < 1), v[i] ** 2 * 3.5 / sx[i] ** 2, 0.0) * fam.shape(
                np.clip(r, 0.0, 1.0), 2
            )
            assert got[i] == pytest.approx(np.abs(np.diff(a)).max() / JERK_SAMPLE, rel=1e-12)
        closed_form = fam.peak_jerk * 3.5 * v**3 / sx**3
        if name == "quintic":  # smooth: a difference quotient never beats the derivative
            assert (got <= closed_form * (1 + 1e-9)).all()
        else:  # the cubic's a_y steps from 0 to its peak at the start
            step = fam.peak_accel * 3.5 * v**2 / sx**2
            assert (got >= step * (1 - 2 * JERK_SAMPLE * v / sx) / JERK_SAMPLE * (1 - 1e-9)).all()
    with pytest.raises(ValueError, match="speed"):
        sampled_planned_jerk([0.0], 50.0, 3.5)
    with pytest.raises(ValueError, match="sx"):
        sampled_planned_jerk([20.0], float("nan"), 3.5)
    with pytest.raises(ValueError, match="sy"):
        sampled_planned_jerk([20.0], 50.0, float("inf"))


def test_what_cannot_be_integrated_or_previewed_is_refused_by_name():
    with pytest.raises(ValueError, match="preview must be longer than two control steps"):
        TrackingConfig(dt=0.05, controller={"preview": 0.1})
    with pytest.raises(ValueError, match="preview"):
        gains("st", "bmw320i", 0.03, {"preview": 0.05})
    with pytest.raises(ValueError, match="dt"):
        gains("st", "bmw320i", 0.0)
    with pytest.raises(ValueError, match="cannot be integrated stably at dt=0.01"):
        track([0.7], [3.0], SY, "quintic")
    with pytest.raises(ValueError, match=r"needs speed >= 4.3"):
        track([3.0], [13.5], SY, "quintic", {"dt": 0.05})
    with pytest.raises(ValueError, match="v_max"):
        track([60.0], [100.0], SY)
    with pytest.raises(ValueError, match="at most 300 s"):
        track([20.0], [1e6], SY)
    with pytest.raises(ValueError, match="config must name a vehicle model"):
        track([20.0], [100.0], SY, "cubic", "none")
    # The slowest speed the environments use, at the coarsest step accepted: integrated.
    d = track([20 / 3.6], [30.0], SY, "quintic", {"dt": 0.05})
    assert np.isfinite(d.peak_lateral_accel).all() and d.ok.all()


def test_numpy_numbers_configure_as_python_ones():
    a = TrackingConfig(dt=np.float64(0.01), settle_window=np.int64(3),
                       controller={"actuator_lag": np.float32(0.1)})  # fmt: skip
    assert type(a.dt) is float and a.settle_window == 3.0
    assert a.controller.actuator_lag == pytest.approx(0.1)
    assert tracking_config("none") is None


@pytest.mark.slow  # four lags driven over a whole window: seconds
def test_a_lag_shorter_than_the_step_tends_to_the_ideal_actuator():
    v = np.array([8.0, 20.0, 30.0])
    ideal = track(v, 4.5 * v, SY, "quintic")
    for lag in (1e-12, 1e-3):
        tiny = track(v, 4.5 * v, SY, "quintic", {"controller": {"actuator_lag": lag}})
        np.testing.assert_allclose(tiny.peak_lateral_accel, ideal.peak_lateral_accel, rtol=0.01)
        assert not tiny.steering_saturated.any()
    # A slow actuator asked to follow a sharp plan is held at the rate limit: saturated.
    slow = track([20.0], [25.0], SY, "cubic", {"controller": {"actuator_lag": 0.5}})
    assert slow.steering_saturated[0]


def test_a_lane_change_that_never_settles_has_the_whole_window_as_its_times():
    d = track([20.0, 20.0], [1e-6, 90.0], SY)
    assert not d.ok[0] and d.ok[1]
    assert d.settle_time[0] == d.duration[0] == pytest.approx(1e-6 / 20.0 + 3.0)
    assert d.settle_time[1] < d.duration[1] + 1e-12


def test_a_run_away_integration_is_flagged_before_it_enters_a_figure(monkeypatch):
    from lc_env.tracking import simulate

    real = simulate._lateral_accel

    def blowing_up(model, x, xdot, p):
        a = real(model, x, xdot, p)
        return np.where(np.abs(a) > 0.5, a * 1e300, a)

    monkeypatch.setattr(simulate, "_lateral_accel", blowing_up)
    d = track([20.0], [60.0], SY)
    assert not d.ok[0]
    assert np.isfinite([d.peak_lateral_accel[0], d.rms_lateral_accel[0], d.lateral_jerk[0]]).all()
    assert d.peak_lateral_accel[0] <= 0.5
