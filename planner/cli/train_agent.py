"""``lc-planner train-agent``: train a Stable-Baselines3 agent on ``LaneChange-v0``.

A thin front end to :func:`planner.agents.training.train`; the flags are generated from
:class:`planner.agents.config.Args` (torch-free, so ``--help`` stays instant), and SB3 and torch
are imported only when the command runs. The artifact directory (``--out``) is written
atomically at the end, so a failed or interrupted run leaves an earlier agent intact.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from planner.agents.config import Args
    from planner.arguments import add_arguments

    p = sub.add_parser(
        "train-agent",
        help="train a Stable-Baselines3 agent (SAC, TD3, PPO) on LaneChange-v0",
        description=(
            "Train an SB3 agent on LaneChange-v0 with vectorised Monitor-wrapped environments, "
            "an evaluation callback keeping the best model, a progress bar and optional "
            "TensorBoard logging; measure it on the 2,000-scenario yardstick and write "
            "policy.safetensors + agent.json to --out (default: models/sb3-<profile>). The shipped "
            "agents are `--profile P --out planner/pretrained/sb3-P` with the defaults."
        ),
    )
    add_arguments(p, Args)
    p.add_argument(
        "--check",
        action="store_true",
        help=(
            "train twice for at most 400 steps (evaluating every 200 on 50 scenarios) into "
            "temporary directories and exit 1 unless the weights are byte-identical; writes "
            "nothing"
        ),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.agents.config import Args
    from planner.agents.training import summary, train
    from planner.arguments import from_namespace

    if args.check:
        return _check(args)
    if args.out is None:
        args.out = f"models/sb3-{args.profile}"
    config = from_namespace(Args, args)
    result = train(config)
    print(summary(result.metadata))
    print(f"agent -> {config.out}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from pathlib import Path

    from planner.agents.config import Args
    from planner.agents.training import train
    from planner.arguments import from_namespace
    from planner.reproducibility import TINY_AGENT_STEPS, report, train_twice

    steps = min(args.timesteps, TINY_AGENT_STEPS)
    tiny = {"timesteps": steps, "learning_starts": min(args.learning_starts, steps // 2),
            "eval_freq": min(args.eval_freq, steps // 2), "eval_episodes": 50,
            "progress": False, "tensorboard": None}  # fmt: skip

    def run_once(out: Path) -> None:
        train(from_namespace(Args, args, **tiny, out=str(out / "agent")))

    same, text = report(*train_twice(run_once))
    print(text)
    return 0 if same else 1
