"""Highway scenarios: highway-env traffic and the gap-acceptance model.

How a scenario is made (:meth:`HighwayScenarioSampler.sample`)
--------------------------------------------------------------
1. **Road.** A straight highway-env road of ``lanes_count`` (default 2) lanes of width
   ``lane_width``, built once and reused between resets. Lanes have no speed limit, so IDM
   target speeds up to 120 km/h are kept (highway-env clips them to the lane's limit otherwise).
2. **Ego.** In a random lane, at a speed V drawn uniformly in ``speed_range_kmh`` (highway-env
   would fix it at 25 m/s and spawn everything ahead of it). The target lane is the adjacent
   one (the other lane on a two-lane road; a random side on an inner lane).
3. **Surrounding vehicles** (highway-env ``IDMVehicle``: IDM longitudinally, MOBIL lane changes),
   in the ego's lane and the target lane, ``vehicles_ahead`` and ``vehicles_behind`` of them per
   lane (counts drawn uniformly in the given inclusive ranges). Consecutive vehicles are
   ``length + τ·V`` apart with a time gap τ uniform in ``time_gap_range``; in the target lane the
   first leader and follower sit at uniform fractions of that spacing ahead of / behind the ego
   (so a vehicle may be alongside). Each one's initial and desired speed is V times a factor
   uniform in ``speed_ratio_range``.
4. **Warm-up.** highway-env's IDM/MOBIL traffic runs ``warmup_time`` seconds at
   ``simulation_frequency`` so that gaps and speeds mix, reacting to the ego, which cruises
   straight at V (so V_s = V stays uniform over the speed range). No collision checks run here:
   IDM keeps its gaps, and any overlap involving the ego shows up below as a conflict at t = 0.
5. **Range.** With V_s the ego's speed after the warm-up and the surrounding vehicles in the
   ego's frame (positions relative to the ego's lane centre, longitudinal speeds), the
   gap-acceptance model (:func:`lc_env.gap_acceptance.feasible_range`) gives [S_x,min, S_x,max]:
   the longest contiguous run of conflict-free S_x that reaches the shortest S_x meeting the most
   permissive profile (0.30 g), the synthetic source's acceptance rule (``require_reachable``).
   If there is none, the scenario is redrawn and counted in ``resamples``.

Everything random comes from the Generator passed to :meth:`~HighwayScenarioSampler.sample`
(the environment's ``np_random``), so a seeded reset reproduces the scenario exactly.

Closed loop (:func:`simulate_lane_change`): the ego follows the planned cubic at constant
longitudinal speed while highway-env steps the surrounding vehicles (IDM/MOBIL, reacting to the
ego's actual position) for T + ``post_horizon`` seconds; a collision is highway-env's own
rectangle-intersection test between the ego and any vehicle. With ``tracking`` the ego drives
instead: the lane change is first driven on the vehicle model by the tracking controller
(:func:`lc_env.tracking.simulate.track`), and the ego then moves along that driven trajectory
while the traffic reacts to it.

Speed: highway-env is pure Python, so the sampler uses exact fast paths for its straight,
x-aligned road (lane coordinates, closest lane and neighbour search without numpy calls on
2-vectors) — the same formulas as highway-env's general code on this geometry.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lc_env.bounds import LANE_WIDTH
from lc_env.constants import SPEED_RANGE_KMH, kmh_to_mps
from lc_env.extras import requires
from lc_env.families import CUBIC, Family
from lc_env.families import family as _family
from lc_env.gap_acceptance import (
    FeasibleRange,
    GapAcceptanceConfig,
    SurroundingVehicles,
    feasible_range,
)
from lc_env.scenarios.base import Scenario
from lc_env.scenarios.synthetic import shortest_sx_per_speed
from lc_env.validation import as_float_array, require_bool, require_int, require_positive

with requires("highway", "highway traffic"):
    from highway_env.road.lane import LineType, StraightLane
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.behavior import IDMVehicle
    from highway_env.vehicle.graphics import VehicleGraphics
    from highway_env.vehicle.kinematics import Vehicle
    from highway_env.vehicle.objects import Landmark

__all__ = [
    "HighwayConfig",
    "HighwayScene",
    "HighwayScenarioSampler",
    "simulate_lane_change",
]


def _pair(name: str, value: object, lo: float, integer: bool = False) -> tuple[float, ...]:
    arr = as_float_array(name, value)
    if arr.shape != (2,) or not lo <= arr[0] <= arr[1]:
        raise ValueError(
            f"{name} must be an ordered pair (low, high) with low >= {lo}, got {value!r}"
        )
    if integer and not np.all(arr == np.round(arr)):
        raise ValueError(f"{name} must hold integers, got {value!r}")
    return tuple(int(x) for x in arr) if integer else tuple(float(x) for x in arr)


@dataclass(frozen=True)
class HighwayConfig:
    """Traffic of highway scenarios (module notes). Speeds km/h only where named so; else SI.

    Attributes:
        lanes_count: lanes of the road (≥ 2).
        speed_range_kmh: range of the ego's speed, km/h (inclusive; also the accepted V_s range).
        vehicles_ahead, vehicles_behind: inclusive range of the count per lane.
        time_gap_range: time gap τ between consecutive vehicles at spawn, s.
        speed_ratio_range: surrounding vehicle speed / ego speed at spawn.
        warmup_time: simulated time before the decision, s.
        simulation_frequency: highway-env simulation rate, Hz (warm-up and closed loop).
        ego_start: ego's longitudinal position on the road at spawn, m.
        max_resamples: give up (ValueError) after this many rejected draws in a row.
        require_reachable: keep only ranges in which the most permissive profile (0.30 g) can
            be met, as DESIGN.md's synthetic source does (a conflict-free lane change exists that
            a driver would make); see :func:`lc_env.gap_acceptance.feasible_range`.
    """

    lanes_count: int = 2
    speed_range_kmh: tuple[float, float] = SPEED_RANGE_KMH
    vehicles_ahead: tuple[int, int] = (1, 2)
    vehicles_behind: tuple[int, int] = (1, 2)
    time_gap_range: tuple[float, float] = (0.5, 3.0)
    speed_ratio_range: tuple[float, float] = (0.8, 1.2)
    warmup_time: float = 3.0
    simulation_frequency: float = 5.0
    ego_start: float = 400.0
    max_resamples: int = 1000
    require_reachable: bool = True

    def __post_init__(self) -> None:
        require_bool("require_reachable", self.require_reachable)
        require_int("lanes_count", self.lanes_count, minimum=2)
        object.__setattr__(
            self, "speed_range_kmh", _pair("speed_range_kmh", self.speed_range_kmh, 1.0)
        )
        object.__setattr__(
            self, "vehicles_ahead", _pair("vehicles_ahead", self.vehicles_ahead, 0, True)
        )
        object.__setattr__(
            self, "vehicles_behind", _pair("vehicles_behind", self.vehicles_behind, 0, True)
        )
        object.__setattr__(
            self, "time_gap_range", _pair("time_gap_range", self.time_gap_range, 0.0)
        )
        object.__setattr__(
            self, "speed_ratio_range", _pair("speed_ratio_range", self.speed_ratio_range, 0.05)
        )
        if kmh_to_mps(self.speed_range_kmh[1]) * self.speed_ratio_range[1] > Vehicle.MAX_SPEED:
            raise ValueError(
                f"speed_range_kmh × speed_ratio_range exceeds highway-env's {Vehicle.MAX_SPEED} m/s"
            )
        v = float(as_float_array("warmup_time", self.warmup_time))
        if v < 0:
            raise ValueError(f"warmup_time must be >= 0, got {self.warmup_time!r}")
        require_positive("simulation_frequency", self.simulation_frequency)
        require_positive("ego_start", self.ego_start)
        require_int("max_resamples", self.max_resamples, minimum=1)


class _AxisLane(StraightLane):
    """A StraightLane along +x. heading = 0 makes direction (1, 0) and direction_lateral (0, 1)
    exactly, so highway-env's dot products reduce to these subtractions (same values)."""

    def __init__(self, y: float, length: float, width: float, line_types: Sequence[int]) -> None:
        super().__init__(
            [0.0, y], [length, y], width=width, line_types=line_types, speed_limit=None
        )
        self._y = float(y)

    def local_coordinates(self, position: np.ndarray) -> tuple[float, float]:
        return float(position[0]), float(position[1]) - self._y

    def position(self, longitudinal: float, lateral: float) -> np.ndarray:
        return np.array([longitudinal, self._y + lateral], dtype=np.float64)

    def on_lane(
        self,
        position: np.ndarray,
        longitudinal: float | None = None,
        lateral: float | None = None,
        margin: float = 0,
    ) -> bool:
        if longitudinal is None or lateral is None:
            longitudinal, lateral = self.local_coordinates(position)
        return (
            abs(lateral) <= self.width / 2 + margin
            and -self.VEHICLE_LENGTH <= longitudinal < self.length + self.VEHICLE_LENGTH
        )


