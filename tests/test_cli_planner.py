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
    gated = {"planner-pcomf", "planner-pmobi", "planner-pcomf-plus", "planner-pmobi-plus"}
    names = gated | {"benchmark-1", "benchmark-2", "benchmark-3"}
    assert {p.name for p in out.iterdir()} == names
    meta = json.loads((out / "planner-pcomf" / "planner.json").read_text())
    assert meta["kind"] == "gated" and 0.2 <= meta["tau"] <= 0.8
    assert (
        meta["p_head"]["kind"] == "linear"
        and meta["metadata"]["gate_config"]["weighting"] == "none"
    )
    assert "lc-planner train --models planner-pcomf" in meta["metadata"]["reproduce"]
    plus = json.loads((out / "planner-pcomf-plus" / "planner.json").read_text())
    assert plus["p_head"]["kind"] == "residual"
    assert plus["metadata"]["gate_config"]["weighting"] == "error"
    assert {p.name for p in figs.iterdir()} == {f"fig3-{n}.png" for n in gated}
    assert (figs / "fig3-planner-pcomf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_train_reuses_a_stage1_bit_for_bit(trained, tmp_path, capsys):
    out, _ = trained
    argv = [
        "train",
        "--models",
        "planner-pmobi",
        "benchmark-1",
        "--stage1",
        str(out / "benchmark-1"),
    ]
    argv += ["--out", str(tmp_path / "m"), "--no-progress", "--n-baseline", "600"]
    argv += ["--n-comfort", "200", "--n-mobility", "200", "--max-epochs", "3"]
    assert main(argv) == 0
    from planner.catalog import load

    stage1, planner = load(out / "benchmark-1"), load(tmp_path / "m" / "planner-pmobi")
    for k, v in stage1.weights.items():
        assert planner.weights[k].tobytes() == v.tobytes(), k
    # Provenance: the gated planner's command names the stage 1 it reused; the reused stage 1
    # keeps the command it was trained with.
    assert f"--stage1 {out / 'benchmark-1'}" in planner.metadata["reproduce"]
    again = load(tmp_path / "m" / "benchmark-1")
    assert again.metadata["reproduce"] == stage1.metadata["reproduce"]
    # The same seeds give the same P head as training stage 1 afresh did.
    before = load(out / "planner-pmobi")
    assert (
        planner.weights["head_p.0.weight"].tobytes() == before.weights["head_p.0.weight"].tobytes()
    )


@pytest.mark.slow
def test_train_refuses_a_stage1_of_other_data(trained, tmp_path, capsys):
    out, _ = trained
    argv = ["train", "--models", "planner-pcomf", "--stage1", str(out / "benchmark-1")]
    argv += ["--out", str(tmp_path / "m"), "--no-progress", "--n-baseline", "700"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--stage1" in err[0] and "not on this run's baseline data" in err[0]
    assert not (tmp_path / "m").exists()
    argv[4] = str(out / "planner-pcomf")  # a gated planner is not a stage-1 network
    assert main(argv) == 2
    assert "single-head planner" in capsys.readouterr().err


@pytest.mark.slow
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
    assert len(err) == 1 and "--max-epochs must be an integer in [1, 50,000]" in err[0]
    assert not out.exists()


def test_plan_unknown_model_lists_names(capsys):
    assert main(["plan", "--model", "no-such-model"]) == 2
    err = capsys.readouterr().err
    assert "planner-pcomf" in err and "benchmark-3" in err
