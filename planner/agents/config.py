"""What an agent training run depends on: the typed ``Args`` of ``lc-planner train-agent``.

No torch or Stable-Baselines3 here, so the command line (whose flags are generated from
:class:`Args`) builds its help without loading them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from lc_env.bounds import LANE_WIDTH
from lc_env.constants import DEFAULT_LANE_WIDTH, TRAFFIC_SOURCES
from lc_env.profiles import PROFILES, profile_limit
from lc_env.validation import require_choice, require_float, require_int
from planner.arguments import arg

__all__ = ["ALGORITHMS", "VEC_ENVS", "OBS_NORMS", "DEFAULT_TIMESTEPS", "Args", "SweepArgs"]

ALGORITHMS = ("sac", "td3", "ppo")
"""Algorithms the training command supports (Stable-Baselines3 class names, lower case)."""
MAX_LAYERS = 16
"""Most hidden layers an agent's network may have (the agent artifact refuses more)."""
MAX_LAYER_WIDTH = 4096
"""Widest hidden layer an agent's network may have (the agent artifact refuses wider)."""

MAX_TIMESTEPS = 50_000_000
"""Most environment steps (``timesteps``, ``learning_starts``, ``eval_freq``): TD3 trained
50,000 steps in 42 s on the 2-core build machine (docs/rl.md), so the most is about 12 hours
there, under a day."""
LEARNING_RATE_RANGE = (1e-8, 1.0)
"""Adam's step size, far beyond any use either way (SB3's defaults: 3·10⁻⁴ to 10⁻³)."""
MAX_ACTION_NOISE = 10.0
"""Largest σ of the exploration noise on actions in [-1, 1]: beyond it nearly every action is
clipped to a bound."""
MAX_ENT_COEF = 100.0
"""Largest entropy weight (``ent_coef``, or the initial one of ``auto_<value>``): far beyond any
use (SB3's ``auto`` starts at 1)."""
MAX_BUFFER_SIZE = 10_000_000
"""Largest replay buffer: SB3 allocates it whole, about 40 bytes per transition (0.4 GB here)."""
MAXIMA = MappingProxyType({
    "timesteps": MAX_TIMESTEPS, "n_envs": 1024, "batch_size": 1_000_000,
    "buffer_size": MAX_BUFFER_SIZE, "train_freq": 1_000_000, "n_steps": 1_000_000,
    "n_epochs": 10_000, "eval_freq": MAX_TIMESTEPS, "eval_episodes": 1_000_000, "threads": 256,
})  # fmt: skip
"""Largest value of each size option of :class:`Args` (all must be ≥ 1)."""

VEC_ENVS = ("dummy", "subproc", "gym-async", "native")
"""Vectorisation back ends (:func:`planner.agents.envs.make_training_env`)."""

OBS_NORMS = ("bounds", "vecnormalize", "none")
DEFAULT_TIMESTEPS = 50_000
"""Training budget of the shipped agents, chosen by measurement (docs/rl.md)."""


