"""Lane changes extracted from CommonRoad scenarios (XML, or XML compressed with gzip).

CommonRoad is the field's common format for naturalistic traffic: ``commonroad-dataset-converter``
turns highD, inD, exiD, INTERACTION and others into it, and CommonRoad's repositories ship NGSIM
US-101 scenarios (``tests/data/commonroad-us101/``). Each dynamic obstacle with a trajectory
is a vehicle; its state positions are the centre of its rectangle (m), at the scenario's time
step ``dt`` (s). Reading needs ``commonroad-io`` (the ``commonroad`` extra).

Lane frame
----------
Every step of a vehicle is assigned the lanelet that holds its centre (kept while it still
does; otherwise the candidate whose centre line is nearest). Its lateral coordinate ``l`` is its
signed offset from that lanelet's centre line (positive to the left), chained across changes of
lanelet so that it is continuous (:mod:`planner.personalization.commonroad_lanes`): the offset
is measured against the lanes the vehicle is actually in, so a lane that bends or converges (an
on-ramp joining the main lanes) shows no lateral motion. Its longitudinal coordinate ``s``
advances by each step's displacement along the lane's tangent. The lane index counts the moves
into the adjacent lane of the same direction (+1 left, −1 right). A stay in the next lane
shorter than ``min_dwell`` that returns to the lane it left (a vehicle riding the line) is not a
lane change. A step off every lanelet, or a change to an unrelated lanelet, cuts the track.

Extraction rule
---------------
1. Lateral speed w and longitudinal speed u are the Savitzky–Golay derivatives (quadratic,
   ``smoothing_window`` wide) of l and s: NGSIM positions are noisy at 10 Hz.
2. A vehicle is **settled** at a step when |w| ≤ ``settle_speed`` and it is within
   ``centre_band`` of its lane's centre line.
3. Each change of lane index is one lane change. Its **start** is the last settled step in the
   old lane before it, its **end** the first settled step in the new lane after it; both are
   refined to where w crosses ``settle_speed`` (linear interpolation between the two steps).
   A lane change with no settled step before it in its lane, back to the start of the track, is
   **incomplete** ("starts before the scenario"); one with none after it, up to the end, is
   incomplete too ("ends after the scenario"). Incomplete lane changes are counted and reported,
   never made records. A change into a third lane before settling is rejected ("multi-lane").
4. **Measures** (definition A, settled to settled): the cubic of eq. (6) that crosses
   ``settle_speed`` where the vehicle does. Its lateral speed is w_max·4u(1 − u) with u the
   progress, so with f = ``settle_speed`` / w_max (w_max the vehicle's peak lateral speed
   between start and end) the crossings sit at u_f and 1 − u_f, 1 − 2u_f = √(1 − f):
   S_x = Δs / √(1 − f), T = Δt / √(1 − f), S_y = Δl / (1 − 2h(u_f)) with Δ from start to end,
   and V_s = u(start) — the highD reader's step 5 with an absolute threshold. Checked as for
   highD: |S_y| in ``lateral_displacement_range``, V_s in range, S_x inside the candidate
   bounds.
5. **Second definition** (10–90 %): the observed Δs and Δt between where the lateral offset
   has covered 10 % and 90 % of its change from start to end (``sx_10_90``,
   ``duration_10_90``). For a cubic they are 0.61 of its S_x and T, so the two definitions
   differ by about a third; the gap-acceptance step and the records use definition A.
6. **Feasible range** at the step nearest the start: every other vehicle present then is
   projected onto the ego's lane (its lanelet's centre line extended along the road), giving its
   position ahead and to the left of the ego and its speed along the lane; then
   :func:`lc_env.gap_acceptance.feasible_range` with the ego's own length and width, and the
   highD reader's rule for an observed S_x outside the model's range
   (:func:`~planner.personalization.highd_extraction.choose_range`, ``out_of_range``).

Bad files (not XML, not a CommonRoad scenario, no lanelets, a single lane, a time step out of
range) give one :class:`~planner.personalization.recordings.Problem` line each and refuse the
input; a vehicle with a gap in its time steps is skipped and reported as a rejection.
"""

from __future__ import annotations

import gzip
import math
import os
import tempfile
import warnings
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from lc_env.extras import MissingExtra
from lc_env.gap_acceptance import GapAcceptanceConfig, SurroundingVehicles, feasible_range
from lc_env.validation import as_config, require_choice, require_positive
from planner.personalization.commonroad_lanes import (
    ALONG,
    JUMP,
    LEFT,
    SAME,
    LaneGeometry,
    project,
)
from planner.personalization.highd import OUT_OF_RANGE_POLICIES
from planner.personalization.highd_extraction import checked_measures, choose_range
from planner.personalization.recordings import (
    MAX_INPUT_BYTES,
    Problem,
    RecordsError,
    RecordSet,
    parse_time_window,
    refuse_repeated_files,
)

__all__ = [
    "CommonRoadExtractionConfig",
    "CommonRoadLaneChange",
    "Extraction",
    "extract_lane_changes",
    "read_commonroad",
    "records_from",
    "scenario_files",
    "SCENARIO_SUFFIXES",
    "TIME_STEP_RANGE",
]

