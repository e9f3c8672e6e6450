"""One shard of the comparison study: a contiguous block of episodes, run anywhere, as bytes.

A study of N episodes is cut into shards of ``shard_episodes`` consecutive episode indices
(:func:`plan_shards`); the cut depends on N and the shard size only, never on how many processes
run it. :func:`run_shard` runs every policy on one shard and returns its records as bytes (CSV
rows or a Parquet table per policy, and the columns the summary needs as an ``.npz`` of plain
arrays), so the same function serves the serial loop, local worker processes and Ray tasks on
other machines, and the merge (:class:`planner.evaluation.spool.ShardSpool`) sees the same bytes
whichever ran it. That is why a study's outputs are identical across 1 process, N processes and
Ray.

Episode ``i`` always has seed ``episode_seeds(seed, N)[i]``; a job carries its shard's slice of
those seeds.
"""

from __future__ import annotations

import csv
import io
import itertools
import time
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import numpy.typing as npt

from lc_env.families import family as _family
from lc_env.profiles import profile_limit
from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from lc_env.scoring import RewardConfig, score
from planner.evaluation.policies import Choice, Policy, choose_in_scenario, make_policy

if TYPE_CHECKING:
    import pyarrow as pa

    from lc_env.tracking.simulate import Driven

__all__ = [
    "CSV_COLUMNS",
    "SUMMARY_COLUMNS",
    "TRACKING_COLUMNS",
    "TRACKING_FLAGS",
    "TRACKING_SUMMARY_COLUMNS",
    "csv_columns",
    "summary_columns",
    "parquet_schema",
    "ShardJob",
    "ShardOutput",
    "plan_shards",
    "run_shard",
]

CSV_COLUMNS = (
    "episode", "seed", "speed", "sx_min", "sx_max", "policy", "profile", "sx", "duration",
    "peak_lateral_accel", "meets_limit", "reward", "collision", "min_gap", "head", "clamped",
    "sx_star", "abs_sx_error", "lateral_jerk", "rms_lateral_jerk", "endpoint_accel_step",
    "family", "planned",
)  # fmt: skip
"""``episodes.csv``'s columns. ``lateral_jerk``, ``rms_lateral_jerk``, ``endpoint_accel_step``:
peak |jerk| (m/s³; the cubic's interior jerk), RMS jerk (m/s³) and the a_y step at each end
(m/s²; the cubic's impulses, 0 for the quintic). ``family``: the family the row's lane change is
scored as. ``planned``: 0 when the policy chose no lane change (a peer planner with no feasible
trajectory); its S_x, duration, peak a_y, reward, S_x*, error and jerk columns are then NaN,
``meets_limit`` and ``collision`` 0 and ``min_gap`` inf.

With tracking (``lc-planner benchmark --tracking ks|st``, :class:`ShardJob`'s ``tracking``) the
:data:`TRACKING_COLUMNS` follow these (:func:`csv_columns`): every planned lane change driven on
the vehicle model (:func:`lc_env.tracking.simulate.track` at the row's V_s and S_x, S_y the
lane width), ``driven_peak_lateral_accel``, ``driven_rms_lateral_accel`` (m/s²),
``driven_lateral_jerk`` (m/s³, a_y sampled at 10 Hz), ``driven_duration`` (s, at least T: until
settled in the target lane), ``driven_reward`` (the reward formula on the driven duration and
peak, :func:`lc_env.tracking.scores.driven_reward`; ``reward`` stays the planned curve's),
``driven_meets_limit``, ``driven_exceeds`` (driven peak > 1.05 × the profile's limit),
``max_lateral_tracking_error`` (m), ``max_steering_angle`` (rad), ``max_steering_rate`` (rad/s),
``steering_saturated``, ``settle_time`` (s), ``tracking_ok`` (settled, never diverged) and
``tracking_physical`` (driven peak ≤ 0.8 g); NaN, and 0 for the flags (:data:`TRACKING_FLAGS`),
where no lane change was planned. Without tracking the file is exactly what it always was."""

