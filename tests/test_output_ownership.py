"""Outputs are atomic, exclusive and owned: runs killed at random moments, concurrent runs,
directories of another kind or holding a user's files, special-file targets, a directory
``--out`` that is a symbolic link, names too long for any file system."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner.cli import main
from planner.io import OUTPUT_MARKER, atomic_directory, claim_output, release_output
from planner.io import atomic as atomic_mod

PY = sys.executable
FAST = ["--policies", "oracle-comfort", "benchmark-1", "--no-figures", "--no-progress"]


def _benchmark(out: Path, episodes: int = 50) -> list[str]:
    return [PY, "-m", "planner.cli", "benchmark", "--episodes", str(episodes), "--out", str(out),
            *FAST]  # fmt: skip


def _intact(out: Path) -> dict:
    """The result at ``out`` is complete: its summary parses and its marker lists its files."""
    summary = json.loads((out / "summary.json").read_text())
    marker = json.loads((out / OUTPUT_MARKER).read_text())
    assert marker["writer"] == "benchmark"
    assert set(marker["files"]) == {p.name for p in out.iterdir() if p.name != OUTPUT_MARKER}
    return summary


def _strays(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}."))


@pytest.mark.slow
def test_cli_module_runs():  # the kill tests start the CLI as `python -m planner.cli`
    r = subprocess.run([PY, "-m", "planner.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "benchmark" in r.stdout


def _sigint_default() -> None:
    """In the child: SIGINT back to its default. Under a background job (``cmd &`` in a
    script, as some CI runners start the suite) every child inherits it ignored (POSIX), and
    Python then never raises KeyboardInterrupt: the study would run to its end."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _temporary(parent: Path, name: str) -> bool:
    return any(p.name.startswith(f".{name}.lc-tmp-") for p in parent.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_a_killed_study_leaves_the_previous_result_and_no_strays(tmp_path, sig):
    # Each signal at two random moments of a run: while it starts (importing, claiming the
    # output), and while it computes into its temporary result beside the output (shards
    # spooled there; a kill at each rename of the swap is tests/test_rename_faults.py's).
    out = tmp_path / "D"
    assert main(["benchmark", "--episodes", "50", "--out", str(out), *FAST]) == 0
    before = _intact(out)
    rng = random.Random(int(sig))
    for phase in ("starting", "computing"):
        proc = subprocess.Popen(_benchmark(out, 400_000), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, preexec_fn=_sigint_default)  # fmt: skip
        if phase == "computing":
            deadline = time.monotonic() + 60
            while not _temporary(tmp_path, "D") and time.monotonic() < deadline:
                time.sleep(0.02)
            assert _temporary(tmp_path, "D"), "the study never started writing"
            time.sleep(rng.uniform(0.0, 0.5))
        else:
            time.sleep(rng.uniform(0.1, 1.0))
        proc.send_signal(sig)
        proc.wait(timeout=60)
        assert proc.returncode != 0, phase  # it was stopped before it finished
        assert _intact(out) == before, phase  # the old result, whole: never broken or absent
    assert main(["benchmark", "--episodes", "50", "--out", str(out), *FAST]) == 0
    _intact(out)
    assert _strays(tmp_path, "D") == []  # the next run removed what the killed ones left


@pytest.mark.slow
def test_a_second_run_into_the_same_out_fails_at_once(tmp_path, capsys):
    out = tmp_path / "D"
    holder = subprocess.Popen(
        [PY, "-c", "import sys, time; from planner.io import claim_output; "
         f"claim_output('--out', {str(out)!r}, 'dir', 'benchmark'); print('held', flush=True); "
         "time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        t0 = time.perf_counter()
        assert main(["benchmark", "--episodes", "20", "--out", str(out), *FAST]) == 2
        assert time.perf_counter() - t0 < 10
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"another lc-planner run (pid {holder.pid} on " in err[0], err
        assert not out.exists()
    finally:
        holder.kill()
        holder.wait()
    # The lock died with its process.
    assert main(["benchmark", "--episodes", "20", "--out", str(out), *FAST]) == 0
    _intact(out)


_SECOND_HOLDER = """
import sys, filelock
from planner.io import claim_output
try:  # any other holder of the lock file, not only lc-planner's code
    filelock.FileLock(sys.argv[2]).acquire(blocking=False).lock.release()
except filelock.Timeout:
    print("locked")
else:
    print("free")
try:
    claim_output("--out", sys.argv[1], "dir", "benchmark")
except ValueError as exc:
    print("refused:", exc)
else:
    print("claimed")
"""


@pytest.mark.slow
def test_the_lock_excludes_a_holder_in_another_process_and_is_reentrant_here(tmp_path):
    out, lock = tmp_path / "D", tmp_path / ".D.lc-lock"

    def second_holder() -> list[str]:
        r = subprocess.run([PY, "-c", _SECOND_HOLDER, str(out), str(lock)], capture_output=True,
                           text=True, timeout=60)  # fmt: skip
        assert r.returncode == 0, r.stderr
        return r.stdout.splitlines()

    claim_output("--out", out, "dir", "benchmark")
    try:
        with atomic_directory(out, "benchmark") as d:  # the writer takes the same lock again
            (d / "a.txt").write_text("1")
        # ...and its release leaves this process's claim in force
        locked, refused = second_holder()
        assert locked == "locked" and f"another lc-planner run (pid {os.getpid()} on " in refused
    finally:
        release_output(out)
    assert not lock.exists()  # removed when released
    assert second_holder() == ["free", "claimed"]  # and its claim ended with it, file and all
    assert [p.name for p in tmp_path.iterdir()] == ["D"]


@pytest.mark.parametrize("err", ["ENOSYS", "ENOLCK"])
def test_a_file_system_that_cannot_lock_is_refused(tmp_path, capsys, monkeypatch, err):
    import errno
    import fcntl

    def refuse(fd, operation):  # a file system without flock (or NFS without its lock daemon)
        raise OSError(getattr(errno, err), os.strerror(getattr(errno, err)))

    monkeypatch.setattr(fcntl, "flock", refuse)  # what filelock's native lock calls
    target = tmp_path / "new" / "x.csv"
    assert main(["scenarios", "--traffic", "synthetic", "--n", "3", "--out", str(target)]) == 2
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert len(err_lines) == 1 and "cannot lock files" in err_lines[0], err_lines
    assert list(tmp_path.iterdir()) == []  # nothing written, no lock file, no parent left
    assert atomic_mod._HELD == {}  # and no soft lock held in its place


@pytest.mark.slow
def test_the_fallback_without_exchange_puts_a_result_back_after_a_kill(tmp_path):
    out = tmp_path / "D"
    with atomic_directory(out, "benchmark") as d:
        (d / "a.txt").write_text("old")
    # A run that has no RENAME_EXCHANGE and dies between its two renames.
    script = (
        "import os, sys; from planner.io import atomic as a\n"
        "a._renameat2 = lambda src, dst, flags: False\n"
        "real = os.rename\n"
        "def rename(src, dst):\n"
        "    real(src, dst)\n"
        "    if '.lc-old-' in str(dst): os._exit(9)\n"
        "os.rename = rename\n"
        f"with a.atomic_directory({str(out)!r}, 'benchmark') as d:\n"
        "    (d / 'a.txt').write_text('new')\n"
    )
    assert subprocess.run([PY, "-c", script]).returncode == 9
    assert not out.exists()  # what the two-rename scheme risks; the next run repairs it
    with pytest.raises(RuntimeError), atomic_directory(out, "benchmark"):
        raise RuntimeError("this run fails too")
    assert (out / "a.txt").read_text() == "old"
    assert _strays(tmp_path, "D") == []


def test_the_exchange_is_used_here():
    assert atomic_mod._renameat2_function() is not None  # Linux with glibc >= 2.28


def test_a_directory_of_another_kind_or_with_a_users_file_is_not_replaced(tmp_path, capsys):
    model = tmp_path / "benchmark-3"
    import planner

    planner.load_pretrained("benchmark-3").save(model)
    assert main(["benchmark", "--episodes", "20", "--out", str(model), *FAST]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a planner output" in err[0]
    assert planner.load(model).name == "benchmark-3"
    out = tmp_path / "D"
    assert main(["benchmark", "--episodes", "20", "--out", str(out), *FAST]) == 0
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["benchmark", "--episodes", "20", "--out", str(out), *FAST]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did not write (notes.txt)" in err[0]
    assert (out / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("what", ["fifo", "device", "symlink", "dangling-symlink", "long-name"])
def test_special_targets_are_refused_and_nothing_is_created(tmp_path, capsys, what):
    target = tmp_path / "new" / "sub" / "x.csv"
    if what == "fifo":
        target = tmp_path / "x.csv"
        os.mkfifo(target)
    elif what == "device":
        target = Path("/dev/null")
    elif what in ("symlink", "dangling-symlink"):
        target = tmp_path / "x.csv"
        real = tmp_path / "real.csv"
        if what == "symlink":
            real.write_text("keep")
        target.symlink_to(real)
    else:
        target = tmp_path / "new" / "sub" / ("x" * 230 + ".csv")
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    assert main(["scenarios", "--traffic", "synthetic", "--n", "5", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before
    if what == "device":
        assert Path("/dev/null").is_char_device()


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _refused(root: Path, capsys, argv: list[str], needle: str) -> None:
    """The command exits 2 with one stderr line holding ``needle`` and writes nothing."""
    before = _tree(root)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert _tree(root) == before, "the failed command wrote or removed something"


@pytest.mark.parametrize("dangling", [False, True], ids=["to-a-directory", "dangling"])
def test_a_directory_out_that_is_a_symbolic_link_is_refused(tmp_path, capsys, monkeypatch,
                                                            dangling):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    if not dangling:
        (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / ("nowhere" if dangling else "real"))
    _refused(tmp_path, capsys, ["benchmark", "--episodes", "5", "--out", "link", *FAST],
             "symbolic link")  # fmt: skip


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["datasets", "--n", "20", "--out", "new/ds", "--plot", "new/" + "p" * 300 + ".png"],
         "--plot"),
        (["benchmark", "--episodes", "5", "--out", "new/" + "o" * 300, *FAST], "--out"),
    ],
    ids=["plot-file", "out-directory"],
)  # fmt: skip
def test_an_output_name_too_long_is_refused_naming_its_flag(tmp_path, capsys, monkeypatch, argv,
                                                           flag):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, capsys, argv, flag)


def test_a_failed_write_removes_the_parents_it_created(tmp_path):
    with pytest.raises(RuntimeError), atomic_directory(tmp_path / "a" / "b" / "c", "benchmark"):
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_a_planted_lock_link_truncates_nothing(tmp_path):
    from planner.io import atomic_write_text

    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    target = tmp_path / "out.txt"
    (tmp_path / ".out.txt.lc-lock").symlink_to(victim)
    with pytest.raises(ValueError, match="lock file"):
        atomic_write_text(target, "x")
    assert victim.read_text() == "precious" and not target.exists()


def test_only_this_modules_temporaries_are_removed(tmp_path):
    from planner.io import atomic_write_text

    keep = [tmp_path / ".D.lc-tmp-99999-notes.txt", tmp_path / ".D.lc-old-99998-backup"]
    keep[0].write_text("mine")
    keep[1].mkdir()
    (keep[1] / OUTPUT_MARKER).write_text("")
    stale = tmp_path / ".D.lc-tmp-4242-abcd1234"
    stale.mkdir()
    with atomic_directory(tmp_path / "D", "benchmark") as d:
        (d / "a.txt").write_text("1")
    assert all(p.exists() for p in keep) and not stale.exists()
    atomic_write_text(tmp_path / "E.csv", "x")
    assert keep[0].read_text() == "mine"


def test_a_legacy_marker_or_an_added_folder_is_not_replaced(tmp_path):
    legacy = tmp_path / "L"
    legacy.mkdir()
    (legacy / OUTPUT_MARKER).write_text("")
    (legacy / "thesis.tex").write_text("precious")
    with (
        pytest.raises(ValueError, match="earlier lc-planner"),
        atomic_directory(legacy, "benchmark"),
    ):
        pass
    assert (legacy / "thesis.tex").read_text() == "precious"
    out = tmp_path / "D"
    with atomic_directory(out, "benchmark") as d:
        (d / "a.txt").write_text("1")
    (out / "my-folder").mkdir()
    with pytest.raises(ValueError, match="my-folder/"), atomic_directory(out, "benchmark"):
        pass
    assert (out / "my-folder").is_dir()


def test_long_extensions_and_a_plot_inside_out_are_refused_up_front(tmp_path, capsys):
    long_ext = tmp_path / "new" / ("a." + "x" * 60)
    assert main(["scenarios", "--traffic", "synthetic", "--n", "3", "--out", str(long_ext)]) == 2
    assert "extension is longer" in capsys.readouterr().err
    argv = ["datasets", "--out", str(tmp_path / "DS"), "--plot", str(tmp_path / "DS" / "f.png")]
    assert main(argv) == 2
    assert "inside one another" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_personalize_writes_no_nested_temporaries(tmp_path):
    from planner.personalization.synthetic import synthetic_driver

    data = tmp_path / "d.csv"
    synthetic_driver(80, seed=5).to_csv(data)
    out = tmp_path / ("p" * 190)  # the old nested swap failed on names this long
    argv = ["personalize", "--data", str(data), "--out", str(out), "--max-epochs", "5"]
    assert main(argv) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([data.name, out.name])
    marker = json.loads((out / OUTPUT_MARKER).read_text())
    assert marker["writer"] == "personalize" and "planner.json" in marker["files"]
