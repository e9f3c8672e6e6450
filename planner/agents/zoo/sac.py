"""SAC for ``LaneChange-v0``: ``--conf-file planner.agents.zoo.sac``. ``hyperparams`` is made
afresh at each access (rl_zoo3 changes it in place)."""

from planner.agents.zoo import OFF_POLICY, hyperparams_attribute

__getattr__ = hyperparams_attribute(**OFF_POLICY)
