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


def test_perf_bad_repeat(capsys):
    assert main(["perf", "--quick", "--repeat", "0", "--json", ""]) == 2
    assert "repeat" in capsys.readouterr().err
