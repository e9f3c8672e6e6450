import json

import pytest

from planner.cli import main


@pytest.mark.slow
def test_perf_harness_runs_on_tiny_sizes(tmp_path, capsys):
    out = tmp_path / "perf.json"
    assert (
        main(["perf", "--quick", "--json", str(out), "--markdown", str(tmp_path / "perf.md")]) == 0
    )
    res = json.loads(out.read_text())
    for key in ("planning", "env", "vector", "startup", "machine"):
        assert key in res
    assert res["args"]["scenarios"] == 200  # the quick sizes were used
    assert res["startup"]["torch_imported"] is False
    assert res["startup"]["sklearn_imported"] is False
    text = capsys.readouterr().out
    for row in ("plan_batch", "single `plan()`", "highway-fast-v0", "async vector env",
                "fresh process", "peak memory"):  # fmt: skip
        assert row in text


def test_perf_bad_repeat(capsys, tmp_path):
    assert main(["perf", "--quick", "--repeat", "0", "--json", str(tmp_path / "p.json")]) == 2
    assert "repeat" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize(
    "argv, needle",
    [(["--json", ""], "--json must be a file path"),
     (["--model", "sb3-comfort"], "is an SB3 agent"),
     (["--model", "no-such-planner"], "model must be a shipped or registered planner")],
)  # fmt: skip
def test_perf_refuses_what_it_cannot_measure_in_one_line(capsys, tmp_path, argv, needle):
    json = [] if "--json" in argv else ["--json", str(tmp_path / "p.json")]  # a flag goes once
    full = ["perf", "--quick", *json, *argv]
    assert main(full) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert list(tmp_path.iterdir()) == []