class _ParallelLanes(RoadNetwork):
    """Network of parallel _AxisLanes; the closest lane is found from y alone (for equal headings
    every lane has the same heading term and the same longitudinal term in highway-env's
    ``distance_with_heading``, so the argmin is the laterally nearest lane)."""

    def __init__(self, lanes: int, width: float, length: float) -> None:
        super().__init__()
        self.width = float(width)
        self.lanes = int(lanes)
        for i in range(lanes):
            line_types = [
                LineType.CONTINUOUS_LINE if i == 0 else LineType.STRIPED,
                LineType.CONTINUOUS_LINE if i == lanes - 1 else LineType.NONE,
            ]
            self.add_lane("0", "1", _AxisLane(i * width, length, width, line_types))
        self._lanes = self.graph["0"]["1"]

    def get_closest_lane_index(
        self, position: np.ndarray, heading: float | None = None
    ) -> tuple[str, str, int]:
        k = math.floor(float(position[1]) / self.width + 0.5)
        return ("0", "1", min(max(k, 0), self.lanes - 1))

    def get_lane(self, index: tuple[str, str, int | None]) -> _AxisLane:
        return self._lanes[index[2] if index[2] is not None else 0]


class _FastRoad(Road):
    """highway-env's Road with its neighbour search specialised to _AxisLanes (same result)."""

    def neighbour_vehicles(
        self, vehicle: Vehicle, lane_index: tuple[str, str, int] | None = None
    ) -> tuple[Vehicle | None, Vehicle | None]:
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        s = float(vehicle.position[0])
        y_lane, half = lane._y, lane.width / 2 + 1.0
        lo, hi = -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH
        s_front = s_rear = None
        v_front = v_rear = None
        for v in self.vehicles + self.objects:
            if v is vehicle or isinstance(v, Landmark):
                continue
            s_v = float(v.position[0])
            if not (abs(float(v.position[1]) - y_lane) <= half and lo <= s_v < hi):
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front, v_front = s_v, v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear, v_rear = s_v, v
        return v_front, v_rear


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _not_zero(x: float, eps: float = 1e-2) -> float:
    return x if abs(x) > eps else (eps if x >= 0 else -eps)


