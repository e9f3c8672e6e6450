"""A driver's recorded lane changes: the CSV schema, its validation, and the record set.

CSV schema (one row per lane change, header required, extra columns ignored)
---------------------------------------------------------------------------
=============  =========  ==================================================================
column         unit       meaning
=============  =========  ==================================================================
``speed_kmh``  km/h       V_s at the start of the lane change  (give this **or** ``speed_mps``;
``speed_mps``  m/s        with both, they must agree to 0.01 km/h and ``speed_mps`` is used)
``sx_min``     m          shortest feasible S_x the traffic allowed (> 0)
``sx_max``     m          longest feasible S_x (> ``sx_min``)
``sx``         m          the observed longitudinal length of that lane change, in [sx_min, sx_max]
``driver``     text       optional; ``driver=ID`` keeps that driver's rows only
``timestamp``  s or ISO   optional; seconds (any epoch) or ISO 8601 (naive = UTC); a
                          ``time_window=(start, end)`` keeps rows with start ≤ t ≤ end
``lane_width`` m          optional; S_y of that lane change (> 0), else the ``lane_width`` default
=============  =========  ==================================================================

Validation collects *every* problem as one :class:`Problem` line naming the file, the row (its
line number in the file, the header being line 1), the column and the value: a missing file or
column, a row with the wrong number of fields, an empty, non-numeric or non-finite value, a
speed, ``sx_min``, ``sx_max`` or ``lane_width`` outside its bound (:mod:`lc_env.bounds`),
``sx_min`` ≥ ``sx_max``, an ``sx`` outside [``sx_min``, ``sx_max``],
a blank row (an empty line, or every field empty such as ``,,,``) with a row after it. Blank
rows after the last row that holds a value are the file's end (an editor's or a spreadsheet's
trailing empty lines) and are not rows. Rows of other drivers and outside the time window are
not checked (they are not used). In strict mode (the default) any problem raises one
:class:`RecordsError` listing all lines; with ``skip_invalid=True`` invalid rows are dropped and
kept in :attr:`RecordSet.rejected` with their reasons. A problem with the file itself (missing,
unreadable, missing column) cannot be skipped, nor can one file named twice (however spelt:
:func:`refuse_repeated_files`).
"""

from __future__ import annotations

import collections
import csv
import io
import math
import os
import stat
from array import array
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from lc_env.bounds import LANE_WIDTH, LENGTH, SPEED
from lc_env.constants import DEFAULT_LANE_WIDTH, kmh_to_mps, mps_to_kmh
from planner.columns import ScenarioColumns
from planner.datasets import Dataset
from planner.io import atomic_write_text

__all__ = [
    "Problem",
    "RecordsError",
    "RecordSet",
    "read_records",
    "parse_timestamp",
    "parse_time_window",
    "CsvStream",
    "CsvTable",
    "MAX_KEPT_PROBLEMS",
    "open_csv_table",
    "read_csv_table",
    "RECORD_COLUMNS",
    "refuse_repeated_files",
]

RECORD_COLUMNS = ("sx_min", "sx_max", "sx")
"""Required columns besides one speed column."""
SPEED_COLUMNS = ("speed_mps", "speed_kmh")
_SPEED_AGREEMENT_KMH = 0.01


@dataclass(frozen=True)
class Problem:
    """One problem with the input, printable as one line.

    Attributes:
        file: the file it is in.
        where: ``"row N"`` (line number in the file) or another locator (highD: vehicle, frames);
            None for a problem with the whole file.
        column: the column concerned, if one.
        value: the offending value as read, if one.
        message: what is wrong.
        kind: short category used to count reasons (e.g. ``"non-numeric"``, ``"sx outside range"``).
    """

    file: str
    where: str | None
    column: str | None
    value: str | None
    message: str
    kind: str

    def __str__(self) -> str:
        parts = [p for p in (self.where, f"column {self.column}" if self.column else None) if p]
        head = f"{self.file}: " + (", ".join(parts) + ": " if parts else "")
        got = "" if self.value is None else f", got {self.value!r}"
        return f"{head}{self.message}{got}"


MAX_INPUT_BYTES = 2 * 2**30
"""Largest record file read (2 GiB), checked before it is opened."""
MAX_LISTED_PROBLEMS = 50
"""Problems a :class:`RecordsError` message lists one per line; the rest are counted."""
MAX_KEPT_PROBLEMS = 1_000
"""Row problems kept as :class:`Problem` objects per read (in ``RecordsError.problems`` and
``RecordSet.rejected``); all of them are counted by kind. A file of a million bad rows would
otherwise hold a million objects."""


