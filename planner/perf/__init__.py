"""The performance harness behind ``lc-planner perf``: each figure against a reference measured
in the same run (:mod:`~planner.perf.harness`), its timing primitives
(:mod:`~planner.perf.timing`), the environment's episode rates (:mod:`~planner.perf.env_speed`)
and the report (:mod:`~planner.perf.report`)."""
