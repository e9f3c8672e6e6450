"""Synthetic recorded lane changes with a known ground truth: for tests, demos and studies.

- :func:`synthetic_driver`: a driver who follows a known rule (:class:`DriverRule`: the oracle
  at a limit that may vary with speed) plus Gaussian noise, on a chosen speed band (the
  record-set form of a CSV a user would bring).
- :func:`write_highd_recording`: a small recording in the published highD layout whose vehicles
  drive at constant speed and change lane along the cubic of eq. (6), so the extraction of
  :mod:`planner.personalization.highd` can be checked against the exact S_x and V_s.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lc_env.bounds import ACCEL_LIMIT, SPEED
from lc_env.constants import DEFAULT_LANE_WIDTH, MPS_PER_KMH, SPEED_RANGE_KMH, G
from lc_env.scenarios.synthetic import sample_synthetic_batch
from lc_env.validation import require_positive
from planner.io import atomic_write_text
from planner.oracle import optimal_sx
from planner.personalization.recordings import RecordSet

__all__ = [
    "DriverRule",
    "synthetic_driver",
    "synthetic_scenarios",
    "SyntheticLaneChange",
    "SyntheticVehicle",
    "write_highd_recording",
    "HIGHD_TRACKS_HEADER",
    "HIGHD_TRACKS_META_HEADER",
    "HIGHD_RECORDING_META_HEADER",
]


def synthetic_scenarios(
    n: int,
    speed_kmh: tuple[float, float] = SPEED_RANGE_KMH,
    seed: int = 0,
    lane_width: float = DEFAULT_LANE_WIDTH,
) -> np.ndarray:
    """``n`` scenarios [speed m/s, sx_min m, sx_max m] of DESIGN.md's ``synthetic`` source with
    V_s uniform in ``speed_kmh``; a draw is kept only if 0.30 g can be met inside its range at
    ``lane_width`` (m). See :func:`lc_env.scenarios.synthetic.sample_synthetic_batch`."""
    return sample_synthetic_batch(n, seed, lane_width, speed_kmh)


@dataclass(frozen=True)
class DriverRule:
    """A driver who keeps to the peak lateral-acceleration limit a(V_s) = a_ref·(V_s/V_ref)^k:
    the optimum of DESIGN.md at that limit, S_x = clip(V_s·√(6 S_y / a(V_s)), S_x,min, S_x,max).

    Attributes:
        a_ref: the limit at ``reference_speed``, m/s² (default 0.06 g).
        exponent: k; 0 is one fixed limit, −0.6 a driver whose limit falls with speed.
        reference_speed: V_ref, m/s (default 100 km/h).
    """

    a_ref: float = 0.06 * G
    exponent: float = 0.0
    reference_speed: float = 100.0 * MPS_PER_KMH

    def __post_init__(self) -> None:
        require_positive("a_ref", self.a_ref)
        require_positive("reference_speed", self.reference_speed)
        if not np.isfinite(self.exponent):
            raise ValueError(f"exponent must be finite, got {self.exponent!r}")

    def limit(self, speed: object) -> np.ndarray:
        """a(V_s), m/s², for speeds in m/s."""
        v = SPEED.check("speed", speed)
        return self.a_ref * (v / self.reference_speed) ** self.exponent

    def sx(self, X: np.ndarray, lane_width: float = DEFAULT_LANE_WIDTH) -> np.ndarray:
        """The rule's S_x (m) for scenarios X (N, 3) [speed m/s, sx_min m, sx_max m]."""
        X = np.asarray(X, dtype=np.float64)
        return optimal_sx(X[:, 0], X[:, 1], X[:, 2], self.limit(X[:, 0]), lane_width)