SCENARIO_SUFFIXES = (".xml", ".xml.gz")
TIME_STEP_RANGE = (0.001, 1.0)
"""Scenario time steps accepted, s (CommonRoad's NGSIM scenarios use 0.1 s)."""
INCOMPLETE_KINDS = ("starts before the scenario", "ends after the scenario")
"""Rejection kinds of incomplete lane changes."""
_MIN_STEPS = 5


_CONFIG_MAXIMA = {
    "smoothing_window": 10.0,
    "settle_speed": 5.0,
    "centre_band": 10.0,
    "min_dwell": 10.0,
    "settle_hold": 10.0,
}
"""Largest accepted values of :class:`CommonRoadExtractionConfig`'s thresholds (s, m/s, m)."""


@dataclass(frozen=True)
class CommonRoadExtractionConfig:
    """How lane changes are cut out of CommonRoad trajectories (the module's extraction rule).

    Attributes:
        smoothing_window: width of the Savitzky–Golay window for the speeds, s.
        settle_speed: lateral speed at or below which a vehicle may be settled, m/s.
        centre_band: largest distance from the lane's centre line of a settled vehicle, m.
        min_dwell: shortest stay in a lane that counts (shorter returns are line riding), s.
        settle_hold: how long a vehicle must stay settled for it to count (so a track that
            ends just as the lateral speed falls is not taken for a settled one), s.
        lateral_displacement_range: accepted |S_y|, m.
        out_of_range: ``"widen"`` or ``"reject"`` (observed S_x outside the model's range).
        gap: the gap-acceptance model (the ego's length and width come from its shape).
    """

    smoothing_window: float = 1.0
    settle_speed: float = 0.25
    centre_band: float = 1.25
    min_dwell: float = 1.0
    settle_hold: float = 0.3
    lateral_displacement_range: tuple[float, float] = (2.0, 6.0)
    out_of_range: str = "widen"
    gap: GapAcceptanceConfig = field(default_factory=GapAcceptanceConfig)

    def __post_init__(self) -> None:
        for name, most in _CONFIG_MAXIMA.items():
            value = float(require_positive(name, getattr(self, name)))
            if value > most:
                raise ValueError(f"{name} must be at most {most:g}, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        rng = require_positive("lateral_displacement_range", self.lateral_displacement_range)
        if np.shape(rng) != (2,):
            raise ValueError(
                "lateral_displacement_range must be (lo, hi), got "
                f"{self.lateral_displacement_range!r}"
            )
        lo, hi = (float(v) for v in rng)
        if not lo < hi:
            raise ValueError(
                "lateral_displacement_range must be (lo, hi) with lo < hi, "
                f"got {self.lateral_displacement_range!r}"
            )
        object.__setattr__(self, "lateral_displacement_range", (lo, hi))
        require_choice("out_of_range", self.out_of_range, OUT_OF_RANGE_POLICIES)
        object.__setattr__(self, "gap", as_config("gap", self.gap, GapAcceptanceConfig))


@dataclass(frozen=True)
class CommonRoadLaneChange:
    """One complete lane change (SI units) and where it came from.

    ``speed`` V_s (m/s), ``sx_min``/``sx_max`` the feasible range (m), ``sx`` S_x (m), ``sy``
    |S_y| (m), ``t`` start (s from the scenario's step 0), ``duration`` T (s), ``sx_10_90`` and
    ``duration_10_90`` the second definition's S_x (m) and T (s), ``direction`` +1 left / −1
    right, ``time_steps`` the start and end steps (floor, ceil), ``range_source`` as for highD.
    """

    scenario: str
    file: str
    obstacle: int
    speed: float
    sx_min: float
    sx_max: float
    sx: float
    sy: float
    t: float
    duration: float
    sx_10_90: float
    duration_10_90: float
    direction: int
    time_steps: tuple[int, int]
    range_source: str

    @property
    def source(self) -> str:
        """Locator: file, obstacle id and time steps."""
        a, b = self.time_steps
        return f"{self.file}: obstacle {self.obstacle}, time steps {a}-{b}"


@dataclass(frozen=True)
class Extraction:
    """What :func:`extract_lane_changes` found: the complete lane changes, the rejected ones
    (incomplete ones among them, kinds :data:`INCOMPLETE_KINDS`), lane changes seen, and the
    problems with the files (which refuse the input)."""

    lane_changes: tuple[CommonRoadLaneChange, ...]
    rejected: tuple[Problem, ...]
    n_read: int
    n_unselected: int
    file_problems: tuple[Problem, ...]

    @property
    def n_incomplete(self) -> int:
        """Lane changes cut off by a scenario's start or end."""
        return sum(p.kind in INCOMPLETE_KINDS for p in self.rejected)


# --------------------------------------------------------------------------------------------
# Files


def _is_scenario_file(p: Path) -> bool:
    return any(p.name.lower().endswith(s) for s in SCENARIO_SUFFIXES)


def scenario_files(path: str | os.PathLike[str]) -> list[Path]:
    """The scenario files ``path`` names: the file itself, or a directory's ``*.xml`` and
    ``*.xml.gz`` files (sorted, not recursive)."""
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"paths must be str or PathLike, got {path!r}")
    p = Path(path)
    if p.is_dir():
        found = sorted(q for q in p.iterdir() if q.is_file() and _is_scenario_file(q))
        if not found:
            raise ValueError(f"paths: no CommonRoad scenario (*.xml, *.xml.gz) in {p}")
        return found
    if not p.exists():
        raise ValueError(f"paths: {p} does not exist")
    return [p]


