"""PPO for ``LaneChange-v0`` with SB3's default PPO settings on the scaled observation:
``--conf-file planner.agents.zoo.ppo``."""

from planner.agents.zoo import common

hyperparams = common(n_envs=4, n_timesteps=100_000)