class RecordsError(ValueError):
    """Input refused; :attr:`problems` holds the problems (the first :data:`MAX_KEPT_PROBLEMS`
    row problems, after every file problem), :attr:`total` counts all of them, and the message
    lists the first :data:`MAX_LISTED_PROBLEMS`, one per line, and counts the rest."""

    def __init__(
        self, problems: Sequence[Problem], hint: str = "", total: int | None = None
    ) -> None:
        self.problems = tuple(problems)
        self.total = n = len(self.problems) if total is None else max(int(total), len(problems))
        head = f"{n} problem{'s' if n != 1 else ''} in the input{hint}:"
        lines = [head, *(str(p) for p in self.problems[:MAX_LISTED_PROBLEMS])]
        if n > MAX_LISTED_PROBLEMS:
            lines.append(f"... and {n - MAX_LISTED_PROBLEMS} more problems")
        super().__init__("\n".join(lines))


def parse_timestamp(value: object) -> float:
    """Seconds from a number or an ISO 8601 string (a naive time is taken as UTC).

    Raises ``ValueError`` if ``value`` is neither.
    """
    if isinstance(value, (int, float, np.integer, np.floating)):
        t = float(value)
    else:
        text = str(value).strip()
        try:
            if "_" in text:  # float() would read "1_700" as 1700
                raise ValueError(text)
            t = float(text)
        except ValueError:
            try:
                dt = datetime.fromisoformat(text)
            except ValueError:
                raise ValueError(f"timestamp must be seconds or ISO 8601, got {value!r}") from None
            if dt.tzinfo is None:
                dt = dt.replace(tzinfo=timezone.utc)
            t = dt.timestamp()
    if not math.isfinite(t):
        raise ValueError(f"timestamp must be finite, got {value!r}")
    return t


def parse_time_window(window: Sequence[object] | None) -> tuple[float, float] | None:
    """``(start, end)`` seconds of a time window given as numbers or ISO 8601, or None."""
    if window is None:
        return None
    if len(window) != 2:
        raise ValueError(f"time_window must be (start, end), got {window!r}")
    start, end = (parse_timestamp(w) for w in window)
    if not start <= end:
        raise ValueError(f"time_window start must be <= end, got {window!r}")
    return start, end