@dataclass(frozen=True)
class _Vehicle:
    """One obstacle's trajectory: time steps (n,), centre positions (n, 2) m, speed (n,) m/s,
    orientation (n,) rad, and its rectangle's length and width (m)."""

    steps: np.ndarray
    pos: np.ndarray
    speed: np.ndarray
    orientation: np.ndarray
    length: float
    width: float


@dataclass(frozen=True)
class _Scenario:
    name: str
    scenario_id: str
    dt: float
    network: object
    geometry: LaneGeometry
    vehicles: dict[int, _Vehicle]
    """Obstacles whose lane changes are read: a trajectory of consecutive time steps."""
    neighbours: dict[int, _Vehicle]
    """Every obstacle the gap-acceptance step sees: the vehicles, dynamic obstacles with gaps
    in their time steps (at the steps they have), and static obstacles (time step −1: always)."""


def _file_reader() -> type:
    """commonroad-io's ``CommonRoadFileReader``, or :class:`~lc_env.extras.MissingExtra`."""
    try:
        from commonroad.common.file_reader import CommonRoadFileReader
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] != "commonroad":
            raise
        raise MissingExtra("commonroad", "commonroad", "reading CommonRoad scenarios") from None
    return CommonRoadFileReader


def _open(path: Path) -> tuple[object, str | None]:
    """(scenario, None), or (None, why the file cannot be read)."""
    CommonRoadFileReader = _file_reader()
    try:
        size = path.stat().st_size
    except OSError as e:
        return None, f"cannot read the file ({e.strerror or e})"
    if not path.is_file():
        return None, "not a regular file"
    if size > MAX_INPUT_BYTES:
        return None, f"larger than {MAX_INPUT_BYTES // 2**30} GiB"
    if size == 0:
        return None, "empty file"
    tmp: str | None = None
    try:
        target = path
        if not path.name.endswith(".xml"):
            # commonroad-io knows a file's format by its exact suffix: read a .gz (or an .XML)
            # through a temporary .xml.
            opener = gzip.open if path.name.lower().endswith(".gz") else open
            with opener(path, "rb") as f:
                data = f.read(MAX_INPUT_BYTES + 1)
            if len(data) > MAX_INPUT_BYTES:
                return None, f"decompresses to more than {MAX_INPUT_BYTES // 2**30} GiB"
            fd, tmp = tempfile.mkstemp(suffix=".xml")
            with os.fdopen(fd, "wb") as out:
                out.write(data)
            target = Path(tmp)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scenario, _ = CommonRoadFileReader(str(target)).open()
    except (OSError, EOFError, gzip.BadGzipFile) as e:
        return None, f"cannot read the file ({e})"
    except Exception as e:  # noqa: BLE001 - commonroad-io raises anything on a foreign file
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return None, f"not a CommonRoad scenario ({first[:200]})"
    finally:
        if tmp is not None:
            os.unlink(tmp)
    return scenario, None


def _extent(shape: object) -> tuple[float, float] | None:
    """(length, width) in m of a shape's bounding box in the obstacle's own frame (a rectangle's
    own sides; a circle's diameter; a polygon's or a shape group's box), or None."""
    length, width = getattr(shape, "length", None), getattr(shape, "width", None)
    if isinstance(length, (int, float)) and isinstance(width, (int, float)):
        box = (float(length), float(width))
    elif isinstance(getattr(shape, "radius", None), (int, float)):
        box = (2.0 * float(shape.radius),) * 2  # type: ignore[attr-defined]
    else:
        try:
            x0, y0, x1, y1 = shape.shapely_object.bounds  # type: ignore[attr-defined]
        except (AttributeError, ValueError, TypeError):
            return None
        box = (float(x1 - x0), float(y1 - y0))
    return box if all(math.isfinite(b) and b > 0 for b in box) else None


def _states(obstacle: object) -> tuple[np.ndarray, ...] | str | None:
    """(time steps, positions (n, 2) m, speeds m/s, orientations rad) of a dynamic obstacle's
    trajectory, a problem message, or None if it has none."""
    prediction = getattr(obstacle, "prediction", None)
    trajectory = getattr(prediction, "trajectory", None)
    if trajectory is None:
        return None
    states = [obstacle.initial_state, *trajectory.state_list]  # type: ignore[attr-defined]
    try:
        steps = np.array([int(s.time_step) for s in states])
        pos = np.array([np.asarray(s.position, dtype=np.float64) for s in states]).reshape(-1, 2)
        speed = np.array([float(s.velocity) for s in states])
        orientation = np.array([float(s.orientation) for s in states])
    except (AttributeError, TypeError, ValueError):
        return "a state without a point position, velocity or orientation"
    if not (np.isfinite(pos).all() and np.isfinite(speed).all() and np.isfinite(orientation).all()):
        return "non-finite position, velocity or orientation"
    if np.any(np.diff(steps) <= 0):
        return "time steps not increasing"
    return steps, pos, speed, orientation


