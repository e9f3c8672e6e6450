"""Reading artifact files that are checked before they are parsed.

An artifact (a planner or an SB3 agent) is a directory with one JSON document that names its
format and version and lists its payload files by name and sha256, and a manifest
(``manifest.json``) with the size and sha256 of every artifact file, the JSON document
included. :func:`verified_files` reads the files the manifest lists and returns their bytes
only after checking each (a bare name, a regular file and not a symbolic link, its size before
reading it, then its checksum), so nothing is parsed before it is verified whole;
:func:`parse_document` then parses and checks the JSON. :func:`read_listed_file` does the same
for one payload of an artifact written before manifests. All of them raise ``ValueError``
saying what is wrong, never a parser's traceback.

The checksums catch truncated, corrupted, edited or swapped files. They are not a signature:
whoever can write the directory can write matching checksums.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import stat
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "MANIFEST_FILE",
    "MAX_DOCUMENT_BYTES",
    "MAX_PAYLOAD_BYTES",
    "json_number",
    "json_numbers",
    "listed_path",
    "parse_document",
    "read_document",
    "read_listed_file",
    "reading_artifact",
    "sha256_hex",
    "short_repr",
    "verified_files",
    "write_manifest",
]

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = "lc-planner/manifest"
MANIFEST_VERSION = 1
MAX_DOCUMENT_BYTES = 4 * 2**20
"""Largest JSON document read (4 MiB; a shipped planner.json has ~60 kB)."""
_SHA256 = re.compile(r"[0-9a-f]{64}")


def sha256_hex(data: bytes) -> str:
    """Hex sha256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def _refuse_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                raise ValueError(f"key {k!r} appears twice")
            seen.add(k)
    return out


class UnsupportedFormatVersion(ValueError):
    """An artifact of a known format but of a version this code does not read; ``found`` is
    the version the file names (so a caller can tell an old layout from a broken file by type,
    not by the message)."""

    def __init__(self, message: str, found: object) -> None:
        super().__init__(message)
        self.found = found


