"""Small CommonRoad scenarios with known lane changes, written with commonroad-io itself."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

W = 3.5  # lane width, m
LENGTH = 600.0  # road length, m

Lateral = Callable[[np.ndarray], np.ndarray]
"""x (m) → y (m) of a vehicle's centre."""


def cubic_lane_change(x0: float, sx: float, y0: float, sy: float) -> Lateral:
    """y(x): ``y0`` until ``x0``, the paper's cubic over ``sx`` m, then ``y0 + sy``."""

    def y(x: np.ndarray) -> np.ndarray:
        u = np.clip((x - x0) / sx, 0.0, 1.0)
        return y0 + sy * (3 * u**2 - 2 * u**3)

    return y


def _lanelet(lid: int, y_left: Lateral, y_right: Lateral, x: np.ndarray, **kw):
    from commonroad.scenario.lanelet import Lanelet, LaneletType

    kw.setdefault("lanelet_type", {LaneletType.HIGHWAY})
    left = np.c_[x, y_left(x)]
    right = np.c_[x, y_right(x)]
    return Lanelet(left, 0.5 * (left + right), right, lid, **kw)


def write_scenario(
    path: Path,
    vehicles: Sequence[tuple[int, float, float, Lateral, int]],
    *,
    lanes: int = 2,
    dt: float = 0.1,
    ramp: bool = False,
    parked: Sequence[tuple[float, float]] = (),
) -> Path:
    """A straight road of ``lanes`` lanes along +x (lane k's centre at y = k·W, lane 0 the
    rightmost), with an optional on-ramp right of lane 0 whose centre converges from y = −2.5 W
    to −W over the first 300 m; vehicles ``(id, x0, speed, y(x), steps)`` drive at constant
    speed from x0 with y(x) laterally; ``parked`` puts static 4.5 × 1.8 m obstacles at (x, y).
    Written as CommonRoad XML (gzip if ``path`` ends .gz)."""
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile
    from commonroad.geometry.shape import Rectangle
    from commonroad.planning.planning_problem import PlanningProblemSet
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.lanelet import LaneletNetwork
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType, StaticObstacle
    from commonroad.scenario.scenario import Location, Scenario, ScenarioID, Tag
    from commonroad.scenario.state import InitialState, KSState
    from commonroad.scenario.trajectory import Trajectory

    x = np.linspace(0.0, LENGTH, 121)
    ids = [100 + k for k in range(lanes)]
    lls = []
    for k, lid in enumerate(ids):
        lls.append(
            _lanelet(
                lid,
                lambda x, k=k: np.full_like(x, (k + 0.5) * W),
                lambda x, k=k: np.full_like(x, (k - 0.5) * W),
                x,
                adjacent_left=ids[k + 1] if k + 1 < lanes else None,
                adjacent_left_same_direction=True if k + 1 < lanes else None,
                adjacent_right=ids[k - 1] if k > 0 else (99 if ramp else None),
                adjacent_right_same_direction=True if k > 0 or ramp else None,
            )
        )
    if ramp:
        xr = np.linspace(0.0, 300.0, 61)

        def converge(x: np.ndarray) -> np.ndarray:  # right bound: from -3 W to -1.5 W
            u = np.clip(x / 300.0, 0.0, 1.0)
            return -3.0 * W + 1.5 * W * (3 * u**2 - 2 * u**3)

        lls.append(
            _lanelet(
                99,
                lambda x: np.full_like(x, -0.5 * W),
                converge,
                xr,
                adjacent_left=ids[0],
                adjacent_left_same_direction=True,
            )  # fmt: skip
        )
    scenario = Scenario(dt, ScenarioID(country_id="ZAM", map_name="Test", map_id=1))
    if lls:
        scenario.add_objects(LaneletNetwork.create_from_lanelet_list(lls))
    for j, (px0, py0) in enumerate(parked):
        state = InitialState(time_step=0, position=np.array([px0, py0]), velocity=0.0,
                             orientation=0.0, acceleration=0.0, yaw_rate=0.0, slip_angle=0.0)  # fmt: skip
        scenario.add_objects(
            StaticObstacle(9000 + j, ObstacleType.PARKED_VEHICLE, Rectangle(4.5, 1.8), state)
        )
    for vid, x0, speed, lateral, steps in vehicles:
        t = np.arange(steps) * dt
        px = x0 + speed * t
        py = lateral(px)
        heading = np.arctan2(np.gradient(py), np.gradient(px))
        states = [
            KSState(
                time_step=int(k),
                position=np.array([px[k], py[k]]),
                velocity=float(speed),
                orientation=float(heading[k]),
                steering_angle=0.0,
            )  # fmt: skip
            for k in range(steps)
        ]
        init = InitialState(time_step=0, position=states[0].position, velocity=float(speed),
                            orientation=float(heading[0]), acceleration=0.0, yaw_rate=0.0,
                            slip_angle=0.0)  # fmt: skip
        shape = Rectangle(4.5, 1.8)
        pred = TrajectoryPrediction(Trajectory(1, states[1:]), shape)
        scenario.add_objects(DynamicObstacle(vid, ObstacleType.CAR, shape, init, pred))
    xml = path.with_suffix("") if path.suffix == ".gz" else path
    writer = CommonRoadFileWriter(scenario, PlanningProblemSet(), "tests", "lc-planner",
                                  "synthetic", tags={Tag.HIGHWAY}, location=Location())  # fmt: skip
    writer.write_to_file(str(xml), OverwriteExistingFile.ALWAYS)
    if path.suffix == ".gz":
        import gzip

        path.write_bytes(gzip.compress(xml.read_bytes()))
        xml.unlink()
    return path
