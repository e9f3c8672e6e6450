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
def test_train_suffix_renames_the_models_it_trains_and_nothing_else(trained, tmp_path, capsys):
    import shlex

    from planner.catalog import load
    from planner.cli import build_parser

    out, _ = trained
    argv = ["train", "--models", "planner-pcomf", "benchmark-1", "--suffix=-x", "--out"]
    argv += [str(tmp_path), "--no-progress", "--n-baseline", "600", "--n-comfort", "200"]
    argv += ["--n-mobility", "200", "--max-epochs", "3"]
    assert main(argv) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"planner-pcomf-x", "benchmark-1-x"}
    gated, stage1 = load(tmp_path / "planner-pcomf-x"), load(tmp_path / "benchmark-1-x")
    assert gated.name == "planner-pcomf-x" and stage1.name == "benchmark-1-x"
    assert gated.metadata["base"]["name"] == "benchmark-1-x"
    before = load(out / "planner-pcomf")
    for k, v in before.weights.items():  # the same seeds: the same weights, renamed only
        assert gated.weights[k].tobytes() == v.tobytes(), k
    command = gated.metadata["reproduce"]
    assert "--models planner-pcomf " in command and command.count("--suffix=-x") == 1
    assert build_parser().parse_args(shlex.split(command)[1:]).suffix == "-x"


@pytest.mark.parametrize("suffix", ["a/b", "-" * 41, "é"])
def test_train_refuses_a_suffix_that_is_no_directory_name(suffix, capsys):
    assert main(["train", f"--suffix={suffix}", "--out", "unused"]) == 2
    assert "--suffix: letters, digits" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["--models", "planner-pcomf", "--suffix=-plus"],  # another model's name
        ["--models", "benchmark-1", "--suffix=-driven"],  # planned labels
        ["--models", "benchmark-1", "--suffix=-driven", "--tracking", "st"],  # no lag
        ["--suffix=-driven", "--tracking", "ks", "--actuator-lag", "0.1"],  # another vehicle
    ],
)
def test_train_refuses_a_suffix_that_would_pass_for_another_shipped_model(argv, capsys):
    assert main(["train", *argv, "--out", "unused"]) == 2
    err = capsys.readouterr().err
    assert "is a shipped model trained otherwise" in err and len(err.strip().splitlines()) == 1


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


# ------------------------------------------- a shipped name or an artifact directory, alike


@pytest.fixture()
def artifacts(tmp_path):
    """Copies of two shipped artifacts, the smallest at hand: a planner's and an agent's."""
    import shutil

    from planner.catalog import SHIPPED

    out = {}
    for name, copy in (("benchmark-2", "my planner"), ("sb3-comfort", "my-agent")):
        if not SHIPPED[name].path.is_dir():
            pytest.skip(f"{name} is not shipped in this checkout")
        out[name] = tmp_path / "artifacts" / copy
        shutil.copytree(SHIPPED[name].path, out[name])
    return out


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_plan_takes_an_artifact_directory_like_a_name(artifacts, capsys):
    assert main(["plan", "--model", "benchmark-2"]) == 0
    by_name = capsys.readouterr().out
    assert main(["plan", "--model", str(artifacts["benchmark-2"])]) == 0
    assert capsys.readouterr().out == by_name  # a long path is shown by its artifact's name
    assert main(["plan", "--model", str(artifacts["sb3-comfort"] / "agent.json")]) == 0
    assert "SB3 policy" in capsys.readouterr().out  # an agent, through the safe loader
    for arg, needle in (
        (str(artifacts["benchmark-2"].parent / "gone"), "--model: no artifact directory at"),
        ("nope", "--model: 'nope' is not a policy name (oracle, planner-pcomf"),
        (str(artifacts["benchmark-2"] / "planner.json.zip"), "no artifact directory at"),
    ):
        assert main(["plan", "--model", arg]) == 2
        line = _one_error_line(capsys)
        assert needle in line and capsys.readouterr().out == ""


def test_benchmark_takes_an_artifact_directory(artifacts, tmp_path, capsys):
    out = tmp_path / "study"
    planner_dir = str(artifacts["benchmark-2"])
    argv = ["benchmark", "--episodes", "20", "--no-figures", "--no-progress", "--out", str(out)]
    policies = ["--policies", "benchmark-2", planner_dir, f"{planner_dir}@mobility"]
    assert main([*argv, *policies]) == 0
    summary = json.loads((out / "summary.json").read_text())["policies"]
    assert list(summary) == ["benchmark-2", planner_dir, f"{planner_dir}@mobility"]
    assert [summary[p]["profile"] for p in summary] == ["comfort", "comfort", "mobility"]
    same = ("mean_abs_sx_error", "peak_lateral_accel")
    assert all(summary[planner_dir][k] == summary["benchmark-2"][k] for k in same)
    capsys.readouterr()
    gone = tmp_path / "gone"
    assert main([*argv[:-1], str(tmp_path / "o2"), "--policies", str(gone)]) == 2
    assert f"--policies: no artifact directory at '{gone}'" in _one_error_line(capsys)
    assert not (tmp_path / "o2").exists()


@pytest.mark.slow
def test_benchmark_takes_an_agent_directory_in_workers_too(artifacts, tmp_path, capsys):
    agent = str(artifacts["sb3-comfort"])
    argv = ["benchmark", "--episodes", "40", "--shard-episodes", "20", "--no-figures",
            "--no-progress", "--policies", "sb3-comfort", agent]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "one")]) == 0
    assert main([*argv, "--workers", "2", "--out", str(tmp_path / "two")]) == 0
    one, two = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("one", "two"))
    assert one == two and one["policies"][agent]["profile"] == "comfort"
    assert (
        one["policies"][agent]["mean_abs_sx_error"]
        == (one["policies"]["sb3-comfort"]["mean_abs_sx_error"])
    )


@pytest.mark.slow
def test_render_takes_an_artifact_directory(artifacts, tmp_path, capsys):
    pytest.importorskip("highway_env")
    pytest.importorskip("pygame")
    gif = tmp_path / "lc.gif"
    assert main(["render", "--policy", str(artifacts["benchmark-2"]), "--seed", "4",
                 "--out", str(gif)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert f"{artifacts['benchmark-2']} (comfort)" in text and gif.read_bytes()[:6] == b"GIF89a"
    missing = tmp_path / "gone.gif"
    assert main(["render", "--policy", str(tmp_path / "none"), "--out", str(missing)]) == 2
    assert "--policy: no artifact directory at" in _one_error_line(capsys)
    assert not missing.exists()


@pytest.mark.slow
def test_personalize_takes_an_artifact_directory_as_base(artifacts, tmp_path, capsys):
    import shutil

    from planner.catalog import SHIPPED, load
    from planner.personalization.synthetic import synthetic_driver

    base = tmp_path / "my base"
    shutil.copytree(SHIPPED["planner-pcomf"].path, base)
    data = tmp_path / "driver.csv"
    synthetic_driver(60, a_lim=0.6, noise_std=1.0, speed_kmh=(80, 120), seed=0).to_csv(data)
    out = tmp_path / "me"
    argv = ["personalize", "--data", str(data), "--max-epochs", "5"]
    assert main([*argv, "--base", str(base), "--out", str(out)]) == 0
    assert load(out).metadata["personalized_from"] == "planner-pcomf"
    capsys.readouterr()
    agent = str(artifacts["sb3-comfort"])
    assert main([*argv, "--base", agent, "--out", str(tmp_path / "no")]) == 2
    assert f"--base: '{agent}' is an SB3 agent, not an MLP planner" in _one_error_line(capsys)
    assert not (tmp_path / "no").exists()
