"""TD3 for ``LaneChange-v0`` (the algorithm of the shipped ``sb3-*`` agents): ``--conf-file
planner.agents.zoo.td3``."""

from planner.agents.zoo import OFF_POLICY, common

hyperparams = common(**OFF_POLICY, noise_type="normal", noise_std=0.1)
