"""The planner artifact format: a directory of safetensors weights and one JSON document.

A planner artifact is a directory holding three files:

- ``weights.safetensors``: the float32 network tensors (names as in
  :mod:`planner.training.model`), read with ``safetensors.numpy`` so loading never imports torch;
- ``planner.json``: format name and version, the kind (``gated`` or ``single``), the sha256 of
  the weights file and the tensor shapes, the kind's fields (input scaler, Yeo–Johnson
  parameters, the P head's kind, gate features and coefficients, τ), and ``metadata`` (name,
  data, training configuration, metrics);
- ``manifest.json`` (format version 3 on): the size and sha256 of both
  (:mod:`planner.io.checked`).

This module reads and writes that layout and knows nothing of the planner classes
(:func:`planner.inference.planners.load_planner` builds a planner from what it reads, checking
every field's type and range). Reading verifies both files against the manifest before parsing
either (an edited ``planner.json`` fails here, as does a truncated weights file), then checks
the format and version, that the tensors are exactly the ones listed, and that they are float32;
any failure is a ``ValueError`` saying what is wrong. Artifacts of versions 1 and 2 (written
before manifests) still load, with only their weights checksummed. No pickle anywhere.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from safetensors.numpy import load as st_load
from safetensors.numpy import save as st_save

from planner.io import (
    MANIFEST_FILE,
    atomic_directory,
    jsonable,
    parse_document,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
    verified_files,
    write_manifest,
)

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "READABLE_VERSIONS",
    "META_FILE",
    "WEIGHTS_FILE",
    "ArtifactContents",
    "artifact_directory",
    "read_planner_artifact",
    "write_planner_artifact",
]

FORMAT = "lc-planner/mlp-planner"
FORMAT_VERSION = 3
"""The version this code writes. Version 3 adds ``manifest.json``; version 2 records the P
head's kind (and a physics head's speed law) and the gate's features and method; version 1
artifacts, which had neither (their P head was linear or hidden, their gate the paper's
error-winner gate on [V_s, width]), still load: :data:`READABLE_VERSIONS`."""
READABLE_VERSIONS = (1, 2, 3)
WEIGHTS_FILE = "weights.safetensors"
META_FILE = "planner.json"


@dataclass(frozen=True)
class ArtifactContents:
    """What a planner artifact holds, checked but not yet interpreted.

    Attributes:
        path: the artifact directory.
        kind: ``"gated"`` or ``"single"``.
        tensors: name → float32 array, exactly the tensors ``planner.json`` lists.
        fields: the kind's fields of ``planner.json`` (``input_scaler``, ``yj_b`` …).
        metadata: the provenance record.
    """

    path: Path
    kind: str
    tensors: dict[str, np.ndarray]
    fields: dict[str, Any]
    metadata: dict[str, Any]


def write_planner_artifact(
    path: str | os.PathLike[str],
    kind: str,
    weights: Mapping[str, np.ndarray],
    fields: Mapping[str, Any],
    metadata: Mapping[str, Any],
    into_existing: bool = False,
) -> None:
    """Write an artifact of ``kind`` to directory ``path`` atomically (an earlier artifact at
    ``path`` survives a failure). ``fields`` are stored in the given order after the weights.
    With ``into_existing`` the files go straight into the existing directory ``path`` (a
    writer's own temporary directory, which it swaps in itself)."""
    tensors = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in weights.items()}
    blob = st_save(tensors)
    meta: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "weights": {
            "file": WEIGHTS_FILE,
            "sha256": sha256_hex(blob),
            "tensors": {k: list(v.shape) for k, v in sorted(tensors.items())},
        },
        **fields,
        "metadata": jsonable(dict(metadata)),
    }
    text = json.dumps(meta, indent=1, allow_nan=False) + "\n"

    def write(directory: Path) -> None:
        (directory / WEIGHTS_FILE).write_bytes(blob)
        (directory / META_FILE).write_text(text, encoding="utf-8")
        write_manifest(directory, (META_FILE, WEIGHTS_FILE))

    if into_existing:
        write(Path(path))
        return
    with atomic_directory(path, "planner") as tmp:
        write(tmp)


def artifact_directory(path: str | os.PathLike[str]) -> Path:
    """The directory of an artifact given as the directory itself or as its ``planner.json``."""
    p = Path(path)
    if p.is_file() and p.name == META_FILE:
        return p.parent
    if p.exists() and not p.is_dir():
        raise ValueError(f"{str(p)!r} is not a planner artifact directory")
    return p


def read_planner_artifact(path: str | os.PathLike[str]) -> ArtifactContents:
    """Read and check the planner artifact at ``path`` (a directory, or its ``planner.json``)."""
    p = artifact_directory(path)
    if not p.exists():
        raise ValueError(f"path: no planner artifact at {str(p)!r}")
    meta_path = p / META_FILE
    if not (meta_path.exists() or meta_path.is_symlink()):
        raise ValueError(f"{str(p)!r} is not a planner artifact: {META_FILE} is missing")
    files = verified_files(p, (META_FILE, WEIGHTS_FILE))
    if files is None:  # written before manifests (versions 1 and 2)
        meta = read_document(meta_path, FORMAT, READABLE_VERSIONS)
        if meta["format_version"] >= 3:
            raise ValueError(
                f"{str(p)!r}: {MANIFEST_FILE} is missing (a version-3 artifact has one)"
            )
    else:
        meta = parse_document(files[META_FILE], meta_path, FORMAT, READABLE_VERSIONS)
    with reading_artifact(meta_path):
        winfo = meta["weights"]
        if files is None or winfo["file"] != WEIGHTS_FILE:
            blob = read_listed_file(p, winfo, "weights")
        else:
            blob = files[WEIGHTS_FILE]
            if sha256_hex(blob) != winfo["sha256"]:
                raise ValueError(f"{p / WEIGHTS_FILE}: checksum mismatch with {META_FILE}")
        try:
            tensors = st_load(blob)
        except Exception as exc:  # safetensors raises its own error type
            raise ValueError(f"{p / winfo['file']}: unreadable safetensors data ({exc})") from None
        listed = {k: tuple(v) for k, v in winfo["tensors"].items()}
        found = {k: tuple(v.shape) for k, v in tensors.items()}
        if listed != found:
            raise ValueError(
                f"{p / winfo['file']}: tensors {found} do not match {META_FILE} ({listed})"
            )
        for name, t in tensors.items():
            if t.dtype != np.float32:
                raise ValueError(f"{p / winfo['file']}: tensor {name!r} is {t.dtype}, not float32")
            if not np.isfinite(t).all():
                raise ValueError(f"{p / winfo['file']}: tensor {name!r} holds NaN or inf")
        skip = {"format", "format_version", "kind", "weights", "metadata"}
        fields = {k: v for k, v in meta.items() if k not in skip}
        metadata = meta.get("metadata", {})
        if not isinstance(metadata, dict):
            raise ValueError(f"metadata must be an object, got {type(metadata).__name__}")
        return ArtifactContents(p, meta["kind"], tensors, fields, metadata)
