"""The field's controller toolbox beside ours: commonroad-control's PID and MPC and our tracking
controller drive the same planned lane changes.

    .venv/bin/python benchmarks/research/peer_control.py --json results/peer_control.json
    .venv/bin/python benchmarks/research/peer_control.py --quick

Needs the ``control`` extra (``pip install -e ".[control]"``: commonroad-control 0.0.1, which
supports Python >=3.10,<3.12 only); without it the script says so in one line and exits with
status 2.

The paths: the cubic and the quintic, S_y = 3.5 m, at 20, 60 and 120 km/h, each at the
profile's optimum S_x (``lc_env.optimum.optimal_sx(V, 5, 1e4, limit, 3.5)``: its planned peak
|a_y| is the profile's limit). Every vehicle starts at the path's start on the old lane's centre
line, straight, at V, and is driven for the planned T = S_x / V plus 3 s, holding V.

- **Ours**: :func:`lc_env.tracking.simulate.track`, the discrete LQR with the steering angle as a
  state and an optimal preview feedforward, at 10 ms, on CommonRoad's single-track model
  (``"st"``, BMW 320i, ``parameters_vehicle2``, centre of gravity on the path) and on the
  kinematic one (``"ks"``, rear axle on the path), RK4 at 10 ms.
- **commonroad-control 0.0.1**, at its easy API's 0.1 s control step, on its own plant: the
  ``DynamicBicycle`` (linear tyres, body-frame velocities, centre of gravity on the path) with
  ``BMW3seriesParams`` (the same BMW 320i set), simulated by its ``Simulation`` (scipy's RK45),
  no noise and no disturbance. Its reference is a kinematic-bicycle trajectory of the centre of
  gravity along the path at V (steering angle from the curvature, steering rate its difference
  quotient), the kind of trajectory its planner converters make.

  - ``PIDLongLat`` with the 0.5 s look-ahead of ``pid_with_lookahead_for_planner``: the lateral
    PID acts on the signed offset from the path of the state predicted 0.5 s ahead, its output
    (a steering rate) added to the reference's. It has one pair of gains for every speed. The
    easy API's (kp_lat 0.05, kd_lat 0.1) are stable at 20 km/h, but at 60 km/h and above the
    steering flips sign every step with a growing, then large amplitude (at 120 km/h the
    vehicle leaves the road); the gains of the main rows (kp_lat 0.05, kd_lat 0.02, tuned by
    hand at 20 m/s on the cubic) are stable from 60 km/h up but too weakly damped at 20 km/h.
    The rows "defaults" show the easy API's at ``--default-speeds``. The package limits
    neither the PID's steering rate nor, in its plant, the applied one.
  - ``ModelPredictiveControl(OptimalControlSCvx)`` as ``mpc_for_planner`` sets it up: a kinematic
    bicycle as the prediction model, horizon 25 steps (2.5 s), state cost I but 0 on the
    steering angle, input cost 0.1 I on a zero input reference, the steering rate bounded at
    the parameter set's 0.4 rad/s; SCvx to convergence at the first step, then one iteration
    per step (its real-time iteration). Each iteration is a cvxpy problem solved by Clarabel.

The figures, per lane change, the same way for every row:

- max lateral tracking error: the largest distance of the reference point from the path
  (foot point by Newton's method on the closed-form path), sampled every 10 ms;
- driven peak |a_y|: the centre of gravity's inertial acceleration along the body's lateral axis
  (a lateral accelerometer at the CoG), from the plant's state and its model's state derivative
  every 10 ms with the input held: for the ST model v̇ sin β + v cos β (β̇ + ψ̇), for the KS
  model v ψ̇ + b ψ̈ (the CoG b ahead of the rear axle), for the DynamicBicycle v̇_y + ψ̇ v_x, which
  is (F_yf cos δ + F_yr) / m (:func:`lc_env.tracking.vehicles.lateral_acceleration` and the
  package's own ``compute_normalized_acceleration``). Their plant is simulated in 10 ms pieces
  (``Simulation(delta_t_w=0.01)``) to sample it as finely as ours; the input is the same over
  the 0.1 s step;
- peak |steering rate| as applied, and whether it exceeded the set's 0.4 rad/s;
- the settle time: until the reference point is within 0.1 m and 0.5° of the target lane's
  centre line for good (none if never in the window); a run whose lateral error exceeds 2 m
  is stopped there and flagged as diverged (as ``track`` does);
- wall time per lane change: ours one lane change at a time (N = 1, warm, the best of three
  calls) and per lane change of a batch of ``--batch`` identical ones (how the environments
  use it); theirs the closed loop (controller and plant), the controller's own share (for the
  PID its look-ahead simulation included), and apart from both the set-up (the OCP and the
  reference objects) and the MPC's first, converged, step.

Not the same: their plant is not ours (body-frame velocities and slip angles by atan against
CommonRoad's ST in β; a few parameters rounded), their control step is 0.1 s against our 10 ms,
their references come from the kinematic model, and their MPC predicts with it (the PID's
look-ahead uses the plant's model). The times are this machine's, with its
load recorded beside them.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import math
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from types import SimpleNamespace
from typing import Any

import numpy as np

from lc_env.constants import G, kmh_to_mps
from lc_env.families import FAMILIES, family
from lc_env.optimum import optimal_sx
from lc_env.profiles import PROFILE_LIMITS, PROFILES
from lc_env.validation import require_choice, require_int
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json

INSTALL_HINT = (
    "peer_control needs commonroad-control: pip install -e '.[control]' "
    "(the control extra; Python >=3.10,<3.12)"
)
SY = 3.5
SETTLE_WINDOW = 3.0
"""Driven after the planned end, s (as lc_env.tracking's default)."""
SAMPLE = 0.01
"""Every figure is sampled at this step, s (our control step; their plant's pieces)."""
LATERAL_BOUND = 2.0
"""A lateral error above this (m) stops a run as diverged."""
SETTLE_LATERAL, SETTLE_HEADING = 0.1, math.radians(0.5)
PHYSICAL_LIMIT = 0.8 * G
"""Peaks above this (m/s²) are beyond what linear tyres with no friction limit can say."""
DEFAULT_GAINS = (0.05, 0.1)
"""(kp_lat, kd_lat) of commonroad-control's easy API (pid_with_lookahead_for_planner)."""


@dataclass(frozen=True)
class Args:
    """The paths, the peer's settings, and where the numbers go."""

    speeds: tuple[float, ...] = arg((20.0, 60.0, 120.0), "speeds V, km/h", metavar="KMH")
    families: tuple[str, ...] = arg(tuple(FAMILIES), "trajectory families", metavar="FAMILY")
    profile: str = arg("baseline", "the profile whose optimum S_x is driven", choices=PROFILES)
    horizon: int = arg(25, "the MPC's horizon, steps of --dt")
    dt: float = arg(0.1, "commonroad-control's control step, s")
    kp_lat: float = arg(0.05, "the PID's lateral P gain, rad/s per m (tuned)")
    kd_lat: float = arg(0.02, "the PID's lateral D gain, rad per m (tuned)")
    default_speeds: tuple[float, ...] = arg((20.0, 60.0), "speeds of the rows with the easy "
                                            "API's PID gains (on the first family), km/h",
                                            metavar="KMH")  # fmt: skip
    batch: int = arg(1000, "lane changes per batch for our batched time")
    quick: bool = arg(False, "smoke size: 60 km/h only, MPC horizon 8, batch 50")
    json: str | None = arg(None, "write the results to this JSON file", metavar="FILE")

    def __post_init__(self) -> None:
        if not self.speeds or not self.families:
            raise ValueError("speeds and families must name at least one value")
        for v in (*self.speeds, *self.default_speeds):
            if not 5.0 <= v <= 200.0:
                raise ValueError(f"speeds must be in [5, 200] km/h, got {v!r}")
        for fam in self.families:
            require_choice("families", fam, FAMILIES)
        require_int("horizon", self.horizon, minimum=2, maximum=200)
        require_int("batch", self.batch, minimum=1, maximum=100_000)
        if not 0.01 <= self.dt <= 0.5:
            raise ValueError(f"dt must be in [0.01, 0.5] s, got {self.dt!r}")
        if abs(self.dt / SAMPLE - round(self.dt / SAMPLE)) > 1e-9:
            raise ValueError(f"dt must be a multiple of {SAMPLE} s, got {self.dt!r}")
        for name in ("kp_lat", "kd_lat"):
            if not 0.0 <= getattr(self, name) <= 10.0:
                raise ValueError(f"{name} must be in [0, 10], got {getattr(self, name)!r}")

    def sized(self) -> Args:
        """These arguments at the smoke size with ``quick``."""
        if not self.quick:
            return self
        smoke = {"speeds": (60.0,), "default_speeds": (60.0,), "horizon": min(self.horizon, 8),
                 "batch": min(self.batch, 50)}  # fmt: skip
        return Args(**(asdict(self) | smoke))


# ----------------------------------------------------------------------------- the path
class PlannedPath:
    """The planned path y(x) = S_y s(x / S_x) of the reference point (straight outside)."""

    def __init__(self, fam: str, sx: float, sy: float) -> None:
        self.fam, self.sx, self.sy = family(fam), sx, sy

    def eval(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = x / self.sx
        inside = (r > 0.0) & (r < 1.0)
        rc = np.clip(r, 0.0, 1.0)
        y = self.sy * self.fam.shape(rc, 0)
        dy = np.where(inside, self.sy / self.sx * self.fam.shape(rc, 1), 0.0)
        ddy = np.where(inside, self.sy / self.sx**2 * self.fam.shape(rc, 2), 0.0)
        return y, dy, ddy

    def lateral_error(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Signed distance of (X, Y) from the path (positive to its left), m."""
        xp = X.copy()
        for _ in range(3):  # Newton on the foot point's x, from x = X
            y, dy, ddy = self.eval(xp)
            F = (xp - X) + (y - Y) * dy
            dF = 1.0 + dy * dy + (y - Y) * ddy
            xp = xp - F / np.where(np.abs(dF) > 1e-9, dF, 1.0)
        yp, dyp, _ = self.eval(xp)
        theta = np.arctan(dyp)
        return -(X - xp) * np.sin(theta) + (Y - yp) * np.cos(theta)


def settle_time(t: np.ndarray, y: np.ndarray, heading: np.ndarray, sy: float) -> float | None:
    """From the start until within 0.1 m and 0.5° of the target lane for good, s (None:
    not in the window)."""
    out = (np.abs(y - sy) > SETTLE_LATERAL) | (np.abs(heading) > SETTLE_HEADING)
    if out[-1]:
        return None
    idx = np.flatnonzero(out)
    return float(t[idx[-1] + 1]) if idx.size else 0.0


# ----------------------------------------------------------------------------- ours
def run_ours(model: str, fam: str, v: float, sx: float, batch: int) -> dict[str, Any]:
    """Our controller on our model: ``track``'s figures and its wall times."""
    from lc_env.tracking.simulate import TrackingConfig, track

    cfg = TrackingConfig(model=model)
    track([v], sx, SY, fam, cfg)  # warm: the gain schedule is computed once per setting
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        driven = track([v], sx, SY, fam, cfg)
        walls.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    track(np.full(batch, v), sx, SY, fam, cfg)
    batched = (time.perf_counter() - t0) / batch
    r = driven.row(0)  # type: ignore[union-attr]
    p = cfg.vehicle
    return {
        "controller": f"ours: LQR + preview ({model.upper()})",
        "key": f"ours-{model}",
        "plant": f"CommonRoad {model.upper()}, {p.name}, RK4",
        "control_dt": cfg.dt,
        "max_lateral_tracking_error": r["max_lateral_tracking_error"],
        "peak_lateral_accel": r["peak_lateral_accel"],
        "peak_steering_rate": r["max_steering_rate"],
        "steering_rate_limit": float(p.steering_rate_max),
        "rate_limit_exceeded": r["max_steering_rate"] > p.steering_rate_max * (1 + 1e-9),
        "rate_limited": bool(r["steering_saturated"]),
        "physical": bool(r["physical"]),
        "max_steering_angle": r["max_steering_angle"],
        "settle_time": r["settle_time"] if r["ok"] else None,
        "diverged": not r["ok"] and r["max_lateral_tracking_error"] > cfg.lateral_bound,
        "wall_per_lane_change": min(walls),
        "wall_per_lane_change_batched": batched,
        "control_seconds": None,
        "setup_seconds": None,
        "first_step_seconds": None,
    }


# ----------------------------------------------------------------------------- theirs
_PEER_NAMES = {
    "ModelPredictiveControl": "control.model_predictive_control.model_predictive_control",
    "OptimalControlSCvx": "control.model_predictive_control.optimal_control.optimal_control_scvx",
    "SCvxParameters": "control.model_predictive_control.optimal_control.optimal_control_scvx",
    "PIDLongLat": "control.pid.pid_long_lat",
    "ReferenceTrajectoryFactory": "control.reference_trajectory_factory",
    "Simulation": "simulation.simulation.simulation",
    "signed_distance_point_to_linestring": "util.geometry",
    "convert_state_db2kb": "util.state_conversion",
    "convert_state_kb2db": "util.state_conversion",
    "DBSIDTFactory": "vehicle_dynamics.dynamic_bicycle.db_sidt_factory",
    "DBStateIndices": "vehicle_dynamics.dynamic_bicycle.db_state",
    "DynamicBicycle": "vehicle_dynamics.dynamic_bicycle.dynamic_bicycle",
    "KBInputIndices": "vehicle_dynamics.kinematic_bicycle.kb_input",
    "KBSIDTFactory": "vehicle_dynamics.kinematic_bicycle.kb_sidt_factory",
    "KBStateIndices": "vehicle_dynamics.kinematic_bicycle.kb_state",
    "KinematicBicycle": "vehicle_dynamics.kinematic_bicycle.kinematic_bicycle",
    "TrajectoryMode": "vehicle_dynamics.utils",
    "BMW3seriesParams": "vehicle_parameters.BMW3series",
}
"""What the script uses of commonroad-control: name → its module under commonroad_control."""


def load_peer() -> SimpleNamespace | None:
    """commonroad-control's parts, or None if it is not installed."""
    if importlib.util.find_spec("commonroad_control") is None:
        return None
    if sys.version_info >= (3, 11):
        # commonroad-control 0.0.1 cannot be imported on Python 3.11 as shipped:
        # BMW3seriesParams, a dataclass, has DBDisturbance and DBNoise instances as field
        # defaults, and those (eq=True, not frozen) dataclasses are unhashable, which 3.11's
        # dataclasses reject ("mutable default ... is not allowed: use default_factory"). An
        # identity hash, given before BMW3series is first imported, lets it (and the modules
        # importing it) import; nothing in the package hashes them.
        from commonroad_control.vehicle_dynamics.dynamic_bicycle.db_disturbance import (
            DBDisturbance,
        )
        from commonroad_control.vehicle_dynamics.dynamic_bicycle.db_noise import DBNoise

        DBDisturbance.__hash__ = object.__hash__  # type: ignore[method-assign]
        DBNoise.__hash__ = object.__hash__  # type: ignore[method-assign]
    return SimpleNamespace(**{
        name: getattr(importlib.import_module(f"commonroad_control.{module}"), name)
        for name, module in _PEER_NAMES.items()
    })  # fmt: skip


class Peer:
    """One lane change driven by commonroad-control on its DynamicBicycle plant."""

    def __init__(self, cc: SimpleNamespace, fam: str, v: float, sx: float, dt: float,
                 extra_steps: int) -> None:  # fmt: skip
        self.cc, self.v, self.dt = cc, v, dt
        self.params = cc.BMW3seriesParams()
        self.kbf, self.dbf = cc.KBSIDTFactory(), cc.DBSIDTFactory()
        self.path = PlannedPath(fam, sx, SY)
        self.n_steps = int(math.ceil((sx / v + SETTLE_WINDOW) / dt - 1e-9))
        self.x_ref, self.u_ref = self._reference(fam, sx, self.n_steps + 1 + extra_steps)
        model = cc.DynamicBicycle(params=self.params, delta_t=dt)
        self.model = model
        self.plant = cc.Simulation(vehicle_model=model, sidt_factory=self.dbf, delta_t_w=SAMPLE)
        self.idx = cc.DBStateIndices

    def _reference(self, fam: str, sx: float, n: int) -> tuple[Any, Any]:
        """The kinematic-bicycle reference of the CoG at V along the path, every dt (n points):
        straight at t = 0 (the vehicle's state), on the path after."""
        p, v, dt = self.params, self.v, self.dt
        x = np.linspace(0.0, sx, 20001)
        y, dy, ddy = self.path.eval(x)
        dy[[0, -1]] = 0.0
        theta = np.arctan(dy)
        kappa = ddy / (1 + dy**2) ** 1.5
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        s_lc = s[-1]
        sq = v * np.arange(n) * dt  # arc length travelled
        on = (sq > 0) & (sq < s_lc)
        X = np.where(sq >= s_lc, sx + sq - s_lc, np.interp(sq, s, x))
        Y = np.where(sq >= s_lc, SY, np.interp(sq, s, y))
        TH = np.where(on, np.interp(sq, s, theta), 0.0)
        K = np.where(on, np.interp(sq, s, kappa), 0.0)
        # Kinematic bicycle at the CoG: the path's curvature is sin(beta) / l_r, and the
        # velocity's direction heading + beta.
        beta = np.arcsin(np.clip(K * p.l_r, -1, 1))
        delta = np.arctan(np.tan(beta) * p.l_wb / p.l_r)
        heading = TH - beta
        ddelta = np.append(np.diff(delta) / dt, 0.0)
        states = {k: self.kbf.state_from_args(position_x=float(X[k]), position_y=float(Y[k]),
                                              velocity=v, heading=float(heading[k]),
                                              steering_angle=float(delta[k]))
                  for k in range(n)}  # fmt: skip
        inputs = {k: self.kbf.input_from_args(acceleration=0.0,
                                              steering_angle_velocity=float(ddelta[k]))
                  for k in range(n - 1)}  # fmt: skip
        mode = self.cc.TrajectoryMode
        x_ref = self.kbf.trajectory_from_points(trajectory_dict=states, mode=mode.State,
                                                t_0=0.0, delta_t=dt)  # fmt: skip
        u_ref = self.kbf.trajectory_from_points(trajectory_dict=inputs, mode=mode.Input,
                                                t_0=0.0, delta_t=dt)  # fmt: skip
        return x_ref, u_ref

    def initial_state(self) -> Any:
        return self.cc.convert_state_kb2db(kb_state=self.x_ref.initial_point,
                                           vehicle_params=self.params)  # fmt: skip

    def loop(self, control: Any) -> dict[str, Any]:
        """The closed loop: ``control(k, x)`` → (input, seconds it took); the figures."""
        i = self.idx
        x = self.initial_state()
        zero_w = np.zeros(self.model.disturbance_dimension)
        samples, a_y, rates, t_ctrl, diverged = [], [], [], 0.0, False
        samples.append(x.convert_to_array())
        t0 = time.perf_counter()
        for k in range(self.n_steps):
            u, seconds = control(k, x)
            t_ctrl += seconds
            _, traj, _ = self.plant.simulate(x0=x, u=u, t_final=self.dt)
            pts = [traj.points[j].convert_to_array() for j in sorted(traj.points)]
            u_np = u.convert_to_array()
            for xs in pts[:-1]:  # a_y at each 10 ms sample, the step's input held
                f = self.model.dynamics_ct(xs, u_np, zero_w)
                a_y.append(f[i.velocity_lat] + xs[i.yaw_rate] * xs[i.velocity_long])
            samples += pts[1:]
            rates.append(float(u.steering_angle_velocity))
            x = traj.final_point
            e = self.path.lateral_error(np.array([x.position_x]), np.array([x.position_y]))
            if not np.isfinite(pts[-1]).all() or abs(float(e[0])) > LATERAL_BOUND:
                diverged = True
                break
        wall = time.perf_counter() - t0
        S = np.array(samples)
        t = np.arange(len(S)) * SAMPLE
        err = self.path.lateral_error(S[:, i.position_x], S[:, i.position_y])
        limit = float(self.params.steering_angle_velocity_max)
        peak_rate = float(np.max(np.abs(rates)))
        peak_a = float(np.max(np.abs(a_y)))
        return {
            "control_dt": self.dt,
            "max_lateral_tracking_error": float(np.max(np.abs(err))),
            "peak_lateral_accel": peak_a,
            "peak_steering_rate": peak_rate,
            "steering_rate_limit": limit,
            "rate_limit_exceeded": peak_rate > limit * (1 + 1e-9),
            "rate_limited": peak_rate >= limit * (1 - 1e-6),
            "physical": peak_a <= PHYSICAL_LIMIT,
            "max_steering_angle": float(np.max(np.abs(S[:, i.steering_angle]))),
            "settle_time": None if diverged else settle_time(
                t, S[:, i.position_y], S[:, i.heading], SY),
            "diverged": diverged,
            "wall_per_lane_change": wall,
            "wall_per_lane_change_batched": None,
            "control_seconds": t_ctrl,
            "steps": k + 1,
        }  # fmt: skip


def run_pid(cc: SimpleNamespace, fam: str, v: float, sx: float, dt: float, kp_lat: float,
            kd_lat: float, t_look_ahead: float = 0.5) -> dict[str, Any]:  # fmt: skip
    """commonroad-control's PIDLongLat with look-ahead (the loop of its
    pid_with_lookahead_for_planner, without noise and disturbance)."""
    t_setup = time.perf_counter()
    h = math.ceil(t_look_ahead / dt - 1e-9)
    peer = Peer(cc, fam, v, sx, dt, extra_steps=h + 1)
    look_ahead = cc.Simulation(vehicle_model=peer.model, sidt_factory=peer.dbf)
    pid = cc.PIDLongLat(kp_long=1.0, ki_long=0.0, kd_long=0.0, kp_lat=kp_lat, ki_lat=0.0,
                        kd_lat=kd_lat, delta_t=dt)  # fmt: skip
    rtf = cc.ReferenceTrajectoryFactory(delta_t_controller=dt, sidt_factory=peer.kbf,
                                        t_look_ahead=t_look_ahead)  # fmt: skip
    rtf.set_reference_trajectory(state_ref=peer.x_ref, input_ref=peer.u_ref, t_0=0.0)
    from shapely.geometry import LineString, Point

    ref_path = LineString([(p.position_x, p.position_y) for p in peer.x_ref.points.values()])
    setup = time.perf_counter() - t_setup

    def control(k: int, x: Any) -> tuple[Any, float]:
        tc = time.perf_counter()
        x_r, _ = rtf.get_reference_trajectory_at_time(t=k * dt)
        uff = peer.u_ref.points[k]
        u_la = peer.dbf.input_from_args(acceleration=uff.acceleration,
                                        steering_angle_velocity=uff.steering_angle_velocity)  # fmt: skip
        _, _, x_la = look_ahead.simulate(x0=x, u=u_la, t_final=t_look_ahead)
        x_la_kb = cc.convert_state_db2kb(x_la.final_point)
        off = cc.signed_distance_point_to_linestring(
            point=Point(x_la_kb.position_x, x_la_kb.position_y), linestring=ref_path
        )
        u_acc, u_steer = pid.compute_control_input(
            measured_v_long=x_la_kb.velocity,
            reference_v_long=x_r.points[0].velocity,
            measured_lat_offset=off,
            reference_lat_offset=0.0,
        )
        u = peer.dbf.input_from_args(
            acceleration=u_acc + uff.acceleration,
            steering_angle_velocity=u_steer + uff.steering_angle_velocity,
        )
        return u, time.perf_counter() - tc  # fmt: skip

    out = peer.loop(control)
    return out | {"setup_seconds": setup, "first_step_seconds": None}


def run_mpc(cc: SimpleNamespace, fam: str, v: float, sx: float, dt: float,
            horizon: int) -> dict[str, Any]:  # fmt: skip
    """commonroad-control's MPC (the loop of its mpc_for_planner, without noise and
    disturbance): SCvx on a kinematic bicycle, converged at the first step, then one
    iteration per step."""
    t_setup = time.perf_counter()
    peer = Peer(cc, fam, v, sx, dt, extra_steps=horizon + 1)
    cost_xx = np.eye(cc.KBStateIndices.dim)
    cost_xx[cc.KBStateIndices.steering_angle, cc.KBStateIndices.steering_angle] = 0.0
    cost_uu = 0.1 * np.eye(cc.KBInputIndices.dim)
    ocp = cc.OptimalControlSCvx(
        vehicle_model=cc.KinematicBicycle(params=peer.params, delta_t=dt), sidt_factory=peer.kbf,
        horizon=horizon, delta_t=dt, cost_xx=cost_xx, cost_uu=cost_uu, cost_final=cost_xx,
        ocp_parameters=cc.SCvxParameters())  # fmt: skip
    mpc = cc.ModelPredictiveControl(ocp_solver=ocp)
    rtf = cc.ReferenceTrajectoryFactory(delta_t_controller=dt, sidt_factory=peer.kbf,
                                        mpc_horizon=mpc.horizon)  # fmt: skip
    # As the easy API: the states are tracked, against a zero input reference.
    u_zero = peer.kbf.trajectory_from_numpy_array(
        traj_np=np.zeros((cc.KBInputIndices.dim, len(peer.u_ref.steps))),
        mode=cc.TrajectoryMode.Input, time_steps=peer.u_ref.steps, t_0=0.0, delta_t=dt)  # fmt: skip
    rtf.set_reference_trajectory(state_ref=peer.x_ref, input_ref=u_zero, t_0=0.0)
    setup = time.perf_counter() - t_setup
    first: list[float] = []

    def control(k: int, x: Any) -> tuple[Any, float]:
        tc = time.perf_counter()
        x_r, u_r = rtf.get_reference_trajectory_at_time(t=k * dt)
        u = mpc.compute_control_input(x0=cc.convert_state_db2kb(x), x_ref=x_r, u_ref=u_r)
        if k == 0:  # converged at the first step; real-time iteration after
            mpc.ocp_solver.reset_ocp_parameters(
                new_ocp_parameters=cc.SCvxParameters(max_iterations=1)
            )
            first.append(time.perf_counter() - tc)
        u_db = peer.dbf.input_from_args(
            acceleration=u.acceleration, steering_angle_velocity=u.steering_angle_velocity
        )
        return u_db, time.perf_counter() - tc  # fmt: skip

    out = peer.loop(control)
    return out | {"setup_seconds": setup, "first_step_seconds": first[0] if first else None}


# ----------------------------------------------------------------------------- the table
def _fmt(x: float | None, spec: str, none: str = "—") -> str:
    return none if x is None or not math.isfinite(x) else format(x, spec)


def _limit_cell(r: dict) -> str:
    if r["rate_limit_exceeded"]:
        return "yes"
    return "no, at it" if r["rate_limited"] else "no"


def table(results: dict) -> str:
    """The comparison as Markdown (also the docs' generated block)."""
    pid = results["pid"]
    planned = results["planned_peak_lateral_accel"]
    lines = [
        f"Planned paths: S_y {results['sy']} m at the {results['profile']} profile's optimum "
        f"S_x (planned peak |a_y| {planned:.3f} m/s²), driven for T + "
        f"{results['settle_window']:g} s. Ours at {results['ours_dt'] * 1000:g} ms on "
        "CommonRoad's ST / KS model (BMW 320i); commonroad-control "
        f"{results['peer_version']} at {results['peer_dt']:g} s on its DynamicBicycle "
        f"(BMW3seriesParams): PID gains kp_lat {pid['kp_lat']:g}, kd_lat {pid['kd_lat']:g} "
        f"(tuned; the 'defaults' rows have its easy API's {pid['default_kp_lat']:g} / "
        f"{pid['default_kd_lat']:g}), MPC horizon {results['horizon']} steps. Every figure "
        f"sampled every {results['sample'] * 1000:g} ms; a_y is the CoG's body-lateral "
        "acceleration from the plant's state.",
        "",
        "| controller | family | V (km/h) | S_x (m) | max lat. error (m) | peak a_y (m/s²) | "
        "vs planned | peak steer rate (rad/s) | > 0.4 rad/s | settled (s) | "
        "wall / lane change (s) | controller alone (s) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in results["rows"]:
        wall = _fmt(r["wall_per_lane_change"], ".3f")
        if r["wall_per_lane_change_batched"] is not None:
            wall += f" ({r['wall_per_lane_change_batched'] * 1000:.2f} ms batched)"
        flag = " (diverged)" if r["diverged"] else ""
        peak = f"{r['peak_lateral_accel']:.3f}" + ("" if r["physical"] else " †")
        lines.append(
            f"| {r['controller']}{flag} | {r['family']} | {r['speed_kmh']:g} | {r['sx']:.1f} | "
            f"{r['max_lateral_tracking_error']:.3f} | {peak} | "
            f"{r['peak_lateral_accel'] / r['planned_peak_lateral_accel'] - 1:+.1%} | "
            f"{r['peak_steering_rate']:.3f} | "
            f"{_limit_cell(r)} | {_fmt(r['settle_time'], '.2f', 'never')} | {wall} | "
            f"{_fmt(r['control_seconds'], '.2f')} |"
        )
    load = results["load_avg"]
    lines += [
        "",
        "† above 0.8 g: the models' tyres are linear with no friction limit, so no car would "
        "do this. 'at it': the steering rate reached the limit (ours: was clipped to it; the "
        "MPC: its constraint was active).",
        "",
        "Wall times on this machine, under a load average of "
        f"{load['before'][0]:.2f} before and {load['after'][0]:.2f} after (1 min; "
        f"{results['cores']} cores): ours one lane change at a time (RK4 plant included) and, "
        f"in brackets, per lane change of a batch of {results['batch']:,}; theirs the closed "
        "loop with its plant, which is simulated here in 10 ms pieces to be sampled like ours "
        "(about ten times the plant's cost at the easy API's 0.1 s pieces), and the "
        "controller alone (the PID's 0.5 s look-ahead simulation included). Their set-up "
        "(OCP, references) and the MPC's converged first step are in the JSON.",
        "",
    ]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0]).sized()
    if args.json:
        check_output_path("--json", args.json)
    cc = load_peer()
    if cc is None:
        print(f"error: {INSTALL_HINT}", file=sys.stderr)
        return 2
    import importlib.metadata

    from lc_env.tracking.simulate import TrackingConfig
    from planner.provenance import machine

    logging.getLogger("commonroad_control").setLevel(logging.WARNING)
    load_before = os.getloadavg()
    limit = PROFILE_LIMITS[args.profile]
    rows: list[dict[str, Any]] = []

    def add(row: dict[str, Any], fam: str, kmh: float, sx: float) -> None:
        v = float(kmh_to_mps(kmh))
        planned = family(fam).peak_accel * SY * v**2 / sx**2
        row = {"family": fam, "speed_kmh": kmh, "sx": sx,
               "planned_peak_lateral_accel": planned} | row  # fmt: skip
        rows.append(row)
        print(f"  {row['controller']:<34} {fam:<8} {kmh:>5g} km/h: error "
              f"{row['max_lateral_tracking_error']:.3f} m, peak a_y "
              f"{row['peak_lateral_accel']:.3f} m/s², steer rate {row['peak_steering_rate']:.3f} "
              f"rad/s, {row['wall_per_lane_change']:.2f} s", flush=True)  # fmt: skip

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cvxpy's "not DPP" and solver chatter, every step
        for fam in args.families:
            for kmh in args.speeds:
                v = float(kmh_to_mps(kmh))
                sx = float(optimal_sx(v, 5.0, 1e4, limit, SY, family=fam))
                for model in ("st", "ks"):
                    add(run_ours(model, fam, v, sx, args.batch), fam, kmh, sx)
                pid = run_pid(cc, fam, v, sx, args.dt, args.kp_lat, args.kd_lat)
                add(pid | {"controller": "commonroad-control PID", "key": "cr-pid",
                           "plant": "DynamicBicycle, BMW3seriesParams, RK45"}, fam, kmh, sx)  # fmt: skip
                mpc = run_mpc(cc, fam, v, sx, args.dt, args.horizon)
                add(mpc | {"controller": "commonroad-control MPC", "key": "cr-mpc",
                           "plant": "DynamicBicycle, BMW3seriesParams, RK45"}, fam, kmh, sx)  # fmt: skip
        fam = args.families[0]
        for kmh in args.default_speeds:
            v = float(kmh_to_mps(kmh))
            sx = float(optimal_sx(v, 5.0, 1e4, limit, SY, family=fam))
            pid = run_pid(cc, fam, v, sx, args.dt, *DEFAULT_GAINS)
            add(pid | {"controller": "commonroad-control PID, defaults", "key": "cr-pid-default",
                       "plant": "DynamicBicycle, BMW3seriesParams, RK45"}, fam, kmh, sx)  # fmt: skip
    results = {
        "sy": SY,
        "profile": args.profile,
        "planned_peak_lateral_accel": float(limit),  # at every optimum S_x (not clipped)
        "settle_window": SETTLE_WINDOW,
        "sample": SAMPLE,
        "ours_dt": TrackingConfig().dt,
        "peer_dt": args.dt,
        "peer_version": importlib.metadata.version("commonroad-control"),
        "horizon": args.horizon,
        "pid": {
            "kp_lat": args.kp_lat,
            "kd_lat": args.kd_lat,
            "look_ahead": 0.5,
            "default_kp_lat": DEFAULT_GAINS[0],
            "default_kd_lat": DEFAULT_GAINS[1],
        },  # fmt: skip
        "batch": args.batch,
        "cores": os.cpu_count(),
        "load_avg": {"before": list(load_before), "after": list(os.getloadavg())},
        "rows": rows,
    }
    print()
    print(table(results))
    if args.json:
        write_json({"args": asdict(args), "date": datetime.now(timezone.utc).isoformat(),
                    "machine": machine(), "results": results}, args.json)  # fmt: skip
        print("wrote", args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
