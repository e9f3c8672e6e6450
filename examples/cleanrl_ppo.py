"""A minimal PPO in CleanRL's style on the native vector ``LaneChange-v0``, correct in every
autoreset mode.

    .venv/bin/python examples/cleanrl_ppo.py --autoreset-mode SAME_STEP --total-timesteps 200000

One file, one typed ``Args`` (flags generated from its fields), torch. The environments are
``gym.make_vec("LaneChange-v0", num_envs=N, autoreset_mode=...)``: the native numpy vector env
on the default task (synthetic traffic), with the ``"scaled"`` observation so that a plain MLP
learns from it, under Gymnasium's ``RecordEpisodeStatistics`` and ``ClipAction`` wrappers.

Every episode of ``LaneChange-v0`` is one step, so the autoreset mode decides what a step is:

- ``SAME_STEP`` (the default here): every step is a real transition; the episode statistics are
  in ``infos["episode"]``, the finished episodes' own infos in ``infos["final_info"]``.
- ``NEXT_STEP`` (Gymnasium's default): the step after an episode ends only resets that
  sub-environment (reward 0, its action ignored): half of all steps here. They are not the
  agent's transitions, so they are kept out of the loss (``valid``), as CleanRL's own scripts
  would need to.
- ``DISABLED``: the loop resets the finished sub-environments itself
  (``reset(options={"reset_mask": done})``); every step is a real transition.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.distributions.normal import Normal

import lc_env  # noqa: F401  (registers LaneChange-v0)

MODES = ("SAME_STEP", "NEXT_STEP", "DISABLED")


@dataclass
class Args:
    """The run's settings (CleanRL's names)."""

    seed: int = 1
    profile: str = "comfort"
    autoreset_mode: str = "SAME_STEP"
    num_envs: int = 64
    num_steps: int = 16
    total_timesteps: int = 200_000
    learning_rate: float = 3e-3
    gamma: float = 0.99  # no effect: every real transition ends its episode
    gae_lambda: float = 0.95
    update_epochs: int = 4
    num_minibatches: int = 4
    clip_coef: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    threads: int = 1

    def __post_init__(self) -> None:
        if self.autoreset_mode not in MODES:
            raise ValueError(f"autoreset_mode must be one of {MODES}, got {self.autoreset_mode!r}")
        for name in ("num_envs", "num_steps", "total_timesteps", "num_minibatches", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def num_iterations(self) -> int:
        return max(1, self.total_timesteps // (self.num_envs * self.num_steps))


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        parser.add_argument(flag, type=type(f.default), default=f.default)
    return Args(**vars(parser.parse_args(argv)))


def layer(n_in: int, n_out: int, std: float = np.sqrt(2)) -> nn.Linear:
    out = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(out.weight, std)
    nn.init.constant_(out.bias, 0.0)
    return out


class Agent(nn.Module):
    def __init__(self, n_obs: int, n_act: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0)
        )
        self.actor_mean = nn.Sequential(
            layer(n_obs, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, n_act, 0.01)
        )
        self.actor_logstd = nn.Parameter(torch.full((1, n_act), -0.5))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Train; returns the episodes counted, the valid transitions learnt from and the mean
    return of the last iteration's episodes."""
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    envs = gym.make_vec("LaneChange-v0", num_envs=args.num_envs, profile=args.profile,
                        observation="scaled", autoreset_mode=args.autoreset_mode)  # fmt: skip
    stats = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    envs = gym.wrappers.vector.ClipAction(stats)
    obs_space, act_space = envs.single_observation_space, envs.single_action_space
    assert isinstance(obs_space, gym.spaces.Box) and isinstance(act_space, gym.spaces.Box)
    n_obs, n_act = obs_space.shape[0], act_space.shape[0]
    agent = Agent(n_obs, n_act)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    shape = (args.num_steps, args.num_envs)
    obs = torch.zeros((*shape, n_obs))
    actions = torch.zeros((*shape, n_act))
    logprobs, rewards, dones, values = (torch.zeros(shape) for _ in range(4))
    valid = torch.zeros(shape, dtype=torch.bool)  # a transition the agent's action made

    next_obs_np, _ = envs.reset(seed=args.seed)
    next_obs = torch.tensor(next_obs_np)
    next_valid = torch.ones(args.num_envs, dtype=torch.bool)
    learnt, start = 0, time.time()
    returns: list[float] = []
    for iteration in range(1, args.num_iterations + 1):
        returns = []
        for step in range(args.num_steps):
            obs[step], valid[step] = next_obs, next_valid
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
            actions[step], logprobs[step], values[step] = action, logprob, value.flatten()
            next_obs_np, reward, terminated, truncated, infos = envs.step(action.numpy())
            done = np.logical_or(terminated, truncated)
            rewards[step] = torch.tensor(reward, dtype=torch.float32)
            dones[step] = torch.tensor(done, dtype=torch.float32)
            if args.autoreset_mode == "NEXT_STEP":
                # The next step of a finished sub-environment is its reset, not a transition.
                next_valid = torch.tensor(~done)
            elif args.autoreset_mode == "DISABLED" and done.any():
                next_obs_np, _ = envs.reset(options={"reset_mask": done})
            next_obs = torch.tensor(next_obs_np)
            if "episode" in infos:  # RecordEpisodeStatistics, in every mode
                returns += infos["episode"]["r"][infos["_episode"]].tolist()

        # CleanRL's GAE. A reset-only step follows a done one, which cuts the recursion.
        with torch.no_grad():
            next_value = agent.get_value(next_obs).flatten()
            advantages = torch.zeros(shape)
            lastgaelam = torch.zeros(args.num_envs)
            for t in reversed(range(args.num_steps)):
                nextvalues = next_value if t == args.num_steps - 1 else values[t + 1]
                nextnonterminal = 1.0 - dones[t]
                delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
                lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
                advantages[t] = lastgaelam
            returns_t = advantages + values

        keep = valid.reshape(-1)  # only the agent's own transitions
        b_obs, b_actions = obs.reshape(-1, n_obs)[keep], actions.reshape(-1, n_act)[keep]
        b_logprobs, b_advantages = logprobs.reshape(-1)[keep], advantages.reshape(-1)[keep]
        b_returns = returns_t.reshape(-1)[keep]
        batch = len(b_obs)
        learnt += batch
        minibatch = max(2, batch // args.num_minibatches)
        for _ in range(args.update_epochs):
            order = rng.permutation(batch)
            for lo in range(0, batch, minibatch):
                mb = order[lo : lo + minibatch]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_obs[mb], b_actions[mb]
                )
                ratio = (newlogprob - b_logprobs[mb]).exp()
                adv = b_advantages[mb]
                if len(mb) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(
                    -adv * ratio, -adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
                ).mean()
                v_loss = 0.5 * ((newvalue.flatten() - b_returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
        mean = float(np.mean(returns)) if returns else float("nan")
        print(f"iteration {iteration}/{args.num_iterations}: {len(returns)} episodes, "
              f"mean return {mean:.3f}, {learnt} transitions learnt from, "
              f"{int(learnt / (time.time() - start))} per s")  # fmt: skip
    envs.close()
    return {
        "episodes": int(stats.episode_count),
        "transitions": learnt,
        "mean_return": float(np.mean(returns)) if returns else float("nan"),
    }


if __name__ == "__main__":
    main()
