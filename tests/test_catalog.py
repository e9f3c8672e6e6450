"""One catalog of names: shipped models, their kind and profile, and the two loaders."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from planner import catalog
from planner.evaluation.config import DEFAULT_POLICIES, own_profile
from planner.inference import GatedPlanner, SingleHeadPlanner


def test_every_shipped_name_has_a_kind_a_profile_and_a_directory():
    assert list(catalog.SHIPPED)[:7] == list(catalog.SHIPPED_PLANNERS)
    for name, e in catalog.SHIPPED.items():
        assert e.name == name and e.kind in catalog.KINDS and e.profile in planner_profiles()
        assert e.path == catalog.PRETRAINED_DIR / name
        assert e.reproduce.startswith("lc-planner ")
    assert catalog.shipped_names("sb3") == ("sb3-baseline", "sb3-comfort", "sb3-mobility")
    assert catalog.entry("planner-pmobi").profile == "mobility"
    with pytest.raises(ValueError, match="shipped: planner-pcomf"):
        catalog.entry("planner-x")


def test_each_planner_has_a_driven_twin_left_out_of_the_study_defaults():
    assert catalog.SHIPPED_DRIVEN == tuple(n + "-driven" for n in catalog.SHIPPED_PLANNERS)
    assert catalog.shipped_names("single", driven=True) == (
        "benchmark-1-driven", "benchmark-2-driven", "benchmark-3-driven",
    )  # fmt: skip
    assert set(catalog.shipped_names(driven=None)) == set(catalog.SHIPPED)
    for name in catalog.SHIPPED_DRIVEN:
        e, twin = catalog.entry(name), catalog.entry(name.removesuffix("-driven"))
        assert e.driven and not twin.driven and (e.kind, e.profile) == (twin.kind, twin.profile)
        assert (e.tracking, e.actuator_lag) == ("st", 0.1)
        assert own_profile(name) == twin.profile
        assert name not in DEFAULT_POLICIES


@pytest.mark.parametrize("name", catalog.SHIPPED_DRIVEN)
def test_a_driven_planner_records_the_vehicle_its_catalog_entry_names(name):
    e = catalog.entry(name)
    if not e.path.is_dir():
        pytest.skip(f"{name} is not shipped in this checkout")
    p = planner.load_pretrained(name)
    assert p.name == name
    tracking = p.metadata["source"]["tracking"]
    assert tracking["model"] == e.tracking and tracking["vehicle"] == "bmw320i"
    assert tracking["controller"]["actuator_lag"] == e.actuator_lag
    assert p.metadata["data_spec"]["tracking"] == tracking
    assert "label_workers" not in p.metadata["data_spec"]
    # The catalog's command trains it: the artifact's own names the same flags.
    for flag in ("--tracking st", "--actuator-lag 0.1", "--suffix=-driven"):
        assert flag in e.reproduce and flag in p.metadata["reproduce"], flag


def test_a_shipped_name_whose_artifact_was_labelled_otherwise_is_refused(tmp_path, monkeypatch):
    import shutil

    # A planned-curve benchmark-1 where benchmark-1-driven should be, and the other way round.
    shutil.copytree(catalog.PRETRAINED_DIR / "benchmark-1", tmp_path / "benchmark-1-driven")
    shutil.copytree(catalog.PRETRAINED_DIR / "benchmark-1-driven", tmp_path / "benchmark-1")
    monkeypatch.setattr(catalog, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(ValueError, match="trained for tracking 'none' .* not 'st' with 0.1 s"):
        planner.load_pretrained("benchmark-1-driven")
    with pytest.raises(ValueError, match="trained for tracking 'st' .* not 'none'"):
        planner.load_pretrained("benchmark-1")
    assert planner.load(tmp_path / "benchmark-1").name == "benchmark-1-driven"  # by path: as is


def test_the_study_notes_a_driven_planner_scored_on_another_vehicle():
    from planner.cli.benchmark import _driven_notes
    from planner.evaluation.config import StudyArgs

    policies = ("benchmark-1", "benchmark-2-driven@baseline")
    (note,) = _driven_notes(StudyArgs(policies=policies))
    assert note.startswith("benchmark-2-driven plans for the lane change driven on ST")
    assert "--tracking st --actuator-lag 0.1" in note
    assert _driven_notes(StudyArgs(policies=policies, tracking="st", actuator_lag=0.1)) == []
    assert len(_driven_notes(StudyArgs(policies=policies, tracking="st"))) == 1


def planner_profiles():
    from lc_env.profiles import PROFILES

    return PROFILES


def test_the_study_reads_its_names_and_profiles_from_the_catalog():
    assert DEFAULT_POLICIES == (
        "oracle-baseline", "oracle-comfort", "oracle-mobility", "always-longest",
        "always-shortest", "benchmark-1", "benchmark-2", "benchmark-3", "planner-pcomf",
        "planner-pmobi", "planner-pcomf-plus", "planner-pmobi-plus", "sb3-baseline",
        "sb3-comfort", "sb3-mobility",
    )  # fmt: skip
    assert own_profile("oracle-comfort") == "comfort"
    assert own_profile("always-longest") == "comfort"
    assert own_profile("always-shortest") == "mobility"
    assert own_profile("planner-pmobi-plus") == "mobility"
    assert own_profile("benchmark-3") == "mobility"
    assert own_profile("my_module:Thing") is None


@pytest.mark.parametrize("name", catalog.SHIPPED_PLANNERS)
def test_shipped_planners_are_policies(name):
    if not catalog.SHIPPED[name].path.is_dir():
        pytest.skip(f"{name} is not shipped in this checkout")
    p = planner.load_pretrained(name)
    assert isinstance(p, planner.Policy) and p.name == name
    expected = GatedPlanner if catalog.SHIPPED[name].kind == "gated" else SingleHeadPlanner
    assert isinstance(p, expected)
    sx = p.plan(25.0, 30.0, 200.0)
    assert 30.0 <= sx <= 200.0
    assert p.plan_batch(np.array([[25.0, 30.0, 200.0]]))[0] == pytest.approx(sx, abs=1e-3)


@pytest.mark.slow
def test_a_shipped_agent_is_a_policy_too():
    name = "sb3-comfort"
    if not catalog.SHIPPED[name].path.is_dir():
        pytest.skip(f"{name} is not shipped in this checkout")
    agent = planner.load_pretrained(name)
    assert isinstance(agent, planner.Policy) and agent.name == name
    X = np.array([[25.0, 30.0, 200.0], [12.0, 10.0, 60.0]])
    sx = agent.plan_batch(X)
    assert ((sx >= X[:, 1]) & (sx <= X[:, 2])).all()
    assert agent.plan(*X[0]) == sx[0]
    assert planner.load(catalog.SHIPPED[name].path).name == name  # load() reads agent.json


def test_load_dispatches_by_the_artifact_json(tmp_path, tiny_stage1):
    tiny_stage1.save(tmp_path / "p")
    assert isinstance(planner.load(tmp_path / "p"), SingleHeadPlanner)
    assert isinstance(planner.load(tmp_path / "p" / "planner.json"), SingleHeadPlanner)
    (tmp_path / "q").mkdir()
    with pytest.raises(ValueError, match="planner.json is missing .*agent.json is missing"):
        planner.load(tmp_path / "q")


def test_a_missing_shipped_model_says_how_to_rebuild_it(monkeypatch, tmp_path):
    monkeypatch.setattr(catalog, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(
        ValueError, match="not installed .*lc-planner train-agent --profile comfort"
    ):
        planner.load_pretrained("sb3-comfort")


def test_a_missing_or_unknown_model_has_its_own_exception_type(monkeypatch, tmp_path):
    monkeypatch.setattr(catalog, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(catalog.ModelNotInstalled, match="'benchmark-2' is not installed"):
        planner.load_pretrained("benchmark-2")
    for call in (lambda: planner.load_pretrained("planner-x"), lambda: catalog.entry("x")):
        with pytest.raises(catalog.UnknownModel):
            call()
    # Both are lookups that failed, and bad arguments as before they had a type.
    for kind in (catalog.ModelNotInstalled, catalog.UnknownModel):
        assert issubclass(kind, LookupError) and issubclass(kind, ValueError)
    assert not issubclass(catalog.ModelNotInstalled, catalog.UnknownModel)


def test_resolve_planner_takes_objects_names_and_paths(tmp_path, tiny_stage1):
    assert catalog.resolve_planner(tiny_stage1) is tiny_stage1
    tiny_stage1.save(tmp_path / "p")
    assert catalog.resolve_planner(str(tmp_path / "p")).name == "tiny-b1"
    with pytest.raises(ValueError, match="base: 'nowhere' is neither a shipped planner"):
        catalog.resolve_planner("nowhere")
    with pytest.raises(ValueError, match="base must be a planner name"):
        catalog.resolve_planner(3.5)


def test_registered_names_come_after_the_shipped_ones(tiny_stage1):
    catalog.register_pretrained("mine", lambda name: tiny_stage1)
    try:
        assert catalog.available_pretrained()[-1] == "mine"
        assert planner.load_pretrained("mine") is tiny_stage1
        with pytest.raises(ValueError, match="registered already"):
            catalog.register_pretrained("benchmark-1", lambda name: tiny_stage1)
    finally:
        catalog.unregister_pretrained("mine")
    assert "mine" not in catalog.available_pretrained()


def test_load_takes_an_artifact_file_but_no_other(tmp_path, tiny_stage1):
    tiny_stage1.save(tmp_path / "p")
    (tmp_path / "p" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="notes.txt' is not a planner artifact directory"):
        planner.load(tmp_path / "p" / "notes.txt")
    with pytest.raises(ValueError, match="is not a planner artifact directory"):
        planner.load(tmp_path / "p" / "weights.safetensors")


def test_load_refuses_a_directory_holding_only_a_model_zip_without_opening_it(tmp_path):
    agent = tmp_path / "agent"
    agent.mkdir()
    with open(agent / "model.zip", "wb") as fh:  # sparse, 1.5 GB: never read
        fh.truncate(1_500_000_000)
    with pytest.raises(ValueError, match="not a planner artifact"):
        planner.load(agent)


def test_the_stage1_network_of_a_gated_planner(tiny_gated, tiny_stage1):
    b = tiny_gated("comfort").baseline_planner()
    X = np.array([[25.0, 30.0, 200.0], [12.0, 10.0, 60.0]])
    assert isinstance(b, SingleHeadPlanner)
    np.testing.assert_array_equal(b.plan_batch(X), tiny_stage1.plan_batch(X))