@dataclass(frozen=True)
class Args:
    """Everything a training run depends on; validated on construction.

    Attributes:
        profile: ``baseline`` | ``comfort`` | ``mobility``: the reward's limit.
        traffic: scenario source of the training environments (``synthetic`` | ``highway``).
        algo: ``sac`` | ``td3`` | ``ppo``.
        timesteps: environment steps (= episodes = lane changes) to train for.
        seed: seeds the networks, the exploration and the training environments.
        n_envs: parallel training environments.
        vec_env: ``dummy`` | ``subproc`` (SB3) | ``gym-async`` (``gym.make_vec``) | ``native``
            (the numpy vector env, synthetic traffic only).
        obs_norm: ``bounds`` (fixed map of the observation bounds onto [-1, 1], in the policy),
            ``vecnormalize`` (SB3's running mean/std, folded into the policy afterwards) or
            ``none`` (raw SI observations).
        norm_reward: also normalise rewards with ``VecNormalize``.
        net_arch: hidden layer widths of actor and critic.
        learning_rate, batch_size, gamma: as in SB3.
        buffer_size, learning_starts, train_freq, gradient_steps: off-policy (SAC, TD3).
        action_noise: TD3's Gaussian exploration noise (std, in action units).
        n_steps, n_epochs: PPO's rollout length per environment and epochs per update.
        ent_coef: SAC's entropy coefficient (``"auto"`` or a number) / PPO's (a number).
        eval_freq: environment steps between evaluations; eval_episodes: scenarios per one.
        lane_width: S_y, m.
        tensorboard: TensorBoard log directory (None: no TensorBoard).
        out: artifact directory written at the end (None: nothing written).
        progress: show SB3's progress bar (tqdm + rich).
        threads: torch CPU threads.
        verbose: SB3 verbosity (0, 1, 2).
    """

    profile: str = arg("comfort", "driver profile", choices=PROFILES)
    traffic: str = arg("synthetic", "scenario source", choices=TRAFFIC_SOURCES)
    algo: str = arg("td3", "algorithm", choices=ALGORITHMS)
    timesteps: int = arg(DEFAULT_TIMESTEPS, "environment steps")
    seed: int = arg(0, "seed")
    n_envs: int = arg(4, "parallel environments")
    vec_env: str = arg("dummy", "vectorisation", choices=VEC_ENVS)
    obs_norm: str = arg("bounds", "observation normalisation", choices=OBS_NORMS)
    norm_reward: bool = arg(False, "normalise rewards with VecNormalize")
    net_arch: tuple[int, ...] = arg((64, 64), "hidden widths")
    learning_rate: float = arg(1e-3, "")
    batch_size: int = arg(256, "")
    gamma: float = arg(0.0, "discount; no effect on one-step episodes")
    buffer_size: int = arg(100_000, "SAC/TD3 replay buffer")
    learning_starts: int = arg(1_000, "SAC/TD3")
    train_freq: int = arg(1, "SAC/TD3")
    gradient_steps: int = arg(1, "SAC/TD3")
    action_noise: float = arg(0.1, "TD3 noise std")
    n_steps: int = arg(256, "PPO rollout per env")
    n_epochs: int = arg(10, "PPO epochs")
    ent_coef: str = arg("auto", "SAC 'auto' or number; PPO number")
    eval_freq: int = arg(2_500, "steps between evaluations")
    eval_episodes: int = arg(500, "scenarios per evaluation")
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "S_y, m")
    tensorboard: str | None = arg(
        None, "TensorBoard log directory (needs the tensorboard extra)", metavar="DIR"
    )
    out: str | None = arg(None, "artifact directory to write", metavar="PATH")
    progress: bool = arg(True, "show a progress bar")
    threads: int = arg(1, "torch threads")
    verbose: int = arg(0, "SB3 verbosity")

    def __post_init__(self) -> None:
        require_choice("profile", self.profile, PROFILES)
        require_choice("traffic", self.traffic, TRAFFIC_SOURCES)
        require_choice("algo", self.algo, ALGORITHMS)
        require_choice("vec_env", self.vec_env, VEC_ENVS)
        require_choice("obs_norm", self.obs_norm, OBS_NORMS)
        if self.vec_env == "native" and self.traffic != "synthetic":
            raise ValueError(
                f"vec_env='native' runs traffic='synthetic' only, got traffic={self.traffic!r}; "
                "use dummy, subproc or gym-async"
            )
        for name, most in MAXIMA.items():
            require_int(name, getattr(self, name), minimum=1, maximum=most)
        require_int("learning_starts", self.learning_starts, minimum=0, maximum=MAX_TIMESTEPS)
        # SB3 seeds numpy's legacy generator, which takes seeds below 2**32.
        require_int("seed", self.seed, minimum=0, maximum=2**32 - 1)
        require_int("verbose", self.verbose, minimum=0, maximum=2)
        if require_int("gradient_steps", self.gradient_steps, minimum=-1, maximum=10**6) == 0:
            raise ValueError(
                "gradient_steps must be a non-zero integer (-1: as many as steps collected), got 0"
            )
        self._check_net_arch()
        require_float("learning_rate", self.learning_rate, *LEARNING_RATE_RANGE)
        LANE_WIDTH.check("lane_width", self.lane_width)
        require_float("gamma", self.gamma, 0.0, 1.0)
        require_float("action_noise", self.action_noise, 0.0, MAX_ACTION_NOISE)
        object.__setattr__(self, "ent_coef", self._checked_ent_coef())
        if self.algo == "ppo" and self.batch_size < 2:  # SB3 asserts it (advantage normalisation)
            raise ValueError(f"PPO needs batch_size >= 2, got {self.batch_size}")
        if self.algo == "ppo" and (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"PPO needs n_steps * n_envs ({self.n_steps * self.n_envs}) divisible by "
                f"batch_size ({self.batch_size})"
            )
        if self.algo != "ppo" and self.learning_starts >= self.timesteps:
            raise ValueError(
                f"learning_starts ({self.learning_starts}) must be < timesteps ({self.timesteps})"
            )

    def _check_net_arch(self) -> None:
        if isinstance(self.net_arch, (str, bytes)) or not hasattr(self.net_arch, "__iter__"):
            raise ValueError(f"net_arch must be a sequence of layer widths, got {self.net_arch!r}")
        arch = tuple(self.net_arch)
        if not arch:
            raise ValueError(f"net_arch must be positive layer widths, got {self.net_arch!r}")
        # The agent artifact's limits, checked before training rather than when saving.
        if len(arch) > MAX_LAYERS:
            raise ValueError(f"net_arch may have at most {MAX_LAYERS} layers, got {len(arch)}")
        for i, width in enumerate(arch):
            require_int(f"net_arch[{i}]", width, minimum=1, maximum=MAX_LAYER_WIDTH)
        object.__setattr__(self, "net_arch", arch)

    def _checked_ent_coef(self) -> str:
        """``ent_coef`` as the one type downstream code sees: a string SB3 understands
        (``"auto"``, ``"auto_<initial value>"`` for SAC, or a number)."""
        text = str(self.ent_coef) if not isinstance(self.ent_coef, bool) else "bool"
        if text == "auto":
            return text
        is_auto = text.startswith("auto_")
        if is_auto and self.algo != "sac":
            raise ValueError(f"ent_coef 'auto_<value>' is for SAC only, got {self.ent_coef!r}")
        number = text[len("auto_") :] if is_auto else text
        try:  # (no "1_0": Python reads it as 10, SB3 splits "auto_1_0" at its "_" and reads 1)
            coef = math.nan if "_" in number else float(number)
        except ValueError:
            coef = math.nan
        if math.isnan(coef):
            raise ValueError(
                f"ent_coef must be 'auto', 'auto_<number>' or a number, got {self.ent_coef!r}"
            )
        if is_auto and not 0 < coef <= MAX_ENT_COEF:  # SB3 takes the log of the initial value
            raise ValueError(
                f"ent_coef 'auto_<value>' needs a value in (0, {MAX_ENT_COEF:g}], got "
                f"{self.ent_coef!r}"
            )
        if not 0 <= coef <= MAX_ENT_COEF:
            raise ValueError(f"ent_coef must be in [0, {MAX_ENT_COEF:g}], got {self.ent_coef!r}")
        return text

    @property
    def a_lim(self) -> float:
        """The profile's peak lateral-acceleration limit, m/s²."""
        return profile_limit(self.profile)

    def env_kwargs(self) -> dict[str, Any]:
        """The ``LaneChange-v0`` keywords of the run's training and evaluation environments.
        Everything else is the environment's default, the SI observation included: the
        policy's first layer maps it onto [-1, 1] (``obs_norm``)."""
        return {"traffic": self.traffic, "profile": self.profile, "lane_width": self.lane_width}

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "net_arch": list(self.net_arch)}


