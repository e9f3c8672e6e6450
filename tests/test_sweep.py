"""Agent sweeps: runs in parallel, one artifact each, a table; a failed run does not stop the
others."""

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

import planner  # noqa: E402
from planner.agents.config import SweepArgs  # noqa: E402
from planner.agents.sweep import run_sweep  # noqa: E402
from planner.cli import main  # noqa: E402
from tests.study_helpers import child_pids  # noqa: E402

TINY = dict(algos=("td3",), profiles=("comfort",), seeds=(3,), timesteps=300, eval_freq=150,
            eval_episodes=20, progress=False)  # fmt: skip


def _check_output(out: Path, ok: list[str], failed: list[str]) -> list[dict]:
    rows = json.loads((out / "runs.json").read_text())
    assert [r["name"] for r in rows if r["status"] == "ok"] == ok
    assert [r["name"] for r in rows if r["status"] == "failed"] == failed
    for name in ok:
        agent = planner.load(out / "runs" / name)  # a verified agent artifact
        assert agent.name == name
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(ok)
    table = (out / "table.md").read_text()
    assert "| td3 | " in table and f"{len(ok)}/{len(ok) + len(failed)} |" in table
    return rows


@pytest.mark.slow
def test_a_sweep_in_two_workers_reports_a_run_whose_process_dies_and_finishes_the_other(
    tmp_path, capsys
):
    # Two runs in two worker processes; one of them (whichever it is) is killed as soon as both
    # exist. The other finishes with its agent, and both are in the table in seed order.
    out = tmp_path / "s"
    killed: list[int] = []
    others = set(child_pids(os.getpid(), "multiprocessing.spawn"))

    def kill_one_run() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            runs = sorted(set(child_pids(os.getpid(), "multiprocessing.spawn",
                                         "resource_tracker")) - others)  # fmt: skip
            if len(runs) == 2:
                os.kill(runs[0], signal.SIGKILL)
                killed.append(runs[0])
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_run, daemon=True)
    killer.start()
    argv = ["sweep", "--algos", "td3", "--profiles", "comfort", "--seeds", "0", "1",
            "--timesteps", "300", "--eval-freq", "150", "--eval-episodes", "20",
            "--workers", "2", "--out", str(out)]  # fmt: skip
    try:
        code = main(argv)
    finally:
        killer.join(timeout=10)
    assert killed, "the sweep did not start two run processes"
    stdout, stderr = capsys.readouterr()
    assert code == 1, stderr
    rows = json.loads((out / "runs.json").read_text())
    assert [r["seed"] for r in rows] == [0, 1]  # table order, whichever finished first
    (dead,) = [r["name"] for r in rows if r["status"] == "failed"]
    (alive,) = [r for r in rows if r["status"] == "ok"]
    assert alive["timesteps"] == 300 and alive["mean_abs_sx_error"] >= 0
    _check_output(out, [alive["name"]], [dead])
    assert "its worker process died (exit code -9)" in next(r["error"] for r in rows
                                                            if r["name"] == dead)  # fmt: skip
    assert f"1 of 2 runs failed: {dead}" in stdout
    assert f"{dead}`: its worker process died" in (out / "table.md").read_text()


@pytest.mark.parametrize(
    "argv, needle",
    [(["--seeds", "-1"], "seeds must be"), (["--algos", "td3", "td3"], "algos must not repeat"),
     (["--workers", "0"], "workers must be"), (["--timesteps", "0"], "timesteps must be"),
     (["--seeds", *map(str, range(400)), "--profiles", "comfort", "mobility", "baseline"],
      "at most 1000 runs")],
)  # fmt: skip
def test_bad_sweep_options_are_one_line(tmp_path, capsys, argv, needle):
    assert main(["sweep", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def ray_running():
    """A running Ray instance: test_study_shards.py's, left running for this module (starting
    one takes seconds), or a new local one; stopped after the test."""
    ray = pytest.importorskip("ray", reason="the ray extra is not installed")
    if not ray.is_initialized():
        path = os.pathsep.join(p for p in sys.path if p and os.path.isdir(p))
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": path}})  # fmt: skip
    shutdown = ray.shutdown  # the real one, whatever the test puts in its place
    yield ray
    shutdown()


@pytest.mark.slow
def test_a_sweep_as_ray_tasks_stops_the_instance_it_started(tmp_path, monkeypatch, ray_running):
    # start_ray's own start of a local instance (none running, no RAY_ADDRESS) is checked in
    # test_study_shards.py; here it reports that it started the running one for this sweep,
    # whose runs then go to it as Ray tasks, and the sweep must stop it (its shutdown is
    # recorded, not run, and the fixture stops the instance).
    import planner.agents.sweep as sweep

    asked, shutdowns = [], []
    monkeypatch.setattr(sweep, "start_ray", lambda address, cpus: asked.append((address, cpus))
                        or True)  # fmt: skip
    monkeypatch.setattr(ray_running, "shutdown", lambda *a, **k: shutdowns.append(a))
    res = run_sweep(SweepArgs(out=str(tmp_path / "s"), ray="", **TINY))
    assert res.failed == []
    assert asked == [("", 1)]  # a new local instance of workers × threads CPUs
    assert len(shutdowns) == 1  # the instance it started, stopped again
    _check_output(tmp_path / "s", ["td3-comfort-seed3"], [])


test_a_sweep_as_ray_tasks_stops_the_instance_it_started.takes_over_ray = True


def test_sweep_ray_without_the_extra_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ray" else real(name, *a))  # fmt: skip
    assert main(["sweep", "--ray", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install -e '.[ray]'" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_ray_client_address_without_grpc_says_which_extra_before_ray_starts(monkeypatch):
    # Ray Client (a ray:// address) needs grpc, from the ray[client] extra: refused up front by
    # what is installed, so Ray's own error text is never parsed and Ray is never started.
    import importlib.util

    ray = pytest.importorskip("ray", reason="the ray extra is not installed")
    from planner.ray_cluster import start_ray

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "grpc" else real(name, *a))  # fmt: skip
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    started = []
    monkeypatch.setattr(ray, "init", lambda **kw: started.append(kw))
    with pytest.raises(ValueError, match=r"ray://head:10001: Ray Client needs .*ray\[client\]"):
        start_ray("ray://head:10001", 1)
    monkeypatch.setenv("RAY_ADDRESS", "ray://env-head:10001")
    with pytest.raises(ValueError, match=r"ray://env-head:10001"):
        start_ray("", 1)
    assert started == []