def parse_document(
    data: bytes, where: Path, fmt: str, version: int | Collection[int]
) -> dict[str, Any]:
    """The JSON object in ``data`` (read from ``where``), checked to be of format ``fmt`` and
    of version ``version`` (or of one of several versions this code reads). Strict JSON: no
    NaN or Infinity, no key twice, any nesting depth refused with a ``ValueError``."""
    versions = (version,) if isinstance(version, int) else tuple(version)
    try:
        meta = json.loads(
            data.decode("utf-8"), parse_constant=_refuse_constant, object_pairs_hook=_unique_keys
        )
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{where}: corrupted or truncated JSON ({exc})") from None
    except RecursionError:  # json.loads recurses once per nesting level
        raise ValueError(f"{where}: JSON nested too deeply to be an artifact") from None
    except ValueError as exc:
        raise ValueError(f"{where}: not strict JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        raise ValueError(f"{where}: not a {fmt} artifact")
    found = meta.get("format_version")
    if isinstance(found, bool) or found not in versions:
        readable = " or ".join(str(v) for v in versions)
        raise UnsupportedFormatVersion(
            f"{where}: format version {found!r} is not supported (this code reads version "
            f"{readable})",
            found,
        )
    return meta


def read_document(path: Path, fmt: str, version: int | Collection[int]) -> dict[str, Any]:
    """:func:`parse_document` of the file at ``path`` (a regular file, not a link, of at most
    :data:`MAX_DOCUMENT_BYTES`)."""
    return parse_document(_read_regular(path, path.name, MAX_DOCUMENT_BYTES), path, fmt, version)


MAX_PAYLOAD_BYTES = 256 * 2**20
"""Largest payload file read (256 MiB; a shipped model's is under 0.3 MB): checked before
reading, so a listed file that is huge (or a device) is never read whole."""


def _bare_name(name: Any, role: str) -> str:
    # A payload must sit inside the artifact: a bare file name, never a path elsewhere.
    if not isinstance(name, str) or not name or Path(name).name != name or name in (".", ".."):
        raise ValueError(f"{role} file must be a bare file name, got {name!r}")
    return name


def _regular(path: Path, role: str) -> os.stat_result:
    """``path``'s stat after checking it is a regular file and not a symbolic link."""
    if path.is_symlink():
        raise ValueError(
            f"{path}: the {role} file is a symbolic link; artifacts hold regular files"
        )
    if not path.exists():
        raise ValueError(f"{str(path.parent)!r}: {role} file {path.name!r} is missing")
    if not path.is_file():
        raise ValueError(f"{path}: the {role} file is not a regular file")
    return path.stat()


def _read_regular(path: Path, role: str, max_bytes: int, size: int | None = None) -> bytes:
    """The bytes of the regular file ``path``, its size checked (``size`` if given, at most
    ``max_bytes``) before reading; read without following a link swapped in meanwhile."""
    st = _regular(path, role)
    if size is not None and st.st_size != size:
        raise ValueError(f"{path}: {st.st_size} bytes, but the artifact lists {size}")
    if st.st_size > max_bytes:
        raise ValueError(
            f"{path}: {st.st_size} bytes, more than the {max_bytes} a {role} file may have"
        )
    # No link followed, and no blocking on a FIFO swapped in since the check: the open file
    # itself must be the regular file checked.
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ValueError(f"{path}: the {role} file is not a regular file")
    with os.fdopen(fd, "rb") as fh:
        data = fh.read(max_bytes + 1)
    if len(data) != st.st_size:
        raise ValueError(f"{path}: changed while it was read")
    return data


def listed_path(directory: Path, entry: Mapping[str, Any], role: str) -> Path:
    """The payload file ``entry["file"]`` of ``directory``: a bare name of a regular file that
    is present on disk and is not a symbolic link (which could point anywhere)."""
    path = directory / _bare_name(entry["file"], role)
    _regular(path, role)
    return path


def read_listed_file(
    directory: Path, entry: Mapping[str, Any], role: str, max_bytes: int = MAX_PAYLOAD_BYTES
) -> bytes:
    """The bytes of the payload file of ``entry`` (``{"file": name, "sha256": hex}``, and
    ``"size"`` in bytes where the artifact lists it), after :func:`listed_path`, a size check
    (the listed size, and at most ``max_bytes``) before reading, and a checksum comparison."""
    path = listed_path(directory, entry, role)
    listed = entry.get("size")
    if listed is not None and (isinstance(listed, bool) or not isinstance(listed, int)):
        raise ValueError(f"{role} size must be an integer number of bytes, got {listed!r}")
    data = _read_regular(path, role, max_bytes, listed)
    if sha256_hex(data) != entry["sha256"]:
        raise ValueError(
            f"{path}: checksum mismatch (the {role} file is truncated, corrupted or from another "
            "artifact)"
        )
    return data


def write_manifest(directory: Path, names: Collection[str]) -> None:
    """Write ``manifest.json`` in ``directory``: the size and sha256 of each file in ``names``
    (the artifact's files, its JSON document included)."""
    files = {}
    for name in sorted(names):
        data = (directory / _bare_name(name, "artifact")).read_bytes()
        files[name] = {"size": len(data), "sha256": sha256_hex(data)}
    doc = {"format": MANIFEST_FORMAT, "format_version": MANIFEST_VERSION, "files": files}
    (directory / MANIFEST_FILE).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


def verified_files(
    directory: Path, required: Collection[str], max_bytes: Mapping[str, int] | None = None
) -> dict[str, bytes] | None:
    """The bytes of every file that ``directory``'s manifest lists, each verified (bare name,
    regular file, size before reading, sha256) before the caller parses any; None when the
    directory has no manifest (an artifact written before manifests). ``required`` names files
    the manifest must list; ``max_bytes`` caps a file's size (default :data:`MAX_PAYLOAD_BYTES`,
    :data:`MAX_DOCUMENT_BYTES` for ``.json`` files)."""
    path = directory / MANIFEST_FILE
    if not (path.exists() or path.is_symlink()):
        return None
    doc = parse_document(_read_regular(path, "manifest", 2**20), path, MANIFEST_FORMAT,
                         MANIFEST_VERSION)  # fmt: skip
    files = doc.get("files")
    if not isinstance(files, dict) or not files or len(files) > 64:
        raise ValueError(f"{path}: files must be an object listing 1 to 64 files")
    missing = sorted(set(required) - set(files))
    if missing:
        raise ValueError(f"{path}: does not list {missing}")
    caps = dict(max_bytes or {})
    out = {}
    for name, entry in files.items():
        _bare_name(name, "manifest")
        if not (isinstance(entry, dict) and set(entry) == {"size", "sha256"}
                and isinstance(entry["size"], int) and not isinstance(entry["size"], bool)
                and entry["size"] >= 0 and isinstance(entry["sha256"], str)
                and _SHA256.fullmatch(entry["sha256"])):  # fmt: skip
            raise ValueError(
                f"{path}: entry {name!r} must be {{size: bytes, sha256: hex}}, got {entry!r}"
            )
        cap = caps.get(name, MAX_DOCUMENT_BYTES if name.endswith(".json") else MAX_PAYLOAD_BYTES)
        out[name] = read_listed_file(directory, {"file": name, **entry}, name, cap)
    return out


def short_repr(value: Any) -> str:
    """``repr(value)``, cut to 80 characters for an error message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def json_number(name: str, value: Any, *, positive: bool = False) -> float:
    """``value`` from an artifact's JSON as a finite float: a JSON number (not a string or a
    boolean), > 0 when ``positive``; a ``ValueError`` names ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {short_repr(value)}")
    try:
        x = float(value)
    except OverflowError:  # an integer of hundreds of digits
        x = math.inf
    if not math.isfinite(x) or (positive and not x > 0):
        raise ValueError(
            f"{name} must be a finite number{' > 0' if positive else ''}, got {short_repr(value)}"
        )
    return x


def json_numbers(
    name: str, value: Any, size: int | None = None, *, positive: bool = False
) -> list[float]:
    """A list of :func:`json_number` of length ``size`` (any length if None)."""
    if not isinstance(value, list) or (size is not None and len(value) != size):
        want = f"a list of {size} numbers" if size is not None else "a list of numbers"
        raise ValueError(f"{name} must be {want}, got {short_repr(value)}")
    return [json_number(f"{name}[{i}]", v, positive=positive) for i, v in enumerate(value)]


@contextlib.contextmanager
def reading_artifact(meta_path: Path) -> Iterator[None]:
    """Report what goes wrong while interpreting an artifact as one ``ValueError``.

    A missing key or a value of the wrong type (``KeyError``, ``TypeError``, ``AttributeError``)
    becomes "malformed artifact" naming ``meta_path``; any other ``ValueError`` gets the artifact
    directory in front unless it names it already.
    """
    directory = str(meta_path.parent)
    try:
        yield
    except (KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{meta_path}: malformed artifact ({type(exc).__name__}: {exc})") from None
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if directory in msg else f"{directory!r}: {msg}") from None