def _vehicle(obstacle: object) -> _Vehicle | str | None:
    """The obstacle as a vehicle (a track whose lane changes are read, and a neighbour of the
    others), a problem message, or None if it has no trajectory."""
    states = _states(obstacle)
    if states is None or isinstance(states, str):
        return states
    steps, pos, speed, orientation = states
    box = _extent(getattr(obstacle, "obstacle_shape", None))
    if box is None:
        return "its shape has no positive, finite size"
    return _Vehicle(steps, pos, speed, orientation, *box)


def _static(obstacle: object) -> _Vehicle | None:
    """A static obstacle as a neighbour present at every step (speed 0), or None if unusable."""
    state = getattr(obstacle, "initial_state", None)
    box = _extent(getattr(obstacle, "obstacle_shape", None))
    try:
        pos = np.asarray(state.position, dtype=np.float64).reshape(1, 2)  # type: ignore[union-attr]
        ori = float(getattr(state, "orientation", 0.0) or 0.0)
    except (AttributeError, TypeError, ValueError):
        return None
    if box is None or not np.isfinite(pos).all() or not math.isfinite(ori):
        return None
    return _Vehicle(np.array([-1]), pos, np.zeros(1), np.array([ori]), *box)


def _read_scenario(
    path: Path, problems: list[Problem], rejected: list[Problem]
) -> _Scenario | None:
    """One scenario, or None (with a problem appended) if the file is unusable."""
    name = str(path)
    scenario, why = _open(path)
    if scenario is None:
        problems.append(Problem(name, None, None, None, str(why), "file"))
        return None
    dt = float(getattr(scenario, "dt", float("nan")))
    if not TIME_STEP_RANGE[0] <= dt <= TIME_STEP_RANGE[1]:
        msg = f"time step {dt!r} s is outside [{TIME_STEP_RANGE[0]}, {TIME_STEP_RANGE[1]}] s"
        problems.append(Problem(name, None, "timeStepSize", repr(dt), msg, "bad time step"))
        return None
    network = scenario.lanelet_network  # type: ignore[attr-defined]
    if not network.lanelets:
        problems.append(Problem(name, None, None, None, "no lanelets", "no lanelets"))
        return None
    geometry = LaneGeometry.from_network(network)
    if geometry.lane_count() < 2:
        msg = "a single lane: no lanelet has a neighbour in the same direction"
        problems.append(Problem(name, None, None, None, msg, "single lane"))
        return None
    vehicles: dict[int, _Vehicle] = {}
    neighbours: dict[int, _Vehicle] = {}
    for ob in scenario.dynamic_obstacles:  # type: ignore[attr-defined]
        v = _vehicle(ob)
        where = f"obstacle {ob.obstacle_id}"
        if isinstance(v, str):
            rejected.append(Problem(name, where, None, None, v, "bad trajectory"))
        elif v is not None:
            neighbours[int(ob.obstacle_id)] = v
            if np.all(np.diff(v.steps) == 1):
                vehicles[int(ob.obstacle_id)] = v
            else:
                at = int(np.flatnonzero(np.diff(v.steps) != 1)[0])
                msg = (
                    f"time steps not consecutive ({int(v.steps[at])} then "
                    f"{int(v.steps[at + 1])}): kept as a neighbour, its lane changes not read"
                )
                rejected.append(Problem(name, where, None, None, msg, "bad trajectory"))
    for ob in getattr(scenario, "static_obstacles", []):
        st = _static(ob)
        if st is not None:
            neighbours[int(ob.obstacle_id)] = st
    sid = str(getattr(scenario, "scenario_id", path.stem))
    return _Scenario(name, sid, dt, network, geometry, vehicles, neighbours)


# --------------------------------------------------------------------------------------------
# One vehicle in its lane frame


@dataclass(frozen=True)
class _Run:
    """A stretch of a vehicle's track on the lanelet network (index range i0..i1 of its
    arrays): lanelet per step, lane index, lateral coordinate l, offset from the lanelet's
    centre, longitudinal coordinate s (m), all (n,)."""

    i0: int
    lanelet: np.ndarray
    lane: np.ndarray
    lat: np.ndarray
    offset: np.ndarray
    s: np.ndarray


def _assign_lanelets(sc: _Scenario, v: _Vehicle) -> list[int | None]:
    """The lanelet of each step (kept while it still holds the centre), None off the network."""
    found = sc.network.find_lanelet_by_position(list(v.pos))  # type: ignore[attr-defined]
    out: list[int | None] = []
    cur: int | None = None
    for k, cands in enumerate(found):
        cands = [int(c) for c in cands]
        if cur not in cands:
            if not cands:
                cur = None
            else:
                offs = [abs(_offset(sc.geometry, c, v.pos[k])) for c in cands]
                cur = cands[int(np.argmin(offs))]
        out.append(cur)
    return out