TRACKING_COLUMNS = (
    "driven_peak_lateral_accel", "driven_rms_lateral_accel", "driven_lateral_jerk",
    "driven_duration", "driven_reward", "driven_meets_limit", "driven_exceeds",
    "max_lateral_tracking_error", "max_steering_angle", "max_steering_rate",
    "steering_saturated", "settle_time", "tracking_ok", "tracking_physical",
)  # fmt: skip
"""The columns tracking appends to ``episodes.csv`` (:data:`CSV_COLUMNS`' notes)."""

TRACKING_FLAGS = (
    "driven_meets_limit", "driven_exceeds", "steering_saturated", "tracking_ok",
    "tracking_physical",
)  # fmt: skip
"""The bool columns of :data:`TRACKING_COLUMNS` (0/1 in the CSV)."""

SUMMARY_COLUMNS = (
    "duration", "peak_lateral_accel", "meets_limit", "collision", "reward", "oracle_reward",
    "abs_sx_error", "clamped", "head_p", "head_bp", "lateral_jerk", "rms_lateral_jerk", "planned",
)  # fmt: skip
"""Per-policy columns kept for the summary (``head_p``: the P head planned; ``head_bp``: the
policy is a gated planner's B or P head)."""

TRACKING_SUMMARY_COLUMNS = (
    "driven_peak_lateral_accel", "driven_duration", "driven_lateral_jerk",
    "max_lateral_tracking_error", "driven_reward", "driven_exceeds", "steering_saturated",
    "tracking_ok", "tracking_physical",
)  # fmt: skip
"""The summary columns tracking adds (:func:`summary_columns`)."""


def csv_columns(tracking: bool = False) -> tuple[str, ...]:
    """``episodes.csv``'s columns: :data:`CSV_COLUMNS`, then with ``tracking``
    :data:`TRACKING_COLUMNS`."""
    return CSV_COLUMNS + TRACKING_COLUMNS if tracking else CSV_COLUMNS


def summary_columns(tracking: bool = False) -> tuple[str, ...]:
    """The per-policy summary columns: :data:`SUMMARY_COLUMNS`, then with ``tracking``
    :data:`TRACKING_SUMMARY_COLUMNS`."""
    return SUMMARY_COLUMNS + TRACKING_SUMMARY_COLUMNS if tracking else SUMMARY_COLUMNS


@dataclass(frozen=True)
class ShardJob:
    """What one shard needs: everything is plain data, so it pickles to any process or node.

    Attributes:
        index: shard number, from 0.
        start: first episode index of the shard.
        seeds: the shard's episode seeds, uint32, shape (n,).
        policies: policy specs to build (the study's, minus skipped ones), in table order.
        traffic: ``"synthetic"`` or ``"highway"``.
        lane_width: S_y, m.
        safety_check: highway collision check.
        records: format of the episode records, ``"csv"`` or ``"parquet"`` (pyarrow).
        family: the trajectory family scored (``"cubic"`` or ``"quintic"``).
        tracking: None (the planned curves are scored), or the tracking settings as plain data
            (``StudyArgs.tracking_config``: a mapping
            :func:`lc_env.tracking.simulate.tracking_config` takes): every planned lane change
            is then driven and the :data:`TRACKING_COLUMNS` are added.
    """

    index: int
    start: int
    seeds: np.ndarray
    policies: tuple[str, ...]
    traffic: str
    lane_width: float
    safety_check: str
    records: str = "csv"
    family: str = "cubic"
    tracking: dict[str, Any] | None = None

    @property
    def stop(self) -> int:
        """One past the shard's last episode index."""
        return self.start + len(self.seeds)

    def describe(self) -> str:
        """``shard 3 (episodes 600–799)`` for messages."""
        return f"shard {self.index} (episodes {self.start}–{self.stop - 1})"


