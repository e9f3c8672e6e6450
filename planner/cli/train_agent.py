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
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.agents.config import Args
    from planner.agents.training import summary, train
    from planner.arguments import from_namespace

    if args.out is None:
        args.out = f"models/sb3-{args.profile}"
    config = from_namespace(Args, args)
    result = train(config)
    print(summary(result.metadata))
    print(f"agent -> {config.out}")
    return 0
