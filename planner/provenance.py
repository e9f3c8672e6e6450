"""Where a result or an artifact came from: the command, seeds, thread settings, library
versions and machine that produced it, recorded beside it so that a reader can tell whether a
rerun under the same conditions should match bit for bit (docs/planner.md#reproducibility).
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from typing import Any

LIBRARIES = ("numpy", "scipy", "torch", "scikit-learn", "gymnasium", "highway-env",
             "stable-baselines3", "safetensors", "matplotlib", "lc-planner")  # fmt: skip
"""The distributions whose version a recorded result names."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def versions(extra: tuple[str, ...] = ()) -> dict[str, str | None]:
    """The installed version of Python and of every library in ``LIBRARIES + extra``
    (``None``: not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in (*LIBRARIES, *extra):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, Any]:
    """Cores, CPU model and platform of this machine."""
    return {"cores": os.cpu_count(), "cpu_model": cpu_model(), "platform": platform.platform()}


def threads(torch_threads: int | None) -> dict[str, Any]:
    """The thread settings a computation ran with: torch's intra-op threads and the BLAS
    environment variables (``None``: unset)."""
    return {"torch": torch_threads, **{k: os.environ.get(k) for k in THREAD_VARIABLES}}


def provenance(command: str, seeds: dict[str, int], torch_threads: int | None) -> dict[str, Any]:
    """The record stored in an artifact's metadata under ``provenance``.

    Args:
        command: the command line that produced it, as a user types it.
        seeds: every seed it used, by name.
        torch_threads: torch intra-op threads during training.
    """
    return {
        "command": command,
        "seeds": dict(seeds),
        "threads": threads(torch_threads),
        "versions": versions(),
        "machine": machine(),
    }
