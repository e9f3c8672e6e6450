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
        (["plan", "--speed-kmh", "-3"], "--speed-kmh must be > 0"),
        (["plan", "--speed-kmh", "nan"], "--speed-kmh must be finite"),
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
