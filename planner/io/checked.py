"""Reading artifact files that are checked before they are parsed.

An artifact (a planner or an SB3 agent) is a directory with one JSON document that names its
format and version and lists its payload files by name and sha256. :func:`read_document` parses
and checks that JSON; :func:`read_listed_file` returns a payload's bytes only after checking
that the name stays inside the directory, that the file exists, and that its checksum matches.
Both raise ``ValueError`` saying what is wrong, never a parser's traceback.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_PAYLOAD_BYTES",
    "sha256_hex",
    "read_document",
    "listed_path",
    "read_listed_file",
    "reading_artifact",
]


def sha256_hex(data: bytes) -> str:
    """Hex sha256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def read_document(path: Path, fmt: str, version: int | Collection[int]) -> dict[str, Any]:
    """The JSON object at ``path``, checked to be of format ``fmt`` and of version ``version``
    (or of one of several versions this code reads)."""
    versions = (version,) if isinstance(version, int) else tuple(version)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: corrupted or truncated JSON ({exc})") from None
    except RecursionError:  # json.loads recurses once per nesting level
        raise ValueError(f"{path}: JSON nested too deeply to be an artifact") from None
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        raise ValueError(f"{path}: not a {fmt} artifact")
    found = meta.get("format_version")
    if isinstance(found, bool) or found not in versions:
        readable = " or ".join(str(v) for v in versions)
        raise ValueError(
            f"{path}: format version {found!r} is not supported (this code reads version "
            f"{readable})"
        )
    return meta


MAX_PAYLOAD_BYTES = 256 * 2**20
"""Largest payload file read (256 MiB; a shipped model's is under 0.3 MB): checked before
reading, so a listed file that is huge (or a device) is never read whole."""


def listed_path(directory: Path, entry: Mapping[str, Any], role: str) -> Path:
    """The payload file ``entry["file"]`` of ``directory``: a bare name of a regular file that
    is present on disk and is not a symbolic link (which could point anywhere)."""
    name = entry["file"]
    # The payload must sit inside the artifact: a bare file name, never a path elsewhere.
    if not isinstance(name, str) or not name or Path(name).name != name or name in (".", ".."):
        raise ValueError(f"{role} file must be a bare file name, got {name!r}")
    path = directory / name
    if path.is_symlink():
        raise ValueError(
            f"{path}: the {role} file is a symbolic link; artifacts hold regular files"
        )
    if not path.exists():
        raise ValueError(f"{str(directory)!r}: {role} file {name!r} is missing")
    if not path.is_file():
        raise ValueError(f"{path}: the {role} file is not a regular file")
    return path


def read_listed_file(
    directory: Path, entry: Mapping[str, Any], role: str, max_bytes: int = MAX_PAYLOAD_BYTES
) -> bytes:
    """The bytes of the payload file of ``entry`` (``{"file": name, "sha256": hex}``, and
    ``"size"`` in bytes where the artifact lists it), after :func:`listed_path`, a size check
    (the listed size, and at most ``max_bytes``) before reading, and a checksum comparison."""
    path = listed_path(directory, entry, role)
    size = path.stat().st_size
    listed = entry.get("size")
    if listed is not None and (isinstance(listed, bool) or not isinstance(listed, int)):
        raise ValueError(f"{role} size must be an integer number of bytes, got {listed!r}")
    if listed is not None and size != listed:
        raise ValueError(f"{path}: {size} bytes, but the artifact lists {listed}")
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes, more than the {max_bytes} a {role} file may have")
    data = path.read_bytes()
    if len(data) != size or sha256_hex(data) != entry["sha256"]:
        raise ValueError(
            f"{path}: checksum mismatch (the {role} file is truncated, corrupted or from another "
            "artifact)"
        )
    return data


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