def _offset(geo: LaneGeometry, lanelet: int, point: np.ndarray) -> float:
    line, _ = geo.chain(lanelet)
    return float(project(line, point[None, :]).offset[0])


def _runs(sc: _Scenario, v: _Vehicle) -> Iterator[_Run]:
    """The vehicle's stretches on the network, cut at steps off it and at jumps."""
    lanelets = _assign_lanelets(sc, v)
    geo = sc.geometry
    k, n = 0, len(lanelets)
    while k < n:
        if lanelets[k] is None:
            k += 1
            continue
        i0 = k
        first = lanelets[k]
        assert first is not None  # checked above
        ids: list[int] = [first]
        lane, c = [0], 0.0
        offsets = [_offset(geo, first, v.pos[k])]
        lat = [offsets[0]]
        s = [0.0]
        k += 1
        while k < n and lanelets[k] is not None:
            a, b = ids[-1], lanelets[k]
            assert b is not None  # the loop's condition
            kind = geo.transition(a, b)
            if kind == JUMP:
                break
            line, _ = geo.chain(b)
            pr = project(line, v.pos[k - 1 : k + 1])
            d_new = float(pr.offset[1])
            if kind != SAME:
                # Keep l continuous across the change: across a lane, the centre lines are a
                # lane width apart; along the lane, any mismatch at the joint is absorbed too.
                c += _offset(geo, a, v.pos[k]) - d_new
            step = v.pos[k] - v.pos[k - 1]
            s.append(s[-1] + float(step @ (0.5 * (pr.tangent[0] + pr.tangent[1]))))
            lane.append(lane[-1] + (0 if kind in (SAME, ALONG) else 1 if kind == LEFT else -1))
            ids.append(b)
            offsets.append(d_new)
            lat.append(d_new + c)
            k += 1
        yield _Run(i0, np.array(ids), np.array(lane), np.array(lat), np.array(offsets), np.array(s))


def _merge_short_returns(lane: np.ndarray, min_steps: int) -> np.ndarray:
    """Merge runs shorter than ``min_steps`` whose neighbours on both sides are the same lane."""
    lane = lane.copy()
    changed = True
    while changed:
        changed = False
        edges = np.flatnonzero(np.diff(lane)) + 1
        starts = np.concatenate([[0], edges])
        stops = np.concatenate([edges, [len(lane)]])
        for j in range(1, len(starts) - 1):
            a, b = starts[j], stops[j]
            if b - a < min_steps and lane[a - 1] == lane[b]:
                lane[a:b] = lane[a - 1]
                changed = True
                break
    return lane


# --------------------------------------------------------------------------------------------
# Lane changes of one vehicle


@dataclass(frozen=True)
class _Signals:
    """One run's smoothed speeds w (lateral), u (longitudinal), m/s, (n,), and whether the
    vehicle is settled at a step and has been for ``settle_hold`` up to it (``settled_since``)
    or will stay so for ``settle_hold`` from it (``settled_until``)."""

    w: np.ndarray
    u: np.ndarray
    settled_since: np.ndarray
    settled_until: np.ndarray


def _signals(run: _Run, lane: np.ndarray, dt: float, cfg: CommonRoadExtractionConfig) -> _Signals:
    from scipy.signal import savgol_filter

    n = len(run.lat)
    window = max(3, int(round(cfg.smoothing_window / dt)) | 1)
    window = min(window, n if n % 2 else n - 1)
    if window <= 2:
        w = np.gradient(run.lat, dt) if n > 1 else np.zeros(n)
        u = np.gradient(run.s, dt) if n > 1 else np.zeros(n)
    else:
        w = savgol_filter(run.lat, window, 2, deriv=1, delta=dt, mode="interp")
        u = savgol_filter(run.s, window, 2, deriv=1, delta=dt, mode="interp")
    settled = (np.abs(w) <= cfg.settle_speed) & (np.abs(run.offset) <= cfg.centre_band)
    settled &= run.lane == lane  # not while the raw lanelet is a short excursion
    h = max(1, int(round(cfg.settle_hold / dt)) + 1)  # steps spanning settle_hold
    full = np.convolve(settled.astype(np.int64), np.ones(h, dtype=np.int64))  # (n + h - 1,)
    since = full[:n] == h  # settled[k-h+1..k] all True
    until = np.zeros(n, dtype=bool)
    until[: max(0, n - h + 1)] = full[h - 1 : n] == h  # settled[k..k+h-1] all True
    return _Signals(w, u, since, until)


def _interp(arr: np.ndarray, q: float) -> float:
    i = min(int(math.floor(q)), len(arr) - 2)
    a = q - i
    return float(arr[i] + a * (arr[i + 1] - arr[i]))


