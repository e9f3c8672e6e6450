"""The study's names and arguments: which policies exist, whom each serves, and ``StudyArgs``.

Light to import (no environment, no figures), so the command line builds its help from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from lc_env.constants import DEFAULT_LANE_WIDTH, SAFETY_CHECKS, TRAFFIC_SOURCES
from lc_env.profiles import PROFILES
from lc_env.validation import require_choice, require_float, require_int
from planner.arguments import arg
from planner.catalog import SHIPPED, shipped_names

__all__ = ["ORACLES", "TRIVIAL", "DEFAULT_POLICIES", "own_profile", "StudyArgs"]

ORACLES = tuple(f"oracle-{p}" for p in PROFILES)
"""The closed-form optimum of each profile, as study policies."""

TRIVIAL = MappingProxyType({"always-longest": "comfort", "always-shortest": "mobility"})
"""Policies that do nothing clever, and the profile each is scored against by default:
``always-longest`` takes S_x,max (the gentlest lane change the range allows, what a comfort
driver does when in doubt), ``always-shortest`` takes S_x,min (the quickest). ``NAME@profile``
scores one against another profile."""

DEFAULT_POLICIES = (
    *ORACLES,
    *TRIVIAL,
    *shipped_names("single"),
    *shipped_names("gated"),
    *shipped_names("sb3"),
)
"""The study's policies, in the order of its tables: oracles, the trivial policies, Benchmarks
1–3, the gated planners (the paper's, then the -plus ones), the SB3 agents."""


def own_profile(name: str) -> str | None:
    """The profile the named policy serves (its reward and regret are measured against it), or
    None for a name that is neither an oracle, a trivial policy nor a shipped model."""
    if name in ORACLES:
        return name.removeprefix("oracle-")
    if name in TRIVIAL:
        return TRIVIAL[name]
    return SHIPPED[name].profile if name in SHIPPED else None


MAX_EPISODES = 100_000_000
"""Most episodes a study may have; the memory it needs is also checked before it runs
(:func:`planner.evaluation.study.run_study`)."""


@dataclass(frozen=True)
class StudyArgs:
    """Arguments of the study (CleanRL-style typed arguments, validated on construction).

    Attributes:
        episodes: number of scenarios (paper: 10,000).
        traffic: ``"synthetic"`` (paper's Monte Carlo setting) or ``"highway"``.
        seed: seeds the episode seeds.
        policies: policy names or ``module:attribute[@profile]`` specs.
        out: output directory.
        lane_width: S_y, m.
        safety_check: highway collision check, ``"predict"`` or ``"simulate"``.
        figures: write the Fig. 4 and Fig. 5 analogues.
        paper_figures: also regenerate the dataset (Fig. 2) and gate (Fig. 3) figures.
        progress: show progress bars.
    """

    episodes: int = arg(10_000, "scenarios")
    traffic: str = arg(
        "synthetic",
        "scenario source (default: %(default)s, the paper's Monte Carlo setting)",
        choices=("synthetic", "highway"),
    )
    seed: int = arg(0, "seed of the episode seeds")
    policies: tuple[str, ...] = arg(
        DEFAULT_POLICIES, "policies to compare (default: all)", metavar="POLICY"
    )
    out: str = arg("results/benchmark", "output directory")
    lane_width: float = arg(DEFAULT_LANE_WIDTH, "S_y, m")
    safety_check: str = arg("predict", "highway collision check", choices=SAFETY_CHECKS)
    figures: bool = arg(True, "skip the Fig. 4 and 5 analogues")
    paper_figures: bool = arg(
        False, "also regenerate the dataset (Fig. 2) and gate (Fig. 3) figures"
    )
    progress: bool = arg(True, "hide progress bars")

    def __post_init__(self) -> None:
        require_int("episodes", self.episodes, minimum=1, maximum=MAX_EPISODES)
        require_choice("traffic", self.traffic, TRAFFIC_SOURCES)
        require_choice("safety_check", self.safety_check, SAFETY_CHECKS)
        require_int("seed", self.seed, minimum=0)
        policies = tuple(self.policies)
        if not policies:
            raise ValueError("policies must name at least one policy")
        if len(set(policies)) != len(policies):
            raise ValueError(f"policies must not repeat, got {list(policies)}")
        object.__setattr__(self, "policies", policies)
        require_float("lane_width", self.lane_width, 0.0, strict=True)
