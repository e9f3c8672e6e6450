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
like a vectorised environment's observation, scaled for a model whose ``observation_space`` is
the scaled one). Each policy is scored against *its own* profile
(:func:`planner.evaluation.policies.make_policy`): reward, S_x* and |S_x − S_x*| use that profile's
limit, and the limit-violation rate is reported against all three profiles.

Outputs under ``out`` (the directory is replaced atomically; a failed run leaves the previous one):
``episodes.csv`` (one row per episode and policy; ``episodes.parquet`` with ``records="parquet"``),
``summary.json`` (top-level key ``policies``;
deterministic for a given seed), ``summary.md``, ``run.json`` (timing, versions, skipped
policies) and the figures ``fig5_monte_carlo.png`` and ``fig4_representative_case.png``.

This module runs the study; each of its parts has a module of its own: the shards' outputs on
disk until merged (:mod:`~planner.evaluation.spool`), ``summary.json``
(:mod:`~planner.evaluation.summary`), ``summary.md`` (:mod:`~planner.evaluation.markdown`),
reading the records back (:mod:`~planner.evaluation.records`, :func:`read_episodes`) and the
memory and disk check before the episodes run (:mod:`~planner.evaluation.resources`). The
names imported from here before the split (:func:`read_episodes`, :func:`summary_markdown`,
:func:`paper_comparison_markdown`, ``PAPER_MEANS``, ``CSV_COLUMNS``) still are.
"""

from __future__ import annotations

import importlib.util
import json
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

import lc_env
import planner
from lc_env.extras import requires
from planner.catalog import SHIPPED, ModelNotInstalled, UnknownModel
from planner.evaluation.config import StudyArgs
from planner.evaluation.executors import RAY_INSTALL_HINT, processes, ray_tasks, serial
from planner.evaluation.figures import (
    plot_monte_carlo,
    plot_paper_figures,
    plot_representative_case,
)
from planner.evaluation.markdown import PAPER_MEANS, paper_comparison_markdown, summary_markdown
from planner.evaluation.policies import Policy, make_policy
from planner.evaluation.records import PARQUET_INSTALL_HINT, read_episodes
from planner.evaluation.resources import check_resources
from planner.evaluation.shards import (
    CSV_COLUMNS,
    ShardJob,
    ShardOutput,
    plan_shards,
    remember_policies,
)
from planner.evaluation.spool import ShardSpool
from planner.evaluation.summary import policy_summary, study_summary
from planner.io import atomic_directory, claimed_output

with requires("study", "the comparison study"):
    from tqdm.auto import tqdm

__all__ = [
    "StudyArgs",
    "StudyResult",
    "episode_seeds",
    "run_study",
    "read_episodes",
    "summary_markdown",
    "paper_comparison_markdown",
    "CSV_COLUMNS",
    "PAPER_MEANS",
    "PARQUET_INSTALL_HINT",
]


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


def _optional(spec: str) -> bool:
    """Whether the study may leave ``spec`` out when it cannot be loaded here: a shipped SB3
    agent (by its kind in the catalog), not a planner the study is about."""
    return spec in SHIPPED and SHIPPED[spec].kind == "sb3"


def _resolve_policies(args: StudyArgs) -> tuple[list[Policy], dict[str, str]]:
    """The policies to run, each built from its spec by
    :func:`~planner.evaluation.policies.make_policy` (names, artifact directories and
    ``module:attribute`` alike), and the optional ones left out with the reason. Errors are told
    apart by their type: a shipped SB3 agent whose files (:class:`ModelNotInstalled`) or
    libraries (``ImportError``) are absent is skipped; any other policy's is an error."""
    policies, skipped = [], {}
    for spec in args.policies:
        try:
            policies.append(make_policy(spec, args.lane_width, family=args.family))
        except (ModelNotInstalled, ImportError) as exc:
            if _optional(spec):
                skipped[spec] = str(exc)
            elif isinstance(exc, ImportError):
                raise
            else:
                raise ValueError(f"--policies: {spec}: {exc}") from None
        except UnknownModel:  # its message names --policies and the spec already
            raise
        except LookupError as exc:  # an extra a policy needs (commonroad) is not installed
            raise ValueError(f"--policies: {spec}: {exc}") from None
    if not policies:
        raise ValueError("no policy could be loaded: " + "; ".join(skipped.values()))
    return policies, skipped


def _jobs(args: StudyArgs, policies: list[Policy]) -> list[ShardJob]:
    seeds = episode_seeds(args.seed, args.episodes)
    specs = tuple(p.name for p in policies)
    tracking = args.tracking_config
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
            tracking,
        )
        for k, (a, b) in enumerate(plan_shards(args.episodes, args.shard_size))
    ]


def _executor(args: StudyArgs, jobs: list[ShardJob]) -> Iterator[ShardOutput]:
    if args.ray is not None:
        return ray_tasks(jobs, args.ray, args.workers, args.worker_threads)
    if args.workers > 1:
        return processes(jobs, args.workers, args.worker_threads)
    return serial(jobs, args.worker_threads)


def _run_shards(args: StudyArgs, jobs: list[ShardJob], spool: ShardSpool) -> None:
    """Run every shard (wherever ``args`` says) into ``spool``, with a progress bar."""
    bar = tqdm(total=args.episodes, unit="ep", desc="episodes", disable=not args.progress)
    with bar:
        for shard in _executor(args, jobs):
            spool.add(shard)
            bar.update(shard.episodes)


def _summarise(args: StudyArgs, spool: ShardSpool, policies: list[Policy]) -> dict[str, Any]:
    """``summary.json`` from the spooled columns, one policy at a time."""
    scenario = {name: spool.scenario(c) for c, name in enumerate(("speed", "sx_min", "sx_max"))}
    summaries = {
        p.name: policy_summary(p, spool.columns(j), args.family) for j, p in enumerate(policies)
    }
    return study_summary(args, scenario, summaries)


def _write_outputs(
    tmp: Path, args: StudyArgs, summary: dict[str, Any], policies: list[Policy]
) -> None:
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
    if args.ray is not None and importlib.util.find_spec("ray") is None:
        raise ValueError(RAY_INSTALL_HINT)
    if args.records == "parquet" and importlib.util.find_spec("pyarrow") is None:
        raise ValueError(PARQUET_INSTALL_HINT)
    # Held from here: a second run into args.out fails at once, not after the episodes.
    with claimed_output("out", args.out, "dir", "benchmark"):
        policies, skipped = _resolve_policies(args)
        check_resources(args, len(policies))
        for name, why in skipped.items():
            print(f"skipping {name}: {why}")
        jobs = _jobs(args, policies)
        remember_policies(jobs[0].policies, args.lane_width, policies, args.family)
        out = Path(args.out)
        with atomic_directory(out, "benchmark") as tmp:
            spool = ShardSpool(tmp / ".shards", len(jobs), len(policies), args.tracking != "none")
            _run_shards(args, jobs, spool)
            summary = _summarise(args, spool, policies)
            compute_time = time.perf_counter() - t0
            if args.records == "parquet":
                spool.write_parquet(tmp / "episodes.parquet")
            else:
                spool.write_csv(tmp / "episodes.csv")
            shard_seconds = sum(spool.seconds.values())
            spool.remove()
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


def _args_dict(args: StudyArgs) -> dict[str, Any]:
    d = asdict(args)
    d["policies"] = list(args.policies)
    return d
