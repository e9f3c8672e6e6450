"""The range of every numeric ``lc-planner`` flag, in one table (``docs/limits.md`` is generated
from it).

:func:`check_flags` checks a parsed command line against :data:`FLAG_RANGES` before the command
does any work, so an out-of-range value is one line and exit status 2, with nothing written.
The commands' own checks (``Args`` and the configs they build) still run after it: they refuse
what only a combination of flags makes wrong (``--sx-min`` ≥ ``--sx-max``, ``--seed + --n`` ≥
2⁶³, ``learning_starts`` ≥ ``timesteps``, ...). The physical ranges are
:mod:`lc_env.bounds`', shared with the API; the size ranges reference the constants the
configs check, so each is defined once.

How long a run may take: each maximum is per flag. The counts are bounded so that one flag at
its maximum and the others at their defaults stays under a day on the 2-core build machine,
where that was measured (the ``why`` of each row says so); a combination of several large
values multiplies (rows × epochs, runs × timesteps), which the table does not forbid: a user
with a cluster may want it.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from dataclasses import dataclass

from lc_env.bounds import LANE_WIDTH, LENGTH, PHYSICAL, SPEED, Bound
from lc_env.constants import mps_to_kmh
from planner.agents.config import (
    LEARNING_RATE_RANGE,
    MAX_ACTION_NOISE,
    MAX_BUFFER_SIZE,
    MAX_ENT_COEF,
    MAX_TIMESTEPS,
    MAXIMA,
)
from planner.agents.config import MAX_LAYER_WIDTH as AGENT_MAX_WIDTH
from planner.datasets import MAX_ROWS
from planner.evaluation.config import (
    MAX_EPISODES,
    MAX_SHARD_EPISODES,
    MAX_WORKERS,
)
from planner.evaluation.scenarios import MAX_SCENARIOS
from planner.labels import MAX_LABEL_WORKERS
from planner.perf.harness import MAX_REPEAT
from planner.tracking import MAX_ACTUATOR_LAG
from planner.training.config import MAX_EPOCHS, MAX_LAYER_WIDTH, MAX_PHYSICS_DEGREE, MAX_THREADS
from planner.training.limits import (
    GATE_C_RANGE,
    HUBER_DELTA_RANGE,
    MAX_DELTA,
    MAX_TAU_VALUES,
    VARPI_RANGE,
)

__all__ = ["FlagRange", "FLAG_RANGES", "SEED_MAX", "SB3_SEED_MAX", "check_flags", "ranges_of"]

SEED_MAX = 2**63 - 1
"""Largest seed of the commands seeded through NumPy and torch (both take 64-bit seeds)."""
SB3_SEED_MAX = 2**32 - 1
"""Largest seed of an SB3 agent: SB3 seeds NumPy's legacy generator, which takes 32-bit seeds."""


