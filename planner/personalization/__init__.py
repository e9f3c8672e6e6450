"""Personalizing a planner from a driver's own recorded lane changes (paper §IV.E).

- :mod:`~planner.personalization.recordings` — the CSV schema, its validation, the record set;
- :mod:`~planner.personalization.highd` — lane changes extracted from highD recordings
  (the extraction rule itself: :mod:`~planner.personalization.highd_extraction`);
- :mod:`~planner.personalization.commonroad` — lane changes extracted from CommonRoad scenarios
  (NGSIM US-101 and anything ``commonroad-dataset-converter`` gives; the lane frame:
  :mod:`~planner.personalization.commonroad_lanes`);
- :mod:`~planner.personalization.options` — :class:`ReadOptions`, :class:`PersonalizeConfig`
  and :func:`read_driver_records` (numpy only);
- :mod:`~planner.personalization.workflow` — :func:`personalize_from_records`, behind
  ``lc-planner personalize``;
- :mod:`~planner.personalization.report` — the Markdown report and the gate-region figure;
- :mod:`~planner.personalization.synthetic` — synthetic drivers and highD-format recordings
  with a known ground truth.

The names below load their module on first use: reading records needs numpy alone, while
personalizing imports torch and scikit-learn.
"""

from __future__ import annotations

from planner._lazy import exports

_R = "planner.personalization.recordings"
_O = "planner.personalization.options"
_W = "planner.personalization.workflow"
__getattr__, __dir__, __all__ = exports(
    __name__,
    {
        "BaselineData": _W,
        "PersonalizationResult": _W,
        "PersonalizeConfig": _O,
        "ReadOptions": _O,
        "min_records": _O,
        "personalize_from_records": _W,
        "read_driver_records": _O,
        "ExtractionConfig": "planner.personalization.highd",
        "read_highd": "planner.personalization.highd",
        "CommonRoadExtractionConfig": "planner.personalization.commonroad",
        "extract_lane_changes": "planner.personalization.commonroad",
        "read_commonroad": "planner.personalization.commonroad",
        "Problem": _R,
        "RecordSet": _R,
        "RecordsError": _R,
        "read_records": _R,
        "synthetic_driver": "planner.personalization.synthetic",
        "write_highd_recording": "planner.personalization.synthetic",
    },
)