@dataclass(frozen=True, eq=False)
class RecordSet(ScenarioColumns):
    """Recorded lane changes, ready to personalize a planner.

    Attributes:
        X: (N, 3) float64, ``[speed (m/s), sx_min (m), sx_max (m)]``, the planner's inputs.
        y: (N,) float64, the observed S_x (m).
        lane_width: (N,) float64, S_y of each lane change (m).
        timestamp: (N,) float64, seconds (NaN when unknown).
        driver: N driver ids (``""`` when unknown).
        source: N locators (file and row, or highD vehicle and frames).
        range_source: N notes on the feasible range: ``"given"`` (CSV), ``"model"`` (the
            gap-acceptance model's range), ``"model-run"`` (another feasible run of the model, the
            one holding the observed S_x) or ``"widened"`` (see :mod:`planner.personalization.highd`).
        n_read: rows (CSV) or laneId switches (highD) read.
        n_unselected: of those, how many belonged to other drivers or lay outside the time window.
        rejected: one :class:`Problem` per problem of each dropped row / lane change (for CSV
            input, the first :data:`MAX_KEPT_PROBLEMS`).
        n_rejected: dropped rows / lane changes (a row may carry several problems).
        duration: (N,) observed duration, s (NaN when unknown).
        rejection_counts: problems by kind among all dropped rows, when ``rejected`` holds
            only the first of them (None: count ``rejected``).
        extra: further per-record measures, name → (N,) float64 (e.g. the CommonRoad
            reader's ``sx_10_90``, m, and ``duration_10_90``, s); written as extra CSV columns
            after :attr:`CSV_COLUMNS`, which the CSV reader ignores.
    """

    X: np.ndarray
    y: np.ndarray
    lane_width: np.ndarray
    timestamp: np.ndarray
    driver: tuple[str, ...]
    source: tuple[str, ...]
    range_source: tuple[str, ...]
    n_read: int = 0
    n_unselected: int = 0
    rejected: tuple[Problem, ...] = ()
    n_rejected: int = 0
    duration: np.ndarray | None = field(default=None)
    rejection_counts: Mapping[str, int] | None = field(default=None)
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        X = np.asarray(self.X, dtype=np.float64).reshape(-1, 3)
        n = X.shape[0]
        object.__setattr__(self, "X", X)
        for name in ("y", "lane_width", "timestamp"):
            arr = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
            object.__setattr__(self, name, arr)
        dur = np.asarray(
            np.full(n, np.nan) if self.duration is None else self.duration, dtype=np.float64
        ).reshape(-1)
        if dur.shape != (n,):
            raise ValueError(f"duration must have shape ({n},), got {dur.shape}")
        object.__setattr__(self, "duration", dur)
        for name in ("driver", "source", "range_source"):
            seq = tuple(getattr(self, name))
            if len(seq) != n:
                raise ValueError(f"{name} must have {n} entries, got {len(seq)}")
            object.__setattr__(self, name, seq)
        extra: dict[str, np.ndarray] = {}
        for name, values in dict(self.extra).items():
            if name in self.CSV_COLUMNS:
                raise ValueError(f"extra column {name!r} clashes with a record column")
            arr = np.asarray(values, dtype=np.float64).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(f"extra[{name!r}] must have shape ({n},), got {arr.shape}")
            extra[name] = arr
        object.__setattr__(self, "extra", extra)
        for arr in (self.X, self.y, self.lane_width, self.timestamp, dur, *extra.values()):
            arr.setflags(write=False)

    def rejection_reasons(self) -> dict[str, int]:
        """Count of problems by kind among the rejected rows / lane changes."""
        counts = self.rejection_counts
        if counts is None:
            counts = collections.Counter(p.kind for p in self.rejected)
        return dict(collections.Counter(counts).most_common())

    def summary(self) -> dict:
        """Counts for a report: read, unselected, used, rejected (with reasons), range sources."""
        return {
            "read": self.n_read,
            "unselected": self.n_unselected,
            "used": len(self),
            "rejected": self.n_rejected,
            "rejection_reasons": self.rejection_reasons(),
            "range_source": dict(collections.Counter(self.range_source).most_common()),
        }

    def to_dataset(self, profile: str = "recorded") -> Dataset:
        """The records as a :class:`planner.datasets.Dataset` whose ``y`` is the observed S_x.

        ``a_lim`` is NaN (a driver has no known limit), ``lane_width`` is the median S_y, and
        ``feasible`` is all True (the driver's own lane change lies inside its range).
        """
        if len(self) == 0:
            raise ValueError("no usable records")
        return Dataset(
            profile=profile,
            a_lim=float("nan"),
            lane_width=float(np.median(self.lane_width)),
            X=self.X.copy(),
            y=self.y.copy(),
            feasible=np.ones(len(self), dtype=bool),
        )

    @staticmethod
    def concatenate(parts: Sequence[RecordSet]) -> RecordSet:
        """One record set from several (e.g. one per file), counts summed."""
        if not parts:
            raise ValueError("nothing to concatenate")
        return RecordSet(
            X=np.concatenate([p.X for p in parts]),
            y=np.concatenate([p.y for p in parts]),
            lane_width=np.concatenate([p.lane_width for p in parts]),
            timestamp=np.concatenate([p.timestamp for p in parts]),
            driver=sum((p.driver for p in parts), ()),
            source=sum((p.source for p in parts), ()),
            range_source=sum((p.range_source for p in parts), ()),
            n_read=sum(p.n_read for p in parts),
            n_unselected=sum(p.n_unselected for p in parts),
            rejected=sum((p.rejected for p in parts), ()),
            n_rejected=sum(p.n_rejected for p in parts),
            duration=np.concatenate([p.duration for p in parts]),
            rejection_counts=sum(
                (collections.Counter(p.rejection_reasons()) for p in parts), collections.Counter()
            ),
            extra={
                name: np.concatenate([p.extra.get(name, np.full(len(p), np.nan)) for p in parts])
                for name in dict.fromkeys(k for p in parts for k in p.extra)
            },
        )

    CSV_COLUMNS = (
        "speed_mps",
        "speed_kmh",
        "sx_min",
        "sx_max",
        "sx",
        "lane_width",
        "driver",
        "timestamp",
        "duration",
        "range_source",
        "source",
    )

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the records in the CSV schema above (readable by :func:`read_records`),
        atomically. Floats use repr() so a reload reproduces them exactly."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow((*self.CSV_COLUMNS, *self.extra))
        duration = self.duration
        assert duration is not None  # __post_init__ made it an array
        for i in range(len(self)):
            v, lo, hi = self.X[i].tolist()
            ts = float(self.timestamp[i])
            dur = float(duration[i])
            w.writerow(
                [
                    repr(v),
                    repr(mps_to_kmh(v)),
                    repr(lo),
                    repr(hi),
                    repr(float(self.y[i])),
                    repr(float(self.lane_width[i])),
                    self.driver[i],
                    "" if math.isnan(ts) else repr(ts),
                    "" if math.isnan(dur) else repr(dur),
                    self.range_source[i],
                    self.source[i],
                    *(_float_cell(float(v[i])) for v in self.extra.values()),
                ]
            )
        atomic_write_text(path, buf.getvalue())


