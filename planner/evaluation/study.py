"""The comparison study (paper §IV.C–D): every policy on the same scenarios, Figs. 4 and 5.

``lc-planner benchmark`` calls :func:`run_study`. The study draws ``episodes`` scenarios from a
``LaneChange-v0`` traffic source, one seed per episode, and runs every policy on exactly those
scenarios. The episodes are cut into shards of consecutive episodes
(:mod:`planner.evaluation.shards`), run here, in worker processes or as Ray tasks
(:mod:`planner.evaluation.executors`), written to disk as they arrive and merged in shard
order, so the outputs are the same wherever the shards ran (``docs/cluster.md``):

- ``synthetic`` traffic (the paper's Monte Carlo study, default): scenarios are pure functions of
  their seeds (:func:`lc_env.scenarios.synthetic.sample_synthetic`, the environment's own
  sampler), so a shard's scenarios are drawn first and each policy answers them in one batch.
- ``highway`` traffic: one environment is reset per episode, every policy plans on that
  scenario, and :meth:`lc_env.env.LaneChangeEnv.evaluate` scores each plan on the same live
  scene (collisions by the environment's ``safety_check``).

Episode ``i`` uses seed ``episode_seeds(seed, n)[i]``; ``env.reset(seed=that)`` reproduces it.
Policies receive the float64 scenario [V_s, S_x,min, S_x,max] (SB3 agents get it as float32,
like a vectorised environment's observation). Each policy is scored against *its own* profile
(:func:`planner.evaluation.policies.own_profile`): reward, S_x* and |S_x − S_x*| use that profile's
limit, and the limit-violation rate is reported against all three profiles.

Outputs under ``out`` (the directory is replaced atomically; a failed run leaves the previous one):
``episodes.csv`` (one row per episode and policy; ``episodes.parquet`` with ``records="parquet"``),
``summary.json`` (top-level key ``policies``;
deterministic for a given seed), ``summary.md``, ``run.json`` (timing, versions, skipped
policies) and the figures ``fig5_monte_carlo.png`` and ``fig4_representative_case.png``.
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

import lc_env
import planner
from lc_env.constants import mps_to_kmh
from lc_env.optimum import within_limit
from lc_env.profiles import PROFILE_LIMITS, PROFILES
from planner.evaluation.config import StudyArgs
from planner.evaluation.executors import RAY_INSTALL_HINT, processes, ray_tasks, serial
from planner.evaluation.figures import (
    plot_monte_carlo,
    plot_paper_figures,
    plot_representative_case,
)
from planner.evaluation.policies import Policy, make_policy
from planner.evaluation.shards import (
    CSV_COLUMNS,
    SUMMARY_COLUMNS,
    ShardJob,
    ShardOutput,
    parquet_schema,
    plan_shards,
    remember_policies,
)
from planner.io import atomic_directory, claimed_output

__all__ = [
    "StudyArgs",
    "StudyResult",
    "episode_seeds",
    "run_study",
    "read_episodes",
    "CSV_COLUMNS",
    "PAPER_MEANS",
]

PAPER_MEANS = {
    # policy: (mean peak lateral acceleration m/s², mean duration s) from paper §IV.D.3 / Fig. 5
    "benchmark-1": (0.88, None),
    "benchmark-2": (0.54, 8.47),
    "benchmark-3": (1.44, 6.23),
    "planner-pcomf": (0.66, None),
    "planner-pmobi": (1.33, None),
}


@dataclass
class StudyResult:
    """What :func:`run_study` returns (and writes).

    Attributes:
        summary: the contents of ``summary.json``.
        skipped: optional policies left out, with the reason.
        wall_time: seconds the study took.
        out: the output directory.
    """

    summary: dict[str, Any]
    skipped: dict[str, str] = field(default_factory=dict)
    wall_time: float = 0.0
    out: Path | None = None

    @cached_property
    def records(self) -> dict[str, dict[str, np.ndarray]]:
        """Per-policy episode records, read from ``out/episodes.csv`` on first use
        (:func:`read_episodes`); a large study's rows are never all in memory before that."""
        if self.out is None:
            raise ValueError("records: this result has no output directory")
        parquet = self.out / "episodes.parquet"
        return read_episodes(parquet if parquet.exists() else self.out / "episodes.csv")


