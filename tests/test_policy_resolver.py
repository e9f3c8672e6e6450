"""One resolver, name or artifact directory → model (``planner.catalog.resolve``), that every
option naming a model goes through; and the study's policy specs on top of it
(``planner.evaluation.policies.make_policy``)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from planner import catalog
from planner.catalog import (
    SHIPPED,
    UnknownModel,
    load_pretrained,
    resolve,
    resolve_planner,
    served_profile,
)
from planner.evaluation.policies import PlannerPolicy, PredictPolicy, make_policy
from planner.inference import GatedPlanner, SingleHeadPlanner


def _shipped(name: str):
    if not SHIPPED[name].path.is_dir():
        pytest.skip(f"{name} is not shipped in this checkout")
    return SHIPPED[name].path


@pytest.fixture()
def planner_dir(tmp_path):
    dst = tmp_path / "my-planner"
    shutil.copytree(_shipped("benchmark-2"), dst)
    return dst


def test_a_name_a_directory_and_a_file_in_it_resolve_to_the_same_planner(planner_dir):
    X = np.array([[25.0, 30.0, 200.0], [12.0, 10.0, 60.0]])
    by_name = resolve("benchmark-2", "--model")
    for spec in (planner_dir, str(planner_dir), planner_dir / "planner.json"):
        model = resolve(spec, "--model")
        assert isinstance(model, SingleHeadPlanner)
        np.testing.assert_array_equal(model.plan_batch(X), by_name.plan_batch(X))
    assert resolve(by_name) is by_name  # a model already loaded is returned as it is


def test_a_name_wins_over_a_directory_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "benchmark-2").mkdir()  # not an artifact: would be refused if it were read
    assert resolve("benchmark-2").name == "benchmark-2"
    with pytest.raises(ValueError, match=r"^m: 'benchmark-2' is not a planner artifact"):
        resolve("./benchmark-2", "m")


def test_unknown_names_and_paths_are_lookup_errors_naming_the_argument(tmp_path):
    with pytest.raises(UnknownModel, match=r"^--model: 'nope' is not a policy name \(oracle, "):
        resolve("nope", "--model", also=("oracle",))
    with pytest.raises(UnknownModel, match=r"^--model: no artifact directory at '.*gone'"):
        resolve(str(tmp_path / "gone"), "--model")
    with pytest.raises(UnknownModel, match="is neither a shipped planner .* nor a planner dir"):
        resolve_planner("nope")
    with pytest.raises(ValueError, match=r"^x must be a model name, a path or a model, got int"):
        resolve(3, "x")
    with pytest.raises(ValueError, match="kinds must name some of"):
        resolve("benchmark-2", kinds=("mlp",))


def test_a_zip_is_never_loaded(tmp_path):
    z = tmp_path / "model.zip"
    z.write_bytes(b"PK\x03\x04 not read")
    holder = tmp_path / "run"
    holder.mkdir()
    with open(holder / "model.zip", "wb") as fh:  # sparse, 1 GB: never read
        fh.truncate(1_000_000_000)
    for spec in (z, holder, holder / "model.zip"):
        with pytest.raises(ValueError, match="import_sb3_zip_executing_its_code"):
            resolve(spec, "--policy")


def test_kinds_refuse_an_agent_before_torch_is_imported(tmp_path):
    agent = tmp_path / "agent"
    shutil.copytree(_shipped("sb3-comfort"), agent)
    code = (
        "import sys\nfrom planner.catalog import resolve_planner\n"
        f"for spec in ('sb3-comfort', {str(agent)!r}):\n"
        "    try:\n        resolve_planner(spec, '--base')\n"
        "    except ValueError as exc:\n        print(exc)\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "--base: 'sb3-comfort' is an SB3 agent, not an MLP planner"
    assert lines[1].endswith("agent' is an SB3 agent, not an MLP planner")
    assert lines[2] == "False"
    with pytest.raises(ValueError, match="is a single-head planner, not an SB3 agent"):
        resolve("benchmark-2", "--agent", kinds=("sb3",))
    with pytest.raises(ValueError, match="is an MLP planner, not an SB3 agent"):
        resolve(SHIPPED["benchmark-2"].path, "--agent", kinds=("sb3",))


def test_a_broken_artifact_names_the_argument(planner_dir):
    meta = json.loads((planner_dir / "planner.json").read_text())
    meta["tau"] = "0.5"
    (planner_dir / "planner.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"^--model: .*planner.json"):
        resolve(planner_dir, "--model")


def test_the_catalog_and_the_artifacts_agree_on_the_profile_each_serves():
    for name, e in SHIPPED.items():
        path = _shipped(name)
        if e.kind == "sb3":
            recorded = json.loads((path / "agent.json").read_text())["profile"]
        else:
            recorded = served_profile(load_pretrained(name))
        assert recorded == e.profile, name
        assert served_profile(object(), name) == e.profile
    assert served_profile(object()) is None


def test_a_directory_is_a_study_policy_scored_against_its_recorded_profile(tmp_path, planner_dir):
    p = make_policy(str(planner_dir), 3.5)
    assert isinstance(p, PlannerPolicy) and p.name == str(planner_dir) and p.profile == "comfort"
    assert make_policy(f"{planner_dir}@mobility", 3.5).profile == "mobility"
    odd = tmp_path / "runs@2026"  # an @ in a directory's name is part of the path
    shutil.copytree(planner_dir, odd)
    assert make_policy(str(odd), 3.5).profile == "comfort"
    # A planner that records no named profile (one personalised from records) serves baseline.
    mine = load_pretrained("benchmark-2")
    mine.metadata["source"] = None
    mine.save(tmp_path / "personal")
    assert make_policy(str(tmp_path / "personal"), 3.5).profile == "baseline"
    with pytest.raises(ValueError, match="profile must be one of"):
        make_policy(f"{planner_dir}@sporty", 3.5)
    with pytest.raises(UnknownModel, match=r"^--policy: 'nope' is not a policy name \(oracle-"):
        make_policy("nope", 3.5, argument="--policy")


def test_make_policy_hands_every_model_to_the_one_resolver(monkeypatch, planner_dir):
    seen = []
    real = catalog.resolve

    def spy(spec, *args, **kwargs):
        seen.append(spec)
        return real(spec, *args, **kwargs)

    monkeypatch.setattr("planner.evaluation.policies.resolve", spy)
    specs = ["oracle-comfort", "always-longest@baseline", "benchmark-2", str(planner_dir)]
    policies = [make_policy(s, 3.5) for s in specs]
    assert seen == ["benchmark-2", str(planner_dir)]  # the study's own names never reach it
    assert [p.profile for p in policies] == ["comfort", "baseline", "comfort", "comfort"]
    assert isinstance(make_policy("study_helpers:ConstantPolicy@comfort", 3.5), PredictPolicy)
    assert seen == ["benchmark-2", str(planner_dir)]  # module:attribute is imported, not resolved


def test_planner_objects_still_resolve_as_planners():
    b1 = load_pretrained("benchmark-1")
    assert resolve_planner(b1) is b1
    assert isinstance(resolve("planner-pcomf", kinds=("gated",)), GatedPlanner)
    with pytest.raises(ValueError, match="is a gated planner, not a single-head planner"):
        resolve("planner-pcomf", "m", kinds=("single",))
