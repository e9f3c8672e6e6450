"""Files in and out: atomic output, JSON, and artifact files checked before they are parsed.

Everything here is standard library and numpy, so plan-time code may use it.
"""

from __future__ import annotations

from planner.io.atomic import (
    OUTPUT_MARKER,
    atomic_directory,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    check_output_path,
)
from planner.io.checked import (
    listed_path,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
)
from planner.io.jsonable import dumps, jsonable, write_json

__all__ = [
    "OUTPUT_MARKER",
    "atomic_directory",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "dumps",
    "jsonable",
    "listed_path",
    "read_document",
    "read_listed_file",
    "reading_artifact",
    "sha256_hex",
    "write_json",
]
