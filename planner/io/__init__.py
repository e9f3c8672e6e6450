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
    check_distinct_outputs,
    check_output_path,
    claim_output,
    claimed_output,
    release_output,
)
from planner.io.checked import (
    MANIFEST_FILE,
    UnsupportedFormatVersion,
    json_number,
    json_numbers,
    listed_path,
    parse_document,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
    short_repr,
    verified_files,
    write_manifest,
)
from planner.io.jsonable import dumps, jsonable, write_json

__all__ = [
    "MANIFEST_FILE",
    "OUTPUT_MARKER",
    "UnsupportedFormatVersion",
    "atomic_directory",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_distinct_outputs",
    "check_output_path",
    "claim_output",
    "claimed_output",
    "release_output",
    "dumps",
    "json_number",
    "json_numbers",
    "jsonable",
    "listed_path",
    "parse_document",
    "read_document",
    "read_listed_file",
    "reading_artifact",
    "sha256_hex",
    "short_repr",
    "verified_files",
    "write_json",
    "write_manifest",
]
