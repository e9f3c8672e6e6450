"""``lc-planner sweep``: train one SB3 agent per algorithm, profile and seed, side by side.

Each run is :func:`planner.agents.training.train` on its own :class:`~planner.agents.config.Args`
(:meth:`~planner.agents.config.SweepArgs.runs`), with ``threads`` torch threads, in one of:

- this process, one run after another (``workers=1``, no Ray);
- local worker processes, ``workers`` at a time, one fresh (spawned) process per run, so a run
  that dies (killed, out of memory) takes no other run with it;
- Ray tasks (``ray``), each asking for ``threads`` CPUs, not retried (a run that fails is
  reported, not repeated).

A run returns its agent artifact as bytes (the files :func:`~planner.agents.artifact.save_agent`
writes), so it may run on another machine. When every run has finished, the output directory
is written at once (atomically; an earlier sweep there is replaced only then):
``runs/<name>/`` holds each finished run's agent (``planner.load`` reads it), ``runs.json`` one
row per run (status, error, yardstick figures, times, arguments) and ``table.md`` the
comparison table (mean |S_x − S_x*| and regret per algorithm and profile, the failed runs and
why). If a run fails the others still finish; :func:`run_sweep` reports the failures and the
command exits with status 1.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import statistics
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lc_env.profiles import PROFILES
from planner.agents.config import Args, SweepArgs
from planner.io import atomic_directory, claimed_output, dumps
from planner.parallel import sigterm_as_exit, threads_limited, worker_init
from planner.ray_cluster import RAY_INSTALL_HINT, start_ray

__all__ = ["SweepResult", "comparison_table", "run_sweep", "sweep_table"]


@dataclass
class SweepResult:
    """What :func:`run_sweep` returns (and writes).

    Attributes:
        rows: one dict per run, in table order (``runs.json``).
        failed: names of the runs that failed.
        wall_time: seconds the sweep took.
        out: the output directory.
    """

    rows: list[dict[str, Any]]
    failed: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    out: Path | None = None


def _train_one(name: str, args: Args, threads: int) -> dict[str, Any]:
    """One run, anywhere: its row, with the agent's files as bytes under ``"files"``."""
    with threads_limited(threads):
        return _train_here(name, args)


def _train_here(name: str, args: Args) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        from planner.agents.artifact import save_agent
        from planner.agents.training import train

        result = train(args, name=name)
        with tempfile.TemporaryDirectory(prefix="lc-sweep-") as tmp:
            save_agent(result.model, Path(tmp) / "agent", result.metadata)
            files = {p.name: p.read_bytes() for p in sorted((Path(tmp) / "agent").iterdir())}
        meta = result.metadata
        return {"name": name, "status": "ok", "error": None, **_run_fields(args),
                "train_time_s": meta["train_time_s"], "wall_time_s": time.perf_counter() - t0,
                "best_timesteps": meta["best_timesteps"], **meta["yardstick"], "files": files}  # fmt: skip
    except Exception as exc:  # the run's own failure: reported in its row, others go on
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" (at {Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        return _failed_row(name, args, f"{type(exc).__name__}: {exc}{where}")


def _run_fields(args: Args) -> dict[str, Any]:
    return {"algo": args.algo, "profile": args.profile, "seed": args.seed,
            "timesteps": args.timesteps, "args": args.to_dict()}  # fmt: skip


def _failed_row(name: str, args: Args, why: str) -> dict[str, Any]:
    return {"name": name, "status": "failed", "error": why, **_run_fields(args)}


def _child(conn: Any, name: str, args: Args, threads: int) -> None:
    worker_init(threads)  # its thread budget; and it dies with the sweep (Linux)
    conn.send(_train_here(name, args))
    conn.close()


def _serial(runs: list[tuple[str, Args]], threads: int) -> Iterator[dict[str, Any]]:
    for name, args in runs:
        yield _train_one(name, args, threads)


def _processes(
    runs: list[tuple[str, Args]], workers: int, threads: int
) -> Iterator[dict[str, Any]]:
    """One spawned process per run, ``workers`` at a time; a dead process fails its run only."""
    ctx = multiprocessing.get_context("spawn")
    queue = list(runs)[::-1]
    running: dict[Any, tuple[Any, Any, str, Args]] = {}  # connection -> (process, conn, run)
    try:
        with sigterm_as_exit():
            yield from _schedule(ctx, queue, running, workers, threads)
    finally:
        for proc, recv, _, _ in running.values():
            proc.terminate()
            recv.close()
        for proc, _, _, _ in running.values():
            proc.join()


def _schedule(
    ctx: multiprocessing.context.SpawnContext,
    queue: list[tuple[str, Args]],
    running: dict[Any, tuple[Any, Any, str, Args]],
    workers: int,
    threads: int,
) -> Iterator[dict[str, Any]]:
    while queue or running:
        while queue and len(running) < workers:
            name, args = queue.pop()
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(send, name, args, threads), daemon=True)
            proc.start()
            send.close()  # the child holds the only writer: EOF when it dies
            running[recv] = (proc, recv, name, args)
        # Wait on the pipes, not the processes: a child blocks in send() until its result
        # (an agent of tens of kB) is read, so it cannot exit first.
        for ready in multiprocessing.connection.wait(list(running)):
            proc, recv, name, args = running.pop(ready)  # recv is ready
            try:
                row = recv.recv()
            except (EOFError, OSError):
                row = None
            recv.close()
            proc.join()
            if row is None:
                row = _failed_row(
                    name, args, f"its worker process died (exit code {proc.exitcode})"
                )
            yield row


