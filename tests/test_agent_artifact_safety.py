"""Agent artifacts load without unpickling anything.

A crafted SB3 ``model.zip`` whose pickled ``learning_rate`` writes a file when unpickled is
placed in a format-1 agent directory with a correct checksum. No loading entry point runs it;
the explicit import does (which shows the payload is live)."""

from __future__ import annotations

import base64
import json
import os
import pickle
import re
import zipfile

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import planner  # noqa: E402
from planner.agents.artifact import (  # noqa: E402
    WEIGHTS_FILE,
    import_sb3_zip_executing_its_code,
    load_agent,
)
from planner.catalog import PRETRAINED_DIR, register_pretrained, unregister_pretrained  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.io import sha256_hex, write_manifest  # noqa: E402
from planner.personalization.synthetic import synthetic_driver  # noqa: E402


class _Payload:
    """Unpickles to 0.001 after writing ``marker``: code from the file, run by pickle."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return eval, (f"(open({self.marker!r}, 'w').write('ran'), 0.001)[1]",)


def _crafted_v1_agent(tmp_path):
    import gymnasium as gym

    from planner.agents import TD3

    marker = tmp_path / "payload-ran"
    model = TD3("MlpPolicy", gym.make("lc_env:LaneChange-v0"), buffer_size=10, device="cpu")
    clean = tmp_path / "clean.zip"
    model.save(clean)
    crafted = tmp_path / "agent" / "model.zip"
    crafted.parent.mkdir()
    with zipfile.ZipFile(clean) as src, zipfile.ZipFile(crafted, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "data":
                doc = json.loads(data)
                blob = base64.b64encode(pickle.dumps(_Payload(str(marker)))).decode()
                doc["learning_rate"] = {":type:": "<class 'float'>", ":serialized:": blob}
                data = json.dumps(doc).encode()
            dst.writestr(item, data)
    meta = {"format": "lc-planner/sb3-agent", "format_version": 1, "algo": "td3",
            "profile": "comfort", "model": {"file": "model.zip",
            "sha256": sha256_hex(crafted.read_bytes())}, "metadata": {"name": "crafted"}}  # fmt: skip
    (crafted.parent / "agent.json").write_text(json.dumps(meta))
    return crafted.parent, marker


@pytest.mark.slow
def test_a_pickle_payload_runs_through_no_loading_entry_point(tmp_path, capsys):
    agent, marker = _crafted_v1_agent(tmp_path)
    for path in (agent, agent / "model.zip", agent / "agent.json"):
        with pytest.raises(ValueError, match="import_sb3_zip_executing_its_code"):
            planner.load(path)
    register_pretrained("crafted-agent", lambda name: planner.load(agent))
    try:
        with pytest.raises(ValueError, match="never loaded implicitly"):
            planner.load_pretrained("crafted-agent")
    finally:
        unregister_pretrained("crafted-agent")
    data = tmp_path / "driver.csv"
    synthetic_driver(40, a_lim=0.6, noise_std=1.0, speed_kmh=(80, 120), seed=0).to_csv(data)
    argv_plan = ["plan", "--model", str(agent)]
    argv_pers = ["personalize", "--base", str(agent), "--data", str(data),
                 "--out", str(tmp_path / "p")]  # fmt: skip
    # Every option that names a model goes through the one resolver, and so the safe loader.
    argv_bench = ["benchmark", "--policies", "oracle-comfort", str(agent), "--episodes", "5",
                  "--no-figures", "--no-progress", "--out", str(tmp_path / "b")]  # fmt: skip
    argv_render = ["render", "--policy", str(agent), "--out", str(tmp_path / "r.gif")]
    for argv in (argv_plan, argv_pers, argv_bench, argv_render):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and re.search("never loaded implicitly|is an SB3 agent", err[0]), err
    for argv in (argv_plan, argv_bench, argv_render):  # the zip itself is refused by name
        assert main([str(agent / "model.zip") if a == str(agent) else a for a in argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "import_sb3_zip_executing_its_code" in err[0], err
    assert not marker.exists()
    assert not any((tmp_path / name).exists() for name in ("p", "b", "r.gif"))
    # The explicit import is what runs it: the payload is live.
    imported = import_sb3_zip_executing_its_code(
        agent / "model.zip", tmp_path / "imported", algo="td3", profile="comfort"
    )
    assert marker.read_text() == "ran"
    assert imported.name == "imported" and planner.load(tmp_path / "imported").name == "imported"


@pytest.fixture()
def agent_copy(tmp_path):
    import shutil

    dst = tmp_path / "sb3-comfort"
    shutil.copytree(PRETRAINED_DIR / "sb3-comfort", dst)
    return dst


def _edit(directory, change):
    """Change agent.json and rewrite the manifest, as someone who means it would."""
    meta = json.loads((directory / "agent.json").read_text())
    change(meta)
    (directory / "agent.json").write_text(json.dumps(meta))
    write_manifest(directory, ("agent.json", WEIGHTS_FILE))


def test_an_edit_without_a_new_manifest_is_caught(agent_copy):
    meta = json.loads((agent_copy / "agent.json").read_text())
    meta["metadata"]["name"] = "renamed"
    (agent_copy / "agent.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="agent.json: .* bytes, but the artifact lists|checksum"):
        load_agent(agent_copy)
    (agent_copy / "manifest.json").unlink()
    with pytest.raises(ValueError, match="manifest.json is missing"):
        load_agent(agent_copy)


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda m: m["architecture"].update(activation="system"), "activation must be one of"),
        (lambda m: m["architecture"]["features_extractor"].update({"class": "os.system"}),
         "features_extractor must be"),
        (lambda m: m["architecture"].update(net_arch=[10**9]), "widths must be integers"),
        (lambda m: m["architecture"].update(net_arch=[64, True]), "widths must be integers"),
        (lambda m: m["architecture"].update(evil=1), "does not take"),
        (lambda m: m["architecture"]["observation_space"].update(low=[0, 0, "x"]), "must be a number"),
        (lambda m: m["architecture"]["action_space"].update(high=[-2.0]), "low < high"),
        (lambda m: m["weights"].update(size=True), "size or checksum differs"),
        (lambda m: m["weights"].update(size=10**12), "size or checksum differs"),
        (lambda m: m["weights"].update(file="agent.json"), "not a safetensors file|differs"),
        (lambda m: m["weights"].update(file="other.safetensors"), "not in manifest.json"),
        (lambda m: m.update(algo="dqn"), "algo must be one of"),
        (lambda m: m.pop("architecture"), "malformed artifact"),
        (lambda m: m["architecture"].update(net_arch=[32, 32]), "do not fit|needs float32"),
    ],
)  # fmt: skip
def test_architecture_fields_are_checked(agent_copy, change, needle):
    _edit(agent_copy, change)
    with pytest.raises(ValueError, match=needle):
        load_agent(agent_copy)


def _rewrite_weights(directory, mutate):
    from safetensors.numpy import load, save

    tensors = load((directory / WEIGHTS_FILE).read_bytes())
    mutate(tensors)
    blob = save(tensors)
    (directory / WEIGHTS_FILE).write_bytes(blob)
    _edit(directory, lambda m: m["weights"].update(size=len(blob), sha256=sha256_hex(blob)))


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda t: t.update(extra=np.zeros(3, np.float32)), "unexpected"),
        (lambda t: t.pop("actor.mu.0.bias"), "missing"),
        (lambda t: t.update({"actor.mu.0.bias": t["actor.mu.0.bias"].astype(np.float16)}),
         "float16"),
        (lambda t: t.update({"actor.mu.0.bias": t["actor.mu.0.bias"][:3].copy()}), r"\(3,\)"),
        (lambda t: t["actor.mu.0.bias"].__setitem__(0, np.nan), "bad values"),
        (lambda t: t.update({"actor.features_extractor.clip": np.array(-1.0, np.float32)}),
         "bad values"),
    ],
)  # fmt: skip
def test_weights_are_checked_against_the_architecture(agent_copy, mutate, needle):
    _rewrite_weights(agent_copy, mutate)
    with pytest.raises(ValueError, match=needle):
        load_agent(agent_copy)


def test_weights_that_are_links_or_not_files_are_refused(agent_copy, tmp_path):
    weights = agent_copy / WEIGHTS_FILE
    outside = tmp_path / "outside.safetensors"
    os.replace(weights, outside)
    weights.symlink_to(outside)
    with pytest.raises(ValueError, match="symbolic link"):
        load_agent(agent_copy)
    weights.unlink()
    weights.mkdir()
    with pytest.raises(ValueError, match="not a regular file"):
        load_agent(agent_copy)
    weights.rmdir()
    os.replace(outside, weights)
    assert load_agent(agent_copy).name == "sb3-comfort"
    (agent_copy / "agent.json").write_text("[" * 200_000 + "]" * 200_000)
    write_manifest(agent_copy, ("agent.json", WEIGHTS_FILE))
    with pytest.raises(ValueError, match="nested too deeply"):
        load_agent(agent_copy)
    (agent_copy / "agent.json").write_text('{"format": "lc-planner/sb3-agent", "x": NaN}')
    write_manifest(agent_copy, ("agent.json", WEIGHTS_FILE))
    with pytest.raises(ValueError, match="not strict JSON"):
        load_agent(agent_copy)


def test_loading_leaves_the_callers_generators_and_dtype_alone(agent_copy):
    # SB3's seed=... reseeds numpy's legacy global generator, the one a user's script may use,
    # and building a network draws from torch's.
    import torch

    np.random.seed(123)  # noqa: NPY002
    torch.manual_seed(123)
    want = load_agent(agent_copy).predict(np.array([[25.0, 40.0, 180.0]], np.float32))[0]
    after = np.random.random(), float(torch.rand(1))  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002
    torch.manual_seed(123)
    assert after == (np.random.random(), float(torch.rand(1)))  # noqa: NPY002
    default = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        got = load_agent(agent_copy).predict(np.array([[25.0, 40.0, 180.0]], np.float32))[0]
    finally:
        torch.set_default_dtype(default)
    np.testing.assert_array_equal(got, want)


def test_an_architecture_too_large_for_its_weights_is_refused_before_it_is_built(agent_copy):
    # 16 layers of 4,096 with 10 critics would take about 22 GB to build.
    _edit(agent_copy, lambda m: m["architecture"].update(net_arch=[4096] * 16, n_critics=10))
    with pytest.raises(ValueError, match="implies at least .* parameters"):
        load_agent(agent_copy)


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda m: m.update(metadata=[1]), "metadata must be an object"),
        (lambda m: m["architecture"]["observation_space"].update(high=[10**400] * 3),
         "must be a finite number"),
        (lambda m: m["architecture"]["observation_space"].update(high=[1e30] * 3), "within"),
        (lambda m: m["architecture"].update(log_std_init=1.0), "does not take"),
        (lambda m: m["architecture"].update(squash_output=True), "does not take"),
        (lambda m: m["architecture"].update(n_critics=0), r"integer in \[1, 10\]"),
        (lambda m: m["architecture"]["action_space"].update(low=[-1e30]), r"must be \[-1, 1\]"),
    ],
)  # fmt: skip
def test_crafted_fields_are_value_errors(agent_copy, change, needle):
    _edit(agent_copy, change)
    with pytest.raises(ValueError, match=needle):
        load_agent(agent_copy)


def test_observation_scale_must_be_positive(agent_copy):
    key = "actor.features_extractor.scale"
    _rewrite_weights(agent_copy, lambda t: t.update({key: np.zeros_like(t[key])}))
    with pytest.raises(ValueError, match="bad values"):
        load_agent(agent_copy)


def _fresh(code: str) -> list[str]:
    """Lines printed by ``code`` in a fresh interpreter (nothing imported before it)."""
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return res.stdout.split()


def test_planner_agents_is_reachable_after_a_plain_import_planner_and_light():
    code = (
        "import sys, planner\n"
        "print(planner.agents.__name__, 'agents' in dir(planner))\n"
        "print(*sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules) or '-')\n"
    )
    assert _fresh(code) == ["planner.agents", "True", "-"]


@pytest.mark.slow
def test_the_explicit_zip_import_is_reachable_after_a_plain_import_planner():
    # It raised AttributeError: module 'planner' has no attribute 'agents'.
    code = (
        "import planner\n"
        "f = planner.agents.import_sb3_zip_executing_its_code\n"
        "print(f.__module__, f.__name__, planner.agents.TD3.__module__)\n"
    )
    assert _fresh(code) == [
        "planner.agents.artifact",
        "import_sb3_zip_executing_its_code",
        "planner.agents",
    ]