def synthetic_driver(
    n: int,
    *,
    a_lim: float = 0.06 * G,
    noise_std: float = 2.0,
    speed_kmh: tuple[float, float] = (80.0, 120.0),
    lane_width: float = DEFAULT_LANE_WIDTH,
    seed: int = 0,
    driver: str = "synthetic",
    rule: DriverRule | None = None,
    relative_noise: float = 0.0,
) -> RecordSet:
    """``n`` lane changes of a driver whose S_x is ``rule.sx`` (by default the optimum at the
    fixed limit ``a_lim``) plus N(0, ``noise_std``²) m and N(0, ``relative_noise``²)·S_x noise,
    clipped into the feasible range.

    Args:
        n: number of lane changes.
        a_lim: the driver's peak lateral-acceleration limit, m/s² (default 0.06 g), when
            ``rule`` is None.
        noise_std: standard deviation of the additive noise on S_x, m.
        speed_kmh: the speed band the driver's data covers, km/h.
        lane_width: S_y, m.
        seed: seeds scenarios and noise.
        driver: the driver id written into the records.
        rule: the driver's :class:`DriverRule` (overrides ``a_lim``).
        relative_noise: standard deviation of the multiplicative noise (0.05: 5 % of S_x).
    """
    rule = DriverRule(a_ref=float(ACCEL_LIMIT.check("a_lim", a_lim))) if rule is None else rule
    if not noise_std >= 0:
        raise ValueError(f"noise_std must be >= 0, got {noise_std!r}")
    if not relative_noise >= 0:
        raise ValueError(f"relative_noise must be >= 0, got {relative_noise!r}")
    X = synthetic_scenarios(n, speed_kmh, seed, lane_width)
    rng = np.random.default_rng([seed, 1])
    planned = rule.sx(X, lane_width)
    noise = rng.normal(0.0, noise_std, len(X))
    if relative_noise > 0:
        # Drawn after the additive noise, so a driver without it keeps the records it had.
        noise = noise + planned * rng.normal(0.0, relative_noise, len(X))
    sx = np.clip(planned + noise, X[:, 1], X[:, 2])
    return RecordSet(
        X=X,
        y=sx,
        lane_width=np.full(len(X), float(lane_width)),
        timestamp=3600.0 * np.arange(len(X), dtype=np.float64),
        driver=(driver,) * len(X),
        source=tuple(f"synthetic: lane change {i}" for i in range(len(X))),
        range_source=("given",) * len(X),
        n_read=len(X),
    )


# --------------------------------------------------------------------------------------------
# highD-format recordings

HIGHD_TRACKS_HEADER = (
    "frame",
    "id",
    "x",
    "y",
    "width",
    "height",
    "xVelocity",
    "yVelocity",
    "xAcceleration",
    "yAcceleration",
    "frontSightDistance",
    "backSightDistance",
    "dhw",
    "thw",
    "ttc",
    "precedingXVelocity",
    "precedingId",
    "followingId",
    "leftPrecedingId",
    "leftAlongsideId",
    "leftFollowingId",
    "rightPrecedingId",
    "rightAlongsideId",
    "rightFollowingId",
    "laneId",
)
HIGHD_TRACKS_META_HEADER = (
    "id",
    "width",
    "height",
    "initialFrame",
    "finalFrame",
    "numFrames",
    "class",
    "drivingDirection",
    "traveledDistance",
    "minXVelocity",
    "maxXVelocity",
    "meanXVelocity",
    "minDHW",
    "minTHW",
    "minTTC",
    "numLaneChanges",
)
HIGHD_RECORDING_META_HEADER = (
    "id",
    "frameRate",
    "locationId",
    "speedLimit",
    "month",
    "weekDay",
    "startTime",
    "duration",
    "totalDrivenDistance",
    "totalDrivenTime",
    "numVehicles",
    "numCars",
    "numTrucks",
    "upperLaneMarkings",
    "lowerLaneMarkings",
)

UPPER_MARKINGS = (6.0, 9.5, 13.0, 16.5)
"""Default lane markings of the upper carriageway (direction 1), image y, m."""
LOWER_MARKINGS = (20.0, 23.5, 27.0, 30.5)
"""Default lane markings of the lower carriageway (direction 2), image y, m."""


@dataclass(frozen=True)
class SyntheticLaneChange:
    """A cubic lane change: starts ``t_start`` s after the vehicle's first frame, lasts ``sx`` m,
    to the ``side`` (+1 = the driver's left, −1 = right) by one lane."""

    t_start: float
    sx: float
    side: int


@dataclass(frozen=True)
class SyntheticVehicle:
    """A vehicle at constant speed.

    Attributes:
        id: highD id. direction: 1 (upper, towards −x) or 2 (lower, towards +x).
        lane: index of the starting lane among its carriageway's lanes, counted in image y order.
        speed: m/s along its direction. s0: start position of its centre along the driving
            direction, m (x_centre = s0 for direction 2, −s0 for direction 1).
        first_frame, n_frames: frames it is visible.
        length, width: footprint, m. lane_changes: its manoeuvres, in time order.
    """

    id: int
    direction: int
    lane: int
    speed: float
    s0: float
    first_frame: int
    n_frames: int
    length: float = 4.5
    width: float = 1.8
    vehicle_class: str = "Car"
    lane_changes: tuple[SyntheticLaneChange, ...] = ()


def _h(u: np.ndarray) -> np.ndarray:
    return u * u * (3.0 - 2.0 * u)


