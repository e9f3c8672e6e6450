"""Connecting to a Ray cluster, or starting one, for ``--ray`` (the study's shards and the
agent sweeps); the ray extra."""

from __future__ import annotations

import importlib.util
import logging
import os
import sys
from typing import Any

__all__ = ["RAY_INSTALL_HINT", "start_ray"]

RAY_INSTALL_HINT = "--ray needs Ray: pip install -e '.[ray]' (or pip install ray)"


def start_ray(address: str, cpus: int) -> bool:
    """Connect to Ray, or start it, for ``--ray ADDRESS`` (an empty address: the cluster in
    ``RAY_ADDRESS``, else always a new local instance of ``cpus`` CPUs with this process's
    import path; never a cluster that merely runs on this machine, which Ray's own
    ``address=None`` would join). True if this call started Ray (the caller then shuts it down).
    ``ValueError`` with one line when Ray is missing or the cluster cannot be used."""
    try:
        import ray
    except ImportError:
        raise ValueError(RAY_INSTALL_HINT) from None
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        "logging_level": logging.ERROR,
    }
    if address:
        kwargs["address"] = address
    elif not os.environ.get("RAY_ADDRESS"):
        # "local": a new instance even when a `ray start` cluster runs on this machine (which
        # address=None would join), with this process's import path, so a module:attribute
        # policy imports in the tasks as in worker processes. (On a cluster, ship your code
        # with Ray's runtime_env or install it on the nodes.)
        path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
        kwargs |= {"address": "local", "num_cpus": cpus,
                   "runtime_env": {"env_vars": {"PYTHONPATH": path}}}  # fmt: skip
    target = address or os.environ.get("RAY_ADDRESS", "")
    # A ray:// address goes through Ray Client, which needs grpc (the ray[client] extra): asked
    # up front, so the refusal does not depend on the wording of Ray's own error.
    if target.startswith("ray://") and importlib.util.find_spec("grpc") is None:
        raise ValueError(f"--ray {target}: Ray Client needs pip install 'ray[client]'")
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise ValueError(f"--ray: cannot use the Ray cluster at {address!r} ({exc})") from None
    return True