def _ray(
    runs: list[tuple[str, Args]], address: str, workers: int, threads: int
) -> Iterator[dict[str, Any]]:
    started = start_ray(address, workers * threads)
    import ray

    task = ray.remote(num_cpus=threads, max_retries=0)(_train_one)
    pending = {task.remote(name, args, threads): (name, args) for name, args in runs}
    try:
        with sigterm_as_exit():
            yield from _collect(ray, pending)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _collect(ray: Any, pending: dict) -> Iterator[dict[str, Any]]:
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            name, args = pending.pop(ref)
            try:
                yield ray.get(ref)
            except Exception as exc:  # the task's process died, or Ray failed it
                dead = "WorkerCrashed" in type(exc).__name__
                why = "its worker process died" if dead else f"{type(exc).__name__}: {exc}"
                yield _failed_row(name, args, why)


def comparison_table(
    rows: list[dict[str, Any]], key: str = "algo", label: str = "algorithm"
) -> str:
    """The agents' comparison table as Markdown: one line per value of ``row[key]``, with the
    mean |S_x − S_x*| (m) and regret per profile over its finished runs and the mean training
    time. Rows with a ``status`` (a sweep's) add a "runs ok" column and a list of the failed
    runs and why; rows without one (``benchmarks/research/compare_sb3.py``'s) are all finished.
    """
    swept = any("status" in r for r in rows)
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    profiles = [p for p in PROFILES if any(r["profile"] == p for r in rows)]
    variants = list(dict.fromkeys(r[key] for r in rows))
    head = f"| {label} | " + " | ".join(f"{p}: mean \\|ΔS_x\\| m / regret" for p in profiles)
    head += " | train time s (mean) |" + (" runs ok |" if swept else "")
    lines = [head, "|---|" + "---|" * (len(profiles) + 1 + swept)]
    for v in variants:
        cells, times = [], []
        for p in profiles:
            sel = [r for r in ok if r[key] == v and r["profile"] == p]
            times += [r["train_time_s"] for r in sel]
            if sel:
                err = statistics.mean(r["mean_abs_sx_error"] for r in sel)
                reg = statistics.mean(r["mean_regret"] for r in sel)
                cells.append(f"{err:.2f} / {reg:.4f}")
            else:
                cells.append("–")
        t = f"{statistics.mean(times):.0f}" if times else "–"
        line = f"| {v} | " + " | ".join(cells) + f" | {t} |"
        if swept:
            n_ok = sum(1 for r in ok if r[key] == v)
            line += f" {n_ok}/{sum(1 for r in rows if r[key] == v)} |"
        lines.append(line)
    failed = [r for r in rows if r.get("status", "ok") != "ok"]
    if failed:
        lines += ["", "Failed runs:", ""]
        lines += [f"- `{r['name']}`: {r['error']}" for r in failed]
    return "\n".join(lines) + "\n"


def sweep_table(rows: list[dict[str, Any]]) -> str:
    """A sweep's ``table.md``: :func:`comparison_table` by algorithm."""
    return comparison_table(rows, "algo", "algorithm")


def run_sweep(args: SweepArgs) -> SweepResult:
    """Run every run of ``args`` and write the output directory (module notes)."""
    t0 = time.perf_counter()
    if args.ray is not None:
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ValueError(RAY_INSTALL_HINT)
    runs = args.runs()
    order = {name: i for i, (name, _) in enumerate(runs)}
    with claimed_output("out", args.out, "dir", "sweep"):
        if args.ray is not None:
            results = _ray(runs, args.ray, args.workers, args.threads)
        elif args.workers > 1:
            results = _processes(runs, args.workers, args.threads)
        else:
            results = _serial(runs, args.threads)
        rows: list[dict[str, Any]] = []
        for row in results:
            rows.append(row)
            if args.progress:
                done = f"{len(rows)}/{len(runs)}"
                if row["status"] == "ok":
                    print(f"[{done}] {row['name']}: mean |S_x - S_x*| "
                          f"{row['mean_abs_sx_error']:.2f} m, {row['train_time_s']:.0f} s",
                          flush=True)  # fmt: skip
                else:
                    print(f"[{done}] {row['name']}: FAILED: {row['error']}", flush=True)
        rows.sort(key=lambda r: order[r["name"]])
        with atomic_directory(args.out, "sweep") as tmp:
            for row in rows:
                files = row.pop("files", None)
                if files:
                    run_dir = tmp / "runs" / row["name"]
                    run_dir.mkdir(parents=True)
                    for fname, data in files.items():
                        (run_dir / fname).write_bytes(data)
            (tmp / "runs.json").write_text(dumps(rows), encoding="utf-8")
            (tmp / "table.md").write_text(sweep_table(rows), encoding="utf-8")
        failed = [r["name"] for r in rows if r["status"] != "ok"]
        return SweepResult(rows, failed, time.perf_counter() - t0, Path(args.out))
