"""TD3 for ``LaneChange-v0`` (the algorithm of the shipped ``sb3-*`` agents): ``--conf-file
planner.agents.zoo.td3``. ``hyperparams`` is made afresh at each access (rl_zoo3 changes it in
place)."""

from planner.agents.zoo import OFF_POLICY, hyperparams_attribute

__getattr__ = hyperparams_attribute(**OFF_POLICY, noise_type="normal", noise_std=0.1)