def _crossing(w: np.ndarray, i: int, j: int, level: float) -> float:
    """Fractional index between steps i and j (= i ± 1) where w crosses ``level`` (i if not)."""
    wi, wj = w[i], w[j]
    if (wi - level) * (wj - level) < 0:
        return i + (j - i) * (level - wi) / (wj - wi)
    return float(i)


def _fraction_point(lat: np.ndarray, qs: float, qe: float, frac: float) -> float:
    """First fractional index in [qs, qe] where l has covered ``frac`` of l(qe) − l(qs)."""
    l0, l1 = _interp(lat, qs), _interp(lat, qe)
    target = l0 + frac * (l1 - l0)
    sgn = 1.0 if l1 >= l0 else -1.0
    grid = np.concatenate([[qs], np.arange(math.floor(qs) + 1, math.ceil(qe)), [qe]])
    vals = np.array([_interp(lat, q) for q in grid]) * sgn
    k = int(np.argmax(vals >= sgn * target))
    if k == 0:
        return qs
    a, b = vals[k - 1], vals[k]
    return float(grid[k - 1] + (grid[k] - grid[k - 1]) * (sgn * target - a) / (b - a))


@dataclass(frozen=True)
class _Context:
    sc: _Scenario
    vid: int
    v: _Vehicle
    cfg: CommonRoadExtractionConfig
    window: tuple[float, float] | None


def _starts_inside(
    ctx: _Context, run: _Run, sig: _Signals, switches: np.ndarray, idx: int, dt: float
) -> bool:
    """Whether the lane change at ``switches[idx]`` has a settled start inside the window (then
    its start, not its switch, decides whether it is selected)."""
    assert ctx.window is not None
    lo = int(switches[idx - 1]) if idx > 0 else 0
    before = [i for i in range(lo, int(switches[idx])) if sig.settled_since[i]]
    if not before:
        return False
    t = float((ctx.v.steps[run.i0] + before[-1]) * dt)
    return ctx.window[0] - dt <= t <= ctx.window[1]


def _lane_changes(ctx: _Context, run: _Run) -> Iterator[CommonRoadLaneChange | Problem | None]:
    """One item per lane change of the run: the lane change, the problem that rejects it, or
    None when it lies outside the time window (a complete one by its start, any other by the
    step at which it enters the new lane)."""
    dt, cfg = ctx.sc.dt, ctx.cfg
    lane = _merge_short_returns(run.lane, max(1, int(round(cfg.min_dwell / dt))))
    sig = _signals(run, lane, dt, cfg)
    switches = np.flatnonzero(np.diff(lane)) + 1
    n = len(lane)
    for idx, k in enumerate(switches):
        step_k = int(ctx.v.steps[run.i0 + k])
        where = f"obstacle {ctx.vid}, lane change at time step {step_k}"

        def reject(msg: str, kind: str, at: str = where) -> Problem:
            return Problem(ctx.sc.name, at, None, None, msg, kind)

        # A lane change that has no start (incomplete or rejected) is selected by the step at
        # which it enters the new lane; a complete one by its start, below.
        t_switch = step_k * dt
        if ctx.window is not None and not ctx.window[0] <= t_switch <= ctx.window[1]:
            if not _starts_inside(ctx, run, sig, switches, idx, dt):
                yield None
                continue
        if abs(int(lane[k]) - int(lane[k - 1])) > 1:
            yield reject("moves two lanes in one step", "multi-lane")
            continue
        sgn = 1.0 if lane[k] > lane[k - 1] else -1.0
        lo = int(switches[idx - 1]) if idx > 0 else 0
        hi = int(switches[idx + 1]) if idx + 1 < len(switches) else n
        before = [i for i in range(lo, k) if sig.settled_since[i]]
        after = [j for j in range(k, hi) if sig.settled_until[j]]
        if not before:
            if lo == 0:
                yield reject("the lane change starts before the scenario does", INCOMPLETE_KINDS[0])
            else:
                yield reject(
                    "moves on from the previous lane change without settling", "multi-lane"
                )
            continue
        if not after:
            if hi == n:
                yield reject("the lane change ends after the scenario does", INCOMPLETE_KINDS[1])
            else:
                yield reject("moves on into a third lane without settling", "multi-lane")
            continue
        i, j = before[-1], after[0]
        qs = _crossing(sgn * sig.w, i, i + 1, cfg.settle_speed)
        qe = _crossing(sgn * sig.w, j, j - 1, cfg.settle_speed)
        t_start = float((ctx.v.steps[run.i0] + qs) * dt)
        if ctx.window is not None and not ctx.window[0] <= t_start <= ctx.window[1]:
            yield None
            continue
        yield _measured(ctx, run, sig, (qs, qe), int(sgn), t_start)


