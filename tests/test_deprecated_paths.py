"""Import paths of the earlier layout keep working for this release, with a warning."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

import planner
from planner._deprecated import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_module_path_warns_and_forwards(old):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated; import {MOVED[old][0]}"):
        module = importlib.import_module(old)
    new = importlib.import_module(MOVED[old][0])
    name = next(n for n in getattr(new, "__all__", dir(new)) if not n.startswith("_"))
    assert getattr(module, name) is getattr(new, name)


# The public names of the previous release (its modules' __all__): each must still resolve.
OLD_NAMES = {
    "planner.artifacts": "FORMAT FORMAT_VERSION PRETRAINED PRETRAINED_DIR SHIPPED_AGENTS "
    "SHIPPED_PLANNERS available_pretrained load load_pretrained load_shipped register_pretrained "
    "save",
    "planner.gate": "GateConfig GateFit LogisticGate MIN_GATE_RECORDS fit_gate gate_features "
    "tau_grid",
    "planner.scaling": "RobustScaler YeoJohnson",
    "planner.model": "DualHeadMLP head_layer_names",
    "planner.figures": "plot_datasets plot_training save_figure",
    "planner.recordings": "Problem RECORD_COLUMNS RecordSet RecordsError parse_timestamp "
    "read_records",
    "planner.highd": "ExtractionConfig RECORDING_META_COLUMNS TRACKS_COLUMNS TRACKS_META_COLUMNS "
    "read_highd recording_files",
    "planner.personalize": "DATA_FORMATS MIN_HELD_OUT P_HEADS PersonalizationResult "
    "PersonalizeConfig load_base min_records personalize_from_records read_driver_records",
    "planner.personalize_report": "jsonable write_gate_figure write_json write_markdown",
    "planner.synthetic_recordings": "HIGHD_RECORDING_META_HEADER HIGHD_TRACKS_HEADER "
    "HIGHD_TRACKS_META_HEADER SyntheticLaneChange SyntheticVehicle synthetic_driver "
    "synthetic_scenarios write_highd_recording",
    "planner.agents": "AGENT_FORMAT AGENT_FORMAT_VERSION AGENT_PROFILES ALGORITHMS "
    "ObservationAffine PPO SAC TD3 agent_metadata fold_vecnormalize load_agent "
    "load_shipped_agent save_agent",
    "planner.training": "DataSpec MIN_GATE_RECORDS MIN_TRAIN_RECORDS MODEL_NAMES StageReport "
    "TrainConfig head_metrics personalize train_models train_p_head train_single_head",
    "planner.inference": "GatedPlanner PlanDetails SingleHeadPlanner validate_inputs",
    "planner": "Dataset GatedPlanner PlanDetails RecordSet SingleHeadPlanner available_pretrained "
    "exhaustive_search load load_agent load_dataset load_pretrained make_dataset optimal_sx "
    "optimal_sx_with_feasibility personalize_from_records read_highd read_records "
    "register_pretrained",
}


@pytest.mark.parametrize("old", sorted(OLD_NAMES))
def test_every_public_name_of_the_previous_release_still_resolves(old):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = importlib.import_module(old)
        for name in OLD_NAMES[old].split():
            assert getattr(module, name) is not None, f"{old}.{name}"


def test_star_imports_give_the_old_names():
    namespace: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        exec("from planner.artifacts import *", namespace)
    assert {"save", "load_shipped", "PRETRAINED", "FORMAT", "load_pretrained"} <= set(namespace)


def test_old_plan_time_paths_stay_numpy_only():
    code = (
        "import sys, warnings; warnings.simplefilter('ignore'); "
        "from planner.gate import LogisticGate, gate_features; "
        "from planner.personalize import PersonalizeConfig, read_driver_records; "
        "from planner.recordings import read_records; "
        "print(sorted(m for m in ('torch', 'sklearn', 'scipy.stats') if m in sys.modules))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_the_old_cli_modules_still_import():
    with pytest.warns(DeprecationWarning, match="planner.commands.plan is deprecated"):
        module = importlib.import_module("planner.commands.plan")
    assert callable(module.register)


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