def _float_cell(x: float) -> str:
    return "" if math.isnan(x) else repr(x)


# --------------------------------------------------------------------------------------------
# CSV reading: one file is opened (_read_table), its header checked (_header_problems), and each
# row checked (_RowReader.read) into a _Record or the problems that refuse it.


def _number(text: str | None) -> tuple[float | None, str | None, str | None]:
    """Parse one cell: (value, problem message, problem kind)."""
    if text is None or text.strip() == "":
        return None, "missing value", "missing value"
    if "_" in text:  # Python's float() reads "2_48" as 248: a CSV number has no underscores
        return None, "not a number", "non-numeric"
    try:
        v = float(text)
    except ValueError:
        return None, "not a number", "non-numeric"
    if not math.isfinite(v):
        return None, "not a finite number", "non-finite"
    return v, None, None


def is_blank(fields: list[str]) -> bool:
    """Whether a CSV row is blank: an empty line, or every field empty or spaces (``,,,``)."""
    return not any(f.strip() for f in fields)


@dataclass(frozen=True)
class CsvTable:
    """The header (stripped) and the non-blank rows of one CSV file, each row with its line
    number in the file (the header is line 1)."""

    header: list[str]
    rows: list[tuple[int, list[str]]]


class CsvStream:
    """The header (stripped) of one open CSV file and, when iterated, its non-blank rows as
    ``(line, fields)`` (the header is line 1), read one at a time so memory does not grow with
    the file; with ``blanks=True`` its blank rows (:func:`is_blank`) too, for the caller to
    report. A file that turns out not to be CSV part-way appends a problem to ``problems``,
    ends the iteration and sets :attr:`failed`. Use as a context manager (closes the file)."""

    def __init__(
        self, name: str, fh: io.TextIOBase, problems: list[Problem], *, blanks: bool = False
    ) -> None:
        self.name, self._fh, self._problems = name, fh, problems
        self.blanks = blanks
        self._reader = csv.reader(fh)
        self.failed = False
        self.header: list[str] | None = None
        try:
            header = next(self._reader, None)
        except (csv.Error, UnicodeDecodeError) as exc:
            self._fail(exc)
            return
        if header is None:
            problems.append(Problem(name, None, None, None, "empty file (no header)", "file"))
            self.failed = True
        else:
            self.header = [h.strip() for h in header]

    def _fail(self, exc: Exception) -> None:
        self._problems.append(
            Problem(self.name, None, None, None, f"not a readable CSV file ({exc})", "file")
        )
        self.failed = True

    def __iter__(self) -> Iterator[tuple[int, list[str]]]:
        if self.failed:
            return
        reader = self._reader
        prev_line = reader.line_num
        try:
            for fields in reader:
                line = prev_line + 1
                prev_line = reader.line_num
                if self.blanks or not is_blank(fields):
                    yield line, fields
        except (csv.Error, UnicodeDecodeError) as exc:
            self._fail(exc)

    def __enter__(self) -> CsvStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self._fh.close()


@dataclass(frozen=True)
class _Record:
    """One accepted row, in SI units."""

    line: int
    speed: float
    sx_min: float
    sx_max: float
    sx: float
    lane_width: float
    timestamp: float
    driver: str


