"""Atomic, exclusive, owned output: a result appears complete or not at all, an earlier result
survives a failure, two runs never write one path at once, and nothing a user put there is lost.

- **Atomic.** A file is written to a temporary file beside it and renamed over it; a directory
  is built in a temporary directory beside it and swapped in with one ``renameat2(...,
  RENAME_EXCHANGE)`` (Linux): the path holds the old result or the new one at every instant,
  never neither. Where the exchange is not available the old result is renamed aside first, and
  the next run puts it back if a kill fell between the two renames.
- **Exclusive.** :func:`claim_output` (called by every command before its work starts) and the
  writers take an exclusive ``flock`` on a lock file named after the output's absolute path, in
  a per-user directory under the system's temporary directory; a second run into the same path
  fails at once with one line naming the process that holds it. The lock dies with its process,
  so a killed run never leaves it held.
- **Owned.** Every directory written here holds :data:`OUTPUT_MARKER`, a small JSON record of
  the writer (``"benchmark"``, ``"planner"``, ``"agent"``, …) and of every file it wrote. A
  directory is replaced only by the same writer, and only when it holds no file the record
  does not list (a file the user added is never deleted). A marker of an earlier version (an
  empty file) records neither; such a directory is replaced as before.
- **Clean.** Temporary files and directories are named ``.<name>.lc-tmp-<pid>-<random>``; the
  next run into the same path (holding its lock) removes those whose process is gone.
- **Checked first.** :func:`check_output_path` refuses, before any work and without creating
  anything: an empty path, a symbolic link (dangling or not), a device, FIFO or socket, a name
  too long for the temporary names beside it, a directory that is the working directory or
  holds it, a parent that is a file or not writable, and a directory of another writer or with
  files it did not write.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import hashlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "MAX_NAME_BYTES",
    "OUTPUT_MARKER",
    "atomic_directory",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "claim_output",
    "claimed_output",
    "release_output",
]

OUTPUT_MARKER = ".lc-planner-output"
"""JSON record in every directory :func:`atomic_directory` writes (module notes)."""
MARKER_FORMAT = "lc-planner/output"
MAX_NAME_BYTES = 200
"""Longest output file or directory name (bytes): the temporary names beside it add up to ~40
characters, and a file system allows 255."""
_TMP_TAG = ".lc-tmp-"
_OLD_TAG = ".lc-old-"


# ----------------------------------------------------------------------------- checking


def _marker(directory: Path) -> dict | None:
    """The marker of ``directory`` (None if absent); an empty legacy marker is ``{}``."""
    path = directory / OUTPUT_MARKER
    if not path.is_file() or path.is_symlink():
        return None
    text = path.read_text(encoding="utf-8", errors="replace")[:1_000_000]
    if not text.strip():
        return {}
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        return None
    ok = (isinstance(doc, dict) and doc.get("format") == MARKER_FORMAT
          and isinstance(doc.get("writer"), str) and isinstance(doc.get("files"), list))  # fmt: skip
    return doc if ok else None


def _files_of(directory: Path) -> list[str]:
    """Relative paths of the files under ``directory`` (links count as files), sorted."""
    out = []
    for root, dirs, files in os.walk(directory):
        rel = Path(root).relative_to(directory)
        out += [str(rel / f) if str(rel) != "." else f for f in files]
        out += [
            str(rel / d) if str(rel) != "." else d for d in dirs if (Path(root) / d).is_symlink()
        ]
    return sorted(f for f in out if f != OUTPUT_MARKER)


def _check_name(where: str, target: Path) -> None:
    name = os.path.basename(os.path.abspath(target))  # "." and ".." name their directories
    if len(os.fsencode(name)) > MAX_NAME_BYTES:
        raise ValueError(f"{where}: the name is longer than {MAX_NAME_BYTES} bytes")
    if len(os.fsencode(os.path.abspath(target))) > 3800:  # PATH_MAX is 4096 on Linux
        raise ValueError(f"{where}: the path is longer than 3800 bytes")


def check_output_path(
    name: str, path: str | os.PathLike[str], kind: str = "file", writer: str | None = None
) -> Path:
    """Check, before any work is done and without creating anything, that ``path`` can receive
    an output of ``kind`` (``"file"`` or ``"dir"``) written by ``writer`` (module notes).
    Raises ``ValueError`` naming ``name``; returns the path."""
    if kind not in ("file", "dir"):
        raise ValueError(f"kind must be 'file' or 'dir', got {kind!r}")
    if path is None or str(path) == "":
        raise ValueError(f"{name}: an output path is needed, got {path!r}")
    target = Path(path)
    where = f"{name} {str(target)!r}"
    _check_name(where, target)
    if target.is_symlink():
        raise ValueError(f"{where} is a symbolic link; give the path it should be written to")
    if target.exists():
        mode = target.stat().st_mode
        if kind == "file":
            if stat.S_ISDIR(mode):
                raise ValueError(f"{where} is a directory; give a file name")
            if not stat.S_ISREG(mode):
                raise ValueError(f"{where} is a device, FIFO or socket, not a regular file")
        else:
            _check_directory(where, target, writer)
    ancestor = target.parent
    while not (ancestor.exists() or ancestor.is_symlink()):
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        what = "a file" if ancestor.is_file() else "a link or special file"
        raise ValueError(f"{where}: {str(ancestor)!r} is {what}, not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{where}: directory {str(ancestor)!r} is not writable")
    return target


def _check_directory(where: str, target: Path, writer: str | None) -> None:
    if not target.is_dir():
        raise ValueError(f"{where} exists and is not a directory")
    resolved, cwd = target.resolve(), Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise ValueError(f"{where} is the working directory or contains it; choose a new directory")
    if not any(target.iterdir()):
        return
    marker = _marker(target)
    if marker is None:
        raise ValueError(
            f"{where} exists and holds files lc-planner did not write; choose a new or empty "
            "directory"
        )
    if not marker:  # an empty marker of an earlier version: writer and files unknown
        return
    if writer is not None and marker["writer"] != writer:
        raise ValueError(
            f"{where} holds a {marker['writer']} output; a {writer} output does not replace it "
            "(choose another directory)"
        )
    extra = sorted(set(_files_of(target)) - {str(f) for f in marker["files"]})
    if extra:
        shown = ", ".join(extra[:5]) + (f" and {len(extra) - 5} more" if len(extra) > 5 else "")
        raise ValueError(
            f"{where} holds files lc-planner did not write ({shown}); move them or choose "
            "another directory"
        )


# ----------------------------------------------------------------------------- locking

_HELD: dict[str, tuple[int, Path, int]] = {}  # absolute target → (fd, lock path, depth)


def _lock_path(target: Path) -> Path:
    key = hashlib.sha256(os.fsencode(os.path.realpath(target))).hexdigest()[:32]
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"lc-planner-locks-{uid}" / key


def _acquire(name: str, target: Path) -> None:
    key = os.path.realpath(target)
    if key in _HELD:
        fd, lock, depth = _HELD[key]
        _HELD[key] = (fd, lock, depth + 1)
        return
    try:
        import fcntl
    except ImportError:  # not POSIX: no exclusion (docs/architecture.md)
        _HELD[key] = (-1, Path(), 1)
        return
    lock = _lock_path(target)
    lock.parent.mkdir(mode=0o700, exist_ok=True)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ValueError(
                f"{name} {str(target)!r} is being written by another lc-planner run (pid "
                f"{holder}); wait for it to finish or choose another path"
            ) from None
        try:  # the holder before us may have unlinked the file we opened: retry on a fresh one
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())
    _HELD[key] = (fd, lock, 1)


def _release(target: Path) -> None:
    key = os.path.realpath(target)
    fd, lock, depth = _HELD[key]
    if depth > 1:
        _HELD[key] = (fd, lock, depth - 1)
        return
    del _HELD[key]
    if fd >= 0:
        with contextlib.suppress(OSError):
            os.unlink(lock)  # while still holding it: a waiter then retries on a new file
        os.close(fd)


def claim_output(
    name: str, path: str | os.PathLike[str], kind: str = "dir", writer: str | None = None
) -> Path:
    """:func:`check_output_path`, then hold ``path``'s lock until :func:`release_output` (or
    the end of the process): a command calls it before its work, so that a second run into
    the same path fails at once rather than after minutes of work. The writers take the same
    lock again (it is re-entrant within a process)."""
    target = check_output_path(name, path, kind, writer)
    _acquire(name, target)
    return target


@contextlib.contextmanager
def claimed_output(
    name: str, path: str | os.PathLike[str], kind: str = "dir", writer: str | None = None
) -> Iterator[Path]:
    """:func:`claim_output` for the duration of a block (library functions that do long work
    before writing: the lock is released when they return)."""
    target = claim_output(name, path, kind, writer)
    try:
        yield target
    finally:
        release_output(target)


def release_output(path: str | os.PathLike[str]) -> None:
    """Release a lock taken by :func:`claim_output` (a no-op if none is held)."""
    if os.path.realpath(Path(path)) in _HELD:
        _release(Path(path))


@contextlib.contextmanager
def _locked(name: str, target: Path) -> Iterator[None]:
    _acquire(name, target)
    try:
        yield
    finally:
        _release(target)


# ----------------------------------------------------------------------------- replacing

_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2
_AT_FDCWD = -100


def _renameat2_function():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        f = libc.renameat2
    except (OSError, AttributeError):
        return None
    f.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    return f


_RENAMEAT2 = _renameat2_function()


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``; False where the call or the flag is not supported."""
    if _RENAMEAT2 is None:
        return False
    if _RENAMEAT2(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


def _swap_in(tmp: Path, target: Path) -> Path | None:
    """Put directory ``tmp`` at ``target``; returns the old result's new path (to delete)."""
    if not target.exists():
        if _renameat2(tmp, target, _RENAME_NOREPLACE):
            return None
        if not target.exists():
            os.rename(tmp, target)
            return None
    if _renameat2(tmp, target, _RENAME_EXCHANGE):
        return tmp  # now holds the old result
    # No exchange here: old aside, new in; a kill between the two is undone by the next run.
    old = target.parent / f".{target.name}{_OLD_TAG}{os.getpid()}-{os.urandom(4).hex()}"
    os.rename(target, old)
    os.rename(tmp, target)
    return old


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _remove_stale(target: Path) -> None:
    """Remove the temporaries of killed runs into ``target`` (their process is gone), and put
    back an old result that a kill left aside (``target`` absent). Called with the lock held."""
    parent = target.parent
    if not parent.is_dir():
        return
    prefixes = (f".{target.name}{_TMP_TAG}", f".{target.name}{_OLD_TAG}")
    for entry in parent.iterdir():
        tag = next((p for p in prefixes if entry.name.startswith(p)), None)
        if tag is None or entry.is_symlink():
            continue
        pid = entry.name[len(tag) :].split("-", 1)[0]
        if not pid.isdigit() or _pid_alive(int(pid)):
            continue
        if tag.endswith(_OLD_TAG) and not target.exists() and _marker(entry) is not None:
            with contextlib.suppress(OSError):
                os.rename(entry, target)  # the previous result, back where it was
                continue
        if entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                entry.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _make_parents(directory: Path) -> list[Path]:
    """Create ``directory`` and its missing parents; returns those created, deepest last."""
    missing = []
    d = directory
    while not d.exists():
        missing.append(d)
        d = d.parent
    directory.mkdir(parents=True, exist_ok=True)
    return missing[::-1]


def _remove_parents(created: list[Path]) -> None:
    for d in reversed(created):
        with contextlib.suppress(OSError):
            d.rmdir()  # only if still empty


def _tmp_prefix(target: Path) -> str:
    return f".{target.name}{_TMP_TAG}{os.getpid()}-"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds.

    Use for writers that want a filename (``savefig``, ``to_csv``). The temporary file keeps the
    target's suffix so that format detection by extension still works. An ``OSError`` names
    ``path``, not the temporary file. Parent directories this call created are removed again if
    the block fails.
    """
    target = check_output_path("output file", path, "file")
    with _locked("output file", target):
        _remove_stale(target)
        created = _make_parents(target.parent)
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=target.suffix,
                                   dir=target.parent)  # fmt: skip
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
            check_output_path("output file", target, "file")  # unchanged while we worked
            os.replace(tmp_path, target)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp_path.unlink()
            _remove_parents(created)
            raise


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
def atomic_directory(path: str | os.PathLike[str], writer: str = "output") -> Iterator[Path]:
    """Yield a fresh temporary directory that replaces ``path`` only if the block succeeds.

    ``writer`` names what writes it (``"benchmark"``, ``"planner"`` …): it is recorded in the
    directory's marker with the files written, and an existing directory is replaced only by
    the same writer and only if it holds nothing else (module notes). An existing directory at
    ``path`` is swapped out only once the new one is complete, so a failed run leaves it intact.
    """
    target = check_output_path("output directory", path, "dir", writer)
    with _locked("output directory", target):
        _remove_stale(target)
        created = _make_parents(target.parent)
        tmp = Path(tempfile.mkdtemp(prefix=_tmp_prefix(target), dir=target.parent))
        try:
            yield tmp
            marker = {"format": MARKER_FORMAT, "format_version": 1, "writer": writer,
                      "files": _files_of(tmp)}  # fmt: skip
            (tmp / OUTPUT_MARKER).write_text(json.dumps(marker, indent=1) + "\n", "utf-8")
            # mkdtemp creates 0700 directories; give the result a plain mkdir()'s permissions.
            os.chmod(tmp, 0o777 & ~_umask())
            check_output_path("output directory", target, "dir", writer)  # still ours to replace
            old = _swap_in(tmp, target)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            _remove_parents(created)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
