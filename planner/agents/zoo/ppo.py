"""PPO for ``LaneChange-v0`` with SB3's default PPO settings on the scaled observation:
``--conf-file planner.agents.zoo.ppo``. ``hyperparams`` is made afresh at each access (rl_zoo3
changes it in place)."""

from planner.agents.zoo import hyperparams_attribute

__getattr__ = hyperparams_attribute(n_envs=4, n_timesteps=100_000)
