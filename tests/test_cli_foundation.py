import subprocess
import sys

import pytest

from planner.cli import main


def test_plan_representative_case(capsys):
    assert main(["plan"]) == 0
    out = capsys.readouterr().out
    assert "97.40 km/h" in out
    for profile in ("oracle-baseline", "oracle-comfort", "oracle-mobility"):
        assert profile in out
    assert "114.27" in out  # baseline S_x* = V sqrt(6 S_y / 0.12 g)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--sx-min", "100", "--sx-max", "50"], "--sx-min must be < --sx-max"),
        (
            ["plan", "--speed-kmh", "-3"],
            "--speed-kmh must be a number in [3.6, 360] km/h, got -3.0",
        ),
        (
            ["plan", "--speed-kmh", "nan"],
            "--speed-kmh must be a number in [3.6, 360] km/h, got nan",
        ),
        (["datasets"], "nothing to do"),
    ],
)
def test_bad_input_is_one_line(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


@pytest.mark.slow
def test_datasets_command_writes_csv_and_png(tmp_path):
    out = tmp_path / "ds"
    fig = tmp_path / "fig2.png"
    assert main(["datasets", "--out", str(out), "--plot", str(fig), "--n", "200"]) == 0
    csvs = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert csvs == {"baseline.csv", "comfort.csv", "mobility.csv"}
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_import_planner_is_light():
    code = (
        "import sys, planner, lc_env; planner.optimal_sx(20.0, 5.0, 100.0, 1.0);"
        "bad = [m for m in ('torch', 'sklearn', 'highway_env') if m in sys.modules];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["render", "--out", "new/x.jpg"], "--out must name a .gif file, got 'new/x.jpg'"),
        (["render", "--out", "new/x.gif", "--fps", "200"], "--fps must be a number in [1, 100] frames/s, got 200.0"),
        (["render", "--out", "new/x.gif", "--seed", "-1"], "--seed must be an integer in [0, 2^63 − 1], got -1"),
        (["perf", "--markdown", " ", "--json", "new/p.json"], "--markdown must be a file path"),
        (["datasets", "--plot", "new/f.jpg"], "--plot must name a .png file"),
        (["personalize", "--data", "d.csv", "--out", "new", "--vehicle-class", "Car"],
         "--vehicle-class applies to --format highd only"),
        (["personalize", "--data", "d.csv", "--out", "new", "--out-of-range", "reject"],
         "--out-of-range applies to --format highd and commonroad only"),
        (["personalize", "--data", "d.csv", "--out", "new", "--p-hidden", "0"],
         "--p-hidden must be an integer in [1, 4,096] units, got 0"),
    ],
)  # fmt: skip
def test_the_args_refuse_bad_values_before_anything_is_touched(tmp_path, monkeypatch, capsys,
                                                              argv, needle):  # fmt: skip
    # Each command's Args is validated on construction, before any output path is claimed.
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"lc-planner {argv[0]}: error: ")
    assert needle in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_commands_args_can_be_built_and_checked_in_python():
    from planner.cli import plan, train

    args = plan.Args(speed_kmh=72.0)
    assert args.speed == pytest.approx(20.0)  # m/s
    with pytest.raises(ValueError, match=r"--sx-min must be < --sx-max"):
        plan.Args(sx_min=200.0, sx_max=100.0)
    with pytest.raises(ValueError, match="--models must be one of"):
        train.Args(models=("planner-nope",))
    assert train.Args(max_epochs=3).train_config().max_epochs == 3


def test_train_agent_trains_on_the_training_args_alone(monkeypatch, capsys):
    # No training: the trainer is replaced; what it is given is the point.
    import planner.agents.training as training
    import planner.reproducibility as reproducibility
    from planner.agents.config import Args as TrainingArgs

    seen = []
    monkeypatch.setattr(training, "train", lambda a: seen.append(a) or _Result())
    monkeypatch.setattr(training, "summary", lambda metadata: "summary")
    assert main(["train-agent", "--profile", "mobility", "--seed", "3"]) == 0
    assert type(seen[-1]) is TrainingArgs  # --check is the command's, not the run's
    assert seen[-1].out == "models/sb3-mobility" and seen[-1].seed == 3

    monkeypatch.setattr(reproducibility, "train_twice", lambda run: _twice(run))
    # 300 steps are fewer than the default 1000 learning_starts: capped before validation.
    assert main(["train-agent", "--check", "--timesteps", "300"]) == 0
    a, b = seen[-2:]
    assert (a.timesteps, a.learning_starts, a.eval_freq, a.eval_episodes) == (300, 150, 150, 50)
    assert a.out.endswith("1/agent") and b.out.endswith("2/agent")


class _Result:
    metadata: dict = {}


def _twice(run):
    from pathlib import Path

    for i in (1, 2):
        run(Path(f"/nonexistent/{i}"))
    return {"w": "same"}, {"w": "same"}