@dataclass
class _FileResult:
    """What reading one file gave: file-level problems (which cannot be skipped), the accepted
    rows as columns (arrays, so a million rows cost tens of bytes each, not a Python object),
    the row problems (the first :data:`MAX_KEPT_PROBLEMS`, all of them counted by kind) and
    counts."""

    problems: list[Problem] = field(default_factory=list)
    row_problems: list[Problem] = field(default_factory=list)
    problem_kinds: collections.Counter = field(default_factory=collections.Counter)
    n_checked: int = 0
    n_rejected: int = 0
    n_rows: int = 0
    n_unselected: int = 0
    drivers_seen: set[str] = field(default_factory=set)
    lines: array = field(default_factory=lambda: array("q"))
    values: dict[str, array] = field(
        default_factory=lambda: {c: array("d") for c in _RECORD_FLOATS}
    )
    drivers: list[str] = field(default_factory=list)

    def keep(self, record: _Record, names: dict[str, str]) -> None:
        self.lines.append(record.line)
        for c in _RECORD_FLOATS:
            self.values[c].append(getattr(record, c))
        # Drivers repeat across rows: one string object per distinct id.
        self.drivers.append(names.setdefault(record.driver, record.driver))

    def reject(self, probs: list[Problem], room: int) -> None:
        self.n_rejected += 1
        self.problem_kinds.update(p.kind for p in probs)
        if room > 0:
            self.row_problems.extend(probs[:room])

    def reject_blank(self, name: str, blank: _BlankRows) -> None:
        """The blank rows ``blank`` holds (a row with a value came after them) as read and
        rejected rows, each with its problem as any bad row (:meth:`reject`); empties
        ``blank``."""
        for line in blank.lines:
            self.n_rows += 1
            self.n_checked += 1
            problem = Problem(name, f"row {line}", None, None, "blank row (no values)", "blank row")
            self.reject([problem], room=MAX_KEPT_PROBLEMS - len(self.row_problems))
        # Past the lines kept no Problem would be kept either (reject's room is 0): counted.
        rest = blank.n - len(blank.lines)
        self.n_rows += rest
        self.n_checked += rest
        self.n_rejected += rest
        self.problem_kinds["blank row"] += rest
        blank.lines.clear()
        blank.n = 0


@dataclass
class _BlankRows:
    """Blank rows not yet followed by a row with a value: their count and the line numbers of
    the first :data:`MAX_KEPT_PROBLEMS` (a run of a million blank lines costs no memory)."""

    lines: list[int] = field(default_factory=list)
    n: int = 0

    def add(self, line: int) -> None:
        self.n += 1
        if len(self.lines) < MAX_KEPT_PROBLEMS:
            self.lines.append(line)


_RECORD_FLOATS: tuple[str, ...] = ("speed", "sx_min", "sx_max", "sx", "lane_width", "timestamp")


def open_csv_table(
    path: Path, problems: list[Problem], *, blanks: bool = False
) -> CsvStream | None:
    """The file as a :class:`CsvStream` (yielding blank rows too with ``blanks``); None (with a
    problem appended to ``problems``) if it is missing, not a regular file, larger than
    :data:`MAX_INPUT_BYTES`, unreadable or empty."""
    name = str(path)
    try:
        # Opened without blocking (a FIFO would wait forever), then the open file is checked.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # a FIFO, a device such as /dev/zero, a directory
            os.close(fd)
            problems.append(Problem(name, None, None, None, "not a regular file", "file"))
            return None
        if st.st_size > MAX_INPUT_BYTES:
            os.close(fd)
            problems.append(Problem(name, None, None, None,
                                    f"larger than {MAX_INPUT_BYTES // 2**30} GiB", "file"))  # fmt: skip
            return None
        # A byte that is not UTF-8 spoils its cell (that row is refused, or skipped with
        # --skip-invalid), not the whole file.
        fh = open(fd, newline="", encoding="utf-8-sig", errors="replace")
    except FileNotFoundError:
        problems.append(Problem(name, None, None, None, "file not found", "file"))
        return None
    except OSError as exc:
        problems.append(
            Problem(name, None, None, None, f"cannot read file ({exc.strerror or exc})", "file")
        )
        return None
    stream = CsvStream(name, fh, problems, blanks=blanks)
    if stream.failed:
        fh.close()
        return None
    return stream


def read_csv_table(path: Path, problems: list[Problem]) -> CsvTable | None:
    """The whole file's header and rows (:func:`open_csv_table`, then every row in a list);
    None (with a problem appended to ``problems``) if it is missing, unreadable, empty or not
    CSV."""
    stream = open_csv_table(path, problems)
    if stream is None:
        return None
    with stream:
        rows = list(stream)
    # (no header only when it failed)
    return None if stream.failed or stream.header is None else CsvTable(stream.header, rows)


def _header_problems(
    name: str, header: list[str], driver: str | None, window: tuple[float, float] | None
) -> list[Problem]:
    """Duplicated or missing columns, including those a selection needs."""
    out = [
        Problem(name, None, d, None, "column appears more than once", "missing column")
        for d in sorted({h for h in header if header.count(h) > 1})
    ]
    if not any(c in header for c in SPEED_COLUMNS):
        out.append(
            Problem(
                name,
                None,
                "speed_kmh/speed_mps",
                None,
                "missing column: give speed_kmh (km/h) or speed_mps (m/s)",
                "missing column",
            )
        )
    out += [
        Problem(name, None, c, None, "missing column", "missing column")
        for c in RECORD_COLUMNS
        if c not in header
    ]
    needs = (
        (driver is not None, "driver", "missing column (needed to select a driver)"),
        (window is not None, "timestamp", "missing column (needed for the time window)"),
    )
    out += [
        Problem(name, None, c, None, msg, "missing column")
        for wanted, c, msg in needs
        if wanted and c not in header
    ]
    return out