@dataclass(frozen=True)
class FlagRange:
    """The closed range ``[minimum, maximum]`` of one or more flags of one or more commands.

    Attributes:
        commands: the subcommands (``"plan"``, ``"train"``, ...).
        flags: the flags (``"--seed"``), each present in every command listed.
        minimum, maximum: the range, in ``unit``; ints for an integer flag.
        unit: the unit as the flag takes it (``"km/h"``, ``"m"``; "" for a count).
        why: the reason for the range, for the docs.
        constant: where the maximum is defined (for scripts and the docs; "" if here).
    """

    commands: tuple[str, ...]
    flags: tuple[str, ...]
    minimum: float
    maximum: float
    unit: str
    why: str
    constant: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum)):
            raise ValueError(f"a flag range must be finite, got {self}")
        if not self.minimum <= self.maximum:
            raise ValueError(f"a flag range's minimum exceeds its maximum: {self}")

    @property
    def integer(self) -> bool:
        """Whether the flags take integers (both ends are ints)."""
        return isinstance(self.minimum, int) and isinstance(self.maximum, int)

    def text(self) -> str:
        """The range as the messages and the docs write it, e.g. ``[1, 100] m/s``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"[{_number(self.minimum)}, {_number(self.maximum)}]{unit}"

    def check(self, flag: str, value: object) -> None:
        """Refuse ``value`` of ``flag`` outside the range with a ``ValueError`` naming both."""
        if isinstance(value, str):  # a flag that also takes words (--baseline-rows all)
            try:  # a number written in the word is checked (--ent-coef 1e308, auto_1e308)
                value = float(value.removeprefix("auto_"))
            except ValueError:
                return  # a word: the command's own check reads it
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{flag} must be a number in {self.text()}, got {value!r}")
        if not self.minimum <= value <= self.maximum:  # (False for NaN)
            kind = "an integer" if self.integer else "a number"
            digits = len(str(abs(value))) if isinstance(value, int) else 0
            shown = f"an integer of {digits} digits" if digits > 20 else repr(value)
            raise ValueError(f"{flag} must be {kind} in {self.text()}, got {shown}")


def _number(x: float) -> str:
    """A bound as the docs write it: ints with thousands separators, powers of two named."""
    if isinstance(x, int):
        for k in (63, 32):
            if x == 2**k - 1:
                return f"2^{k} − 1"
        return f"{x:,}"
    return f"{x:g}"


def _physical(bound: Bound, commands: tuple[str, ...], flags: tuple[str, ...]) -> FlagRange:
    return FlagRange(
        commands, flags, bound.minimum, bound.maximum, bound.unit, bound.why, "lc_env.bounds"
    )


_TRAINING = ("train", "personalize")
_AGENTS = ("train-agent", "sweep")
_WIDTH_WHY = "a hidden layer of 4,096 units is already 16 M weights: far beyond this problem"
_SEED_WHY = "NumPy's and torch's generators take 64-bit seeds"
_SB3_SEED_WHY = "SB3 seeds NumPy's legacy generator, which takes 32-bit seeds"
_THREADS_WHY = "more threads than any machine this runs on has cores"
_STEPS_WHY = (
    "TD3 trained 50,000 steps in 42 s on the 2-core build machine: the most is about 12 hours "
    "there (a sweep runs one such run per algorithm, profile and seed)"
)

FLAG_RANGES: tuple[FlagRange, ...] = (
    # --- physical inputs (lc_env.bounds) ---
    FlagRange(
        ("plan",), ("--speed-kmh",), mps_to_kmh(SPEED.minimum), mps_to_kmh(SPEED.maximum),
        "km/h", SPEED.why + " (lc_env.bounds.SPEED in km/h)", "lc_env.bounds",
    ),
    _physical(LENGTH, ("plan",), ("--sx-min", "--sx-max")),
    _physical(
        LANE_WIDTH,
        ("plan", "train-agent", "scenarios", "personalize", "benchmark", "render"),
        ("--lane-width",),
    ),
    # --- seeds ---
    FlagRange(("train",), ("--seed", "--data-seed", "--split-seed"), 0, SEED_MAX, "", _SEED_WHY),
    FlagRange(("datasets", "scenarios", "personalize", "benchmark", "render"), ("--seed",), 0,
              SEED_MAX, "", _SEED_WHY),
    FlagRange(("train-agent",), ("--seed",), 0, SB3_SEED_MAX, "", _SB3_SEED_WHY),
    FlagRange(("sweep",), ("--seeds",), 0, SB3_SEED_MAX, "", _SB3_SEED_WHY),
    # --- rows, scenarios, episodes ---
    FlagRange(
        ("train",), ("--n-comfort", "--n-mobility", "--n-baseline"), 10, MAX_ROWS, "rows",
        "at least 10 rows for the 80/10/10 split; an epoch of 10⁷ rows takes about 12 "
        "minutes at the measured 1.4 s per epoch of 20,580 rows (early stopping ends a run)",
        "planner.datasets.MAX_ROWS",
    ),
    FlagRange(("datasets",), ("--n",), 1, MAX_ROWS, "rows", "as train's row counts",
              "planner.datasets.MAX_ROWS"),
    FlagRange(("scenarios",), ("--n",), 1, MAX_SCENARIOS, "scenarios",
              "one draw holds 32 bytes a scenario: 0.32 GB at the most", "planner.evaluation.scenarios.MAX_SCENARIOS"),
    FlagRange(
        ("benchmark",), ("--episodes",), 1, MAX_EPISODES, "episodes",
        "10⁶ synthetic episodes took 444 s on the 2-core build machine, so the most is about "
        "12 hours there; highway traffic ran 19 episodes/s per worker, so a day holds about "
        "1.7·10⁶ of its episodes on 2 cores (larger highway studies are for --ray clusters); "
        "a memory and disk estimate is checked too",
        "planner.evaluation.config.MAX_EPISODES",
    ),
    FlagRange(("benchmark",), ("--shard-episodes",), 1, MAX_SHARD_EPISODES, "episodes",
              "a running shard holds 1.2 kB per episode and policy (the memory estimate below)",
              "planner.evaluation.config.MAX_SHARD_EPISODES"),
    FlagRange(
        ("personalize",), ("--baseline-rows",), 5, MAX_ROWS, "rows",
        "the gate needs 5 rows of each domain; at most every baseline validation row is used "
        "(also 'all' or 'Nx')", "planner.datasets.MAX_ROWS",
    ),
    # --- training of the planners ---
    FlagRange(_TRAINING, ("--max-epochs", "--patience"), 1, MAX_EPOCHS, "epochs",
              "the shipped models stop near 600 epochs; 50,000 epochs of the paper's 20,580 "
              "training rows take about 20 hours at the measured 1.4 s an epoch", "planner.training.config.MAX_EPOCHS"),
    FlagRange(("train",), ("--p-hidden",), 0, MAX_LAYER_WIDTH, "units",
              "0: a linear P head; " + _WIDTH_WHY, "planner.training.config.MAX_LAYER_WIDTH"),
    FlagRange(("personalize",), ("--p-hidden",), 1, MAX_LAYER_WIDTH, "units", _WIDTH_WHY,
              "planner.training.config.MAX_LAYER_WIDTH"),
    FlagRange(("train",), ("--residual-hidden",), 1, MAX_LAYER_WIDTH, "units", _WIDTH_WHY,
              "planner.training.config.MAX_LAYER_WIDTH"),
    FlagRange(("train",), ("--huber-delta",), *HUBER_DELTA_RANGE, "",
              "δ of eq. (18) in the standardised (unit-variance) target scale: below 10⁻³ "
              "the loss is nearly L1, above 100 nearly the squared error",
              "planner.training.limits.HUBER_DELTA_RANGE"),
    FlagRange(("train",), ("--threads",), 1, MAX_THREADS, "threads", _THREADS_WHY,
              "planner.training.config.MAX_THREADS"),
    FlagRange(("personalize",), ("--physics-degree",), 0, MAX_PHYSICS_DEGREE, "",
              "a polynomial of degree 10 in ln V_s is far more than a speed law needs",
              "planner.training.config.MAX_PHYSICS_DEGREE"),
    FlagRange(("personalize",), ("--split",), 0.001, 0.998, "",
              "three fractions > 0 that sum to 1 (validation and held-out keep 5 records each)"),
    # --- the gate ---
    FlagRange(("personalize",), ("--tau-min", "--tau-max"), 0.0, 1.0, "",
              "τ is a probability"),
    FlagRange(("personalize",), ("--tau-step",), 1.0 / MAX_TAU_VALUES, 1.0, "",
              "each τ is one pass over the gate's validation rows: at most 10,000 of them",
              "planner.training.limits.MAX_TAU_VALUES"),
    FlagRange(("personalize",), ("--varpi",), *VARPI_RANGE, "",
              "ϖ > 0 weighs the baseline-protection term of J; a weight of 10⁶ either way "
              "already lets one term decide alone", "planner.training.limits.VARPI_RANGE"),
    FlagRange(("personalize",), ("--delta",), 0.0, MAX_DELTA, "m",
              "the tolerated rise of the baseline RMSE, at most the longest lane change",
              "planner.training.limits.MAX_DELTA"),
    FlagRange(("personalize",), ("--gate-c",), *GATE_C_RANGE, "",
              "scikit-learn's inverse regularisation C > 0; beyond 10⁶ it is unregularised",
              "planner.training.limits.GATE_C_RANGE"),
    # --- SB3 agents ---
    FlagRange(_AGENTS, ("--timesteps",), 1, MAX_TIMESTEPS, "steps", _STEPS_WHY,
              "planner.agents.config.MAX_TIMESTEPS"),
    FlagRange(_AGENTS, ("--eval-freq",), 1, MAX_TIMESTEPS, "steps", "at most the timesteps",
              "planner.agents.config.MAX_TIMESTEPS"),
    FlagRange(_AGENTS, ("--eval-episodes",), 1, MAXIMA["eval_episodes"], "episodes",
              "each evaluation runs them all through the agent",
              "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--learning-starts",), 0, MAX_TIMESTEPS, "steps",
              "below the timesteps", "planner.agents.config.MAX_TIMESTEPS"),
    FlagRange(("train-agent",), ("--n-envs",), 1, MAXIMA["n_envs"], "envs",
              "parallel environments; the rollout buffers grow with them",
              "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--net-arch",), 1, AGENT_MAX_WIDTH, "units",
              "the agent artifact refuses wider layers", "planner.agents.config.MAX_LAYER_WIDTH"),
    FlagRange(("train-agent",), ("--learning-rate",), *LEARNING_RATE_RANGE, "",
              "Adam's step size, far beyond any use either way (SB3's defaults: 3·10⁻⁴ to "
              "10⁻³)", "planner.agents.config.LEARNING_RATE_RANGE"),
    FlagRange(("train-agent",), ("--batch-size", "--train-freq", "--n-steps"), 1,
              MAXIMA["batch_size"], "", "SB3's sizes; 10⁶ is beyond any useful value here",
              "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--buffer-size",), 1, MAX_BUFFER_SIZE, "transitions",
              "SB3 allocates the buffer whole: about 40 bytes a transition, 0.4 GB at most",
              "planner.agents.config.MAX_BUFFER_SIZE"),
    FlagRange(("train-agent",), ("--gradient-steps",), -1, MAXIMA["train_freq"], "",
              "-1: as many as steps collected (0 is refused)", "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--n-epochs",), 1, MAXIMA["n_epochs"], "epochs",
              "PPO's passes over each rollout", "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--gamma",), 0.0, 1.0, "", "a discount factor"),
    FlagRange(("train-agent",), ("--ent-coef",), 0.0, MAX_ENT_COEF, "",
              "the entropy bonus's weight (or 'auto', 'auto_<initial weight>'), far beyond any "
              "use at 100 (SB3's 'auto' starts at 1)", "planner.agents.config.MAX_ENT_COEF"),
    FlagRange(("train-agent",), ("--action-noise",), 0.0, MAX_ACTION_NOISE, "",
              "σ of the exploration noise on actions in [-1, 1]: beyond 10 nearly every "
              "action is clipped to a bound", "planner.agents.config.MAX_ACTION_NOISE"),
    FlagRange(("train-agent",), ("--threads",), 1, MAXIMA["threads"], "threads", _THREADS_WHY,
              "planner.agents.config.MAXIMA"),
    FlagRange(("train-agent",), ("--verbose",), 0, 2, "", "SB3's verbosity levels"),
    FlagRange(("sweep",), ("--workers", "--threads"), 1, 256, "", _THREADS_WHY),
    # --- the study, rendering, the harness ---
    FlagRange(("benchmark",), ("--workers", "--worker-threads"), 1, MAX_WORKERS, "",
              _THREADS_WHY, "planner.evaluation.config.MAX_WORKERS"),
    FlagRange(("benchmark", "datasets", "render", "train"), ("--actuator-lag",), 0.0,
              MAX_ACTUATOR_LAG, "s",
              "a first-order steering lag of a second is far slower than any power steering; "
              "the tracking controller refuses more (only with --tracking ks or st)",
              "planner.tracking.MAX_ACTUATOR_LAG"),
    FlagRange(("datasets", "train"), ("--workers",), 1, MAX_LABEL_WORKERS, "",
              _THREADS_WHY, "planner.labels.MAX_LABEL_WORKERS"),
    FlagRange(("render",), ("--fps",), 1.0, 100.0, "frames/s",
              "what a GIF viewer shows (GIF delays are in hundredths of a second)"),
    FlagRange(("perf",), ("--repeat",), 1, MAX_REPEAT, "runs",
              "the default 5 repeats took 80 s on the 2-core build machine, so 1,000 take "
              "about 4.5 hours (--training trains the five models once, not per repeat)",
              "planner.perf.harness.MAX_REPEAT"),
)  # fmt: skip
"""Every numeric flag of every subcommand, with its range (a test checks none is missing)."""


def ranges_of(command: str) -> Iterator[tuple[str, FlagRange]]:
    """``(flag, range)`` of every numeric flag of ``command``."""
    for r in FLAG_RANGES:
        if command in r.commands:
            for flag in r.flags:
                yield flag, r


def dest(flag: str) -> str:
    """The argparse destination of ``flag`` (``--speed-kmh`` → ``speed_kmh``)."""
    return flag.removeprefix("--").replace("-", "_")


def check_flags(command: str, ns: argparse.Namespace) -> None:
    """Refuse any numeric flag of ``command`` in the parsed ``ns`` outside its range
    (:data:`FLAG_RANGES`): a ``ValueError`` naming the flag, its value and the range. A flag
    not given (None) and the values of a multi-valued flag are each checked."""
    for flag, r in ranges_of(command):
        value = getattr(ns, dest(flag), None)
        if value is None:
            continue
        for v in value if isinstance(value, (list, tuple)) else (value,):
            r.check(flag, v)


def markdown_table() -> str:
    """The table of ``docs/limits.md``: one line per range."""
    lines = ["| command | option | range | why | constant |", "|---|---|---|---|---|"]
    for r in FLAG_RANGES:
        flags = ", ".join(f"`{f}`" for f in r.flags)
        where = f"`{r.constant}`" if r.constant else ""
        lines.append(f"| {', '.join(r.commands)} | {flags} | {r.text()} | {r.why} | {where} |")
    return "\n".join(lines) + "\n"


def physical_table() -> str:
    """The table of :data:`lc_env.bounds.PHYSICAL` for ``docs/limits.md``."""
    lines = ["| argument | quantity | range | why |", "|---|---|---|---|"]
    for name, b in PHYSICAL.items():
        lines.append(f"| `{name}` | {b.quantity} | {b.text()} | {b.why} |")
    return "\n".join(lines) + "\n"
