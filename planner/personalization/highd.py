"""Lane changes extracted from highD recordings (``NN_tracks.csv``, ``NN_tracksMeta.csv``,
``NN_recordingMeta.csv``, the published column layout).

highD conventions used here: ``x``/``y`` are the top-left corner of the bounding box in the
image-aligned road frame (m), ``y`` grows downwards; in ``NN_tracks.csv`` ``width`` is the
vehicle's length along x and ``height`` its width; ``xVelocity``/``yVelocity`` are in the same
frame (m/s); ``drivingDirection`` 1 = upper lanes, moving towards −x, 2 = lower lanes, towards +x;
``frameRate`` (Hz) is in ``NN_recordingMeta.csv``. Columns read: tracks ``frame, id, x, y,
width, height, xVelocity, yVelocity, laneId``; tracksMeta ``id, drivingDirection`` (and
``class`` to filter by vehicle class); recordingMeta ``frameRate``. Other columns are ignored.

Driving frame
-------------
Each vehicle is put in its own driving frame: longitudinal s = d·x_c, lateral l = −d·y_c
(positive to the driver's left), with d = +1 for direction 2 and −1 for direction 1 and (x_c,
y_c) the bounding-box centre. Speeds transform the same way, so both directions are handled by
one code path.

Extraction rule
---------------
1. A lane change is found at each ``laneId`` switch of a selected vehicle.
2. Its direction is the sign of the lateral motion across the switch; w(t) is the lateral speed
   towards the new lane.
3. Around the switch, the run of frames with w > 0 is the manoeuvre's extent; its peak w_max
   is found.
4. **Start and end** are where w falls to ``speed_fraction`` · w_max (default 5 %) before and
   after the peak, linearly interpolated between frames. A lane change whose start or end lies
   outside the track, whose window holds another ``laneId`` switch (a change across two lanes
   in one sweep), whose w_max is below ``min_peak_lateral_speed``, or whose lateral
   displacement is outside ``lateral_displacement_range`` (e.g. an aborted change that turns
   back after crossing the marking) is rejected with that reason.
5. **S_x and S_y.** For the cubic of eq. (6) at constant speed, the lateral speed is
   w_max·4u(1 − u) with u the progress, so the f·w_max points sit at u_f = (1 − √(1 − f))/2 and
   1 − u_f. The measured longitudinal distance Δs between them is √(1 − f)·S_x, hence
   S_x = Δs / √(1 − f) (and S_y = Δl / (1 − 2h(u_f)), T = Δt / √(1 − f)): the length of the
   cubic that matches the recorded manoeuvre, exact for a cubic and unbiased by the threshold.
6. **V_s** is the longitudinal speed (d · ``xVelocity``) at the start, interpolated.
7. **Feasible range.** At the recorded frame nearest the start, every other vehicle of the same
   driving direction is put into the ego's frame (relative to the ego's centre, positive ahead
   and to the left, speeds along the driving direction) as
   :class:`lc_env.gap_acceptance.SurroundingVehicles`, and
   :func:`lc_env.gap_acceptance.feasible_range` is applied with the environment's
   :class:`~lc_env.gap_acceptance.GapAcceptanceConfig` (the ego's own length and width from the
   track) and the signed S_y.
8. **Observed S_x outside that range.** The driver's own lane change was evidently acceptable to
   them, so by default (``out_of_range="widen"``) the range is adapted rather than the lane
   change dropped: if the observed S_x lies in another feasible run of the model, that run is
   the range (``range_source="model-run"``: the driver took a different gap than the longest);
   otherwise the model's range is widened just enough to include it (``"widened"``: the model's
   safety margins are stricter than this driver). If the model finds no feasible range at all,
   or S_x is outside the candidate bounds (5–250 m), the lane change is rejected with that
   reason. ``out_of_range="reject"`` rejects every lane change outside the model's range.
   The counts per ``range_source`` are reported.

Timestamps are ``frame / frameRate`` seconds; a ``time_window`` selects lane changes by their
start. Malformed files (missing file or column, non-numeric or non-finite values, non-positive
sizes, an unknown ``drivingDirection``, duplicated or missing frames) are refused with one
:class:`~planner.personalization.recordings.Problem` line each, or, with ``skip_invalid``, the affected vehicles
are dropped and reported.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lc_env.gap_acceptance import GapAcceptanceConfig
from lc_env.validation import as_config, as_float_array, require_choice, require_positive
from planner.personalization.highd_extraction import (
    LaneChange,
    Tracks,
    lane_changes,
    vehicle_track,
)
from planner.personalization.recordings import (
    CsvTable,
    Problem,
    RecordsError,
    RecordSet,
    parse_time_window,
    read_csv_table,
    refuse_repeated_files,
)

__all__ = [
    "ExtractionConfig",
    "read_highd",
    "recording_files",
    "TRACKS_COLUMNS",
    "TRACKS_META_COLUMNS",
    "RECORDING_META_COLUMNS",
]

TRACKS_COLUMNS = ("frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity", "laneId")
TRACKS_META_COLUMNS = ("id", "drivingDirection")
RECORDING_META_COLUMNS = ("frameRate",)
FRAME_RATE_HZ = (1.0, 1000.0)
"""The frame rates accepted (highD's is 25 Hz): beyond them durations are absurd."""
OUT_OF_RANGE_POLICIES = ("widen", "reject")


@dataclass(frozen=True)
class ExtractionConfig:
    """How lane changes are cut out of highD tracks (see the module's extraction rule).

    Attributes:
        speed_fraction: f; start and end are where the lateral speed towards the new lane falls
            to f times its peak (0 < f < 1).
        min_peak_lateral_speed: peak lateral speed below which a laneId switch is not taken for
            a lane change, m/s.
        lateral_displacement_range: accepted |S_y|, m.
        out_of_range: ``"widen"`` or ``"reject"`` (observed S_x outside the model's range).
        gap: the gap-acceptance model (the ego's length and width are taken from its track).
    """

    speed_fraction: float = 0.05
    min_peak_lateral_speed: float = 0.2
    lateral_displacement_range: tuple[float, float] = (2.0, 6.0)
    out_of_range: str = "widen"
    gap: GapAcceptanceConfig = field(default_factory=GapAcceptanceConfig)

    def __post_init__(self) -> None:
        f = float(as_float_array("speed_fraction", self.speed_fraction))
        if not 0.0 < f < 1.0:
            raise ValueError(f"speed_fraction must be in (0, 1), got {self.speed_fraction!r}")
        require_positive("min_peak_lateral_speed", self.min_peak_lateral_speed)
        lo, hi = (
            float(v)
            for v in require_positive("lateral_displacement_range", self.lateral_displacement_range)
        )
        if not lo < hi:
            raise ValueError(
                f"lateral_displacement_range must be (lo, hi) with lo < hi, got {self.lateral_displacement_range!r}"
            )
        require_choice("out_of_range", self.out_of_range, OUT_OF_RANGE_POLICIES)
        if not isinstance(self.gap, GapAcceptanceConfig):
            raise ValueError(f"gap must be a GapAcceptanceConfig, got {self.gap!r}")

    @property
    def progress_at_threshold(self) -> float:
        """u_f = (1 − √(1 − f)) / 2, the cubic's progress where its lateral speed is f · peak."""
        return 0.5 * (1.0 - math.sqrt(1.0 - self.speed_fraction))


# --------------------------------------------------------------------------------------------
# Files


def recording_files(path: str | os.PathLike[str]) -> list[tuple[Path, Path, Path]]:
    """The (tracks, tracksMeta, recordingMeta) triples named by ``path``.

    ``path`` is an ``NN_tracks.csv`` file, a prefix such as ``data/01``, or a directory (every
    ``*_tracks.csv`` in it). Missing companion files are reported when read.
    """
    p = Path(path)
    if p.is_dir():
        tracks = sorted(p.glob("*_tracks.csv"))
        if not tracks:
            raise ValueError(f"{p}: no highD recording (*_tracks.csv) in this directory")
    elif p.name.endswith("_tracks.csv"):
        tracks = [p]
    else:
        tracks = [p.with_name(p.name + "_tracks.csv")]
    out = []
    for t in tracks:
        prefix = t.name[: -len("_tracks.csv")]
        out.append(
            (t, t.with_name(f"{prefix}_tracksMeta.csv"), t.with_name(f"{prefix}_recordingMeta.csv"))
        )
    return out


@dataclass
class _Columns:
    """Columns of a CSV: numeric ones as float arrays (NaN where invalid), text ones as str."""

    columns: dict[str, np.ndarray]
    lines: np.ndarray  # line number of each row in the file
    bad: np.ndarray  # rows with a problem


@dataclass(frozen=True)
class _ColumnSpec:
    """Which columns a file must have and how its cells are checked."""

    numeric: tuple[str, ...]
    text: tuple[str, ...] = ()
    optional_text: tuple[str, ...] = ()
    integer: tuple[str, ...] = ()
    positive: tuple[str, ...] = ()


_RECORDING_META = _ColumnSpec(RECORDING_META_COLUMNS, positive=("frameRate",))
_TRACKS_META = _ColumnSpec(
    TRACKS_META_COLUMNS, optional_text=("class",), integer=TRACKS_META_COLUMNS
)
_TRACKS = _ColumnSpec(
    TRACKS_COLUMNS, integer=("frame", "id", "laneId"), positive=("width", "height")
)


def _numeric_column(
    name: str, c: str, raw: list[str], lines: np.ndarray, spec: _ColumnSpec, problems: list
) -> tuple[np.ndarray, np.ndarray]:
    """Column ``c`` as floats and the rows whose cell is refused (one Problem per cell)."""
    n = len(raw)

    def problem(i: int | np.integer, message: str, kind: str) -> None:
        problems.append(Problem(name, f"row {lines[i]}", c, raw[i], message, kind))

    unparsed = np.zeros(n, dtype=bool)
    try:
        if any("_" in text for text in raw):  # float() reads "2_48" as 248
            raise ValueError("underscore")
        vals = np.asarray(raw, dtype=np.float64)  # fast path: every cell parses
    except ValueError:
        vals = np.full(n, np.nan)
        for i, text in enumerate(raw):
            try:
                if "_" in text:
                    raise ValueError(text)
                vals[i] = float(text)
            except ValueError:
                unparsed[i] = True
                empty = not text.strip()
                problem(i, *(("missing value",) * 2 if empty else ("not a number", "non-numeric")))
    for j in np.flatnonzero(~np.isfinite(vals) & ~unparsed):
        problem(j, "not a finite number", "non-finite")
    bad = ~np.isfinite(vals)
    if c in spec.integer:
        frac = np.isfinite(vals) & (vals != np.round(vals))
        for j in np.flatnonzero(frac):
            problem(j, "must be an integer", "non-integer")
        bad |= frac
    if c in spec.positive:
        nonpos = np.isfinite(vals) & (vals <= 0)
        for j in np.flatnonzero(nonpos):
            problem(j, "must be > 0", "non-positive")
        bad |= nonpos
    return vals, bad


def _read_columns(path: Path, spec: _ColumnSpec, problems: list[Problem]) -> _Columns | None:
    """Read ``path``; append a Problem per missing column / bad cell; None if unusable."""
    name = str(path)
    table: CsvTable | None = read_csv_table(path, problems)
    if table is None:
        return None
    header = table.header
    missing = [c for c in (*spec.numeric, *spec.text) if c not in header]
    for c in missing:
        problems.append(Problem(name, None, c, None, "missing column", "missing column"))
    if missing:
        return None
    ncol = len(header)
    lines = np.asarray([line for line, _ in table.rows], dtype=np.int64)
    bad = np.zeros(len(lines), dtype=bool)
    rows = []
    for i, (line, r) in enumerate(table.rows):
        if len(r) != ncol:
            msg = f"has {len(r)} fields, the header has {ncol}"
            problems.append(Problem(name, f"row {line}", None, None, msg, "field count"))
            bad[i] = True
            r = (r + [""] * ncol)[:ncol]
        rows.append(r)
    cols: dict[str, np.ndarray] = {}
    for c in spec.numeric:
        j = header.index(c)
        cols[c], bad_c = _numeric_column(name, c, [r[j] for r in rows], lines, spec, problems)
        bad |= bad_c
    for c in (*spec.text, *spec.optional_text):
        if c in header:
            j = header.index(c)
            cols[c] = np.asarray([r[j].strip() for r in rows], dtype=object)
    return _Columns(cols, lines, bad)


# --------------------------------------------------------------------------------------------
# One recording


@dataclass(frozen=True)
class _Selection:
    """What to extract: vehicle ids and classes to keep (None: all), the time window (s)."""

    vehicle_ids: set[int] | None
    classes: set[str] | None
    window: tuple[float, float] | None


@dataclass
class _RecordingResult:
    """What one recording gave: lane changes, rejections and counts, and the vehicle ids it
    holds (to report ids asked for that no recording has)."""

    records: list[LaneChange] = field(default_factory=list)
    rejected: list[Problem] = field(default_factory=list)
    n_read: int = 0
    n_unselected: int = 0
    n_rejected: int = 0
    present: set[int] = field(default_factory=set)


@dataclass
class _Meta:
    """tracksMeta, interpreted: direction and class per vehicle, and the vehicles refused."""

    directions: dict[int, int] = field(default_factory=dict)
    vclass: dict[int, str] = field(default_factory=dict)
    bad: set[int] = field(default_factory=set)


def _vehicle_meta(meta: _Columns, meta_path: Path, problems: list[Problem]) -> _Meta:
    out = _Meta()
    for i in range(len(meta.bad)):
        vid, dd = meta.columns["id"][i], meta.columns["drivingDirection"][i]
        if meta.bad[i]:
            if np.isfinite(vid):
                out.bad.add(int(vid))
            continue
        if dd not in (1.0, 2.0):
            problems.append(
                Problem(
                    str(meta_path),
                    f"row {meta.lines[i]}",
                    "drivingDirection",
                    repr(dd),
                    "must be 1 or 2",
                    "bad direction",
                )
            )
            out.bad.add(int(vid))
            continue
        if int(vid) in out.directions or int(vid) in out.bad:  # an id listed twice
            problems.append(
                Problem(str(meta_path), f"row {meta.lines[i]}", "id", repr(vid),
                        "vehicle id appears more than once in tracksMeta", "duplicate id")
            )  # fmt: skip
            out.bad.add(int(vid))
            out.directions.pop(int(vid), None)
            continue
        out.directions[int(vid)] = int(dd)
        if "class" in meta.columns:
            out.vclass[int(vid)] = str(meta.columns["class"][i])
    return out


def _frame_problem(vid: int, frames: np.ndarray) -> str | None:
    """Why a vehicle's frames are not one consecutive run, or None if they are."""
    step = np.diff(frames)
    if not (step != 1).any():
        return None
    at = int(np.flatnonzero(step != 1)[0])
    if step[at] == 0:
        return f"frame {int(frames[at + 1])} appears more than once"
    return f"frames missing between {int(frames[at])} and {int(frames[at + 1])}"


def _vehicle_rows(
    tracks: _Columns, meta: _Meta, name: str, meta_path: Path, problems: list[Problem]
) -> dict[int, np.ndarray]:
    """Vehicle id → its rows of the tracks table sorted by frame, for every valid vehicle;
    vehicles with bad rows, gaps in their frames or no tracksMeta row are refused."""
    tr, ids = tracks.columns, tracks.columns["id"]
    meta.bad.update(int(v) for v in ids[tracks.bad & np.isfinite(ids)])
    order = np.lexsort((tr["frame"], ids))
    order = order[~tracks.bad[order]]
    vehicles: dict[int, np.ndarray] = {}
    if not order.size:
        return vehicles
    for chunk in np.split(order, np.flatnonzero(np.diff(ids[order])) + 1):
        vid = int(ids[chunk[0]])
        if vid in meta.bad:
            continue  # already reported; its remaining rows have gaps by construction
        msg = _frame_problem(vid, tr["frame"][chunk])
        if msg is not None:
            problems.append(Problem(name, f"vehicle {vid}", "frame", None, msg, "frame sequence"))
            meta.bad.add(vid)
            continue
        if vid not in meta.directions:
            msg = "vehicle is in the tracks but not in tracksMeta"
            problems.append(
                Problem(str(meta_path), f"vehicle {vid}", "id", None, msg, "missing vehicle")
            )
            meta.bad.add(vid)
            continue
        vehicles[vid] = chunk
    return vehicles


def _read_tables(
    paths: tuple[Path, Path, Path], classes: set[str] | None, problems: list[Problem]
) -> tuple[_Columns, _Columns, _Columns] | None:
    """The three files of a recording, or None when one of them is unusable."""
    tracks_path, meta_path, rec_path = paths
    rec = _read_columns(rec_path, _RECORDING_META, problems)
    meta = _read_columns(meta_path, _TRACKS_META, problems)
    tracks = _read_columns(tracks_path, _TRACKS, problems)
    if rec is not None and len(rec.bad) == 0:
        problems.append(Problem(str(rec_path), None, None, None, "no rows", "file"))
        rec = None
    if rec is not None and not rec.bad[0]:
        rate = float(rec.columns["frameRate"][0])
        if not FRAME_RATE_HZ[0] <= rate <= FRAME_RATE_HZ[1]:  # highD records at 25 Hz
            problems.append(Problem(str(rec_path), "row 2", "frameRate", repr(rate),
                                    f"must be in [{FRAME_RATE_HZ[0]:g}, {FRAME_RATE_HZ[1]:g}] Hz",
                                    "bad frame rate"))  # fmt: skip
            rec = None
    if meta is not None and classes is not None and "class" not in meta.columns:
        msg = "missing column (needed to filter by class)"
        problems.append(Problem(str(meta_path), None, "class", None, msg, "missing column"))
        meta = None
    if rec is None or meta is None or tracks is None or rec.bad[0]:
        return None
    return rec, meta, tracks


def _read_recording(
    paths: tuple[Path, Path, Path],
    sel: _Selection,
    skip_invalid: bool,
    cfg: ExtractionConfig,
    problems: list[Problem],
) -> _RecordingResult | None:
    """Extract the selected lane changes of one recording (``(tracks, tracksMeta,
    recordingMeta)`` paths). Input problems are appended to ``problems``; with
    ``skip_invalid`` they become rejections instead. None if the recording is unusable."""
    n0 = len(problems)
    tables = _read_tables(paths, sel.classes, problems)
    if tables is None:
        return None
    rec, meta_cols, tracks = tables
    name = str(paths[0])
    meta = _vehicle_meta(meta_cols, paths[1], problems)
    vehicles = _vehicle_rows(tracks, meta, name, paths[1], problems)
    out = _RecordingResult(present=set(vehicles) | meta.bad | set(meta.directions))
    selected_bad = meta.bad if sel.vehicle_ids is None else meta.bad & sel.vehicle_ids
    if len(problems) > n0 and not skip_invalid:
        return None
    # Skipping: the input problems become rejections, and each affected vehicle is dropped whole.
    out.rejected = list(problems[n0:])
    del problems[n0:]
    out.n_rejected = len(selected_bad)
    tr = tracks.columns
    fsorted = np.argsort(tr["frame"], kind="stable")
    fsorted = fsorted[~tracks.bad[fsorted]]
    context = Tracks(
        tr,
        meta.directions,
        (fsorted, tr["frame"][fsorted]),
        float(rec.columns["frameRate"][0]),
        name,
    )
    for vid, rows in vehicles.items():
        if sel.vehicle_ids is not None and vid not in sel.vehicle_ids:
            continue
        if sel.classes is not None and meta.vclass.get(vid, "") not in sel.classes:
            continue
        track = vehicle_track(vid, rows, meta.directions[vid], tr)
        for item in lane_changes(track, context, cfg, sel.window):
            out.n_read += 1
            if isinstance(item, LaneChange):
                out.records.append(item)
            elif item is None:
                out.n_unselected += 1
            else:
                out.rejected.append(item)
                out.n_rejected += 1
    return out


def _selection(
    vehicle_ids: int | str | Iterable[int | str] | None,
    classes: Iterable[str] | None,
    time_window: Sequence[object] | None,
) -> _Selection:
    ids: set[int] | None = None
    if vehicle_ids is not None:
        raw = (
            [vehicle_ids] if isinstance(vehicle_ids, (int, str, np.integer)) else list(vehicle_ids)
        )
        ids = set()
        for v in raw:
            try:
                ids.add(int(str(v).strip()))
            except ValueError:
                raise ValueError(f"vehicle_ids must be integer highD ids, got {v!r}") from None
    cls = None if classes is None else {str(c) for c in classes}
    return _Selection(ids, cls, parse_time_window(time_window))


def read_highd(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    vehicle_ids: int | str | Iterable[int | str] | None = None,
    classes: Iterable[str] | None = None,
    time_window: Sequence[object] | None = None,
    skip_invalid: bool = False,
    config: ExtractionConfig | None = None,
) -> RecordSet:
    """Extract every lane change of the selected vehicles from highD recordings.

    Args:
        paths: ``NN_tracks.csv`` files, prefixes (``data/01``) or directories (see
            :func:`recording_files`); naming one recording twice is refused.
        vehicle_ids: keep these vehicles (highD ``id``, the "driver"; applied to every recording
            given, since ids are per recording); None keeps all.
        classes: keep these ``class`` values of tracksMeta (e.g. ``{"Car"}``); None keeps all.
        time_window: ``(start, end)`` in seconds from the recording's frame 0 (frame / frameRate);
            keeps lane changes starting inside it.
        skip_invalid: drop vehicles with malformed rows (reported) instead of refusing the input.
        config: the extraction rule's parameters.

    Returns:
        A :class:`~planner.personalization.recordings.RecordSet` (``driver`` = vehicle id, ``timestamp`` = start, s,
        ``duration`` = the matched cubic's T, s, ``range_source`` as in the module docstring).

    Raises:
        RecordsError: listing every problem with the files, one per line.
    """
    cfg = as_config("config", config, ExtractionConfig)
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    triples = [t for p in paths for t in recording_files(p)]
    if not triples:
        raise ValueError("paths: give at least one highD recording")
    # One recording named twice (a directory and a file in it, say) is refused, as a CSV is.
    refuse_repeated_files("paths", [t[0] for t in triples])
    sel = _selection(vehicle_ids, classes, time_window)
    problems: list[Problem] = []
    read = [_read_recording(t, sel, skip_invalid, cfg, problems) for t in triples]
    parts = [p for p in read if p is not None]
    if sel.vehicle_ids is not None and not problems:
        present = set().union(*(p.present for p in parts))
        where = ", ".join(str(t[0]) for t in triples)
        for vid in sorted(sel.vehicle_ids - present):
            msg = "no such vehicle in the recording(s)"
            problems.append(Problem(where, None, "id", str(vid), msg, "unknown vehicle"))
    if problems:
        hint = (
            "" if skip_invalid else " (fix them, or drop the affected vehicles with --skip-invalid)"
        )
        raise RecordsError(problems, hint=hint)
    recs = [r for p in parts for r in p.records]
    return RecordSet(
        X=np.array([[r.speed, r.sx_min, r.sx_max] for r in recs], dtype=np.float64).reshape(-1, 3),
        y=np.array([r.sx for r in recs], dtype=np.float64),
        lane_width=np.array([r.sy for r in recs], dtype=np.float64),
        timestamp=np.array([r.t for r in recs], dtype=np.float64),
        driver=tuple(r.driver for r in recs),
        source=tuple(r.source for r in recs),
        range_source=tuple(r.range_source for r in recs),
        n_read=sum(p.n_read for p in parts),
        n_unselected=sum(p.n_unselected for p in parts),
        rejected=tuple(x for p in parts for x in p.rejected),
        n_rejected=sum(p.n_rejected for p in parts),
        duration=np.array([r.duration for r in recs], dtype=np.float64),
    )