class _RowReader:
    """Checks the rows of one file against the schema and the selection (driver, window)."""

    def __init__(
        self,
        name: str,
        header: list[str],
        driver: str | None,
        window: tuple[float, float] | None,
        default_lane_width: float,
    ) -> None:
        self.name, self.header = name, header
        self.col = {h: i for i, h in enumerate(header)}
        self.driver, self.window = driver, window
        self.default_lane_width = default_lane_width
        self.speed_cols = [c for c in SPEED_COLUMNS if c in header]
        numeric = (*self.speed_cols, *RECORD_COLUMNS)
        self.numeric = (*numeric, "lane_width") if "lane_width" in self.col else numeric

    def _cell(self, fields: list[str], c: str) -> str | None:
        i = self.col[c]
        return fields[i] if i < len(fields) else None

    def selected(self, fields: list[str]) -> bool:
        """Whether the row belongs to the selected driver (the window is checked per row)."""
        return self.driver is None or (self._cell(fields, "driver") or "").strip() == self.driver

    def read(self, line: int, fields: list[str]) -> tuple[_Record | None, list[Problem] | None]:
        """(record, []) for a good row, (None, problems) for a bad one, (None, None) for a row
        outside the time window."""
        probs: list[Problem] = []

        def bad(column: str | None, value: str | None, message: str, kind: str) -> None:
            probs.append(Problem(self.name, f"row {line}", column, value, message, kind))

        t = self._timestamp(fields, bad)
        if t is None:
            return None, None
        if len(fields) != len(self.header):
            n, m = len(fields), len(self.header)
            bad(None, None, f"has {n} fields, the header has {m}", "field count")
        values = self._numbers(fields, bad)
        speed = self._speed(fields, values, bad)
        lo, hi, sx = values.get("sx_min"), values.get("sx_max"), values.get("sx")
        self._check_range(fields, lo, hi, sx, bad)
        sy = values.get("lane_width", self.default_lane_width)
        if not LANE_WIDTH.contains(sy):
            msg = f"must be in {LANE_WIDTH.text()}"
            bad("lane_width", self._cell(fields, "lane_width"), msg, "lane_width out of range")
        if probs:
            return None, probs
        # No problem: every value was read.
        assert speed is not None and lo is not None and hi is not None and sx is not None
        drv = (self._cell(fields, "driver") or "").strip() if "driver" in self.col else ""
        return _Record(line, speed, lo, hi, sx, sy, t, drv), probs

    def _timestamp(self, fields: list[str], bad: Callable) -> float | None:
        """The row's time (NaN when unknown); None when it lies outside the time window."""
        raw = self._cell(fields, "timestamp") if "timestamp" in self.col else None
        if self.window is None:
            if raw is None or not raw.strip():
                return float("nan")
            try:
                return parse_timestamp(raw)
            except ValueError:
                return float("nan")  # not used for selection; kept as unknown
        try:
            t = parse_timestamp(raw if raw is not None else "")
        except ValueError:
            bad("timestamp", raw, "not a timestamp (seconds or ISO 8601)", "bad timestamp")
            return float("nan")
        return t if self.window[0] <= t <= self.window[1] else None

    def _numbers(self, fields: list[str], bad: Callable) -> dict[str, float]:
        values: dict[str, float] = {}
        for c in self.numeric:
            raw = self._cell(fields, c)
            if c == "lane_width" and (raw is None or raw.strip() == ""):
                continue  # optional per row
            v, msg, kind = _number(raw)
            if v is None:  # msg says why
                bad(c, raw, msg, kind)
            else:
                values[c] = v
        return values

    def _speed(self, fields: list[str], values: dict[str, float], bad: Callable) -> float | None:
        """V_s in m/s from speed_mps or speed_kmh (both must agree when both are given)."""
        speed = None
        if "speed_mps" in values:
            speed = values["speed_mps"]
            if not SPEED.contains(speed):
                msg = f"speed must be in {SPEED.text()}"
                bad("speed_mps", self._cell(fields, "speed_mps"), msg, "speed out of range")
                speed = None
        if "speed_kmh" in values:
            kmh = values["speed_kmh"]
            raw = self._cell(fields, "speed_kmh")
            if not SPEED.contains(kmh_to_mps(kmh)):
                lo_kmh, hi_kmh = mps_to_kmh(SPEED.minimum), mps_to_kmh(SPEED.maximum)
                msg = f"speed must be in [{lo_kmh:g}, {hi_kmh:g}] km/h"
                bad("speed_kmh", raw, msg, "speed out of range")
            elif "speed_mps" in values and speed is not None:
                if abs(kmh - mps_to_kmh(speed)) > _SPEED_AGREEMENT_KMH:
                    msg = f"disagrees with speed_mps = {speed!r} m/s ({mps_to_kmh(speed):.3f} km/h)"
                    bad("speed_kmh", raw, msg, "speed mismatch")
            elif "speed_mps" not in self.col:
                speed = kmh_to_mps(kmh)
        return speed

    def _check_range(
        self,
        fields: list[str],
        lo: float | None,
        hi: float | None,
        sx: float | None,
        bad: Callable,
    ) -> None:
        cell = self._cell
        msg = f"must be in {LENGTH.text()}"
        for name, value in (("sx_min", lo), ("sx_max", hi)):
            if value is not None and not LENGTH.contains(value):
                bad(name, cell(fields, name), msg, f"{name} out of range")
        if lo is not None and hi is not None and lo >= hi:
            msg = f"must be < sx_max = {cell(fields, 'sx_max')}"
            bad("sx_min", cell(fields, "sx_min"), msg, "sx_min >= sx_max")
        elif sx is not None and lo is not None and hi is not None and not lo <= sx <= hi:
            msg = f"outside [sx_min, sx_max] = [{cell(fields, 'sx_min')}, {cell(fields, 'sx_max')}]"
            bad("sx", cell(fields, "sx"), msg, "sx outside range")


