"""Train a Stable-Baselines3 agent on ``LaneChange-v0`` (CleanRL-style: one typed ``Args``).

    lc-planner train-agent --profile comfort --traffic synthetic --algo sac --out models/sb3-comfort

The flags of ``lc-planner train-agent`` are generated from :class:`Args`
(:mod:`planner.arguments`). What a run does:

1. ``n_envs`` Monitor-wrapped, seeded environments (:mod:`planner.agents.envs`), optionally
   under ``VecNormalize``;
2. the agent (SAC, TD3 or PPO) with a small MLP whose first layer is the fixed observation map
   :class:`planner.agents.policy.ObservationAffine` (raw SI observations in, [-1, 1] out);
3. :class:`~planner.agents.callback.ScenarioEvalCallback` every ``eval_freq`` steps: the same
   ``eval_episodes`` validation scenarios each time (re-seeded), mean reward, the oracle's mean
   reward and mean |S_x − S_x*|; the best model (by mean reward, as SB3's ``EvalCallback``) is
   kept;
4. the best model, with any ``VecNormalize`` statistics folded into its observation layer, is
   measured on the yardstick (:mod:`planner.evaluation.yardstick`) and written with its metadata
   to ``out`` atomically (:func:`planner.agents.artifact.save_agent`).

Every episode is one step, so every transition is terminal: the TD target is the reward alone
and ``gamma`` has no effect (set to 0 to say so). torch runs on ``threads`` CPU threads (default
1: results are reproducible for a seed, and the 2-core machines stay responsive).
"""

from __future__ import annotations

import importlib.util
import sys
import time
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium
import numpy as np

from lc_env.extras import requires
from planner.agents.artifact import save_agent
from planner.agents.callback import ScenarioEvalCallback
from planner.agents.config import DEFAULT_TIMESTEPS, Args
from planner.agents.envs import ENV_SPEC, make_training_env
from planner.agents.policy import ObservationAffine, algorithm_class, fold_vecnormalize
from planner.arguments import command_line
from planner.evaluation.yardstick import yardstick_metrics, yardstick_scenarios
from planner.io import claim_output, release_output
from planner.provenance import provenance

with requires("agents", "training an SB3 agent"):
    import stable_baselines3
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import HumanOutputFormat, KVWriter, Logger
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize

__all__ = ["Args", "TrainResult", "train", "summary", "DEFAULT_TIMESTEPS"]

