"""Where a study's shards run: this process, local worker processes, or Ray tasks.

Every executor calls the same :func:`planner.evaluation.shards.run_shard` on the same jobs, with
the same thread budget (``threads``: torch's float32 results depend on its thread count), and
yields its :class:`~planner.evaluation.shards.ShardOutput` objects as they finish (in any
order; the merge puts them in shard order). At most ``2 × workers`` shards are in flight, so the
driver holds a bounded amount of results however long the study.

- :func:`serial`: one shard after another in this process.
- :func:`processes`: a pool of ``workers`` fresh (spawned) processes, each limited to
  ``threads`` BLAS/torch threads, so N workers on N cores do not oversubscribe them. They die
  with the driver (``PR_SET_PDEATHSIG`` on Linux), and a SIGTERM to the driver stops them first.
- :func:`ray_tasks`: one Ray task per shard, each asking for ``threads`` CPUs, on the cluster at
  ``address`` (``"auto"``: Ray's rule, a cluster running on this machine; ``"HOST:PORT"``;
  ``"ray://HOST:10001"`` through Ray Client, which needs ``ray[client]``), or, for an empty
  address, the cluster named by ``RAY_ADDRESS``, else always a new local instance of
  ``workers × threads`` CPUs (never a cluster that happens to run here). Ray is the optional
  ``ray`` extra; the nodes must have this package installed.

A shard that raises, or whose worker dies, ends the study with :class:`ShardError` naming the
shard (Ray retries a task whose worker died once before giving up; a local pool cannot tell
which of its running shards a dead process held, so the message names all of them).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from concurrent.futures.process import BrokenProcessPool

from planner.evaluation.shards import ShardJob, ShardOutput, run_shard
from planner.parallel import limit_threads, sigterm_as_exit, spawned_pool, threads_limited
from planner.ray_cluster import RAY_INSTALL_HINT, start_ray

__all__ = ["ShardError", "serial", "processes", "ray_tasks", "RAY_INSTALL_HINT"]


class ShardError(RuntimeError):
    """A shard of the study failed; the message names the shard and why."""


def _why(exc: BaseException) -> str:
    # Ray's WorkerCrashedError (a dead task process) is matched by name: ray is optional.
    if isinstance(exc, BrokenProcessPool) or type(exc).__name__ == "WorkerCrashedError":
        return "its worker process died (killed, out of memory, or an error it could not send back)"
    return f"{type(exc).__name__}: {exc}"


def _failed(job: ShardJob, exc: BaseException) -> ShardError:
    return ShardError(f"{job.describe()} failed: {_why(exc)}")


def serial(jobs: Sequence[ShardJob], threads: int = 1) -> Iterator[ShardOutput]:
    """Run the shards one after another in this process, with ``threads`` threads."""
    for job in jobs:
        try:
            with threads_limited(threads):
                out = run_shard(job)
        except Exception as exc:  # a policy's own error: one line, as from a worker
            raise _failed(job, exc) from None
        yield out


def _pooled_shard(job: ShardJob) -> ShardOutput:
    return run_shard(job)


def _running(jobs: Sequence[ShardJob]) -> str:
    jobs = sorted(jobs, key=lambda j: j.index)
    if len(jobs) == 1:
        return jobs[0].describe()
    return (f"one of shards {', '.join(str(j.index) for j in jobs)} (episodes "
            f"{jobs[0].start}–{jobs[-1].stop - 1})")  # fmt: skip


def processes(jobs: Sequence[ShardJob], workers: int, threads: int = 1) -> Iterator[ShardOutput]:
    """Run the shards in ``workers`` spawned processes of ``threads`` threads each."""
    pending: dict[Future, ShardJob] = {}
    queue = list(jobs)[::-1]
    with spawned_pool(workers, threads) as pool:
        while queue or pending:
            while queue and len(pending) < 2 * workers:
                job = queue.pop()
                pending[pool.submit(_pooled_shard, job)] = job
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: pending[f].index):
                job = pending[fut]
                try:
                    out = fut.result()
                except BrokenProcessPool as exc:
                    # Every running shard fails with the pool: which one's process died is
                    # not known, so name them all.
                    raise ShardError(f"{_running(list(pending.values()))} failed: "
                                     f"{_why(exc)}") from None  # fmt: skip
                except Exception as exc:
                    raise _failed(job, exc) from None
                del pending[fut]
                yield out


def _ray_shard(job: ShardJob, threads: int) -> ShardOutput:
    limit_threads(threads)
    return run_shard(job)


def ray_tasks(
    jobs: Sequence[ShardJob], address: str, workers: int, threads: int = 1
) -> Iterator[ShardOutput]:
    """Run the shards as Ray tasks (module notes); ``workers`` sizes a new local instance."""
    import ray

    started = start_ray(address, workers * threads)
    task = ray.remote(num_cpus=threads, max_retries=1)(_ray_shard)
    pending: dict = {}
    queue = list(jobs)[::-1]
    capacity = max(workers, int(ray.cluster_resources().get("CPU", workers)) // threads)
    try:
        with sigterm_as_exit():
            while queue or pending:
                while queue and len(pending) < 2 * capacity:
                    job = queue.pop()
                    pending[task.remote(job, threads)] = job
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    job = pending.pop(ref)
                    try:
                        out = ray.get(ref)
                    except Exception as exc:  # RayTaskError wraps the shard's own error
                        cause = getattr(exc, "cause", None) or exc
                        raise _failed(job, cause) from None
                    yield out
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