def episode_seeds(seed: int, n: int) -> np.ndarray:
    """Distinct per-episode seeds (uint32) derived from ``seed`` by numpy's SeedSequence."""
    return np.random.SeedSequence(int(seed)).generate_state(int(n), dtype=np.uint32)


def _resolve_policies(args: StudyArgs) -> tuple[list[Policy], dict[str, str]]:
    policies, skipped = [], {}
    for spec in args.policies:
        try:
            policies.append(make_policy(spec, args.lane_width, family=args.family))
        except LookupError as exc:
            # Optional shipped models (the SB3 agents) are skipped, not fatal, when absent.
            if spec.startswith("sb3-"):
                skipped[spec] = str(exc)
            else:
                raise ValueError(f"--policies: {spec}: {exc}") from None
    if not policies:
        raise ValueError("no policy could be loaded: " + "; ".join(skipped.values()))
    return policies, skipped


def _stats(x: np.ndarray) -> dict[str, float] | None:
    if not len(x):
        return None  # a policy that planned no episode
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {
        "mean": float(x.mean()),
        "std": float(x.std()),
        "p5": float(p5),
        "p50": float(p50),
        "p95": float(p95),
    }


def _policy_summary(p: Policy, rec: dict[str, np.ndarray], family: str = "cubic") -> dict:
    """One policy's summary. Trajectory statistics are over the episodes it planned (all of
    them but a peer planner's failures, counted in ``failure_rate``); collisions over all."""
    episodes = len(rec["planned"])
    collision_rate = float(np.mean(rec["collision"]))
    ok = rec["planned"]
    if not ok.all():
        rec = {k: v[ok] for k, v in rec.items()}
    peak = rec["peak_lateral_accel"]

    def mean(x: np.ndarray) -> float | None:
        return float(np.mean(x)) if len(x) else None

    out = {
        "profile": p.profile,
        "episodes": int(episodes),
        "family": p.family or family,
        "failure_rate": float(1.0 - len(peak) / episodes),
        "duration": _stats(rec["duration"]),
        "peak_lateral_accel": _stats(peak),
        "violation_rate": {
            prof: mean(~within_limit(peak, PROFILE_LIMITS[prof])) for prof in PROFILES
        },
        "own_violation_rate": mean(~rec["meets_limit"]),
        # A learned planner that lands 1 cm short of S_x* "violates" by a hair; this one counts
        # only violations by more than 5 % of the limit.
        "own_violation_rate_5pct": mean(peak > 1.05 * PROFILE_LIMITS.get(p.profile, np.inf)),
        "collision_rate": collision_rate,
        "mean_reward": mean(rec["reward"]),
        "mean_oracle_reward": mean(rec["oracle_reward"]),
        "mean_abs_sx_error": mean(rec["abs_sx_error"]),
        "clamped_rate": mean(rec["clamped"]),
        # peak |jerk| (the cubic's interior jerk; its ends are impulses) and RMS jerk, m/s³
        "lateral_jerk": _stats(rec["lateral_jerk"]),
        "rms_lateral_jerk": _stats(rec["rms_lateral_jerk"]),
    }
    if rec["head_bp"].any():
        out["p_head_rate"] = float(np.mean(rec["head_p"]))
    return out