def _measured(
    ctx: _Context, run: _Run, sig: _Signals, q: tuple[float, float], sgn: int, t_start: float
) -> CommonRoadLaneChange | Problem:
    """Steps 4–6 for one lane change from fractional index q[0] to q[1] of the run."""
    qs, qe = q
    dt, cfg, v = ctx.sc.dt, ctx.cfg, ctx.v
    a_steps = int(v.steps[run.i0] + math.floor(qs))
    b_steps = int(v.steps[run.i0] + math.ceil(qe))
    where = f"obstacle {ctx.vid}, time steps {a_steps}-{b_steps}"
    peak = float((sgn * sig.w[math.ceil(qs) : math.floor(qe) + 1]).max(initial=0.0))
    if peak <= cfg.settle_speed:
        msg = f"peak lateral speed {peak:.3f} m/s is not above {cfg.settle_speed} m/s"
        return Problem(ctx.sc.name, where, None, None, msg, "too slow laterally")
    # The cubic whose lateral speed crosses settle_speed where the vehicle's does: its speed is
    # peak·4u(1 − u), so the crossings sit at progress u_f and 1 − u_f with 1 − 2u_f = √(1 − f),
    # f = settle_speed / peak (the highD reader's step 5 with an absolute threshold).
    root = math.sqrt(1.0 - cfg.settle_speed / peak)
    u_f = 0.5 * (1.0 - root)
    h_f = 3 * u_f**2 - 2 * u_f**3
    sx = (_interp(run.s, qe) - _interp(run.s, qs)) / root
    sy = (_interp(run.lat, qe) - _interp(run.lat, qs)) / (1.0 - 2.0 * h_f)
    speed = _interp(sig.u, qs)
    failed = checked_measures(cfg.lateral_displacement_range, cfg.gap, sx, sy, speed)
    if failed is not None:
        return Problem(ctx.sc.name, where, None, None, *failed)
    q10, q90 = (_fraction_point(run.lat, qs, qe, f) for f in (0.1, 0.9))
    e = min(int(round(qs)), len(run.lat) - 1)
    gap = replace(cfg.gap, ego_length=v.length, ego_width=v.width)
    fr = feasible_range(speed, _surroundings(ctx, run, e), sy, gap)
    rng = choose_range(sx, fr, gap, cfg.out_of_range)
    if isinstance(rng, str):
        kind = "outside model range" if fr.feasible else "no feasible range"
        return Problem(ctx.sc.name, where, None, None, rng, kind)
    sx_min, sx_max, how = rng
    return CommonRoadLaneChange(
        scenario=ctx.sc.scenario_id,
        file=ctx.sc.name,
        obstacle=ctx.vid,
        speed=speed,
        sx_min=sx_min,
        sx_max=sx_max,
        sx=sx,
        sy=abs(sy),
        t=t_start,
        duration=float((qe - qs) * dt / root),
        sx_10_90=_interp(run.s, q90) - _interp(run.s, q10),
        duration_10_90=float((q90 - q10) * dt),
        direction=sgn,
        time_steps=(a_steps, b_steps),
        range_source=how,
    )


def _surroundings(ctx: _Context, run: _Run, e: int) -> SurroundingVehicles:
    """Step 6: every other vehicle present at the run's step ``e``, in the ego's lane frame."""
    sc, v = ctx.sc, ctx.v
    step = int(v.steps[run.i0 + e])
    line, _ = sc.geometry.chain(int(run.lanelet[e]))
    ego = project(line, v.pos[run.i0 + e][None, :])
    pos, spd, ori, lengths, widths = [], [], [], [], []
    for oid, o in sc.neighbours.items():
        if oid == ctx.vid:
            continue
        k = 0 if o.steps[0] == -1 else int(np.searchsorted(o.steps, step))
        if k >= len(o.steps) or o.steps[k] not in (step, -1):
            continue
        pos.append(o.pos[k])
        spd.append(o.speed[k])
        ori.append(o.orientation[k])
        lengths.append(o.length)
        widths.append(o.width)
    if not pos:
        empty = np.zeros(0)
        return SurroundingVehicles(empty, empty, empty, empty, empty)
    pr = project(line, np.array(pos))
    heading = np.arctan2(pr.tangent[:, 1], pr.tangent[:, 0])
    cos = np.cos(np.array(ori) - heading)
    along = np.array(spd) * cos
    # On the ego's stretch of road, and moving in its direction or standing (a static obstacle,
    # whatever its orientation).
    keep = pr.inside & ((cos > 0) | (np.array(spd) == 0.0))
    return SurroundingVehicles(
        x=(pr.arclength - ego.arclength[0])[keep],
        y=(pr.offset - ego.offset[0])[keep],
        speed=along[keep],
        length=np.array(lengths)[keep],
        width=np.array(widths)[keep],
    )


# --------------------------------------------------------------------------------------------
# Entry points


def _selected_ids(obstacle_ids: int | str | Iterable[int | str] | None) -> set[object] | None:
    """The selection: integer obstacle ids (in every file) and ``"SCENARIO:ID"`` strings (one
    obstacle of one scenario, since ids repeat across scenarios)."""
    if obstacle_ids is None:
        return None
    raw = [obstacle_ids] if isinstance(obstacle_ids, (int, str, np.integer)) else list(obstacle_ids)
    out: set[object] = set()
    for x in raw:
        text = str(x).strip()
        scenario, sep, oid = text.rpartition(":")
        try:
            number = int(oid)
        except ValueError:
            raise ValueError(
                f"obstacle_ids must be obstacle ids (123) or SCENARIO:ID (USA_US101-6_1_T-1:415), "
                f"got {x!r}"
            ) from None
        out.add(f"{scenario.strip()}:{number}" if sep else number)
    return out


