"""Evaluating policies: the comparison study of the paper (§IV.C–D) and the shared yardstick.

- :mod:`~planner.evaluation.study` — ``lc-planner benchmark``: every policy on the same seeded
  scenarios, per-episode records, the summary and Figs. 4–5;
- :mod:`~planner.evaluation.policies` — the study's policies (oracles, shipped models, anything
  with SB3's ``predict``);
- :mod:`~planner.evaluation.figures` — the study's figures;
- :mod:`~planner.evaluation.yardstick` — 2,000 fixed synthetic scenarios every agent is scored on.
"""
