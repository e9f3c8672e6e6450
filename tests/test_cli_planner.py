import json

import pytest

from planner.cli import main


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    figs = tmp_path_factory.mktemp("figs")
    argv = ["train", "--out", str(out), "--figures", str(figs), "--no-progress"]
    argv += ["--n-baseline", "600", "--n-comfort", "200", "--n-mobility", "200"]
    argv += ["--max-epochs", "3"]
    assert main(argv) == 0
    return out, figs


@pytest.mark.slow
def test_train_writes_all_models_table_and_figures(trained, capsys):
    out, figs = trained
    names = {"planner-pcomf", "planner-pmobi", "benchmark-1", "benchmark-2", "benchmark-3"}
    assert {p.name for p in out.iterdir()} == names
    meta = json.loads((out / "planner-pcomf" / "planner.json").read_text())
    assert meta["kind"] == "gated" and 0.2 <= meta["tau"] <= 0.8
    assert "lc-planner train --models planner-pcomf" in meta["metadata"]["reproduce"]
    assert {p.name for p in figs.iterdir()} == {"fig3-planner-pcomf.png", "fig3-planner-pmobi.png"}
    assert (figs / "fig3-planner-pcomf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_with_a_model_path(trained, capsys):
    out, _ = trained
    assert main(["plan", "--model", str(out / "planner-pcomf")]) == 0
    text = capsys.readouterr().out
    assert "97.40 km/h" in text and "head " in text and "tau = " in text
    assert main(["plan", "--model", str(out / "benchmark-2"), "--speed-kmh", "60"]) == 0
    assert "head single" in capsys.readouterr().out


def test_train_refuses_bad_arguments_without_writing(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train", "--out", str(out), "--max-epochs", "0", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "max_epochs" in err[0]
    assert not out.exists()


def test_plan_unknown_model_lists_names(capsys):
    assert main(["plan", "--model", "no-such-model"]) == 2
    err = capsys.readouterr().err
    assert "planner-pcomf" in err and "benchmark-3" in err
