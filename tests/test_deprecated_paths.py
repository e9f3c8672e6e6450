"""Import paths of the earlier layout keep working for this release, with a warning."""

from __future__ import annotations

import importlib
import sys

import pytest

import planner
from planner._deprecated import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_module_path_warns_and_forwards(old):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated; import {MOVED[old]}"):
        module = importlib.import_module(old)
    new = importlib.import_module(MOVED[old])
    name = next(n for n in getattr(new, "__all__", dir(new)) if not n.startswith("_"))
    assert getattr(module, name) is getattr(new, name)


def test_the_old_artifacts_module_keeps_its_functions(tiny_stage1, tmp_path):
    sys.modules.pop("planner.artifacts", None)
    with pytest.warns(DeprecationWarning):
        from planner.artifacts import load, load_shipped, save
    save(tiny_stage1, tmp_path / "p")
    assert load(tmp_path / "p").name == "tiny-b1"
    assert load_shipped is planner.load_pretrained


def test_old_package_names_warn():
    with pytest.warns(DeprecationWarning, match="planner.load_dataset is deprecated"):
        assert callable(planner.load_dataset)
    with pytest.warns(DeprecationWarning, match="planner.load_agent is deprecated"):
        assert callable(planner.load_agent)


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        planner.nothing  # noqa: B018


def test_personalize_from_records_takes_its_old_keywords(tmp_path):
    from planner.personalization.workflow import ReadOptions, _legacy_reading

    with pytest.warns(DeprecationWarning, match="pass reading=ReadOptions"):
        reading = _legacy_reading({"skip_invalid": True, "driver": "anna"}, None)
    assert reading == ReadOptions(skip_invalid=True, driver="anna")
    with pytest.raises(TypeError, match="unexpected keyword"):
        _legacy_reading({"skip_invalid": True, "drivr": "anna"}, None)
