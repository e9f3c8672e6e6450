"""Personalized lane-change planning: the plan-time API.

``import planner`` is cheap and loads no torch or scikit-learn: names load their module on
first use, and planning needs numpy only.

- :func:`load_pretrained` / :func:`load` — a shipped model by name, or an artifact directory
  (:mod:`planner.catalog`); both return a :class:`Policy` with ``plan``, ``plan_batch`` and
  SB3's ``predict``;
- :func:`optimal_sx`, :func:`exhaustive_search` — the optimum S_x* (:mod:`planner.oracle`);
- :func:`make_dataset` — the paper's three datasets (:mod:`planner.datasets`);
- :class:`GatedPlanner`, :class:`SingleHeadPlanner` — the planners (:mod:`planner.inference`);
- :func:`personalize_from_records` — a planner personalized from a driver's lane changes
  (:mod:`planner.personalization`).

The SB3 agents are ``planner.agents`` (:mod:`planner.agents`), reachable after a plain
``import planner``: the attribute imports that package on first use, and its names import
torch and Stable-Baselines3 on theirs (``planner.agents.import_sb3_zip_executing_its_code``).
Training (:mod:`planner.training`, torch), the comparison study (:mod:`planner.evaluation`) and
the command line (:mod:`planner.cli`) are imported explicitly.
"""

from __future__ import annotations

from planner import _lazy

__version__ = "0.2.0"

# Public name -> module that defines it, loaded on first access (PEP 562).
_LAZY = {
    "optimal_sx": "planner.oracle",
    "optimal_sx_with_feasibility": "planner.oracle",
    "exhaustive_search": "planner.oracle",
    "make_dataset": "planner.datasets",
    "Dataset": "planner.datasets",
    "GatedPlanner": "planner.inference",
    "SingleHeadPlanner": "planner.inference",
    "PlanDetails": "planner.inference",
    "Policy": "planner.catalog",
    "load": "planner.catalog",
    "load_pretrained": "planner.catalog",
    "available_pretrained": "planner.catalog",
    "register_pretrained": "planner.catalog",
    "personalize_from_records": "planner.personalization.workflow",
    "read_records": "planner.personalization.recordings",
    "read_highd": "planner.personalization.highd",
    "RecordSet": "planner.personalization.recordings",
    "agents": "planner.agents",  # the subpackage; light until one of its names is used
}

__getattr__, __dir__, __all__ = _lazy.exports(__name__, _LAZY)