@dataclass(frozen=True)
class ShardOutput:
    """What :func:`run_shard` returns.

    Attributes:
        index: the job's shard number.
        episodes: episodes in the shard.
        scenarios: ``.npy`` bytes of the (n, 3) float64 scenarios [V_s m/s, S_x,min m, S_x,max m].
        columns: ``.npz`` bytes with ``"<j>/<column>"`` arrays (j: policy position), the
            summary columns (:func:`summary_columns`) of every policy.
        rows: per policy (same order), the shard's episode records: ``episodes.csv`` rows
            (UTF-8, no header) or one Parquet file's bytes (:func:`parquet_schema`).
        seconds: wall time of the shard in the process that ran it.
    """

    index: int
    episodes: int
    scenarios: bytes
    columns: bytes
    rows: tuple[bytes, ...]
    seconds: float


def plan_shards(episodes: int, shard_episodes: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` blocks of at most ``shard_episodes`` consecutive episodes."""
    return [(a, min(a + shard_episodes, episodes)) for a in range(0, episodes, shard_episodes)]


_Episodes: TypeAlias = tuple[
    np.ndarray, dict[str, Choice], dict[str, np.ndarray], dict[str, np.ndarray]
]
"""What a shard's episodes gave, before scoring: the (n, 3) scenarios, and per policy name its
choices, collisions (n,) and minimum gaps (n,)."""

_POLICIES: dict[tuple[Any, ...], list[Policy]] = {}  # built once per process and study setup


def remember_policies(
    specs: tuple[str, ...], lane_width: float, policies: list[Policy], family: str = "cubic"
) -> None:
    """Let shards run in this process use policies already built here (the serial study)."""
    _POLICIES.clear()
    _POLICIES[(tuple(specs), lane_width, family)] = list(policies)


def _policies(job: ShardJob) -> list[Policy]:
    key = (job.policies, job.lane_width, job.family)
    if key not in _POLICIES:
        _POLICIES.clear()
        _POLICIES[key] = [
            make_policy(spec, job.lane_width, family=job.family) for spec in job.policies
        ]
    return _POLICIES[key]


def _synthetic(job: ShardJob, policies: list[Policy]) -> _Episodes:
    X = synthetic_scenarios_for_seeds(job.seeds.tolist(), job.lane_width)
    n = len(X)
    choices = {p.name: p.choose(X) for p in policies}
    collisions = {p.name: np.zeros(n, dtype=bool) for p in policies}
    gaps = {p.name: np.full(n, np.inf) for p in policies}
    return X, choices, collisions, gaps


def _highway(job: ShardJob, policies: list[Policy]) -> _Episodes:
    from lc_env.env import LaneChangeEnv

    # One environment per family scored: a peer planner's lane changes are quintic whatever
    # the study's family; the same seed gives the same scenario in each (they are
    # family-independent), so every policy sees the same traffic.
    envs: dict[str, LaneChangeEnv] = {}
    for fam in [job.family, *(p.family for p in policies if p.family)]:
        if fam not in envs:
            envs[fam] = LaneChangeEnv(traffic="highway", lane_width=job.lane_width,
                                      safety_check=job.safety_check, family=fam)  # fmt: skip
    n = len(job.seeds)
    X = np.empty((n, 3))
    # Per policy: each episode's sx, head, clamped and planned (elements of its Choice).
    parts: dict[str, tuple[list[Any], list[Any], list[Any], list[Any]]] = {
        p.name: ([], [], [], []) for p in policies
    }
    collisions = {p.name: np.zeros(n, dtype=bool) for p in policies}
    gaps = {p.name: np.full(n, np.inf) for p in policies}
    try:
        for i, s in enumerate(job.seeds.tolist()):
            for env in envs.values():
                env.reset(seed=int(s))
            sc = envs[job.family].scenario
            assert sc is not None  # reset() drew it
            X[i] = (sc.speed, sc.sx_min, sc.sx_max)
            for p in policies:
                c = choose_in_scenario(p, sc)
                if c.planned[0]:
                    _, info = envs[p.family or job.family].evaluate(float(c.sx[0]))
                    collisions[p.name][i] = info["collision"]
                    gaps[p.name][i] = info["min_gap"]
                for store, value in zip(parts[p.name], (c.sx, c.head, c.clamped, c.planned)):
                    store.append(value[0])
    finally:
        for env in envs.values():
            env.close()
    choices = {
        name: Choice(
            np.array(sx, dtype=np.float64),
            np.array(head),
            np.array(cl, dtype=bool),
            np.array(ok, dtype=bool),
        )  # fmt: skip
        for name, (sx, head, cl, ok) in parts.items()
    }
    return X, choices, collisions, gaps


def _planned(X: np.ndarray, choice: Choice) -> tuple[np.ndarray, np.ndarray]:
    """(which rows the policy planned (n,) bool, their S_x): each clipped to its scenario's
    range, which float32 observations can miss by a rounding."""
    ok = np.asarray(choice.planned, dtype=bool)
    return ok, np.clip(choice.sx[ok], X[ok, 1], X[ok, 2])


def _score(
    p: Policy,
    X: np.ndarray,
    choice: Choice,
    collision: np.ndarray,
    gap: np.ndarray,
    lane_width: float,
    family: str = "cubic",
    driven: Driven | None = None,
) -> dict[str, np.ndarray]:
    """The policy's record columns: its planned episodes scored as ``p.family`` (or the
    study's ``family``); unplanned ones NaN in every trajectory column (CSV_COLUMNS). With
    ``driven`` (its planned lane changes driven, :func:`_drive`), the TRACKING_COLUMNS too."""
    family = p.family or family
    ok, sx = _planned(X, choice)
    speed, lo, hi = X[ok, 0], X[ok, 1], X[ok, 2]
    s = score(sx, speed, lo, hi, profile_limit(p.profile), lane_width, collision[ok], family=family)
    head = np.asarray(choice.head).astype(str)
    n = len(X)

    def full(values: npt.ArrayLike, fill: float = np.nan) -> np.ndarray:
        values = np.asarray(values)
        out = np.full(n, fill, dtype=np.float64 if values.dtype.kind == "f" else values.dtype)
        out[ok] = values
        return out

    out = {
        "sx": full(sx),
        "duration": full(s.duration),
        "peak_lateral_accel": full(s.peak_lateral_accel),
        "meets_limit": full(s.meets_limit, False),
        "reward": full(s.reward),
        "collision": full(np.asarray(s.collision, dtype=bool), False),
        "min_gap": gap,
        "head": head,
        "clamped": np.asarray(choice.clamped, dtype=bool),
        "sx_star": full(s.sx_star),
        "abs_sx_error": full(np.abs(sx - s.sx_star)),
        "oracle_reward": full(s.reward + s.regret),
        "head_p": head == "P",
        "head_bp": np.isin(head, ["B", "P"]),
        "lateral_jerk": full(s.lateral_jerk),
        "rms_lateral_jerk": full(s.rms_lateral_jerk),
        "endpoint_accel_step": full(s.endpoint_accel_step),
        "family": np.full(n, family),
        "planned": ok,
    }
    if driven is not None:
        driven_cols = _driven_columns(driven, profile_limit(p.profile), lane_width,
                                      collision[ok], family)  # fmt: skip
        out |= {name: full(driven_cols[name], fill) for name, fill in _TRACKING_FILL.items()}
    return out


_TRACKING_FILL = {c: False if c in TRACKING_FLAGS else np.nan for c in TRACKING_COLUMNS}
"""What an unplanned row holds in each tracking column."""


def _driven_columns(
    d: Driven, a_lim: float, lane_width: float, collision: np.ndarray, family: str
) -> dict[str, np.ndarray]:
    """The TRACKING_COLUMNS of a policy's planned rows (``d``: their lane changes driven), its
    profile's limit ``a_lim`` (m/s²) and their collisions."""
    from lc_env.tracking.scores import driven_info, driven_reward

    info = driven_info(d, a_lim)
    info["driven_reward"] = driven_reward(d, a_lim, lane_width, collision, RewardConfig(),
                                          _family(family))  # fmt: skip
    info["driven_exceeds"] = d.peak_lateral_accel > 1.05 * a_lim
    return {c: np.asarray(info[c]) for c in TRACKING_COLUMNS}


def _drive(job: ShardJob, policies: list[Policy], X: np.ndarray,
           choices: dict[str, Choice]) -> dict[str, Driven]:  # fmt: skip
    """Every policy's planned lane changes driven on the vehicle model (``job.tracking``), in
    one :func:`~lc_env.tracking.simulate.track` call per family: the distinct (V_s, S_x) of
    all policies together, each once (policies that agree, or take a range end, share them)."""
    from lc_env.tracking.simulate import Driven, track

    groups: dict[str, list[tuple[str, np.ndarray]]] = {}  # family: [(policy, rows (m, 2))]
    for p in policies:
        ok, sx = _planned(X, choices[p.name])
        groups.setdefault(p.family or job.family, []).append((p.name, np.stack([X[ok, 0], sx], 1)))
    out: dict[str, Driven] = {}
    for fam, parts in groups.items():
        rows = np.concatenate([r for _, r in parts])
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        d = track(unique[:, 0], unique[:, 1], job.lane_width, fam, job.tracking)
        assert not isinstance(d, tuple)  # no trace asked for
        starts = itertools.accumulate((len(r) for _, r in parts), initial=0)
        for (name, r), a in zip(parts, starts):
            idx = inverse[a : a + len(r)]
            out[name] = Driven(**{f.name: getattr(d, f.name)[idx] for f in fields(Driven)})
    return out


def _prefixes(job: ShardJob, X: np.ndarray) -> list[str]:
    """The scenario part of each row (episode, seed, V_s, S_x,min, S_x,max), the same for
    every policy, so it is formatted once per shard."""
    return [
        f"{i},{s},{v!r},{lo!r},{hi!r},"
        for i, s, v, lo, hi in zip(
            range(job.start, job.stop),
            job.seeds.tolist(),
            X[:, 0].tolist(),
            X[:, 1].tolist(),
            X[:, 2].tolist(),
        )
    ]


def _rows(prefixes: list[str], p: Policy, r: dict[str, np.ndarray]) -> bytes:
    """The policy's ``episodes.csv`` rows: floats as ``repr`` (exact), bools as 0/1.

    Formatted by hand rather than by ``csv.writer``, which took twice as long (formatting is
    most of a synthetic shard's time); only the policy name and profile can need CSV quoting,
    and they go through ``csv.writer`` once.
    """
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow((p.name, p.profile))
    middle = buf.getvalue() + ","
    cols = zip(
        prefixes, r["sx"].tolist(), r["duration"].tolist(), r["peak_lateral_accel"].tolist(),
        r["meets_limit"].tolist(), r["reward"].tolist(), r["collision"].tolist(),
        r["min_gap"].tolist(), r["head"].tolist(), r["clamped"].tolist(), r["sx_star"].tolist(),
        r["abs_sx_error"].tolist(), r["lateral_jerk"].tolist(), r["rms_lateral_jerk"].tolist(),
        r["endpoint_accel_step"].tolist(), r["planned"].tolist(),
        _tracking_tails(r) if "driven_reward" in r else itertools.repeat(""),
    )  # fmt: skip
    family = r["family"][0] if len(r["family"]) else ""
    text = "".join(
        [
            f"{pre}{middle}{sx!r},{T!r},{pk!r},{ok:d},{rew!r},{col:d},{gap!r},{head},{cl:d},"
            f"{star!r},{err!r},{jk!r},{rms!r},{step!r},{family},{planned:d}{tail}\n"
            for pre, sx, T, pk, ok, rew, col, gap, head, cl, star, err, jk, rms, step, planned,
            tail in cols
        ]
    )  # fmt: skip
    return text.encode("utf-8")


def _tracking_tails(r: dict[str, np.ndarray]) -> list[str]:
    """Each row's TRACKING_COLUMNS as the end of its CSV line (``,`` first): floats as
    ``repr``, flags as 0/1."""
    form = "".join(",{:d}" if c in TRACKING_FLAGS else ",{!r}" for c in TRACKING_COLUMNS)
    return [form.format(*values) for values in zip(*(r[c].tolist() for c in TRACKING_COLUMNS))]


def parquet_schema(tracking: bool = False) -> pa.Schema:
    """The Arrow schema of ``episodes.parquet``: the CSV's columns (:func:`csv_columns`),
    typed (pyarrow)."""
    import pyarrow as pa

    types = {"episode": pa.int64(), "seed": pa.int64(), "policy": pa.string(),
             "profile": pa.string(), "meets_limit": pa.bool_(), "collision": pa.bool_(),
             "head": pa.string(), "clamped": pa.bool_(), "family": pa.string(),
             "planned": pa.bool_()}  # fmt: skip
    types |= {c: pa.bool_() for c in TRACKING_FLAGS}
    return pa.schema([(c, types.get(c, pa.float64())) for c in csv_columns(tracking)])


def _parquet(job: ShardJob, X: np.ndarray, p: Policy, r: dict[str, np.ndarray]) -> bytes:
    """The policy's records as one Parquet file (zstd-compressed columns)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(X)
    cols = {"episode": np.arange(job.start, job.stop, dtype=np.int64),
            "seed": job.seeds.astype(np.int64), "speed": X[:, 0], "sx_min": X[:, 1],
            "sx_max": X[:, 2], "policy": np.full(n, p.name), "profile": np.full(n, p.profile)}  # fmt: skip
    tracking = job.tracking is not None
    cols |= {c: r[c] for c in csv_columns(tracking) if c not in cols}
    table = pa.table({c: cols[c] for c in csv_columns(tracking)}, schema=parquet_schema(tracking))
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    return buf.getvalue()


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def run_shard(job: ShardJob) -> ShardOutput:
    """Run every policy of ``job`` on its episodes and return the records (module notes).

    A pure function of ``job``: the same job gives the same bytes in any process.
    """
    t0 = time.perf_counter()
    policies = _policies(job)
    runner = _synthetic if job.traffic == "synthetic" else _highway
    X, choices, collisions, gaps = runner(job, policies)
    driven = _drive(job, policies, X, choices) if job.tracking is not None else {}
    columns: dict[str, np.ndarray] = {}
    rows: list[bytes] = []
    prefixes = _prefixes(job, X) if job.records == "csv" else None
    for j, p in enumerate(policies):
        r = _score(p, X, choices[p.name], collisions[p.name], gaps[p.name], job.lane_width,
                   job.family, driven.get(p.name))  # fmt: skip
        for name in summary_columns(job.tracking is not None):
            columns[f"{j}/{name}"] = np.ascontiguousarray(r[name])
        rows.append(_rows(prefixes, p, r) if prefixes is not None else _parquet(job, X, p, r))
    buf = io.BytesIO()
    # mypy cannot tell that no key ("<j>/<column>") is savez's keyword allow_pickle. Passing that
    # keyword explicitly is no fix: older numpy (>= 1.24 is supported) has no such keyword, and
    # would store it as one more array.
    np.savez(buf, **columns)  # type: ignore[arg-type]
    return ShardOutput(
        job.index, len(X), _npy(X), buf.getvalue(), tuple(rows), time.perf_counter() - t0
    )
