"""The extraction rule of :mod:`planner.personalization.highd`: lane changes from one track.

Steps 1–8 of the rule in :mod:`planner.personalization.highd` are, in order:
:func:`vehicle_track` (the driving frame), :func:`_manoeuvre` (where the lateral motion starts
and ends around a ``laneId`` switch), :func:`_measure` (S_x, S_y, T and V_s of the matching
cubic), :func:`_surroundings` (the other vehicles at the start, in the ego's frame) and
:func:`choose_range` (the feasible range, adapted to the observed S_x).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from lc_env.bounds import SPEED
from lc_env.gap_acceptance import (
    FeasibleRange,
    GapAcceptanceConfig,
    SurroundingVehicles,
    feasible_range,
)
from planner.personalization.recordings import Problem

__all__ = [
    "Tracks",
    "Track",
    "LaneChange",
    "vehicle_track",
    "lane_changes",
    "choose_range",
    "checked_measures",
]


class _Extraction(Protocol):
    """What the steps here read of :class:`planner.personalization.highd.ExtractionConfig`
    (whose module imports this one)."""

    @property
    def speed_fraction(self) -> float: ...
    @property
    def min_peak_lateral_speed(self) -> float: ...
    @property
    def lateral_displacement_range(self) -> tuple[float, float]: ...
    @property
    def out_of_range(self) -> str: ...
    @property
    def gap(self) -> GapAcceptanceConfig: ...
    @property
    def progress_at_threshold(self) -> float: ...


def _interp(arr: np.ndarray, q: float) -> float:
    i = min(int(math.floor(q)), len(arr) - 2)
    a = q - i
    return float(arr[i] + a * (arr[i + 1] - arr[i]))


@dataclass(frozen=True)
class Tracks:
    """One recording's tracks, as the extraction needs them.

    Attributes:
        columns: the ``NN_tracks.csv`` columns (float arrays).
        directions: vehicle id → ``drivingDirection`` (1 or 2).
        by_frame: (row indices of valid rows sorted by frame, their frames), to find every
            vehicle present at a frame.
        frame_rate: Hz.
        name: the tracks file, for problem locators.
    """

    columns: dict[str, np.ndarray]
    directions: dict[int, int]
    by_frame: tuple[np.ndarray, np.ndarray]
    frame_rate: float
    name: str


@dataclass(frozen=True)
class Track:
    """One vehicle in its driving frame (module docstring of :mod:`~planner.personalization.
    highd`): frames, laneId, footprint, longitudinal s and lateral l positions (m) and speeds
    (m/s), each of shape (n,)."""

    vid: int
    direction: int
    frames: np.ndarray
    lane: np.ndarray
    length: np.ndarray
    width: np.ndarray
    s: np.ndarray
    lat: np.ndarray
    vs: np.ndarray
    vl: np.ndarray

    @property
    def sign(self) -> float:
        """d = +1 for direction 2 (towards +x), −1 for direction 1."""
        return 1.0 if self.direction == 2 else -1.0


@dataclass(frozen=True)
class LaneChange:
    """One extracted lane change (SI units) and where it came from."""

    speed: float
    sx_min: float
    sx_max: float
    sx: float
    sy: float
    t: float
    duration: float
    driver: str
    source: str
    range_source: str


@dataclass(frozen=True)
class _Manoeuvre:
    """The lateral motion around one switch: frames i..j above the threshold, its peak lateral
    speed, the interpolated start and end (fractional frame indices qs, qe), and the laneId
    switches inside it."""

    i: int
    j: int
    peak: float
    qs: float
    qe: float
    inside: list[int]


def vehicle_track(vid: int, rows: np.ndarray, direction: int, tr: dict[str, np.ndarray]) -> Track:
    """The track of vehicle ``vid`` (its ``rows`` of the tracks table, sorted by frame)."""
    d = 1.0 if direction == 2 else -1.0
    length = tr["width"][rows]
    width = tr["height"][rows]
    return Track(
        vid=vid,
        direction=direction,
        frames=tr["frame"][rows],
        lane=tr["laneId"][rows],
        length=length,
        width=width,
        s=d * (tr["x"][rows] + 0.5 * length),
        lat=-d * (tr["y"][rows] + 0.5 * width),
        vs=d * tr["xVelocity"][rows],
        vl=-d * tr["yVelocity"][rows],
    )


def _manoeuvre(
    t: Track, k: int, switches: np.ndarray, fraction: float
) -> _Manoeuvre | tuple[str, str]:
    """Steps 2–4 for the switch at row ``k``: the manoeuvre, or (message, kind) if none."""
    sgn = np.sign(t.lat[k] - t.lat[k - 1]) or np.sign(t.vl[k - 1] + t.vl[k])
    if sgn == 0:
        return "no lateral motion across the laneId switch", "no lateral motion"
    w = sgn * t.vl
    n = len(w)
    lo = k if w[k] > 0 else k - 1
    hi = k - 1 if w[k - 1] > 0 else k
    if w[lo] <= 0 or w[hi] <= 0:
        return "no lateral motion towards the new lane at the laneId switch", "no lateral motion"
    while lo > 0 and w[lo - 1] > 0:
        lo -= 1
    while hi < n - 1 and w[hi + 1] > 0:
        hi += 1
    p = lo + int(np.argmax(w[lo : hi + 1]))
    peak = float(w[p])
    thr = fraction * peak
    i = p
    while i > 0 and w[i - 1] > thr:
        i -= 1
    j = p
    while j < n - 1 and w[j + 1] > thr:
        j += 1
    if i == 0:
        return "the lane change starts before the track does", "starts before track"
    if j == n - 1:
        return "the lane change ends after the track does", "ends after track"
    # w[i-1] <= thr < w[i] and w[j] > thr >= w[j+1]: interpolate the two crossings.
    qs = (i - 1) + (thr - w[i - 1]) / (w[i] - w[i - 1])
    qe = j + (w[j] - thr) / (w[j] - w[j + 1])
    inside = [int(m) for m in switches if i - 1 < m <= j + 1]
    return _Manoeuvre(i, j, peak, qs, qe, inside)


def _measure(t: Track, m: _Manoeuvre, fraction: float, u_f: float, frame_rate: float) -> tuple:
    """Steps 5–6: (S_x m, signed S_y m, T s, V_s m/s) of the cubic matching the manoeuvre."""
    h_f = 3 * u_f**2 - 2 * u_f**3
    root = math.sqrt(1.0 - fraction)
    sx = (_interp(t.s, m.qe) - _interp(t.s, m.qs)) / root
    sy = (_interp(t.lat, m.qe) - _interp(t.lat, m.qs)) / (1.0 - 2.0 * h_f)
    dur = (m.qe - m.qs) / frame_rate / root
    return sx, sy, dur, _interp(t.vs, m.qs)


def _surroundings(t: Track, e: int, tracks: Tracks) -> SurroundingVehicles:
    """Step 7: every other vehicle of the same direction at frame row ``e``, in the ego frame."""
    tr, d = tracks.columns, t.sign
    f0 = t.frames[e]
    order, sorted_frames = tracks.by_frame
    a0, b0 = np.searchsorted(sorted_frames, [f0, f0 + 0.5])
    others = order[a0:b0]
    others = others[tr["id"][others] != t.vid]
    same = np.array(
        [tracks.directions.get(int(v), 0) == t.direction for v in tr["id"][others]], dtype=bool
    )
    others = others[same] if others.size else others
    ol = tr["width"][others]
    ow = tr["height"][others]
    return SurroundingVehicles(
        x=d * (tr["x"][others] + 0.5 * ol) - t.s[e],
        y=-d * (tr["y"][others] + 0.5 * ow) - t.lat[e],
        speed=d * tr["xVelocity"][others],
        length=ol,
        width=ow,
    )


def checked_measures(
    displacement_range: tuple[float, float],
    gap: GapAcceptanceConfig,
    sx: float,
    sy: float,
    speed: float,
) -> tuple[str, str] | None:
    """Step 5's plausibility checks, shared with the CommonRoad reader: (message, kind) of the
    first that fails (|S_y| outside ``displacement_range`` m, not moving forward, V_s out of
    range, S_x outside ``gap.sx_bounds``), else None."""
    a, b = displacement_range
    if not a <= abs(sy) <= b:
        return (
            f"lateral displacement {abs(sy):.2f} m is outside [{a}, {b}] m",
            "lateral displacement",
        )
    if speed <= 0:
        return f"not moving forward (speed {speed:.3f} m/s)", "not moving forward"
    if not SPEED.contains(speed):
        return f"speed {speed:.3f} m/s is outside {SPEED.text()}", "speed out of range"
    lo_b, hi_b = gap.sx_bounds
    if not lo_b <= sx <= hi_b:
        return (
            f"observed S_x {sx:.1f} m is outside the candidate bounds [{lo_b}, {hi_b}] m",
            "sx outside bounds",
        )
    return None


def lane_changes(
    t: Track, tracks: Tracks, cfg: _Extraction, window: tuple[float, float] | None
) -> Iterator[LaneChange | Problem | None]:
    """One item per ``laneId`` switch of ``t`` (switches inside an earlier manoeuvre are part of
    it): the :class:`LaneChange`, the :class:`Problem` that rejects it, or None when it starts
    outside the time ``window`` (s). ``cfg`` is the :class:`~planner.personalization.highd.
    ExtractionConfig`."""
    switches = np.flatnonzero(t.lane[1:] != t.lane[:-1]) + 1
    handled: set[int] = set()
    for k in switches:
        if k in handled:
            continue
        handled.add(int(k))
        where = f"vehicle {t.vid}, laneId switch at frame {int(t.frames[k])}"
        m = _manoeuvre(t, int(k), switches, cfg.speed_fraction)
        if isinstance(m, tuple):
            yield Problem(tracks.name, where, None, None, *m)
            continue
        handled.update(m.inside)
        if not m.i - 1 < k <= m.j + 1:
            msg = "the lateral motion pauses at the laneId switch"
            yield Problem(tracks.name, where, None, None, msg, "paused lane change")
            continue
        t_start = _interp(t.frames, m.qs) / tracks.frame_rate
        if window is not None and not window[0] <= t_start <= window[1]:
            yield None
            continue
        yield _lane_change(t, m, tracks, cfg, where, t_start)


def _lane_change(
    t: Track, m: _Manoeuvre, tracks: Tracks, cfg: _Extraction, where: str, t_start: float
) -> LaneChange | Problem:
    """Steps 5–8 for one manoeuvre that passed steps 2–4."""

    def reject(message: str, kind: str, at: str = where) -> Problem:
        return Problem(tracks.name, at, None, None, message, kind)

    if len(m.inside) > 1:
        return reject(
            f"{len(m.inside)} laneId switches in one manoeuvre (multi-lane or aborted lane change)",
            "multiple switches",
        )
    if m.peak < cfg.min_peak_lateral_speed:
        return reject(
            f"peak lateral speed {m.peak:.3f} m/s is below {cfg.min_peak_lateral_speed} m/s",
            "too slow laterally",
        )
    sx, sy, dur, speed = _measure(
        t, m, cfg.speed_fraction, cfg.progress_at_threshold, tracks.frame_rate
    )
    where = f"vehicle {t.vid}, frames {int(t.frames[m.i - 1])}-{int(t.frames[m.j + 1])}"
    failed = checked_measures(cfg.lateral_displacement_range, cfg.gap, sx, sy, speed)
    if failed is not None:
        return reject(*failed, where)
    e = int(round(m.qs))
    gap = replace(cfg.gap, ego_length=float(t.length[e]), ego_width=float(t.width[e]))
    fr = feasible_range(speed, _surroundings(t, e, tracks), sy, gap)
    rng = choose_range(sx, fr, gap, cfg.out_of_range)
    if isinstance(rng, str):
        return reject(rng, "outside model range" if fr.feasible else "no feasible range", where)
    sx_min, sx_max, how = rng
    source = f"{tracks.name}: {where}"
    return LaneChange(speed, sx_min, sx_max, sx, abs(sy), t_start, dur, str(t.vid), source, how)


def choose_range(
    sx: float, fr: FeasibleRange, gap: GapAcceptanceConfig, policy: str
) -> tuple[float, float, str] | str:
    """(sx_min, sx_max, range_source) for an observed ``sx``, or a rejection message."""
    if fr.feasible and fr.sx_min <= sx <= fr.sx_max:
        return fr.sx_min, fr.sx_max, "model"
    described = f"[{fr.sx_min:.1f}, {fr.sx_max:.1f}] m" if fr.feasible else "no feasible range"
    if policy == "reject":
        return f"observed S_x {sx:.1f} m is outside the gap-acceptance range ({described})"
    cand, mask = fr.candidates, fr.mask
    k = int(np.clip(np.searchsorted(cand, sx), 1, len(cand) - 1))  # cand[k-1] < sx <= cand[k]
    if mask[k - 1] and mask[k]:
        lo = k - 1
        while lo > 0 and mask[lo - 1]:
            lo -= 1
        hi = k
        while hi < len(cand) - 1 and mask[hi + 1]:
            hi += 1
        if cand[hi] - cand[lo] >= max(gap.min_width, gap.resolution):
            return float(cand[lo]), float(cand[hi]), "model-run"
    if fr.feasible:
        return min(fr.sx_min, sx), max(fr.sx_max, sx), "widened"
    return (
        f"the gap-acceptance model finds no feasible range at the start (observed S_x {sx:.1f} m)"
    )
