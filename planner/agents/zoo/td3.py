"""TD3 for ``LaneChange-v0`` (the algorithm of the shipped ``sb3-*`` agents): ``--conf-file
planner.agents.zoo.td3``."""

from planner.agents.zoo import common

hyperparams = common(
    n_envs=4,
    n_timesteps=50_000,
    policy_kwargs="dict(net_arch=[64, 64])",
    learning_rate=1e-3,
    buffer_size=100_000,
    learning_starts=1000,
    batch_size=256,
    train_freq=1,
    gradient_steps=1,
    noise_type="normal",
    noise_std=0.1,
)
