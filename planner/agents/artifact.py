"""The agent artifact: an SB3 ``model.zip`` beside a checked ``agent.json``.

An agent artifact is a directory with ``model.zip`` (SB3's own format, saved without replay
buffer) and ``agent.json``: format name and version, the algorithm, profile, sha256 of the zip,
the training arguments, the learning curve and the measured yardstick figures.
:func:`load_agent` checks the format, version and checksum (:mod:`planner.io.checked`, the same
checks as planner artifacts) before SB3 reads the zip.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from planner.agents.policy import algorithm_class
from planner.io import (
    atomic_directory,
    dumps,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
)

__all__ = [
    "AGENT_FORMAT",
    "AGENT_FORMAT_VERSION",
    "META_FILE",
    "MODEL_FILE",
    "agent_metadata",
    "load_agent",
    "save_agent",
]

AGENT_FORMAT = "lc-planner/sb3-agent"
AGENT_FORMAT_VERSION = 1
MODEL_FILE = "model.zip"
META_FILE = "agent.json"


def save_agent(model: Any, path: str | os.PathLike[str], metadata: dict[str, Any]) -> None:
    """Write ``model`` (without replay buffer) and its metadata to directory ``path`` atomically.

    ``metadata`` must hold ``algo`` and ``profile``; it is stored under ``agent.json``.
    """
    for key in ("algo", "profile"):
        if key not in metadata:
            raise ValueError(f"metadata lacks {key!r}")
    algorithm_class(metadata["algo"])
    with atomic_directory(path) as tmp:
        zip_path = tmp / MODEL_FILE
        model.save(zip_path)  # SB3 never includes the replay buffer in save()
        meta = {
            "format": AGENT_FORMAT,
            "format_version": AGENT_FORMAT_VERSION,
            "algo": metadata["algo"],
            "profile": metadata["profile"],
            "model": {"file": MODEL_FILE, "sha256": sha256_hex(zip_path.read_bytes())},
            "metadata": metadata,
        }
        (tmp / META_FILE).write_text(dumps(meta), encoding="utf-8")


def _agent_dir(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_file() and p.name in (META_FILE, MODEL_FILE):
        p = p.parent
    if not p.exists():
        raise ValueError(f"path: no agent artifact at {str(p)!r}")
    if not (p / META_FILE).is_file():
        raise ValueError(f"{str(p)!r} is not an agent artifact: {META_FILE} is missing")
    return p


def agent_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The checked ``agent.json`` of the artifact at ``path`` (a directory or a file in it),
    with ``path`` added: the model file is present and its checksum matches."""
    p = _agent_dir(path)
    meta_path = p / META_FILE
    meta = read_document(meta_path, AGENT_FORMAT, AGENT_FORMAT_VERSION)
    with reading_artifact(meta_path):
        algorithm_class(meta["algo"])
        read_listed_file(p, meta["model"], "model")
    meta["path"] = str(p)
    return meta


def load_agent(path: str | os.PathLike[str]) -> Any:
    """Load the SB3 model of the agent artifact at ``path`` (on CPU), after checking it.

    The result is a Stable-Baselines3 model (``SAC``, ``TD3`` or ``PPO``, see
    :mod:`planner.agents.policy`) whose ``predict(observation, state=None, episode_start=None,
    deterministic=True)`` takes raw ``LaneChange-v0`` observations, with ``plan`` and
    ``plan_batch`` like a planner.
    """
    meta = agent_metadata(path)
    cls = algorithm_class(meta["algo"])
    zip_path = Path(meta["path"]) / meta["model"]["file"]
    try:
        model = cls.load(zip_path, device="cpu")
    except Exception as exc:  # SB3 raises many kinds for a model that does not fit its class
        raise ValueError(
            f"{zip_path}: cannot be loaded as a {meta['algo']} model ({type(exc).__name__}: {exc})"
        ) from None
    model.lc_name = str((meta.get("metadata") or {}).get("name") or Path(meta["path"]).name)
    return model
