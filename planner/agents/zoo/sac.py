"""SAC for ``LaneChange-v0``: ``--conf-file planner.agents.zoo.sac``."""

from planner.agents.zoo import OFF_POLICY, common

hyperparams = common(**OFF_POLICY)
