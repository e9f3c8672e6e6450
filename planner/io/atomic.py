"""Atomic output: a file appears complete or not at all, and an earlier result survives a failure."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "OUTPUT_MARKER",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_path",
    "atomic_directory",
    "check_output_path",
]

OUTPUT_MARKER = ".lc-planner-output"
"""Empty file in every directory :func:`atomic_directory` writes: only such a directory (or an
empty one) may be replaced, so an ``--out`` pointing at a user's own folder never deletes it."""


def check_output_path(name: str, path: str | os.PathLike[str], kind: str = "file") -> Path:
    """Check, before any work is done, that ``path`` can receive an output of ``kind``.

    ``kind`` is ``"file"`` or ``"dir"``. Raises ``ValueError`` naming ``name`` when the path is
    empty, is of the wrong kind, lies under a file, is not writable, or (for a directory) exists
    with content this package did not write, or is the working directory or one of its parents.
    Returns the path.
    """
    if kind not in ("file", "dir"):
        raise ValueError(f"kind must be 'file' or 'dir', got {kind!r}")
    if path is None or str(path) == "":
        raise ValueError(f"{name}: an output path is needed, got {path!r}")
    target = Path(path)
    where = f"{name} {str(target)!r}"
    if target.exists():
        if kind == "file" and target.is_dir():
            raise ValueError(f"{where} is a directory; give a file name")
        if kind == "dir":
            if not target.is_dir():
                raise ValueError(f"{where} exists and is not a directory")
            resolved = target.resolve()
            cwd = Path.cwd().resolve()
            if resolved == cwd or resolved in cwd.parents:
                raise ValueError(
                    f"{where} is the working directory or contains it; choose a new directory"
                )
            if any(target.iterdir()) and not (target / OUTPUT_MARKER).exists():
                raise ValueError(
                    f"{where} exists and holds files lc-planner did not write; "
                    "choose a new or empty directory"
                )
    ancestor = target.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{where}: {str(ancestor)!r} is a file, not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{where}: directory {str(ancestor)!r} is not writable")
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds.

    Use for writers that want a filename (``savefig``, ``to_csv``). The temporary file keeps the
    target's suffix so that format detection by extension still works. An ``OSError`` names
    ``path``, not the temporary file.
    """
    target = check_output_path("output file", path, "file")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        try:
            yield tmp_path
        except OSError as exc:
            if exc.filename is not None and Path(exc.filename) == tmp_path:
                raise OSError(exc.errno, exc.strerror, str(target)) from exc
            raise
        # mkstemp creates 0600 files; give the result the permissions a plain open() would.
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a fresh temporary directory that replaces ``path`` only if the block succeeds.

    An existing directory at ``path`` is kept until the new one is complete, then swapped out,
    so a failed run leaves the earlier result intact. Only an empty directory or one written by
    this function (it holds :data:`OUTPUT_MARKER`) is ever replaced; see
    :func:`check_output_path`.
    """
    target = check_output_path("output directory", path, "dir")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        yield tmp
        (tmp / OUTPUT_MARKER).touch()
        # mkdtemp creates 0700 directories; give the result a plain mkdir()'s permissions.
        os.chmod(tmp, 0o777 & ~_umask())
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    backup = None
    if target.exists():
        backup = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
        backup.rmdir()
        os.replace(target, backup)
    os.replace(tmp, target)
    if backup is not None:
        shutil.rmtree(backup, ignore_errors=True)
