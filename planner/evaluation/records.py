"""Reading a study's episode records back: ``episodes.csv`` or ``episodes.parquet``.

:func:`read_episodes` parses the CSV with :func:`numpy.loadtxt` into a structured array, a chunk
of :data:`READ_CHUNK_ROWS` rows at a time, and keeps only each chunk's columns split by policy,
so reading holds the arrays it returns plus one chunk: no per-field Python strings. Parquet
(the ``parquet`` extra) is read by pyarrow.
"""

from __future__ import annotations

import csv
import itertools
import os
from pathlib import Path

import numpy as np

from planner.evaluation.shards import CSV_COLUMNS, TRACKING_FLAGS, csv_columns

__all__ = ["read_episodes", "PARQUET_INSTALL_HINT", "READ_CHUNK_ROWS"]

PARQUET_INSTALL_HINT = (
    "--records parquet needs pyarrow: pip install -e '.[parquet]' (or pip install pyarrow)"
)

READ_CHUNK_ROWS = 16_384
"""Rows of ``episodes.csv`` parsed at a time (a few MB of text and parsed values)."""

_CSV_COLUMNS_0_2 = CSV_COLUMNS[:-2]
"""``episodes.csv``'s header before the ``family`` and ``planned`` columns (still read)."""

_TRACKED_COLUMNS = csv_columns(tracking=True)
"""The header of a study run with tracking (the driven columns after the others)."""

_INTS = ("episode", "seed")
_BOOLS = ("meets_limit", "collision", "clamped", "planned", *TRACKING_FLAGS)  # written as 0/1
_STRS = ("policy", "profile", "head", "family")

_FIRST_WIDTH = {"policy": 64, "profile": 16, "head": 16, "family": 16}
"""Characters first tried for each text column; a chunk with a value that fills its width is
parsed again with the width doubled (``loadtxt`` cuts a longer text to the width)."""


def read_episodes(path: str | os.PathLike[str]) -> dict[str, dict[str, np.ndarray]]:
    """A study's ``episodes.csv`` (or ``episodes.parquet``) as ``{policy: {column: array
    (episodes,)}}``, policies in the order of their first row.

    Floats come back exactly (the CSV holds their ``repr``, NaN where a policy planned no lane
    change); ``meets_limit``, ``collision``, ``clamped`` and ``planned`` are bool, ``episode``
    and ``seed`` int64, ``head``, ``policy``, ``profile`` and ``family`` str (as wide as their
    longest value); a study run with tracking also has the driven columns
    (:data:`~planner.evaluation.shards.TRACKING_COLUMNS`, its flags bool). A CSV written
    before the ``family`` and ``planned`` columns reads with
    ``family`` "" and ``planned`` True. The CSV is parsed in chunks of :data:`READ_CHUNK_ROWS`
    rows, so memory is the returned arrays plus one chunk; a Parquet file is read whole.
    """
    if Path(path).suffix == ".parquet":
        return _read_parquet(path)
    with open(path, encoding="utf-8") as fh:
        first = fh.readline()
        header = tuple(next(csv.reader([first]), ()))
        if header not in (CSV_COLUMNS, _CSV_COLUMNS_0_2, _TRACKED_COLUMNS):
            raise ValueError(f"{path}: not a study's episodes.csv (header {list(header[:4])} …)")
        parts: dict[str, dict[str, list[np.ndarray]]] = {}
        start = 2  # the file's line number of the chunk's first row
        while lines := list(itertools.islice(fh, READ_CHUNK_ROWS)):
            try:
                chunk = _parse(lines, header)
            except ValueError as exc:
                raise ValueError(f"{path}: a row in lines {start}–{start + len(lines) - 1} is "
                                 f"not an episode record ({exc})") from None  # fmt: skip
            _split_by_policy(chunk, header, parts)
            start += len(lines)
    return {policy: _joined(cols, header) for policy, cols in parts.items()}


def _dtype(header: tuple[str, ...], width: dict[str, int]) -> np.dtype:
    """One parsed row: ints as int64, 0/1 flags as int64 (made bool after), text as
    fixed-width str, the rest float64."""

    def kind(c: str) -> str:
        return "i8" if c in _INTS or c in _BOOLS else f"U{width[c]}" if c in _STRS else "f8"

    return np.dtype([(c, kind(c)) for c in header])


def _parse(lines: list[str], header: tuple[str, ...]) -> np.ndarray:
    """``lines`` (CSV rows with the columns of ``header``) as a structured array."""
    width = {c: _FIRST_WIDTH[c] for c in _STRS if c in header}
    while True:
        rows = np.loadtxt(lines, dtype=_dtype(header, width), delimiter=",", quotechar='"',
                          comments=None, ndmin=1, encoding="utf-8")  # fmt: skip
        full = [c for c in width if len(rows) and np.char.str_len(rows[c]).max() >= width[c]]
        if not full:
            return rows
        for c in full:  # possibly cut short: parse again with room to spare
            width[c] *= 2


def _split_by_policy(
    chunk: np.ndarray, header: tuple[str, ...], parts: dict[str, dict[str, list[np.ndarray]]]
) -> None:
    """Append each policy's rows of ``chunk`` (parsed with the columns ``header``) to ``parts``,
    one compact array per column."""
    names, first, which = np.unique(chunk["policy"], return_index=True, return_inverse=True)
    for k in np.argsort(first, kind="stable"):  # policies in the order of their first row
        rows = chunk[which == k]
        cols = parts.setdefault(str(names[k]), {c: [] for c in header})
        for c in header:
            cols[c].append(_compact(rows[c], c))


def _compact(values: np.ndarray, column: str) -> np.ndarray:
    """A contiguous copy of one column: bools as bool, text only as wide as its longest."""
    if column in _BOOLS:
        return values.astype(bool)
    if column in _STRS:
        longest = int(np.char.str_len(values).max()) if len(values) else 0
        return values.astype(f"U{max(1, longest)}")
    return np.ascontiguousarray(values)


def _joined(cols: dict[str, list[np.ndarray]], header: tuple[str, ...]) -> dict[str, np.ndarray]:
    """One policy's columns, each chunk's parts joined (and freed as they are joined)."""
    out = {c: np.concatenate(cols.pop(c)) for c in header}
    if header == _CSV_COLUMNS_0_2:  # every policy planned; the family is in summary.json
        n = len(out["episode"])
        out["family"], out["planned"] = np.full(n, "", dtype="U1"), np.ones(n, dtype=bool)
    return out


def _read_parquet(path: str | os.PathLike[str]) -> dict[str, dict[str, np.ndarray]]:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    columns = tuple(table.column_names)
    if columns not in (CSV_COLUMNS, _TRACKED_COLUMNS):
        raise ValueError(
            f"{path}: not a study's episodes.parquet (columns {table.column_names[:4]} …)"
        )
    policy = np.asarray(table.column("policy").to_pylist())
    out = {}
    for name in dict.fromkeys(policy.tolist()):
        rows = np.flatnonzero(policy == name)
        sub = table.take(rows)
        out[name] = {
            c: np.asarray(sub.column(c).to_pylist(), dtype=str)
            if c in _STRS
            else sub.column(c).to_numpy()
            for c in columns
        }
    return out
