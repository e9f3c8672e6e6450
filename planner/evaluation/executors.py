"""Where a study's shards run: this process, local worker processes, or Ray tasks.

Every executor calls the same :func:`planner.evaluation.shards.run_shard` on the same jobs and
yields its :class:`~planner.evaluation.shards.ShardOutput` objects as they finish (in any
order; the merge puts them in shard order). At most ``2 × workers`` shards are in flight, so the
driver holds a bounded amount of results however long the study.

- :func:`serial`: one shard after another in this process.
- :func:`processes`: a pool of ``workers`` fresh (spawned) processes, each limited to
  ``threads`` BLAS/torch threads, so N workers on N cores do not oversubscribe them.
- :func:`ray_tasks`: one Ray task per shard (``num_cpus=1`` each) on the cluster at ``address``
  (``"auto"``, ``"ray://host:10001"`` …), or, for an empty address, the cluster named by
  ``RAY_ADDRESS`` or else a new local instance of ``workers`` CPUs. Ray is the optional ``ray``
  extra; the nodes must have this package installed.

A shard that raises, or whose worker dies, ends the study with :class:`ShardError` naming the
shard (Ray retries a task whose worker died once before giving up).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from planner.evaluation.shards import ShardJob, ShardOutput, limit_threads, run_shard

__all__ = ["ShardError", "serial", "processes", "ray_tasks", "RAY_INSTALL_HINT"]

RAY_INSTALL_HINT = "--ray needs Ray: pip install -e '.[ray]' (or pip install 'ray[default]')"


class ShardError(RuntimeError):
    """A shard of the study failed; the message names the shard and why."""


def _failed(job: ShardJob, exc: BaseException) -> ShardError:
    # Ray's WorkerCrashedError (a dead task process) is matched by name: ray is optional.
    if isinstance(exc, BrokenProcessPool) or type(exc).__name__ == "WorkerCrashedError":
        why = "its worker process died (killed, or out of memory)"
    else:
        why = f"{type(exc).__name__}: {exc}"
    return ShardError(f"{job.describe()} failed: {why}")


def serial(jobs: Sequence[ShardJob]) -> Iterator[ShardOutput]:
    """Run the shards one after another in this process."""
    for job in jobs:
        try:
            yield run_shard(job)
        except ValueError as exc:  # a policy's own error (a non-finite action …): one line
            raise ValueError(f"{job.describe()}: {exc}") from None


def _pooled_shard(job: ShardJob) -> ShardOutput:
    return run_shard(job)


def processes(jobs: Sequence[ShardJob], workers: int, threads: int = 1) -> Iterator[ShardOutput]:
    """Run the shards in ``workers`` spawned processes of ``threads`` threads each."""
    # spawn, not fork: a forked child inherits the parent's BLAS and torch thread pools, which
    # are not fork-safe, and fresh processes are what Ray's workers are too.
    context = multiprocessing.get_context("spawn")
    pending: dict[Future, ShardJob] = {}
    queue = list(jobs)[::-1]
    with ProcessPoolExecutor(
        workers, context, initializer=limit_threads, initargs=(threads,)
    ) as pool:
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:
                    job = queue.pop()
                    pending[pool.submit(_pooled_shard, job)] = job
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: pending[f].index):
                    job = pending.pop(fut)
                    try:
                        yield fut.result()
                    except (BrokenProcessPool, Exception) as exc:
                        raise _failed(job, exc) from None
        except BaseException:
            for fut in pending:
                fut.cancel()
            # Do not wait for shards still running: the study is over, so stop their processes
            # (the pool's own shutdown would wait for them).
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            raise


def _ray_shard(job: ShardJob, threads: int) -> ShardOutput:
    limit_threads(threads)
    return run_shard(job)


def ray_tasks(
    jobs: Sequence[ShardJob], address: str, workers: int, threads: int = 1
) -> Iterator[ShardOutput]:
    """Run the shards as Ray tasks (module notes); ``workers`` sizes a new local instance."""
    try:
        import ray
    except ImportError:
        raise ValueError(RAY_INSTALL_HINT) from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"address": address or None, "include_dashboard": False, "log_to_driver": False}
        if not address and not _ray_address_from_environment():
            # A new local instance: this many CPUs, and this process's import path, so a
            # policy given as module:attribute imports in the tasks as in worker processes.
            # (On a cluster, ship your code with Ray's runtime_env or install it on the nodes.)
            kwargs["num_cpus"] = workers
            path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
            kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": path}}
        try:
            ray.init(**kwargs)
        except ConnectionError as exc:
            raise ValueError(f"--ray: cannot reach a Ray cluster at {address!r} ({exc})") from None
    task = ray.remote(num_cpus=1, max_retries=1)(_ray_shard)
    pending: dict = {}
    queue = list(jobs)[::-1]
    capacity = max(workers, int(ray.cluster_resources().get("CPU", workers)))
    try:
        while queue or pending:
            while queue and len(pending) < 2 * capacity:
                job = queue.pop()
                pending[task.remote(job, threads)] = job
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                job = pending.pop(ref)
                try:
                    yield ray.get(ref)
                except Exception as exc:  # RayTaskError wraps the shard's own error
                    cause = getattr(exc, "cause", None) or exc
                    raise _failed(job, cause) from None
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _ray_address_from_environment() -> bool:
    return bool(os.environ.get("RAY_ADDRESS"))