def _read_one(
    path: Path,
    driver: str | None,
    window: tuple[float, float] | None,
    default_lane_width: float,
) -> _FileResult:
    """Read and check one CSV file (see :class:`_FileResult`)."""
    result = _FileResult()
    stream = open_csv_table(path, result.problems, blanks=True)
    if stream is None or stream.header is None:  # (an open stream has its header)
        return result
    with stream:
        result.problems += _header_problems(str(path), stream.header, driver, window)
        if result.problems:
            return result
        reader = _RowReader(str(path), stream.header, driver, window, default_lane_width)
        names: dict[str, str] = {}
        # A blank row is a bad row like any other (a record lost?), of no driver or time; but
        # blank rows after the last row with a value are the file's end, not rows: so they are
        # held until such a row comes.
        blank = _BlankRows()
        for line, fields in stream:
            if is_blank(fields):
                blank.add(line)
                continue
            result.reject_blank(str(path), blank)
            result.n_rows += 1
            if not reader.selected(fields):
                if len(result.drivers_seen) <= _MAX_DRIVERS_SEEN:
                    result.drivers_seen.add((reader._cell(fields, "driver") or "").strip())
                result.n_unselected += 1
                continue
            record, probs = reader.read(line, fields)
            if probs is None:
                result.n_unselected += 1
                continue
            result.n_checked += 1
            if record is not None:
                result.keep(record, names)
            else:
                result.reject(probs, room=MAX_KEPT_PROBLEMS - len(result.row_problems))
    if stream.failed:  # not CSV part-way: the file is refused whole, as if read at once
        kept = result.problems
        result = _FileResult()
        result.problems = kept
    return result


_MAX_DRIVERS_SEEN = 1_000  # other drivers remembered for the "nothing selected" message


def refuse_repeated_files(name: str, paths: Iterable[str | os.PathLike[str]]) -> None:
    """Refuse one file named twice in ``paths`` (the argument ``name``), however spelt: the
    same string, ``a.csv`` and ``./a.csv``, a symlink and its target, a hard link (the same
    device and inode, as :func:`os.path.samefile` decides; a path that does not exist is
    compared resolved). Only looks the paths up: no file is opened.

    Raises:
        ValueError: one line naming ``name`` and both spellings; or naming a path that is not a
            ``str`` or ``os.PathLike`` (``os.stat`` would take bytes, or an int as a file
            descriptor).
    """
    # Refused, not read once: whoever names a file twice has most likely mistyped the name of
    # another file, which would otherwise go unread without a word (and reading it twice
    # would count every record twice).
    seen: dict[tuple[object, ...], str] = {}
    for path in paths:
        if not isinstance(path, (str, os.PathLike)):
            raise ValueError(f"{name} must be file paths (str or os.PathLike), got {path!r}")
        key, again = _file_identity(path), str(path)
        if key in seen:
            first = seen[key]
            what = (
                f"{first!r} twice"
                if first == again
                else f"the same file twice, {first!r} and {again!r}"
            )
            raise ValueError(
                f"{name} names {what}; give each file once (is one a typo for another file?)"
            )
        seen[key] = again