def summary_markdown(summary: dict[str, Any]) -> str:
    """The per-policy summary as a Markdown table (units in the header). A ``no plan`` column
    (the failure rate; the other columns are over planned episodes) appears when a policy
    failed to plan some episodes."""
    meta = summary["meta"]
    failed = [n for n, s in summary["policies"].items() if s.get("failure_rate", 0.0) > 0]
    failures = bool(failed)
    lines = [
        f"Comparison study: {meta['episodes']:,} {meta['traffic']} episodes, seed {meta['seed']}, "
        f"lane width {meta['lane_width']} m, {meta.get('family', 'cubic')} lane changes"
        + (f", safety check {meta['safety_check']}" if meta["traffic"] == "highway" else "")
        + ".",
        "",
        "| policy | profile | mean T (s) | std T | T p5/p50/p95 (s) | mean peak a_y (m/s²) | "
        "std peak | peak p5/p50/p95 | viol. own (>5 %) | viol. b/c/m | collisions | mean reward "
        "(oracle) | mean \\|S_x − S_x*\\| (m) | clamped | P head | mean peak / RMS jerk (m/s³) |"
        + (" no plan |" if failures else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        + ("---|" if failures else ""),
    ]
    for name, s in summary["policies"].items():
        if s["duration"] is None:  # planned no episode
            row = f"| {name} | {s['profile']} |" + " — |" * 14
            lines.append(row + (f" {s['failure_rate']:.1%} |" if failures else ""))
            continue
        T, pk, vr = s["duration"], s["peak_lateral_accel"], s["violation_rate"]
        p_head = f"{s['p_head_rate']:.1%}" if "p_head_rate" in s else "—"
        lines.append(
            f"| {name} | {s['profile']} | {T['mean']:.2f} | {T['std']:.2f} | "
            f"{T['p5']:.2f}/{T['p50']:.2f}/{T['p95']:.2f} | {pk['mean']:.3f} | {pk['std']:.3f} | "
            f"{pk['p5']:.2f}/{pk['p50']:.2f}/{pk['p95']:.2f} | {s['own_violation_rate']:.1%} "
            f"({s['own_violation_rate_5pct']:.1%}) | "
            f"{vr['baseline']:.1%}/{vr['comfort']:.1%}/{vr['mobility']:.1%} | "
            f"{s['collision_rate']:.2%} | {s['mean_reward']:.3f} ({s['mean_oracle_reward']:.3f}) | "
            f"{s['mean_abs_sx_error']:.2f} | {s['clamped_rate']:.1%} | {p_head} | "
            f"{s['lateral_jerk']['mean']:.3f} / {s['rms_lateral_jerk']['mean']:.3f} |"
            + (f" {s.get('failure_rate', 0.0):.1%} |" if failures else "")
        )
    if failures:
        lines += ["", f"{', '.join(failed)}: every column but *no plan* and *collisions* is over "
                  "the episodes it planned, not over all of them; compare on the same episodes "
                  "with `benchmarks/research/peer_comparison.py`."]  # fmt: skip
    return "\n".join(lines) + "\n"


def paper_comparison_markdown(summary: dict[str, Any]) -> str:
    """Our Monte Carlo means next to the paper's (§IV.D.3)."""
    lines = [
        "| policy | paper mean peak a_y (m/s²) | ours | paper mean duration (s) | ours |",
        "|---|---|---|---|---|",
    ]
    for name, (paper_peak, paper_T) in PAPER_MEANS.items():
        s = summary["policies"].get(name)
        if s is None:
            continue
        T = "not given" if paper_T is None else f"{paper_T:.2f}"
        lines.append(
            f"| {name} | {paper_peak:.2f} | {s['peak_lateral_accel']['mean']:.2f} | {T} | "
            f"{s['duration']['mean']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def _summary(args: StudyArgs, scenario: dict[str, np.ndarray], policies: dict[str, Any]) -> dict:
    return {
        "policies": policies,
        "meta": {
            "episodes": args.episodes,
            "traffic": args.traffic,
            "seed": args.seed,
            "lane_width": args.lane_width,
            "safety_check": args.safety_check,
            "family": args.family,
            "scenarios": {
                "speed_kmh": _stats(mps_to_kmh(scenario["speed"])),
                "sx_min": _stats(scenario["sx_min"]),
                "sx_max": _stats(scenario["sx_max"]),
                "width": _stats(scenario["sx_max"] - scenario["sx_min"]),
            },
        },
    }


class _Spool:
    """The shards' outputs on disk, inside the result's temporary directory, until merged.

    Shards arrive in any order; each is written under its own number and read back in shard
    order, so the merge is the same whichever executor ran them. The summary columns of one
    policy are in memory at a time (:data:`BYTES_PER_EPISODE`).
    """

    def __init__(self, directory: Path, n_shards: int, n_policies: int) -> None:
        self.dir = directory
        self.dir.mkdir()
        self.n_shards, self.n_policies = n_shards, n_policies
        self.seconds: dict[int, float] = {}

    def _name(self, k: int, suffix: str) -> Path:
        return self.dir / f"{k:06d}.{suffix}"

    def add(self, out: ShardOutput) -> None:
        self._name(out.index, "X.npy").write_bytes(out.scenarios)
        self._name(out.index, "npz").write_bytes(out.columns)
        for j, rows in enumerate(out.rows):
            self._name(out.index, f"p{j:03d}.rows").write_bytes(rows)
        self.seconds[out.index] = out.seconds

    def columns(self, j: int) -> dict[str, np.ndarray]:
        """Policy ``j``'s summary columns over every shard (each shard's file opened once)."""
        parts: dict[str, list[np.ndarray]] = {name: [] for name in SUMMARY_COLUMNS}
        for k in range(self.n_shards):
            with np.load(self._name(k, "npz"), allow_pickle=False) as z:
                for name in SUMMARY_COLUMNS:
                    parts[name].append(z[f"{j}/{name}"])
        return {name: np.concatenate(p) for name, p in parts.items()}

    def scenario(self, c: int) -> np.ndarray:
        return np.concatenate(
            [
                np.load(self._name(k, "X.npy"), mmap_mode="r", allow_pickle=False)[:, c]
                for k in range(self.n_shards)
            ]
        )

    def write_csv(self, path: Path) -> None:
        """``episodes.csv``: the header, then each policy's rows, shard after shard."""
        with open(path, "wb") as dst:
            dst.write((",".join(CSV_COLUMNS) + "\n").encode())
            for j in range(self.n_policies):
                for k in range(self.n_shards):
                    with open(self._name(k, f"p{j:03d}.rows"), "rb") as src:
                        shutil.copyfileobj(src, dst, 1 << 20)

    def write_parquet(self, path: Path) -> None:
        """``episodes.parquet``: each policy's shards as row groups, in the CSV's order."""
        import pyarrow.parquet as pq

        with pq.ParquetWriter(path, parquet_schema(), compression="zstd") as writer:
            for j in range(self.n_policies):
                for k in range(self.n_shards):
                    writer.write_table(pq.read_table(self._name(k, f"p{j:03d}.rows")))


def _policy_summaries(spool: _Spool, policies: list[Policy], family: str) -> dict[str, dict]:
    out = {}
    for j, p in enumerate(policies):
        out[p.name] = _policy_summary(p, spool.columns(j), family)
    return out


def _jobs(args: StudyArgs, policies: list[Policy]) -> list[ShardJob]:
    seeds = episode_seeds(args.seed, args.episodes)
    specs = tuple(p.name for p in policies)
    return [
        ShardJob(
            k,
            a,
            seeds[a:b],
            specs,
            args.traffic,
            args.lane_width,
            args.safety_check,
            args.records,
            args.family,
        )
        for k, (a, b) in enumerate(plan_shards(args.episodes, args.shard_size))
    ]


def _executor(args: StudyArgs, jobs: list[ShardJob]):
    if args.ray is not None:
        return ray_tasks(jobs, args.ray, args.workers, args.worker_threads)
    if args.workers > 1:
        return processes(jobs, args.workers, args.worker_threads)
    return serial(jobs, args.worker_threads)


def _write_outputs(tmp: Path, args: StudyArgs, summary: dict[str, Any], policies: list) -> None:
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (tmp / "summary.md").write_text(
        summary_markdown(summary)
        + "\nPaper (§IV.D.3) side by side:\n\n"
        + paper_comparison_markdown(summary)
    )
    if args.figures:
        plot_monte_carlo(summary, tmp / "fig5_monte_carlo.png")
        plot_representative_case(
            policies, args.lane_width, tmp / "fig4_representative_case.png", args.family
        )
    if args.paper_figures:
        plot_paper_figures(tmp, args.lane_width)


def run_study(args: StudyArgs) -> StudyResult:
    """Run the study described by ``args`` and write its outputs (see the module notes)."""
    t0 = time.perf_counter()
    # Held from here: a second run into args.out fails at once, not after the episodes.
    if args.ray is not None and importlib.util.find_spec("ray") is None:
        raise ValueError(RAY_INSTALL_HINT)
    if args.records == "parquet" and importlib.util.find_spec("pyarrow") is None:
        raise ValueError(PARQUET_INSTALL_HINT)
    with claimed_output("out", args.out, "dir", "benchmark"):
        policies, skipped = _resolve_policies(args)
        _check_resources(args, len(policies))
        for name, why in skipped.items():
            print(f"skipping {name}: {why}")
        jobs = _jobs(args, policies)
        remember_policies(jobs[0].policies, args.lane_width, policies, args.family)
        out = Path(args.out)
        with atomic_directory(out, "benchmark") as tmp:
            spool = _Spool(tmp / ".shards", len(jobs), len(policies))
            bar = tqdm(total=args.episodes, unit="ep", desc="episodes", disable=not args.progress)
            with bar:
                for shard in _executor(args, jobs):
                    spool.add(shard)
                    bar.update(shard.episodes)
            scenario = {
                name: spool.scenario(c) for c, name in enumerate(("speed", "sx_min", "sx_max"))
            }
            summary = _summary(args, scenario, _policy_summaries(spool, policies, args.family))
            del scenario
            compute_time = time.perf_counter() - t0
            if args.records == "parquet":
                spool.write_parquet(tmp / "episodes.parquet")
            else:
                spool.write_csv(tmp / "episodes.csv")
            shard_seconds = sum(spool.seconds.values())
            shutil.rmtree(spool.dir)
            _write_outputs(tmp, args, summary, policies)
            run = {
                "args": _args_dict(args),
                "shards": len(jobs),
                "shard_seconds": shard_seconds,
                "compute_seconds": compute_time,
                "wall_seconds": time.perf_counter() - t0,
                "skipped_policies": skipped,
                "versions": {"lc_env": lc_env.__version__, "planner": planner.__version__},
            }
            (tmp / "run.json").write_text(json.dumps(run, indent=2) + "\n")
        wall = time.perf_counter() - t0
        return StudyResult(summary, skipped, wall, out)


def read_episodes(path: str | os.PathLike[str]) -> dict[str, dict[str, np.ndarray]]:
    """A study's ``episodes.csv`` (or ``episodes.parquet``) as ``{policy: {column: array
    (episodes,)}}``.

    Floats come back exactly (the CSV holds their ``repr``, NaN where a policy planned no lane
    change); ``meets_limit``, ``collision``, ``clamped`` and ``planned`` are bool, ``episode``
    and ``seed`` int64, ``head``, ``policy``, ``profile`` and ``family`` str. A CSV written
    before the ``family`` and ``planned`` columns reads with ``family`` "" and ``planned`` True.
    Reads the whole file: for large studies, read it in chunks (pandas, pyarrow) instead.
    """
    if Path(path).suffix == ".parquet":
        return _read_parquet(path)
    ints, bools = {"episode", "seed"}, {"meets_limit", "collision", "clamped", "planned"}
    strs = {"policy", "profile", "head", "family"}
    lists: dict[str, dict[str, list]] = {}
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        if tuple(header) not in (CSV_COLUMNS, _CSV_COLUMNS_0_2):
            raise ValueError(f"{path}: not a study's episodes.csv (header {header[:4]} …)")
        at = header.index("policy")
        for row in reader:
            cols = lists.setdefault(row[at], {c: [] for c in header})
            for c, v in zip(header, row):
                cols[c].append(v)
    if tuple(header) == _CSV_COLUMNS_0_2:  # every policy planned; the family is in summary.json
        for cols in lists.values():
            n = len(cols["episode"])
            cols["family"], cols["planned"] = [""] * n, ["1"] * n
    out = {}
    for policy, cols in lists.items():
        out[policy] = {
            c: np.array(v, dtype=str)
            if c in strs
            else np.array(v, dtype=np.int64)
            if c in ints
            else np.array(v, dtype=np.int64).astype(bool)
            if c in bools
            else np.array(v, dtype=np.float64)
            for c, v in cols.items()
        }
    return out


PARQUET_INSTALL_HINT = (
    "--records parquet needs pyarrow: pip install -e '.[parquet]' (or pip install pyarrow)"
)


_CSV_COLUMNS_0_2 = CSV_COLUMNS[:-2]
"""``episodes.csv``'s header before the ``family`` and ``planned`` columns (still read)."""


def _read_parquet(path: str | os.PathLike[str]) -> dict[str, dict[str, np.ndarray]]:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    if table.column_names != list(CSV_COLUMNS):
        raise ValueError(
            f"{path}: not a study's episodes.parquet (columns {table.column_names[:4]} …)"
        )
    policy = np.asarray(table.column("policy").to_pylist())
    out = {}
    for name in dict.fromkeys(policy.tolist()):
        rows = np.flatnonzero(policy == name)
        sub = table.take(rows)
        out[name] = {
            c: np.asarray(sub.column(c).to_pylist(), dtype=str)
            if c in ("policy", "profile", "head", "family")
            else sub.column(c).to_numpy()
            for c in CSV_COLUMNS
        }
    return out


BYTES_PER_EPISODE = 48
"""Memory the driving process holds per episode, whatever the number of policies: the seeds
(4 bytes) and, while summarising, the summary columns of one policy (13 of them, 8 bytes or
1 byte each) and numpy's temporary copies for the percentiles; measured as the slope of peak
memory against episodes. Shards are counted apart."""

SHARD_BYTES_PER_EPISODE_AND_POLICY = 1_200
"""Memory a running shard holds per episode and policy (its choices, scores, CSV text and the
bytes it returns; measured: 1.1 kB at 100,000-episode shards)."""

WORKER_BASE_BYTES = 320 * 2**20
"""Memory of one worker process before its shard (Python, numpy, the policies; with the SB3
agents, torch): measured 120–310 MB."""

DISK_BYTES_PER_EPISODE_AND_POLICY = 2 * 320
"""Disk a study needs per episode and policy while it writes: about 230 bytes of CSV and 90 of
summary columns, held twice while the shards are joined into ``episodes.csv``."""


def _available_memory() -> int | None:
    """Bytes the system can give without swapping (Linux's MemAvailable, which counts the page
    cache it would drop; MemFree would not), else free pages, else None."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def _free_disk(path: Path) -> int | None:
    """Free bytes on the file system that will hold ``path`` (its nearest existing parent)."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def _check_resources(args: StudyArgs, n_policies: int) -> None:
    """Refuse, before any episode runs, a study that would not fit in memory or on disk: the
    driver's share (:data:`BYTES_PER_EPISODE`) plus, on this machine, each running shard's
    (:data:`SHARD_BYTES_PER_EPISODE_AND_POLICY`, and :data:`WORKER_BASE_BYTES` per worker
    process). Ray tasks run elsewhere or within Ray's own memory management: not counted."""
    shard = min(args.shard_size, args.episodes) * max(1, n_policies)
    shard *= SHARD_BYTES_PER_EPISODE_AND_POLICY
    local = 1 if args.ray is not None else args.workers
    need = args.episodes * BYTES_PER_EPISODE + local * shard
    if args.ray is None and args.workers > 1:
        need += args.workers * WORKER_BASE_BYTES
    free = _available_memory()
    if free is not None and need > 0.8 * free:
        raise ValueError(
            f"episodes: {args.episodes} episodes in shards of {args.shard_size} with "
            f"{local} process(es) need about {need / 2**30:.1f} GiB of memory, and "
            f"{free / 2**30:.1f} GiB are free; run fewer episodes, smaller shards or fewer workers"
        )
    disk = args.episodes * max(1, n_policies) * DISK_BYTES_PER_EPISODE_AND_POLICY
    free = _free_disk(Path(args.out))
    if free is not None and disk > free:
        raise ValueError(
            f"episodes: {args.episodes} episodes of {n_policies} policies need about "
            f"{disk / 2**30:.1f} GiB of disk beside {args.out}, and {free / 2**30:.1f} GiB are "
            "free; run fewer episodes or policies"
        )


def _args_dict(args: StudyArgs) -> dict[str, Any]:
    d = asdict(args)
    d["policies"] = list(args.policies)
    return d
