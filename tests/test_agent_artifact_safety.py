"""Agent artifacts load without unpickling anything (issue 17, item 1).

A crafted SB3 ``model.zip`` whose pickled ``learning_rate`` writes a file when unpickled is
placed in a format-1 agent directory with a correct checksum. No loading entry point runs it;
the explicit import does (which shows the payload is live)."""

from __future__ import annotations

import base64
import json
import os
import pickle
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
from planner.io import sha256_hex  # noqa: E402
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
    for argv in (argv_plan, argv_pers):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "never loaded implicitly" in err[0], err
    assert not marker.exists()
    assert not (tmp_path / "p").exists()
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
    meta = json.loads((directory / "agent.json").read_text())
    change(meta)
    (directory / "agent.json").write_text(json.dumps(meta))


@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda m: m["architecture"].update(activation="system"), "activation must be one of"),
        (lambda m: m["architecture"]["features_extractor"].update({"class": "os.system"}),
         "features_extractor must name one of"),
        (lambda m: m["architecture"].update(net_arch=[10**9]), "widths must be integers"),
        (lambda m: m["architecture"].update(net_arch=[64, True]), "widths must be integers"),
        (lambda m: m["architecture"].update(evil=1), "unknown fields"),
        (lambda m: m["architecture"]["observation_space"].update(low=[0, 0, "x"]), "3 numbers"),
        (lambda m: m["architecture"]["action_space"].update(high=[-2.0]), "low < high"),
        (lambda m: m["weights"].update(size=True), "size must be an integer"),
        (lambda m: m["weights"].update(size=10**12), "but the artifact lists"),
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
        (lambda t: t["actor.mu.0.bias"].__setitem__(0, np.nan), "NaN or inf"),
        (lambda t: t.update({"actor.features_extractor.clip": np.array(-1.0, np.float32)}),
         "must be > 0"),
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
    with pytest.raises(ValueError, match="nested too deeply"):
        load_agent(agent_copy)


def test_loading_does_not_reseed_the_callers_generators(agent_copy):
    # SB3's seed=... reseeds numpy's legacy global generator, the one a user's script may use.
    import torch

    np.random.seed(123)  # noqa: NPY002
    torch.manual_seed(123)
    load_agent(agent_copy)
    after = np.random.random()  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002
    assert after == np.random.random()  # noqa: NPY002  (neither reseeded nor drawn from)
