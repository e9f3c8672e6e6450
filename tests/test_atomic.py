import os
import stat

import pytest

from planner.io import atomic_directory, atomic_path, atomic_write_text


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_outputs_have_ordinary_permissions(tmp_path):
    atomic_write_text(tmp_path / "f.txt", "x")
    with atomic_directory(tmp_path / "d") as d:
        (d / "inside.txt").write_text("y")
    assert stat.S_IMODE((tmp_path / "f.txt").stat().st_mode) == 0o666 & ~_umask()
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o777 & ~_umask()


def test_failures_keep_earlier_results(tmp_path):
    atomic_write_text(tmp_path / "f.txt", "old")
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "f.txt") as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert (tmp_path / "f.txt").read_text() == "old"
    with atomic_directory(tmp_path / "d") as d:
        (d / "a.txt").write_text("old")
    with pytest.raises(RuntimeError), atomic_directory(tmp_path / "d") as d:
        (d / "a.txt").write_text("half")
        raise RuntimeError("boom")
    assert (tmp_path / "d" / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f.txt"]  # no temporaries left


def test_a_users_own_directory_is_never_replaced(tmp_path):
    from planner.io import OUTPUT_MARKER

    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious")
    with pytest.raises(ValueError, match="did not write"), atomic_directory(mine) as d:
        (d / "x").write_text("x")
    assert (mine / "chapter1.tex").read_text() == "precious"
    # an empty directory, or one we wrote (it carries the marker), may be replaced
    (tmp_path / "empty").mkdir()
    with atomic_directory(tmp_path / "empty") as d:
        (d / "a").write_text("1")
    assert (tmp_path / "empty" / OUTPUT_MARKER).exists()
    with atomic_directory(tmp_path / "empty") as d:
        (d / "b").write_text("2")
    assert not (tmp_path / "empty" / "a").exists() and (tmp_path / "empty" / "b").exists()


def test_check_output_path_refuses_bad_targets(tmp_path, monkeypatch):
    from planner.io import check_output_path

    (tmp_path / "afile").write_text("x")
    with pytest.raises(ValueError, match="--out .* is a file, not a directory"):
        check_output_path("--out", tmp_path / "afile" / "sub", "dir")
    with pytest.raises(ValueError, match="--out .* exists and is not a directory"):
        check_output_path("--out", tmp_path / "afile", "dir")
    with pytest.raises(ValueError, match="--plot .* is a directory"):
        check_output_path("--plot", tmp_path, "file")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="working directory"):
        check_output_path("--out", ".", "dir")
    with pytest.raises(ValueError, match="--json"):
        check_output_path("--json", "", "file")
    assert (
        check_output_path("--out", tmp_path / "new" / "deeper", "dir")
        == tmp_path / "new" / "deeper"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["datasets", "--out", "{f}"],
        ["datasets", "--plot", "{f}/x.png"],
        ["scenarios", "--traffic", "synthetic", "--n", "5", "--out", "{f}/x.csv"],
        ["benchmark", "--episodes", "5", "--policies", "oracle-baseline", "--out", "{f}/x"],
        ["perf", "--quick", "--json", "{f}/p.json"],
        ["train", "--models", "benchmark-2", "--out", "{f}/sub"],
        ["train-agent", "--profile", "comfort", "--timesteps", "2000", "--out", "{f}/sub"],
    ],
)
def test_cli_refuses_output_under_a_file_before_working(argv, tmp_path, capsys):
    from planner.cli import main

    f = tmp_path / "afile"
    f.write_text("x")
    assert main([a.format(f=f) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a directory" in err[0]
    assert f.read_text() == "x"