def _vehicle_rows(
    v: SyntheticVehicle, fr: float, upper: Sequence[float], lower: Sequence[float], decimals: int
) -> tuple[list[list[float]], float, int]:
    d = 1.0 if v.direction == 2 else -1.0
    marks = np.asarray(upper if v.direction == 1 else lower, dtype=np.float64)
    centre_y = 0.5 * (marks[v.lane] + marks[v.lane + 1])
    lane_w = float(marks[v.lane + 1] - marks[v.lane])
    frames = v.first_frame + np.arange(v.n_frames)
    t = (frames - v.first_frame) / fr
    s = v.s0 + v.speed * t
    lat = np.full_like(t, -d * centre_y)  # lateral, positive left: l = −d·y
    lat_v = np.zeros_like(t)
    lat_a = np.zeros_like(t)
    for lc in v.lane_changes:
        sy = lc.side * lane_w
        u_raw = v.speed * (t - lc.t_start) / lc.sx
        u = np.clip(u_raw, 0.0, 1.0)
        inside = (u_raw > 0) & (u_raw < 1)
        lat = lat + sy * _h(u)
        lat_v = lat_v + np.where(inside, sy * 6 * u * (1 - u) * v.speed / lc.sx, 0.0)
        lat_a = lat_a + np.where(inside, sy * (6 - 12 * u) * (v.speed / lc.sx) ** 2, 0.0)
    cy = -d * lat
    cx = d * s
    idx = np.searchsorted(marks, cy) - 1
    first_id = 2 if v.direction == 1 else len(upper) + 2
    lane_id = first_id + np.clip(idx, 0, len(marks) - 2)
    rows = []
    for i in range(v.n_frames):
        rows.append(
            [
                int(frames[i]),
                v.id,
                round(cx[i] - 0.5 * v.length, decimals),
                round(cy[i] - 0.5 * v.width, decimals),
                v.length,
                v.width,
                round(d * v.speed, decimals),
                round(-d * lat_v[i], decimals),
                0.0,
                round(-d * lat_a[i], decimals),
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                int(lane_id[i]),
            ]
        )
    n_changes = int(np.count_nonzero(np.diff(lane_id)))
    return rows, float(v.speed * (v.n_frames - 1) / fr), n_changes


def _csv_text(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def write_highd_recording(
    directory: str | os.PathLike[str],
    vehicles: Sequence[SyntheticVehicle],
    *,
    recording_id: int = 1,
    frame_rate: float = 25.0,
    upper_markings: Sequence[float] = UPPER_MARKINGS,
    lower_markings: Sequence[float] = LOWER_MARKINGS,
    decimals: int = 2,
) -> Path:
    """Write ``NN_tracks.csv``, ``NN_tracksMeta.csv`` and ``NN_recordingMeta.csv`` (published
    highD columns; positions and speeds rounded to ``decimals`` like the real files) and return
    the tracks path. Surrounding-vehicle id columns and sight distances are written as 0."""
    require_positive("frame_rate", frame_rate)
    if not vehicles:
        raise ValueError("vehicles: give at least one vehicle")
    out = Path(directory)
    tracks, meta = [], []
    for v in vehicles:
        if v.direction not in (1, 2):
            raise ValueError(f"direction must be 1 or 2, got {v.direction!r}")
        rows, dist, n_changes = _vehicle_rows(
            v, float(frame_rate), upper_markings, lower_markings, decimals
        )
        tracks += rows
        meta.append(
            [
                v.id,
                v.length,
                v.width,
                v.first_frame,
                v.first_frame + v.n_frames - 1,
                v.n_frames,
                v.vehicle_class,
                v.direction,
                round(dist, 2),
                v.speed,
                v.speed,
                v.speed,
                -1,
                -1,
                -1,
                n_changes,
            ]
        )
    tracks.sort(key=lambda r: (r[1], r[0]))  # highD orders rows by id, then frame
    n_frames = max(r[0] for r in tracks)
    nn = f"{int(recording_id):02d}"
    rec = [
        int(recording_id),
        frame_rate,
        1,
        -1,
        "01",
        "Monday",
        "08:00",
        round(n_frames / frame_rate, 2),
        0.0,
        0.0,
        len(vehicles),
        sum(v.vehicle_class == "Car" for v in vehicles),
        sum(v.vehicle_class != "Car" for v in vehicles),
        ";".join(str(m) for m in upper_markings),
        ";".join(str(m) for m in lower_markings),
    ]
    atomic_write_text(
        out / f"{nn}_recordingMeta.csv", _csv_text(HIGHD_RECORDING_META_HEADER, [rec])
    )
    atomic_write_text(out / f"{nn}_tracksMeta.csv", _csv_text(HIGHD_TRACKS_META_HEADER, meta))
    path = out / f"{nn}_tracks.csv"
    atomic_write_text(path, _csv_text(HIGHD_TRACKS_HEADER, tracks))
    return path