MAX_SWEEP_RUNS = 1_000
"""Most runs one sweep may have (algorithms × profiles × seeds)."""


@dataclass(frozen=True)
class SweepArgs:
    """Arguments of ``lc-planner sweep``: one training run per algorithm, profile and seed.

    Attributes:
        algos: algorithms to train.
        profiles: driver profiles (each run's reward limit).
        seeds: seeds; each run's :attr:`Args.seed`.
        timesteps: environment steps of each run.
        traffic: scenario source of the training environments.
        eval_freq: steps between evaluations of each run.
        eval_episodes: scenarios per evaluation.
        workers: runs at once in local worker processes (1: one after another in this process).
        ray: run each run as a Ray task: ``""`` for the cluster in ``RAY_ADDRESS`` or else a new
            local instance of ``workers`` × ``threads`` CPUs, or a cluster address; None for no
            Ray.
        threads: torch threads of each run (and the CPUs its Ray task asks for).
        out: output directory: ``runs/<algo>-<profile>-seed<seed>/`` (one agent artifact per
            finished run), ``runs.json`` and ``table.md``.
        progress: print a line per finished run.
    """

    algos: tuple[str, ...] = arg(("td3",), "algorithms", choices=ALGORITHMS)
    profiles: tuple[str, ...] = arg(PROFILES, "driver profiles", choices=PROFILES)
    seeds: tuple[int, ...] = arg((0,), "seeds")
    timesteps: int = arg(DEFAULT_TIMESTEPS, "environment steps per run")
    traffic: str = arg("synthetic", "scenario source", choices=TRAFFIC_SOURCES)
    eval_freq: int = arg(2_500, "steps between evaluations")
    eval_episodes: int = arg(500, "scenarios per evaluation")
    workers: int = arg(1, "runs at once in local worker processes (1: this process)")
    ray: str | None = arg(
        None,
        "run each run as a Ray task on the cluster at ADDRESS; without ADDRESS, on "
        "RAY_ADDRESS's cluster or a new local instance",
        metavar="ADDRESS",
        const="",
    )
    threads: int = arg(1, "torch threads per run")
    out: str = arg("results/sweep", "output directory")
    progress: bool = arg(True, "print a line per finished run")

    def __post_init__(self) -> None:
        for name in ("algos", "profiles", "seeds"):
            values = tuple(getattr(self, name))
            if not values:
                raise ValueError(f"{name} must name at least one value")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} must not repeat, got {list(values)}")
            object.__setattr__(self, name, values)
        for a in self.algos:
            require_choice("algos", a, ALGORITHMS)
        for p in self.profiles:
            require_choice("profiles", p, PROFILES)
        for s in self.seeds:
            require_int("seeds", s, minimum=0, maximum=2**32 - 1)
        n = len(self.algos) * len(self.profiles) * len(self.seeds)
        if n > MAX_SWEEP_RUNS:
            raise ValueError(f"a sweep may have at most {MAX_SWEEP_RUNS} runs, got {n}")
        require_int("workers", self.workers, minimum=1, maximum=256)
        require_int("threads", self.threads, minimum=1, maximum=256)
        if self.ray is not None and not isinstance(self.ray, str):
            raise ValueError(f"ray must be a cluster address (str) or None, got {self.ray!r}")
        self.runs()  # every run's Args is valid before any starts

    def runs(self) -> list[tuple[str, Args]]:
        """``(name, Args)`` of every run, in table order (algorithm, profile, seed)."""
        return [
            (
                f"{algo}-{profile}-seed{seed}",
                Args(
                    profile=profile,
                    traffic=self.traffic,
                    algo=algo,
                    timesteps=self.timesteps,
                    seed=seed,
                    eval_freq=self.eval_freq,
                    eval_episodes=self.eval_episodes,
                    threads=self.threads,
                    progress=False,
                    out=None,
                    learning_starts=min(1_000, self.timesteps - 1),
                ),
            )  # fmt: skip
            for algo in self.algos
            for profile in self.profiles
            for seed in self.seeds
        ]
