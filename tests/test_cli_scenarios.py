import csv

import numpy as np
import pytest

from lc_env.env import LaneChangeEnv
from planner.cli import main


@pytest.mark.slow
def test_scenarios_command_writes_csv_and_png_matching_env_resets(tmp_path, capsys):
    out, fig = tmp_path / "sc.csv", tmp_path / "sc.png"
    argv = ["scenarios", "--traffic", "synthetic", "highway", "--n", "6", "--seed", "10"]
    assert main([*argv, "--out", str(out), "--plot", str(fig)]) == 0
    text = capsys.readouterr().out
    assert "synthetic: 6 scenarios" in text and "highway: 6 scenarios" in text
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 12
    for row in rows[::5]:
        env = LaneChangeEnv(traffic=row["source"])
        obs, info = env.reset(seed=int(row["seed"]))
        sc = env.scenario
        assert (sc.speed, sc.sx_min, sc.sx_max) == (
            float(row["speed_mps"]),
            float(row["sx_min"]),
            float(row["sx_max"]),
        )
        assert info["resamples"] == int(row["resamples"])
        np.testing.assert_array_equal(obs, sc.observation)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["scenarios", "--n", "0"], "--n must be an integer in [1,"),
        (["scenarios", "--traffic", "synthetic", "--plot", "x.jpg"], "--plot must name a .png"),
        (
            ["scenarios", "--traffic", "synthetic", "--lane-width", "-1"],
            "--lane-width must be a number in [1, 10] m, got -1.0",
        ),
    ],
)
def test_scenarios_bad_input_is_one_line(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_failed_plot_leaves_no_partial_csv(tmp_path, capsys):
    out = tmp_path / "sc.csv"
    out.write_text("earlier result\n")
    # --plot is validated before anything is sampled or written.
    assert (
        main(
            [
                "scenarios",
                "--traffic",
                "synthetic",
                "--n",
                "3",
                "--out",
                str(out),
                "--plot",
                str(tmp_path / "f.gif"),
            ]
        )
        == 2
    )
    assert out.read_text() == "earlier result\n"