def _wrap_to_pi(x: float) -> float:
    return ((x + math.pi) % (2 * math.pi)) - math.pi


class _FastIDMVehicle(IDMVehicle):
    """highway-env's IDMVehicle with its per-step arithmetic in scalar ``math``.

    highway-env evaluates every controller formula with numpy on scalars and 2-vectors
    (``np.clip``, ``np.dot``, ``np.array``), which dominates a warm-up's cost. These overrides
    restate the same formulas (IDM, the lateral/heading controllers, the kinematic bicycle step)
    on Python floats; a test checks that trajectories match the stock class to 1e-9 m.
    MOBIL (``change_lane_policy`` / ``mobil``) is inherited unchanged.
    """

    # State set by highway-env's Vehicle (untyped there) that these overrides update.
    position: np.ndarray
    impact: np.ndarray | None
    crashed: bool

    def act(self, action: dict | str | None = None) -> None:
        if self.crashed:
            return
        self.follow_road()
        if self.enable_lane_change:
            self.change_lane_policy()
        steering = _clip(
            self.steering_control(self.target_lane_index),
            -self.MAX_STEERING_ANGLE,
            self.MAX_STEERING_ANGLE,
        )
        front, rear = self.road.neighbour_vehicles(self, self.lane_index)
        acc = self.acceleration(self, front, rear)
        if self.lane_index != self.target_lane_index:
            front, rear = self.road.neighbour_vehicles(self, self.target_lane_index)
            acc = min(acc, self.acceleration(self, front, rear))
        self.action = {
            "steering": steering,
            "acceleration": _clip(acc, -self.ACC_MAX, self.ACC_MAX),
        }

    def steering_control(self, target_lane_index: tuple[str, str, int]) -> float:
        target_lane = self.road.network.get_lane(target_lane_index)
        s, lat = target_lane.local_coordinates(self.position)
        future_heading = target_lane.heading_at(s + self.speed * self.TAU_PURSUIT)
        lateral_speed_command = -self.KP_LATERAL * lat
        heading_command = math.asin(_clip(lateral_speed_command / _not_zero(self.speed), -1, 1))
        heading_ref = future_heading + _clip(heading_command, -math.pi / 4, math.pi / 4)
        heading_rate_command = self.KP_HEADING * _wrap_to_pi(heading_ref - self.heading)
        slip_angle = math.asin(
            _clip(self.LENGTH / 2 / _not_zero(self.speed) * heading_rate_command, -1, 1)
        )
        steering_angle = math.atan(2 * math.tan(slip_angle))
        return float(_clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE))

    def acceleration(
        self,
        ego_vehicle: Vehicle,
        front_vehicle: Vehicle | None = None,
        rear_vehicle: Vehicle | None = None,
    ) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        ego_target_speed = getattr(ego_vehicle, "target_speed", 0)
        if ego_vehicle.lane and ego_vehicle.lane.speed_limit is not None:
            ego_target_speed = _clip(ego_target_speed, 0, ego_vehicle.lane.speed_limit)
        acc = self.COMFORT_ACC_MAX * (
            1 - (max(ego_vehicle.speed, 0) / abs(_not_zero(ego_target_speed))) ** self.DELTA
        )
        if front_vehicle:
            d = ego_vehicle.lane_distance_to(front_vehicle)
            acc -= (
                self.COMFORT_ACC_MAX
                * (self.desired_gap(ego_vehicle, front_vehicle) / _not_zero(d)) ** 2
            )
        return acc

    # front_vehicle: highway-env's signature has None as its default; it is always passed.
    def desired_gap(
        self, ego_vehicle: Vehicle, front_vehicle: Any = None, projected: bool = True
    ) -> float:
        ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
        if projected:
            he = ego_vehicle.heading
            dv = ego_vehicle.speed - front_vehicle.speed * (
                math.cos(front_vehicle.heading) * math.cos(he)
                + math.sin(front_vehicle.heading) * math.sin(he)
            )
        else:
            dv = ego_vehicle.speed - front_vehicle.speed
        return (
            self.DISTANCE_WANTED
            + ego_vehicle.speed * self.TIME_WANTED
            + ego_vehicle.speed * dv / (2 * math.sqrt(ab))
        )

    def step(self, dt: float) -> None:
        self.timer += dt
        self.clip_actions()
        delta_f = self.action["steering"]
        beta = math.atan(0.5 * math.tan(delta_f))
        h = self.heading + beta
        self.position = self.position + np.array(
            [self.speed * math.cos(h) * dt, self.speed * math.sin(h) * dt]
        )
        if self.impact is not None:
            self.position += self.impact
            self.crashed = True
            self.impact = None
        self.heading += self.speed * math.sin(beta) / (self.LENGTH / 2) * dt
        self.speed += self.action["acceleration"] * dt
        self.on_state_update()