def _file_identity(path: str | os.PathLike[str]) -> tuple[object, ...]:
    """``(device, inode)`` of the file ``path`` names (symlinks followed); the resolved path
    when it cannot be looked up (it does not exist, say)."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        st = None
    if st is not None and st.st_ino:  # (0: a file system without inode numbers)
        return ("file", st.st_dev, st.st_ino)
    return ("path", os.path.normcase(os.path.realpath(path)))


def read_records(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    driver: object = None,
    time_window: Sequence[object] | None = None,
    skip_invalid: bool = False,
    lane_width: float = DEFAULT_LANE_WIDTH,
) -> RecordSet:
    """Read recorded lane changes from one or more CSV files (schema: module docstring).

    Args:
        paths: a CSV path or several, each once (one file named twice, however spelt, is
            refused before any is read: :func:`refuse_repeated_files`).
        driver: keep rows whose ``driver`` column equals this (compared as text).
        time_window: ``(start, end)`` in seconds or ISO 8601; keep rows with start ≤ t ≤ end.
        skip_invalid: drop invalid rows (reported in ``rejected``) instead of refusing the input.
        lane_width: S_y (m) for rows without a ``lane_width`` value.

    Raises:
        RecordsError: listing every problem, one per line (in strict mode any problem; with
            ``skip_invalid`` only problems with a file as a whole).
        ValueError: a bad argument (a file named twice, say), or no row selected.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if isinstance(paths, (bytes, Mapping)) or not isinstance(paths, Iterable):
        raise ValueError(f"paths must be a file path or several, got {paths!r}")
    given = list(paths)
    if not given:
        raise ValueError("paths: give at least one CSV file")
    refuse_repeated_files("paths", given)  # as given: the message shows the user's spellings
    paths = [Path(p) for p in given]
    LANE_WIDTH.check("lane_width", lane_width)
    window = parse_time_window(time_window)
    drv = None if driver is None else str(driver).strip()

    results = [(path, _read_one(path, drv, window, float(lane_width))) for path in paths]
    file_problems = [p for _, r in results for p in r.problems]
    row_problems = [p for _, r in results for p in r.row_problems][:MAX_KEPT_PROBLEMS]
    n_row_problems = sum(sum(r.problem_kinds.values()) for _, r in results)
    if file_problems:
        raise RecordsError(file_problems + row_problems, total=len(file_problems) + n_row_problems)
    if row_problems and not skip_invalid:
        raise RecordsError(row_problems, hint=" (fix them, or skip such rows with --skip-invalid)",
                           total=n_row_problems)  # fmt: skip
    n_read = sum(r.n_rows for _, r in results)
    n_unselected = sum(r.n_unselected for _, r in results)
    if n_read - n_unselected == 0:
        seen = sorted(set().union(*(r.drivers_seen for _, r in results)))
        raise ValueError(_nothing_selected(paths, drv, seen, window, time_window))

    def column(name: str) -> np.ndarray:
        parts = [np.frombuffer(r.values[name], dtype=np.float64) for _, r in results]
        return np.concatenate(parts) if parts else np.empty(0)

    kinds = sum((r.problem_kinds for _, r in results), collections.Counter())
    return RecordSet(
        X=np.stack([column("speed"), column("sx_min"), column("sx_max")], axis=1),
        y=column("sx"),
        lane_width=column("lane_width"),
        timestamp=column("timestamp"),
        driver=tuple(d for _, r in results for d in r.drivers),
        source=tuple(f"{p}: row {line}" for p, r in results for line in r.lines),
        range_source=("given",) * sum(len(r.lines) for _, r in results),
        n_read=n_read,
        n_unselected=n_unselected,
        rejected=tuple(row_problems),
        n_rejected=sum(r.n_rejected for _, r in results),
        rejection_counts=dict(kinds),
    )


def _nothing_selected(
    paths: list[Path],
    driver: str | None,
    seen: list[str],
    window: tuple[float, float] | None,
    time_window: Sequence[object] | None,
) -> str:
    """The message for files whose rows all belong to other drivers or times."""
    what = []
    if driver is not None:
        listed = ", ".join(repr(d) for d in seen[:20]) + (", ..." if len(seen) > 20 else "")
        what.append(f"driver {driver!r} (drivers present: {listed or 'none'})")
    if window is not None:
        assert time_window is not None  # the window was parsed from it
        what.append(f"time window {tuple(time_window)!r}")
    sel = " for " + " and ".join(what) if what else ""
    return f"no lane-change rows{sel} in {', '.join(str(p) for p in paths)}"
