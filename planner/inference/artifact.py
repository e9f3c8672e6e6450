"""The planner artifact format: a directory of safetensors weights and one JSON document.

A planner artifact is a directory holding two files:

- ``weights.safetensors``: the float32 network tensors (names as in
  :mod:`planner.training.model`), read with ``safetensors.numpy`` so loading never imports torch;
- ``planner.json``: format name and version, the kind (``gated`` or ``single``), the sha256 of
  the weights file and the tensor shapes, the kind's fields (input scaler, Yeo–Johnson
  parameters, the P head's kind, gate features and coefficients, τ), and ``metadata`` (name,
  data, training configuration, metrics).

This module reads and writes that layout and knows nothing of the planner classes
(:func:`planner.inference.planners.load_planner` builds a planner from what it reads). Reading
checks the format and version, the checksum (a truncated or corrupted weights file fails here)
and that the tensors are the ones listed; any failure is a ``ValueError`` saying what is wrong.
No pickle anywhere.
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
    atomic_directory,
    jsonable,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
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
FORMAT_VERSION = 2
"""The version this code writes. Version 2 records the P head's kind (and a physics head's
speed law) and the gate's features and method; version 1 artifacts, which had neither (their
P head was linear or hidden, their gate the paper's error-winner gate on [V_s, width]), still
load: :data:`READABLE_VERSIONS`."""
READABLE_VERSIONS = (1, 2)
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
) -> None:
    """Write an artifact of ``kind`` to directory ``path`` atomically (an earlier artifact at
    ``path`` survives a failure). ``fields`` are stored in the given order after the weights."""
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
    with atomic_directory(path) as tmp:
        (tmp / WEIGHTS_FILE).write_bytes(blob)
        (tmp / META_FILE).write_text(text, encoding="utf-8")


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
    if not meta_path.is_file():
        raise ValueError(f"{str(p)!r} is not a planner artifact: {META_FILE} is missing")
    meta = read_document(meta_path, FORMAT, READABLE_VERSIONS)
    with reading_artifact(meta_path):
        winfo = meta["weights"]
        blob = read_listed_file(p, winfo, "weights")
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
        skip = {"format", "format_version", "kind", "weights", "metadata"}
        fields = {k: v for k, v in meta.items() if k not in skip}
        return ArtifactContents(p, meta["kind"], tensors, fields, meta.get("metadata", {}))