class _PlannedVehicle(Vehicle):
    """The ego in the closed loop: follows the cubic x = V t, y = S_y h(V t / S_x) exactly.

    Its ``speed`` is the speed along the path, V sqrt(1 + y'²), so that highway-env's velocity
    (speed × heading direction) has longitudinal component V, as the model assumes.
    """

    def __init__(
        self,
        road: Road,
        start: np.ndarray,
        speed: float,
        sx: float,
        sy: float,
        family: Family = CUBIC,
    ) -> None:
        super().__init__(road, start.copy(), 0.0, speed)
        self._start = start.copy()
        self._v, self._sx, self._sy, self._t = float(speed), float(sx), float(sy), 0.0
        self._family = family
        self.color = VehicleGraphics.EGO_COLOR

    def act(self, action: dict | str | None = None) -> None:
        pass

    def step(self, dt: float) -> None:
        self._t += dt
        x = self._v * self._t
        u = min(x / self._sx, 1.0)
        if self._family is CUBIC:
            slope = 6.0 * self._sy / self._sx * u * (1.0 - u)
            y = self._sy * u * u * (3.0 - 2.0 * u)
        else:
            slope = self._sy / self._sx * self._family.shape_one(u, 1)
            y = self._sy * self._family.shape_one(u, 0)
        self.position = self._start + np.array([x, y])
        self.heading = math.atan(slope)
        self.speed = self._v * math.sqrt(1.0 + slope * slope)
        self.impact = None  # a crash is recorded (crashed flag), not acted out
        self.on_state_update()


