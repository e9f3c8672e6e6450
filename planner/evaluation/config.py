"""The study's names and arguments: which policies exist, whom each serves, and ``StudyArgs``.

Light to import (no environment, no figures), so the command line builds its help from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from lc_env.constants import DEFAULT_LANE_WIDTH, SAFETY_CHECKS, TRAFFIC_SOURCES
from lc_env.families import FAMILIES
from lc_env.profiles import PROFILES
from lc_env.validation import require_choice, require_float, require_int
from planner.arguments import arg
from planner.catalog import SHIPPED, shipped_names
from planner.tracking import TRACKING_MODELS, checked_lag, tracking_settings

__all__ = [
    "ORACLES",
    "REACTIVE_POLICIES",
    "TRIVIAL",
    "DEFAULT_POLICIES",
    "own_profile",
    "StudyArgs",
]

ORACLES = tuple(f"oracle-{p}" for p in PROFILES)
"""The closed-form optimum of each profile, as study policies."""

REACTIVE_POLICIES = ("commonroad-reactive", *(f"commonroad-reactive-{p}" for p in PROFILES))
"""The CommonRoad reactive planner (opt-in, ``commonroad`` extra;
:mod:`planner.evaluation.commonroad_reactive`): its own constraints, then each profile's
lateral-acceleration limit."""

TRIVIAL = MappingProxyType({"always-longest": "comfort", "always-shortest": "mobility"})
"""Policies that do nothing clever, and the profile each is scored against by default:
``always-longest`` takes S_x,max (the gentlest lane change the range allows, what a comfort
driver does when in doubt), ``always-shortest`` takes S_x,min (the quickest). ``NAME@profile``
scores one against another profile."""

DEFAULT_POLICIES = (
    *ORACLES,
    *TRIVIAL,
    *shipped_names("single"),
    *shipped_names("gated"),
    *shipped_names("sb3"),
)
"""The study's policies, in the order of its tables: oracles, the trivial policies, Benchmarks
1–3, the gated planners (the paper's, then the -plus ones), the SB3 agents."""


def own_profile(name: str) -> str | None:
    """The profile the named policy serves (its reward and regret are measured against it), or
    None for a name that is neither an oracle, a trivial policy nor a shipped model (an
    artifact directory's is read from the artifact when it loads:
    :func:`planner.catalog.served_profile`)."""
    if name in ORACLES:
        return name.removeprefix("oracle-")
    if name in TRIVIAL:
        return TRIVIAL[name]
    if name in REACTIVE_POLICIES:
        return name.removeprefix("commonroad-reactive").removeprefix("-") or "baseline"
    return SHIPPED[name].profile if name in SHIPPED else None


MAX_EPISODES = 100_000_000
"""Most episodes a study may have; the memory and disk it needs are also checked before it runs
(:func:`planner.evaluation.study.run_study`)."""

FAMILY_NAMES = tuple(FAMILIES)
"""Trajectory families a study can score (:mod:`lc_env.families`)."""

RECORD_FORMATS = ("csv", "parquet")
"""File formats of a study's episode records."""

MAX_WORKERS = 256
"""Most local worker processes (``workers``)."""

MAX_SHARD_EPISODES = 1_000_000
"""Most episodes in one shard (memory per shard grows with it: about 2 kB per episode and
policy while a shard runs)."""

SHARD_EPISODES = MappingProxyType({"synthetic": 20_000, "highway": 100})
"""Default episodes per shard for each traffic source: synthetic shards are batched numpy work
(20,000 episodes take well under a second), highway shards one environment reset and one
evaluation per episode and policy (100 take about a second)."""

TRACKED_SHARD_EPISODES = 2_500
"""Default episodes per synthetic shard with ``tracking``. Driving dominates such a shard: the
distinct lane changes of all its policies are integrated together, sorted by duration in chunks
of 4,096 that each run until their longest has settled, so more episodes per shard pack the
chunks tighter (measured with the 15 default policies: 11.4 s of a core per 1,000 episodes in
shards of 1,000, 9.1 s in shards of 2,500, 8.4 s in shards of 5,000), while a 10,000-episode
study still makes 4 shards that 2 or 4 workers share evenly."""


@dataclass(frozen=True)
class StudyArgs:
    """Arguments of the study (CleanRL-style typed arguments, validated on construction).

    Attributes:
        episodes: number of scenarios (paper: 10,000).
        traffic: ``"synthetic"`` (paper's Monte Carlo setting) or ``"highway"``.
        seed: seeds the episode seeds.
        policies: policy names, artifact directories (a planner's or an SB3 agent's, through
            :func:`planner.catalog.resolve`) or ``module:attribute`` specs, each optionally
            ``@profile`` (:func:`planner.evaluation.policies.make_policy`).
        out: output directory.
        lane_width: S_y, m.
        safety_check: highway collision check, ``"predict"`` or ``"simulate"``.
        figures: write the Fig. 4 and Fig. 5 analogues.
        paper_figures: also regenerate the dataset (Fig. 2) and gate (Fig. 3) figures.
        progress: show progress bars.
        workers: local worker processes that run the shards (1: this process).
        ray: run the shards as Ray tasks: ``""`` for the cluster in ``RAY_ADDRESS`` or else a
            new local instance of ``workers`` CPUs, or a cluster address (``"auto"``,
            ``"ray://host:10001"``); None (default) for no Ray.
        worker_threads: BLAS/torch threads of each worker process or Ray task.
        family: the trajectory family the policies' S_x are scored as, ``"cubic"`` (the
            paper's) or ``"quintic"`` (:mod:`lc_env.families`); the oracles are that family's
            optimum, the learned policies plan the S_x they were trained to (on either family's
            optimum), and a peer planner (``commonroad-reactive``) is always its own quintic.
        records: the episode records' file, ``"csv"`` (``episodes.csv``) or ``"parquet"``
            (``episodes.parquet``, typed columns, zstd: about 4× smaller and faster to write;
            needs the ``parquet`` extra).
        shard_episodes: episodes per shard; None for the traffic source's default
            (:data:`SHARD_EPISODES`; :data:`TRACKED_SHARD_EPISODES` for synthetic traffic with
            ``tracking``). Outputs depend on it not at all (a learned policy plans each row the
            same whatever its batch: :mod:`planner.inference.compiled`), nor on ``workers`` or
            ``ray``; with ``tracking``, see below.
        tracking: ``"none"`` (default: the planned curve is scored, as always), or drive every
            planned lane change on the vehicle model, ``"ks"`` (kinematic single-track) or
            ``"st"`` (dynamic single-track), a BMW 320i tracked by the default controller
            (:func:`lc_env.tracking.simulate.track`, :mod:`lc_env.tracking.controller`).
        actuator_lag: the tracked vehicle's first-order steering lag, s (0: the ideal actuator);
            only with ``tracking``.

    Tracking (``--tracking ks|st [--actuator-lag SECONDS]``): every planned lane change of every
    policy is driven at its V_s over its S_x and S_y = ``lane_width``, and ``episodes.csv`` gets
    these columns after its usual ones (:data:`~planner.evaluation.shards.TRACKING_COLUMNS`;
    NaN, or 0 for the flags, where a policy planned none): ``driven_peak_lateral_accel``,
    ``driven_rms_lateral_accel`` (m/s²), ``driven_lateral_jerk`` (m/s³, of a_y sampled at
    10 Hz), ``driven_duration`` (s, until settled in the target lane, at least T),
    ``driven_reward`` (the environment's reward formula on the driven duration and peak),
    ``driven_meets_limit``, ``driven_exceeds`` (driven peak above 1.05 × the profile's limit),
    ``max_lateral_tracking_error`` (m), ``max_steering_angle`` (rad), ``max_steering_rate``
    (rad/s), ``steering_saturated``, ``settle_time`` (s), ``tracking_ok`` (settled, never
    diverged) and ``tracking_physical`` (driven peak ≤ 0.8 g). ``reward`` stays the planned
    curve's, ``driven_reward`` is beside it. ``summary.json`` adds each policy's driven figures
    and records the tracking settings under ``meta.tracking``; ``summary.md`` adds a *Planned
    against driven* table. With highway traffic the collisions are still those of the planned
    curve. ``tracking="none"`` writes exactly the files of a study without the option.
    ``workers`` and ``ray`` change no byte with tracking either; the shard size can change
    ``max_lateral_tracking_error`` by a hair (a batch of lane changes is integrated until all
    of them have settled, and a settled one's error can still creep up meanwhile: 5 of the
    150,000 rows of the default 10,000-episode study, by at most 2.3·10⁻⁵ m, between shards of
    2,500 and 5,000 episodes), and so its statistics in ``summary.json``.

    Outputs are identical (``summary.json`` byte for byte, ``episodes.csv`` row for row) for the
    same arguments whatever ``workers`` and ``ray`` are.
    """

    episodes: int = arg(10_000, "scenarios")
    traffic: str = arg(
        "synthetic",
        "scenario source (default: %(default)s, the paper's Monte Carlo setting)",
        choices=("synthetic", "highway"),
    )
    seed: int = arg(0, "seed of the episode seeds")
    policies: tuple[str, ...] = arg(
        DEFAULT_POLICIES,
        "policies to compare: names, artifact directories or module:attribute, each optionally "
        "@profile (default: all)",
        metavar="POLICY",
    )
    out: str = arg("results/benchmark", "output directory")
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "S_y, m")
    safety_check: str = arg("predict", "highway collision check", choices=SAFETY_CHECKS)
    figures: bool = arg(True, "write the Fig. 4 and 5 analogues")
    paper_figures: bool = arg(
        False, "also regenerate the dataset (Fig. 2) and gate (Fig. 3) figures"
    )
    progress: bool = arg(True, "show progress bars")
    workers: int = arg(1, "local worker processes running the shards (1: this process)")
    ray: str | None = arg(
        None,
        "run the shards as Ray tasks on the cluster at ADDRESS (auto, ray://host:10001); "
        "without ADDRESS, on RAY_ADDRESS's cluster or a new local instance of --workers CPUs",
        metavar="ADDRESS",
        const="",
    )
    worker_threads: int = arg(1, "BLAS/torch threads per worker process or Ray task")
    records: str = arg("csv", "episode records file format", choices=RECORD_FORMATS)
    family: str = arg(
        "cubic", "trajectory family scored: the paper's cubic or the quintic", choices=FAMILY_NAMES
    )
    shard_episodes: int | None = arg(
        None,
        "episodes per shard (default: 20000 synthetic, 2500 synthetic with --tracking, 100 "
        "highway or with commonroad-reactive)",
        metavar="N",
    )
    tracking: str = arg(
        "none",
        "drive every planned lane change on a vehicle model (kinematic or dynamic single-track, "
        "BMW 320i) and report the driven figures beside the planned ones",
        choices=TRACKING_MODELS,
    )
    actuator_lag: float = arg(0.0, "first-order steering lag of the tracked vehicle, s")

    def __post_init__(self) -> None:
        require_int("episodes", self.episodes, minimum=1, maximum=MAX_EPISODES)
        require_choice("traffic", self.traffic, TRAFFIC_SOURCES)
        require_choice("safety_check", self.safety_check, SAFETY_CHECKS)
        require_int("seed", self.seed, minimum=0)
        policies = tuple(self.policies)
        if not policies:
            raise ValueError("policies must name at least one policy")
        if len(set(policies)) != len(policies):
            raise ValueError(f"policies must not repeat, got {list(policies)}")
        object.__setattr__(self, "policies", policies)
        require_float("lane_width", self.lane_width, 0.0, strict=True)
        require_int("workers", self.workers, minimum=1, maximum=MAX_WORKERS)
        require_int("worker_threads", self.worker_threads, minimum=1, maximum=MAX_WORKERS)
        if self.ray is not None and not isinstance(self.ray, str):
            raise ValueError(f"ray must be a cluster address (str) or None, got {self.ray!r}")
        require_choice("records", self.records, RECORD_FORMATS)
        require_choice("family", self.family, FAMILY_NAMES)
        if self.shard_episodes is not None:
            require_int("shard_episodes", self.shard_episodes, minimum=1,
                        maximum=MAX_SHARD_EPISODES)  # fmt: skip
        # A float, never -0.0, and 0 unless a vehicle is tracked.
        object.__setattr__(self, "actuator_lag", checked_lag(self.tracking, self.actuator_lag))

    @property
    def tracking_config(self) -> dict[str, Any] | None:
        """The tracking settings as plain data (:func:`planner.tracking.tracking_settings`),
        None without tracking."""
        return tracking_settings(self.tracking, self.actuator_lag)

    @property
    def shard_size(self) -> int:
        """Episodes per shard: ``shard_episodes``, or the traffic source's default; with a
        ``commonroad-reactive`` policy, which takes a third of a second per episode, the
        highway default for either source, so that workers share its work and progress shows
        (the results do not depend on the shard size); with tracking on synthetic traffic,
        :data:`TRACKED_SHARD_EPISODES`."""
        if self.shard_episodes:
            return self.shard_episodes
        if any(p in REACTIVE_POLICIES for p in self.policies):
            return SHARD_EPISODES["highway"]
        if self.tracking != "none" and self.traffic == "synthetic":
            return TRACKED_SHARD_EPISODES
        return SHARD_EPISODES[self.traffic]
