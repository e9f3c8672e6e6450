"""What work spread over processes needs: thread budgets, and no orphans when the driver stops.

- :func:`limit_threads` / :func:`threads_limited`: BLAS, OpenMP and torch threads of this
  process. The study runs its shards with the same budget in every executor, because torch's
  float32 results depend on its thread count: the same shard on 1 and 2 threads can differ in
  the last bits, and outputs must not depend on where a shard ran.
- :func:`worker_init`: the first thing a worker process runs: its thread budget, and (Linux)
  ``PR_SET_PDEATHSIG``, so the kernel ends it when its parent dies, however that happens.
- :func:`sigterm_as_exit`: while the driver waits for workers, SIGTERM raises ``SystemExit``
  (status 143) instead of ending the process at once, so the executors' cleanup stops the
  workers and the output is left as it was.
- :func:`spawned_pool`: a pool of spawned workers (both of the above) whose processes are
  stopped at once when the block using it fails, rather than awaited.

Connecting to Ray is :mod:`planner.ray_cluster`'s (the base install, which labels datasets in
worker processes, never imports Ray).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType
from typing import TYPE_CHECKING, NoReturn

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

__all__ = [
    "limit_threads",
    "threads_limited",
    "worker_init",
    "sigterm_as_exit",
    "spawned_pool",
]

_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads(threads: int) -> None:
    """Give this process ``threads`` BLAS/OpenMP threads (and torch, now or once imported).

    The environment variables reach libraries imported later (torch reads ``OMP_NUM_THREADS``
    at import); threadpoolctl changes the ones already loaded.
    """
    for name in _THREAD_VARIABLES:
        os.environ[name] = str(threads)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(threads)
    except Exception:  # no threadpoolctl or nothing it can limit: the variables still apply
        pass
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)


@contextlib.contextmanager
def threads_limited(threads: int) -> Iterator[None]:
    """:func:`limit_threads` for the block, then the previous settings back (this process)."""
    saved_env = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    torch = sys.modules.get("torch")
    saved_torch = torch.get_num_threads() if torch is not None else None
    try:
        from threadpoolctl import threadpool_limits

        limiter = threadpool_limits(threads)
    except Exception:
        limiter = None
    limit_threads(threads)
    try:
        yield
    finally:
        if limiter is not None:
            limiter.restore_original_limits()
        for name, value in saved_env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        torch = sys.modules.get("torch")
        if torch is not None:
            torch.set_num_threads(saved_torch or os.cpu_count() or 1)


def _die_with_parent() -> None:
    """Ask the kernel (Linux) to SIGKILL this process when its parent thread exits."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(Exception):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))


def worker_init(threads: int) -> None:
    """First call in a worker process: its thread budget, and death with its parent."""
    _die_with_parent()
    limit_threads(threads)


@contextlib.contextmanager
def sigterm_as_exit() -> Iterator[None]:
    """SIGTERM raises ``SystemExit(143)`` in the main thread for the block (module notes);
    elsewhere (another thread, no signal support) the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> NoReturn:  # noqa: ARG001 - signal's signature
        raise SystemExit(128 + signal.SIGTERM)

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def spawned_pool(workers: int, threads: int = 1) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` spawned processes (:func:`worker_init` with ``threads`` each), with
    SIGTERM as exit (:func:`sigterm_as_exit`) for the block. If the block raises (an error,
    Ctrl-C, SIGTERM, a generator closed early), the pool's processes are terminated at once,
    since the pool's own shutdown would wait for the work still running; otherwise the pool
    shuts down normally."""
    # Imported here: most importers of this module never start a pool.
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: a forked child inherits the parent's BLAS and torch thread pools, which
    # are not fork-safe, and fresh processes are what Ray's workers are too.
    context = multiprocessing.get_context("spawn")
    # The pool's processes are the children this process gains from here on (the pool has no
    # public list of them).
    others = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(workers, context, initializer=worker_init, initargs=(threads,))
    try:
        with sigterm_as_exit():
            yield pool
    except BaseException:
        procs = [p for p in multiprocessing.active_children() if p not in others]
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        raise
    pool.shutdown(wait=True)