@dataclass(frozen=True)
class _Trajectory:
    """A driven lane change in the lane-change frame (x from its start along the road, y from the
    old lane's centre, signed like S_y; as the road's coordinates, shifted by the start): at
    times ``t`` (K,) s, the tracked point's ``x``, ``y`` (m), ``heading`` (rad), its speed along
    the driven path ``speed`` and its velocity ``vx``, ``vy`` (m/s), each (K,)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    vx: np.ndarray
    vy: np.ndarray

    @classmethod
    def driven(
        cls, speed: float, sx: float, sy: float, family: Family, tracking: Any, horizon: float
    ) -> _Trajectory:
        """The lane change of ``sx`` (m) at ``speed`` (m/s) to the lateral offset ``sy`` (m),
        driven on the vehicle model ``tracking`` (a :class:`~lc_env.tracking.simulate.
        TrackingConfig`) for at least ``horizon`` seconds where the config's settle window
        allows (at most 60 s after the planned end; :meth:`at` extrapolates beyond). A lane
        change whose tracking diverged (``track`` freezes its state there and flags it) ends
        where it diverged."""
        from lc_env.tracking.simulate import track

        cfg = tracking
        needed = horizon - sx / speed + cfg.dt
        if needed > cfg.settle_window:
            cfg = replace(cfg, settle_window=min(needed, 60.0))
        out = track([speed], [sx], [sy], family, cfg, trace=True)
        assert isinstance(out, tuple)  # (Driven, Trace) with trace=True
        tr = out[1]
        t, x, y, heading = tr.t, tr.x[:, 0], tr.y[:, 0], tr.heading[:, 0]
        # Drop the frozen samples at the end (after divergence, or past the settle window).
        moved = np.flatnonzero((np.diff(x) != 0.0) | (np.diff(y) != 0.0))
        k = max(2, int(moved[-1]) + 2) if moved.size else 2
        t, x, y, heading = t[:k], x[:k], y[:k], heading[:k]
        vx, vy = np.gradient(x, t), np.gradient(y, t)
        return cls(t, x, y, heading, np.hypot(vx, vy), vx, vy)

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        """(x, y, heading, speed, vx) at time ``t`` (s): linear interpolation between the
        samples; after the last one, straight on at its velocity (steering held straight)."""
        t_last = float(self.t[-1])
        if t > t_last:
            h, s, vx, vy = (float(a[-1]) for a in (self.heading, self.speed, self.vx, self.vy))
            dt = t - t_last
            return float(self.x[-1]) + vx * dt, float(self.y[-1]) + vy * dt, h, s, vx
        values = (self.x, self.y, self.heading, self.speed, self.vx)
        x, y, h, s, vx = (float(np.interp(t, self.t, a)) for a in values)
        return x, y, h, s, vx


class _DrivenVehicle(Vehicle):
    """The ego in the closed loop with tracking: moves along a lane change driven on the vehicle
    model (:class:`_Trajectory`), interpolated at highway-env's simulation times.

    Its position (highway-env's vehicle centre) is the tracked reference point, as the planned
    ego's centre is on the curve, so that the two differ only by what the tracking did; its
    ``heading`` is the body's yaw, its ``speed`` the speed along the driven path, and
    ``longitudinal_speed`` that speed's component along the road (what the recorded tracks take).
    ``driven_path`` holds the whole driven path (x, y arrays, lane-change frame, m), which the
    renderer draws beside the plan.
    """

    def __init__(self, road: Road, start: np.ndarray, trajectory: _Trajectory) -> None:
        x, y, h, s, vx = trajectory.at(0.0)
        super().__init__(road, start + np.array([x, y]), h, s)
        self._start = start.copy()
        self._trajectory, self._t = trajectory, 0.0
        self.longitudinal_speed = vx
        self.driven_path = (trajectory.x, trajectory.y)
        self.color = VehicleGraphics.EGO_COLOR

    def act(self, action: dict | str | None = None) -> None:
        pass

    def step(self, dt: float) -> None:
        self._t += dt
        x, y, h, s, vx = self._trajectory.at(self._t)
        self.position = self._start + np.array([x, y])
        self.heading, self.speed, self.longitudinal_speed = h, s, vx
        self.impact = None  # a crash is recorded (crashed flag), not acted out
        self.on_state_update()


@dataclass
class HighwayScene:
    """The live highway-env state of one scenario (for rendering and the closed loop).

    Attributes:
        road: the highway-env ``Road`` with its vehicles.
        ego: the ego vehicle at the decision moment.
        others: the surrounding vehicles (highway-env ``IDMVehicle``).
        start_position: ego lane-centre position at the decision, (x, y) m, road frame.
        frequency: simulation frequency, Hz.
        simulated: whether :func:`simulate_lane_change` has run on this scene.
    """

    road: Road
    ego: Vehicle
    others: list[Vehicle]
    start_position: np.ndarray
    frequency: float
    simulated: bool = False


class HighwayScenarioSampler:
    """Draws highway scenarios (module notes); holds the road network reused between resets."""

    ROAD_LENGTH = 10_000.0

    def __init__(
        self,
        lane_width: float = 3.5,
        config: HighwayConfig | None = None,
        gap_acceptance: GapAcceptanceConfig | None = None,
    ) -> None:
        self.lane_width = float(LANE_WIDTH.check("lane_width", lane_width))
        self.config = config or HighwayConfig()
        self.gap_acceptance = gap_acceptance or GapAcceptanceConfig()
        self.network = _ParallelLanes(self.config.lanes_count, self.lane_width, self.ROAD_LENGTH)
        # Shortest S_x meeting 0.30 g is V times this (eq. 8 solved for S_x).
        self._reach_per_speed = shortest_sx_per_speed(self.lane_width)

    def sample(self, rng: np.random.Generator) -> Scenario:
        """One scenario with a feasible range; rejected draws are counted in ``resamples``."""
        cfg = self.config
        for attempt in range(cfg.max_resamples + 1):
            out = self._attempt(rng)
            if out is not None:
                speed, rng_, vehicles, direction, scene = out
                return Scenario(
                    speed=speed,
                    sx_min=rng_.sx_min,
                    sx_max=rng_.sx_max,
                    lane_width=self.lane_width,
                    source="highway",
                    resamples=attempt,
                    direction=direction,
                    vehicles=vehicles,
                    scene=scene,
                )
        raise ValueError(
            f"no feasible highway scenario in {cfg.max_resamples + 1} draws; "
            "loosen GapAcceptanceConfig or HighwayConfig"
        )

    # One draw: spawn, warm up, measure. None when rejected.
    def _attempt(
        self, rng: np.random.Generator
    ) -> tuple[float, FeasibleRange, SurroundingVehicles, int, HighwayScene] | None:
        cfg, w = self.config, self.lane_width
        road = _FastRoad(network=self.network, np_random=rng)
        v_lo, v_hi = (kmh_to_mps(s) for s in cfg.speed_range_kmh)
        speed = float(rng.uniform(v_lo, v_hi))
        ego_lane = int(rng.integers(cfg.lanes_count))
        if ego_lane == 0:
            direction = 1
        elif ego_lane == cfg.lanes_count - 1:
            direction = -1
        else:
            direction = 1 if rng.random() < 0.5 else -1
        target_lane = ego_lane + direction
        x_e = cfg.ego_start
        # The ego cruises at V through the warm-up (a highway-env Vehicle with no action drives
        # straight at constant speed), so V_s = V is uniform over the speed range; the traffic
        # around it reacts to it through IDM/MOBIL.
        ego = Vehicle(road, np.array([x_e, ego_lane * w]), 0.0, speed)
        ego.color = VehicleGraphics.EGO_COLOR
        ego.check_collisions = False  # warm-up; an overlap shows up as a conflict at t = 0 below
        road.vehicles.append(ego)

        L = Vehicle.LENGTH
        others = []

        def spacing() -> float:
            return L + float(rng.uniform(*cfg.time_gap_range)) * speed

        def add(lane: int, x: float) -> None:
            ratio = float(rng.uniform(*cfg.speed_ratio_range))
            v = _FastIDMVehicle(
                road, np.array([x, lane * w]), 0.0, speed * ratio, target_speed=speed * ratio
            )
            v.randomize_behavior()
            v.check_collisions = False  # as highway-fast-v0: only the ego checks collisions
            road.vehicles.append(v)
            others.append(v)

        for lane in (ego_lane, target_lane):
            n_ahead = int(rng.integers(cfg.vehicles_ahead[0], cfg.vehicles_ahead[1] + 1))
            n_behind = int(rng.integers(cfg.vehicles_behind[0], cfg.vehicles_behind[1] + 1))
            if lane == ego_lane:
                ahead, behind = x_e + spacing(), x_e - spacing()
            else:
                ahead = x_e + float(rng.random()) * spacing()
                behind = x_e - float(rng.random()) * spacing()
                behind = min(behind, ahead - L - 1.0)  # leader and follower must not overlap
            for _ in range(n_ahead):
                add(lane, ahead)
                ahead += spacing()
            for _ in range(n_behind):
                add(lane, behind)
                behind -= spacing()

        dt = 1.0 / cfg.simulation_frequency
        for _ in range(int(round(cfg.warmup_time * cfg.simulation_frequency))):
            road.act()
            road.step(dt)
        v_s = float(ego.speed)  # = speed: the ego cruised
        y0 = ego_lane * w
        ego_x = float(ego.position[0])
        vehicles = SurroundingVehicles(
            x=np.array([float(v.position[0]) - ego_x for v in others]),
            y=np.array([float(v.position[1]) - y0 for v in others]),
            speed=np.array([v.speed * math.cos(v.heading) for v in others]),
            length=np.full(len(others), L),
            width=np.full(len(others), Vehicle.WIDTH),
        )
        reach = v_s * self._reach_per_speed if cfg.require_reachable else 0.0
        fr = feasible_range(v_s, vehicles, direction * w, self.gap_acceptance, min_sx_max=reach)
        if not fr.feasible:
            return None
        scene = HighwayScene(road, ego, others, np.array([ego_x, y0]), cfg.simulation_frequency)
        return v_s, fr, vehicles, direction, scene


def _clearance_from_tracks(
    ego: np.ndarray, others: np.ndarray, cfg: GapAcceptanceConfig
) -> tuple[float, float]:
    """Smallest bumper gap (m) and TTC (s) to laterally overlapping vehicles along recorded
    tracks. ``ego`` (n, 4) and ``others`` (n, J, 4) hold x, y, heading, longitudinal speed.

    The definitions of :func:`lc_env.gap_acceptance.clearance_along`, with each footprint taken
    as the axis-aligned box around the (rotated) vehicle rectangle, so a highway-env collision
    (intersecting rectangles) always shows as a negative gap.
    """
    if others.shape[1] == 0:
        return math.inf, math.inf
    L, W = Vehicle.LENGTH, Vehicle.WIDTH

    def extents(h: np.ndarray, length: float, width: float) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.abs(np.cos(h)), np.abs(np.sin(h))
        return 0.5 * (length * c + width * s), 0.5 * (length * s + width * c)

    ex_e, ey_e = extents(ego[:, None, 2], cfg.ego_length, cfg.ego_width)
    ex_o, ey_o = extents(others[..., 2], L, W)
    overlap = np.abs(others[..., 1] - ego[:, None, 1]) < ey_e + ey_o + cfg.lateral_margin
    d = others[..., 0] - ego[:, None, 0]
    gap = np.abs(d) - (ex_e + ex_o)
    closing = -np.sign(d) * (others[..., 3] - ego[:, None, 3])
    with np.errstate(divide="ignore", invalid="ignore"):
        ttc = np.where(overlap & (closing > 0), np.maximum(gap, 0.0) / closing, np.inf)
    return float(np.where(overlap, gap, np.inf).min()), float(ttc.min())


def simulate_lane_change(
    scenario: Scenario,
    sx: float,
    config: GapAcceptanceConfig | None = None,
    on_step: Callable[[float, bool], None] | None = None,
    family: str | Family = "cubic",
    tracking: Any = None,
) -> dict:
    """Closed-loop check of a lane change of length ``sx`` (m) in a highway scenario.

    The ego follows the planned cubic (or quintic, ``family``; constant longitudinal speed V_s)
    while highway-env steps
    the surrounding IDM/MOBIL vehicles, which react to it, for T + ``post_horizon`` seconds.
    Mutates the scene (it ends at the final state; a scene is simulated at most once).
    ``on_step(t, crashed)`` is called at the decision (t = 0) and after every simulation step
    (t in s, crashed: the ego has collided), with the scene at that moment (rendering uses it).

    With ``tracking`` (None, the default: the ego is placed exactly on the planned curve;
    ``"ks"``, ``"st"``, a :class:`~lc_env.tracking.simulate.TrackingConfig` or a mapping of its
    fields) the ego drives instead: the lane change is first driven on the vehicle model by the
    tracking controller (:func:`lc_env.tracking.simulate.track`, its reference point from the
    ego's lane centre at the decision), and the ego then moves along that driven trajectory,
    interpolated at the simulation times (its centre at the tracked point, heading the body's
    yaw), while highway-env steps the traffic reacting to it. The driven trajectory does not
    depend on the other vehicles: the controller follows the plan, and nothing in it brakes or
    swerves for traffic. Past the trajectory's end (the planned end plus the settle window,
    lengthened to cover the closed loop up to 60 s), or past the point where the tracking
    diverged (a lane change ``track`` flags), the ego goes straight on at its last velocity.

    Returns:
        ``{"collision": bool, "min_gap": m, "min_ttc": s}`` — collision from highway-env's
        rectangle test; gap and TTC from the simulated tracks (definitions of
        :func:`lc_env.gap_acceptance.clearance_along`).
    """
    cfg = config or GapAcceptanceConfig()
    scene: HighwayScene = scenario.scene
    if scene is None:
        raise ValueError("simulate_lane_change needs a highway scenario with a scene")
    if scene.simulated:
        raise ValueError("this scene has been simulated already; reset the environment")
    f = scene.frequency
    v = scenario.speed
    n = int(math.ceil((sx / v + cfg.post_horizon) * f))
    sy = scenario.direction * scenario.lane_width
    ego = _closed_loop_ego(scene, v, sx, sy, _family(family), tracking, n / f)
    scene.simulated = True
    road = scene.road
    road.vehicles = [ego if x is scene.ego else x for x in road.vehicles]
    scene.ego = ego
    others = scene.others
    ego_track = np.empty((n + 1, 4))
    tracks = np.empty((n + 1, len(others), 4))
    driven = isinstance(ego, _DrivenVehicle)

    def record(k: int) -> None:
        lon = ego.longitudinal_speed if driven else v
        ego_track[k] = (ego.position[0], ego.position[1], ego.heading, lon)
        for j, o in enumerate(others):
            tracks[k, j] = (o.position[0], o.position[1], o.heading, o.speed * math.cos(o.heading))

    record(0)
    if on_step is not None:
        on_step(0.0, False)
    k = 0
    for k in range(1, n + 1):
        road.act()
        road.step(1.0 / f)
        record(k)
        if on_step is not None:
            on_step(k / f, bool(ego.crashed))
        if ego.crashed:
            break
    gap, ttc = _clearance_from_tracks(ego_track[: k + 1], tracks[: k + 1], cfg)
    return {"collision": bool(ego.crashed), "min_gap": gap, "min_ttc": ttc}


def _closed_loop_ego(
    scene: HighwayScene,
    speed: float,
    sx: float,
    sy: float,
    family: Family,
    tracking: Any,
    horizon: float,
) -> _PlannedVehicle | _DrivenVehicle:
    """The ego of :func:`simulate_lane_change`: on the planned curve (``tracking`` None), or
    along the lane change driven on the vehicle model for ``horizon`` seconds."""
    if tracking is None:
        return _PlannedVehicle(scene.road, scene.start_position, speed, sx, sy, family)
    from lc_env.tracking.simulate import tracking_config

    cfg = tracking_config(tracking)
    if cfg is None:  # "none"
        return _PlannedVehicle(scene.road, scene.start_position, speed, sx, sy, family)
    trajectory = _Trajectory.driven(speed, sx, sy, family, cfg, horizon)
    return _DrivenVehicle(scene.road, scene.start_position, trajectory)