def extract_lane_changes(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    obstacle_ids: int | str | Iterable[int | str] | None = None,
    time_window: Sequence[object] | None = None,
    config: CommonRoadExtractionConfig | None = None,
) -> Extraction:
    """Every lane change of the selected vehicles in CommonRoad scenario files (the module's
    rule), with the rejected and incomplete ones and any problems with the files.

    Args:
        paths: scenario files (``.xml``, ``.xml.gz``) or directories of them; naming one file
            twice is refused.
        obstacle_ids: keep these dynamic obstacles: an id (in every file) or
            ``"SCENARIO:ID"`` (one scenario's; records carry that as their driver); None keeps
            all.
        time_window: ``(start, end)`` in seconds from each scenario's time step 0; keeps lane
            changes starting inside it.
        config: the rule's parameters (a :class:`CommonRoadExtractionConfig` or a mapping).
    """
    cfg = as_config("config", config, CommonRoadExtractionConfig)
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    files = [f for p in paths for f in scenario_files(p)]
    if not files:
        raise ValueError("paths: give at least one CommonRoad scenario")
    refuse_repeated_files("paths", files)
    ids = _selected_ids(obstacle_ids)
    window = parse_time_window(time_window)
    problems: list[Problem] = []
    rejected: list[Problem] = []
    found: list[CommonRoadLaneChange] = []
    n_read = n_unselected = 0
    seen: dict[str, str] = {}  # scenario id → the file that held it
    for f in files:
        sc = _read_scenario(f, problems, rejected)
        if sc is None:
            continue
        if sc.scenario_id in seen:
            # The same scenario twice (a file and its .gz, say) would count its lane changes
            # twice: refused, as a file named twice is.
            msg = f"the same scenario ({sc.scenario_id}) as {seen[sc.scenario_id]}"
            problems.append(Problem(sc.name, None, None, None, msg, "repeated scenario"))
            continue
        seen[sc.scenario_id] = sc.name
        for vid, v in sc.vehicles.items():
            if ids is not None and vid not in ids and f"{sc.scenario_id}:{vid}" not in ids:
                continue
            ctx = _Context(sc, vid, v, cfg, window)
            for run in _runs(sc, v):
                if len(run.lat) < _MIN_STEPS:
                    continue
                for item in _lane_changes(ctx, run):
                    n_read += 1
                    if item is None:
                        n_unselected += 1
                    elif isinstance(item, Problem):
                        rejected.append(item)
                    else:
                        found.append(item)
    return Extraction(tuple(found), tuple(rejected), n_read, n_unselected, tuple(problems))


def read_commonroad(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    obstacle_ids: int | str | Iterable[int | str] | None = None,
    time_window: Sequence[object] | None = None,
    config: CommonRoadExtractionConfig | None = None,
) -> RecordSet:
    """The complete lane changes of CommonRoad scenarios as a
    :class:`~planner.personalization.recordings.RecordSet` (arguments as
    :func:`extract_lane_changes`).

    ``driver`` is ``SCENARIO:OBSTACLE`` (obstacle ids repeat across scenarios), ``timestamp``
    the start (s), ``duration`` T (s); the extra
    columns ``sx_10_90`` (m) and ``duration_10_90`` (s) carry the second definition. Incomplete
    lane changes are rejections of kinds :data:`INCOMPLETE_KINDS`.

    Raises:
        RecordsError: listing every problem with the files, one per line.
    """
    return records_from(
        extract_lane_changes(
            paths, obstacle_ids=obstacle_ids, time_window=time_window, config=config
        )
    )


def records_from(ex: Extraction) -> RecordSet:
    """The :class:`~planner.personalization.recordings.RecordSet` of an extraction (see
    :func:`read_commonroad`); raises ``RecordsError`` listing its file problems, if any."""
    if ex.file_problems:
        raise RecordsError(list(ex.file_problems))
    recs = ex.lane_changes
    return RecordSet(
        X=np.array([[r.speed, r.sx_min, r.sx_max] for r in recs], dtype=np.float64).reshape(-1, 3),
        y=np.array([r.sx for r in recs], dtype=np.float64),
        lane_width=np.array([r.sy for r in recs], dtype=np.float64),
        timestamp=np.array([r.t for r in recs], dtype=np.float64),
        driver=tuple(f"{r.scenario}:{r.obstacle}" for r in recs),
        source=tuple(r.source for r in recs),
        range_source=tuple(r.range_source for r in recs),
        n_read=ex.n_read,
        n_unselected=ex.n_unselected,
        rejected=ex.rejected,
        n_rejected=len(ex.rejected),
        duration=np.array([r.duration for r in recs], dtype=np.float64),
        extra={
            "sx_10_90": np.array([r.sx_10_90 for r in recs], dtype=np.float64),
            "duration_10_90": np.array([r.duration_10_90 for r in recs], dtype=np.float64),
        },
    )
