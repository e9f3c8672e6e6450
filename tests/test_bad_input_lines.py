"""Bad input to the commands: out-of-range numbers, unusable policies, special files and
malformed records give one readable line (one per problem, at most 50, for records) and exit 2
with nothing written; inputs that only look odd (a seed above 2**53, an SB3 agent given to
``plan``, a row with a non-UTF-8 byte under ``--skip-invalid``) give the right answer."""

from __future__ import annotations

import csv
import os

import pytest

from planner.cli import main
from planner.personalization.synthetic import synthetic_driver


@pytest.fixture(scope="module")
def driver_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("driver") / "driver.csv"
    synthetic_driver(80, seed=5).to_csv(path)
    return path


def _one_line(capsys, needle):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    return err[0]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["benchmark", "--policies", "planner.inference:GatedPlanner", "--episodes", "5"],
         "is a class that cannot be called without arguments"),
        (["benchmark", "--policies", "json:dumps", "--episodes", "5"], "is a function"),
        (["benchmark", "--policies", "json:JSONDecoder", "--episodes", "5"], "has no predict()"),
        (["benchmark", "--episodes", "1000000000"], "episodes must be an integer in [1,"),
        (["scenarios", "--traffic", "synthetic", "--seed", "-1", "--n", "5"], "--seed must be"),
        (["scenarios", "--traffic", "synthetic", "--seed", str(2**200), "--n", "5"],
         "--seed must be"),
        (["scenarios", "--traffic", "synthetic", "--n", "1000000000000"], "--n must be"),
        (["datasets", "--n", "10000000000"], "--n must be an integer in [1, 10,000,000] rows, got 10000000000"),
        (["train", "--seed", "-1", "--models", "benchmark-1"], "--seed must be an integer in [0, 2^63 − 1], got -1"),
        (["perf", "--quick", "--json", ""], "--json must be a file path"),
    ],
)  # fmt: skip
def test_one_line_and_exit_2_and_nothing_written(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    out = ["--out", str(tmp_path / "out")] if argv[0] in ("benchmark", "datasets", "train") else []
    assert main([*argv, *out]) == 2
    _one_line(capsys, needle)
    assert list(tmp_path.iterdir()) == []


def test_a_study_too_large_for_memory_is_refused_before_it_runs(tmp_path, capsys):
    argv = ["benchmark", "--episodes", "90000000", "--no-figures", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    _one_line(capsys, "GiB are free; run fewer episodes")
    assert list(tmp_path.iterdir()) == []


def test_the_sb3_agents_plan_from_the_cli(capsys):
    assert main(["plan", "--model", "planner/pretrained/sb3-comfort"]) == 0
    assert "sb3-comfort" in capsys.readouterr().out


def test_seeds_are_written_exactly(tmp_path):
    out = tmp_path / "s.csv"
    big = 9_007_199_254_740_993  # 2**53 + 1: not a float64
    assert main(["scenarios", "--traffic", "synthetic", "--seed", str(big), "--n", "3",
                 "--out", str(out)]) == 0  # fmt: skip
    with open(out) as fh:
        seeds = [int(row["seed"]) for row in csv.DictReader(fh)]
    assert seeds == [big, big + 1, big + 2]


@pytest.mark.parametrize("what", ["dev-zero", "fifo", "directory"])
def test_record_files_must_be_regular_files(tmp_path, capsys, what):
    data = {"dev-zero": "/dev/zero", "fifo": str(tmp_path / "f.csv"), "directory": str(tmp_path)}
    if what == "fifo":
        os.mkfifo(data["fifo"])  # reading it would block forever
    before = sorted(tmp_path.iterdir())
    assert main(["personalize", "--data", data[what], "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "1 problem in the input" in err[0], err
    assert err[1] == f"{data[what]}: not a regular file"
    assert sorted(tmp_path.iterdir()) == before


def test_a_tau_step_too_fine_is_refused(driver_csv, tmp_path, capsys):
    argv = ["personalize", "--data", str(driver_csv), "--out", str(tmp_path / "o"),
            "--tau-step", "1e-12"]  # fmt: skip
    assert main(argv) == 2
    # The flag's range (planner.limits) keeps the τ grid within MAX_TAU_VALUES thresholds.
    _one_line(capsys, "--tau-step must be a number in [0.0001, 1], got 1e-12")
    assert not (tmp_path / "o").exists()


def test_numbers_with_underscores_are_not_numbers_and_listings_stop_at_50(tmp_path, capsys,
                                                                         driver_csv):  # fmt: skip
    lines = driver_csv.read_text().splitlines()
    header = lines[0].split(",")
    col = header.index("speed_mps")
    rows = []
    for line in lines[1:]:
        cells = line.split(",")
        cells[col] = cells[col][:2] + "_" + cells[col][2:]  # 27.5 -> 27_.5 (float() reads 27.5)
        rows.append(",".join(cells))
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([lines[0], *rows]) + "\n")
    assert main(["personalize", "--data", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "80 problems in the input" in err[0]
    assert len(err) == 1 + 50 + 1 and err[-1] == "... and 30 more problems"
    assert "not a number" in err[1]


@pytest.mark.slow
def test_a_byte_that_is_not_utf8_spoils_its_row_not_the_file(tmp_path, capsys, driver_csv):
    raw = driver_csv.read_bytes().split(b"\n")
    raw[3] = raw[3].replace(b".", b"\xff", 1)
    data = tmp_path / "d.csv"
    data.write_bytes(b"\n".join(raw))
    argv = ["personalize", "--data", str(data), "--out", str(tmp_path / "o"), "--skip-invalid",
            "--max-epochs", "10", "--patience", "3"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    assert "1 rejected" in capsys.readouterr().out