EVAL_SEED_OFFSET = 10_000  # validation scenarios: a stream of their own, not the yardstick's


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes:
        model: the best SB3 model (normalisation folded in: it takes raw observations).
        metadata: the JSON-ready record saved as ``agent.json`` (args, curve, yardstick, times).
    """

    model: Any
    metadata: dict[str, Any] = field(default_factory=dict)


def _build_model(args: Args, venv: Any) -> Any:
    mode = "bounds" if args.obs_norm == "bounds" else "identity"
    policy_kwargs = {
        "net_arch": list(args.net_arch),
        "features_extractor_class": ObservationAffine,
        "features_extractor_kwargs": {"mode": mode},
    }
    common = {
        "learning_rate": args.learning_rate,
        "gamma": args.gamma,
        "batch_size": args.batch_size,
        "policy_kwargs": policy_kwargs,
        "tensorboard_log": args.tensorboard,
        "seed": args.seed,
        "device": "cpu",
        "verbose": args.verbose,
    }
    cls = algorithm_class(args.algo)
    if args.algo == "ppo":
        ent = 0.0 if args.ent_coef == "auto" else float(args.ent_coef)
        return cls(
            "MlpPolicy", venv, n_steps=args.n_steps, n_epochs=args.n_epochs, ent_coef=ent, **common
        )
    off_policy = {
        "buffer_size": args.buffer_size,
        "learning_starts": args.learning_starts,
        "train_freq": args.train_freq,
        "gradient_steps": args.gradient_steps,
    }
    if args.algo == "sac":
        sac_ent: str | float = (
            args.ent_coef if args.ent_coef.startswith("auto") else float(args.ent_coef)
        )
        return cls("MlpPolicy", venv, ent_coef=sac_ent, **off_policy, **common)
    noise = NormalActionNoise(np.zeros(1), np.full(1, args.action_noise))
    return cls("MlpPolicy", venv, action_noise=noise, **off_policy, **common)


def _set_logger(args: Args, model: Any) -> None:
    """Without TensorBoard, a logger that writes nowhere but stdout (when verbose): SB3's own
    default makes an empty ``SB3-<date>`` directory in the temporary directory on every
    ``learn()``, one per run, never removed."""
    if args.tensorboard is None:
        outputs: list[KVWriter] = [HumanOutputFormat(sys.stdout)] if args.verbose else []
        model.set_logger(Logger(folder=None, output_formats=outputs))


def _library_versions() -> dict[str, str]:
    return {
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


def _check_optional_packages(args: Args) -> None:
    if args.tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        raise ValueError(
            "--tensorboard needs the tensorboard package: pip install 'lc-planner[tensorboard]'"
        )
    # SB3's progress bar imports tqdm.rich, so it needs tqdm and rich (nothing else here uses
    # rich). The agents extra brings both, but SB3 itself pulls them only with its own extra:
    # with SB3 installed alone this is one line now, not an ImportError when learn() starts.
    if args.progress and any(importlib.util.find_spec(m) is None for m in ("tqdm", "rich")):
        raise ValueError(
            "SB3's progress bar needs tqdm and rich: pip install 'lc-planner[agents]', "
            "or pass --no-progress"
        )


def _make_envs(args: Args, env_kwargs: dict[str, Any]) -> tuple[VecEnv, VecEnv]:
    """The training environments and the one evaluation environment (both under
    ``VecNormalize`` when the run normalises observations or rewards)."""
    venv = make_training_env(args.n_envs, args.seed, env_kwargs, args.vec_env)
    try:
        eval_env = make_vec_env(
            ENV_SPEC, n_envs=1, seed=args.seed + EVAL_SEED_OFFSET, env_kwargs=env_kwargs
        )
    except BaseException:
        venv.close()
        raise
    if args.obs_norm == "vecnormalize" or args.norm_reward:
        norm_obs = args.obs_norm == "vecnormalize"
        venv = VecNormalize(venv, norm_obs=norm_obs, norm_reward=args.norm_reward, gamma=args.gamma)
        eval_env = VecNormalize(eval_env, norm_obs=norm_obs, norm_reward=False, training=False)
    return venv, eval_env


def _learn(args: Args, model: Any, callback: ScenarioEvalCallback, name: str) -> None:
    # One-step episodes: log every ~eval_freq episodes, not SB3's default of every 4.
    log_interval = 1 if args.algo == "ppo" else max(1, args.eval_freq)
    with warnings.catch_warnings():
        # The evaluation env is always one DummyVecEnv; SB3 warns when training uses another
        # VecEnv class, which is harmless here (both are wrapped alike).
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same")
        model.learn(
            args.timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=f"{name}-{args.algo}",
            progress_bar=args.progress,
        )
    callback.evaluate()


def train(args: Args, name: str | None = None) -> TrainResult:
    """Train one agent as ``args`` says; write it to ``args.out`` if given.

    Args:
        args: the run's configuration.
        name: the agent's name in its metadata (default ``sb3-<profile>``).

    Returns:
        :class:`TrainResult` with the best model and its metadata (including the yardstick
        figures of :func:`planner.evaluation.yardstick.yardstick_metrics`).
    """
    _check_optional_packages(args)
    torch.set_num_threads(args.threads)
    name = name or f"sb3-{args.profile}"
    env_kwargs = args.env_kwargs()
    if args.out is not None:  # held from here: a second run fails at once, not after training
        claim_output("--out", args.out, "dir", "agent")
    try:
        return _train(args, name, env_kwargs)
    finally:
        if args.out is not None:
            release_output(args.out)


def _train(args: Args, name: str, env_kwargs: dict[str, Any]) -> TrainResult:
    t_start = time.perf_counter()
    venv, eval_env = _make_envs(args, env_kwargs)
    try:
        model = _build_model(args, venv)
        _set_logger(args, model)
        callback = ScenarioEvalCallback(
            eval_env,
            eval_seed=args.seed + EVAL_SEED_OFFSET,
            n_eval_episodes=args.eval_episodes,
            eval_freq=max(1, args.eval_freq // args.n_envs),
            verbose=args.verbose,
        )
        t_learn = time.perf_counter()
        _learn(args, model, callback, name)
        learn_time = time.perf_counter() - t_learn
        obs_rms = callback.restore_best()
        if args.obs_norm == "vecnormalize":
            assert isinstance(venv, VecNormalize)  # _make_envs wraps it when obs_norm says so
            fold_vecnormalize(model.policy, obs_rms, venv.epsilon, venv.clip_obs)
            # The statistics now live in the policy, which takes raw observations: the model no
            # longer depends on the wrapper (and says so to what asks, e.g. the yardstick).
            model._vec_normalize_env = None
    finally:
        venv.close()
        eval_env.close()
    metadata = {
        "name": name,
        "algo": args.algo,
        "profile": args.profile,
        "a_lim": args.a_lim,
        "lane_width": args.lane_width,
        "args": args.to_dict(),
        "train_time_s": learn_time,
        "total_time_s": time.perf_counter() - t_start,
        "best_timesteps": max(callback.history, key=lambda p: p["mean_reward"])["timesteps"],
        "learning_curve": callback.history,
        "yardstick": yardstick_metrics(
            model, args.profile, yardstick_scenarios(lane_width=args.lane_width), args.lane_width
        ),
        "versions": _library_versions(),
        # out and the progress bar do not change the weights; the seed and threads always shown.
        "provenance": provenance(
            command_line(
                "lc-planner train-agent",
                replace(args, out=None, progress=True),
                always=("profile", "seed", "threads"),
            ),
            {"seed": args.seed},
            args.threads,
        ),  # fmt: skip
    }
    model.lc_name = name
    if args.out is not None:
        save_agent(model, args.out, metadata)
    return TrainResult(model, metadata)


def summary(metadata: dict[str, Any]) -> str:
    """Human-readable lines for a finished run."""
    y = metadata["yardstick"]
    return "\n".join(
        [
            f"{metadata['name']} ({metadata['algo']}, {metadata['profile']}): trained "
            f"{metadata['args']['timesteps']} steps in {metadata['train_time_s']:.1f} s, best at "
            f"{metadata['best_timesteps']} steps",
            f"yardstick ({y['n']} scenarios): mean |S_x - S_x*| {y['mean_abs_sx_error']:.2f} m "
            f"(median {y['median_abs_sx_error']:.2f}, p95 {y['p95_abs_sx_error']:.2f}), "
            f"mean reward {y['mean_reward']:.4f} vs oracle {y['oracle_mean_reward']:.4f}, "
            f"violations {y['violation_rate']:.1%} (> 5 %: {y['violation_rate_5pct']:.1%}; "
            f"limit unreachable in {y['unreachable_rate']:.1%})",
        ]
    )
