"""Every research script of benchmarks/research/ runs, on tiny sizes (a smoke test each)."""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scripts import RESEARCH, ROOT, load_script

from planner.catalog import SHIPPED

pytestmark = pytest.mark.slow

SCRIPTS = sorted(p.stem for p in RESEARCH.glob("*.py"))

BACKGROUND = {
    "test_kill_study": ("kill_study", ["--kills", "1", "--episodes", "3000",
                                       "--delay", "0.2", "1.0"]),
    "test_study_scaling": ("study_scaling", ["--highway-episodes", "2", "--synthetic-episodes",
                                             "20", "--no-ray", "--no-parquet", "--policies",
                                             "oracle-comfort", "benchmark-1"]),
    "test_driven_optimum": ("driven_optimum", ["--speeds", "40", "--settings", "st-lag-0.1",
                                               "--scan-step", "2"]),
    "test_driven_planners": ("driven_planners", ["--episodes", "10", "--repeat", "1",
                                                 "--profiles", "mobility"]),
    "test_driven_study": ("driven_study", ["--episodes", "40", "--lags", "0.1", "--policies",
                                           "oracle-baseline", "benchmark-1", "always-shortest"]),
}  # fmt: skip
"""Test → (script, arguments) of the scripts that mostly wait for the ``lc-planner benchmark``
processes they start: run as ``python SCRIPT.py ARGS --json FILE``, one after the other, in a
process started with this module's first test, so that they use the second core while the
in-process tests run; their tests check the exit code and the JSON."""

_DRIVER = """\
import json, os, runpy, sys, traceback
from pathlib import Path

done = Path(sys.argv[1])
for test, path, argv in json.loads(sys.argv[2]):
    sys.argv = [path, *argv]
    try:
        runpy.run_path(path, run_name="__main__")
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    except BaseException:
        traceback.print_exc()
        code = "raised"
    (done / (test + ".part")).write_text(str(code))
    os.replace(done / (test + ".part"), done / (test + ".code"))
"""


@pytest.fixture(scope="module", autouse=True)
def _background(request, tmp_path_factory):
    """The BACKGROUND scripts of the selected tests, started now: ``(directory, process)`` or
    None; the process and its studies are killed if still running at the module's end."""
    selected = {getattr(item, "originalname", None) for item in request.session.items
                if item.module is request.module}  # fmt: skip
    jobs = [test for test in BACKGROUND if test in selected]
    if not jobs:
        yield None
        return
    tmp = tmp_path_factory.mktemp("background")
    runs = []
    for test in jobs:
        script, argv = BACKGROUND[test]
        runs.append(
            (test, str(RESEARCH / f"{script}.py"), [*argv, "--json", str(tmp / f"{test}.json")])
        )
    with open(tmp / "output.txt", "w") as out:  # a file, not a pipe: nobody reads it meanwhile
        cmd = [sys.executable, "-c", _DRIVER, str(tmp), json.dumps(runs)]
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=ROOT,
                                start_new_session=True)  # fmt: skip
    try:
        yield tmp, proc
    finally:
        if proc.poll() is None:  # with the studies it started: its process group
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _background_result(background, test: str) -> dict:
    """The JSON that ``test``'s BACKGROUND script wrote, once it has exited with status 0."""
    tmp, proc = background
    code = tmp / f"{test}.code"
    deadline = time.monotonic() + 600
    while not code.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    output = (tmp / "output.txt").read_text()[-4000:]
    assert code.exists() and code.read_text() == "0", output
    return json.loads((tmp / f"{test}.json").read_text())


def test_every_script_has_a_typed_args_and_a_main():
    assert len(SCRIPTS) == 30
    for name in SCRIPTS:
        module = load_script(name)
        assert callable(module.main) and hasattr(module.Args, "__dataclass_fields__"), name


def test_closed_loop(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert load_script("closed_loop").main(["--n", "2", "--json", str(out)]) == 0
    assert "simulate" in capsys.readouterr().out
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 6 and all(r["episodes"] == 2 for r in rows)


def test_planner_targets(tmp_path, capsys):
    if not SHIPPED["benchmark-1"].path.is_dir():
        pytest.skip("the shipped planners are not in this checkout")
    out = tmp_path / "t.json"
    assert load_script("planner_targets").main(["--n-random", "200", "--json", str(out)]) == 0
    assert "Benchmark 1 vs oracle" in capsys.readouterr().out
    assert json.loads(out.read_text())["n_random"] == 200


def test_planner_training_speed(tmp_path, capsys):
    out = tmp_path / "t.json"
    argv = ["--epochs", "1", "--threads", "1", "--rows", "200", "--json", str(out)]
    assert load_script("planner_training_speed").main(argv) == 0
    assert "threads 1:" in capsys.readouterr().out
    assert json.loads(out.read_text())["rows"][0]["threads"] == 1


def test_dataset_summary(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert load_script("dataset_summary").main(["--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["profile"], r["rows"]) for r in rows] == [
        ("baseline", 25725), ("comfort", 5000), ("mobility", 5000),
    ]  # fmt: skip
    assert all(0 < r["feasible"] <= 1 for r in rows)


def test_scenario_summary(tmp_path, capsys):
    out, plot = tmp_path / "s.json", tmp_path / "s.png"
    argv = ["--n", "8", "--json", str(out), "--plot", str(plot)]
    assert load_script("scenario_summary").main(argv) == 0
    sources = json.loads(out.read_text())["sources"]
    assert set(sources) == {"highway", "synthetic"} and sources["synthetic"]["n"] == 8
    assert sum(sources["synthetic"]["speed_band_counts"]) == 8
    assert plot.stat().st_size > 0


def test_personalize_synthetic(tmp_path, capsys, monkeypatch):
    # Each run's gate_region.png (about half the run time) goes to a scratch directory the
    # script deletes; the figure itself is tested with personalization (test_personalize.py).
    monkeypatch.setattr(
        "planner.personalization.workflow.write_gate_figure",
        lambda *args, **kwargs: Path(args[-1]).write_bytes(b""),
    )
    out, md = tmp_path / "p.json", tmp_path / "p.md"
    argv = ["--sizes", "30", "300", "--seeds", "0", "--eval-n", "100", "--heads", "physics",
            "linear", "--max-epochs", "5", "--json", str(out), "--markdown", str(md)]  # fmt: skip
    assert load_script("personalize_synthetic").main(argv) == 0
    printed = capsys.readouterr().out
    assert "target fixed, 300 records" in printed and "NOT MET" not in printed
    payload = json.loads(out.read_text())
    assert len(payload["runs"]) == 2 * 2 * 2  # drivers × sizes × heads
    assert all(t["met"] for t in payload["targets"]) and len(payload["targets"]) == 5
    assert "| fixed | physics | density-ratio |" in md.read_text()


def test_study_targets(tmp_path, capsys):
    if not SHIPPED["planner-pcomf-plus"].path.is_dir():
        pytest.skip("the shipped planners are not in this checkout")
    out = tmp_path / "s.json"
    code = load_script("study_targets").main(["--episodes", "300", "--json", str(out)])
    targets = json.loads(out.read_text())["targets"]
    assert code == (0 if all(t["met"] for t in targets) else 1)
    assert len(targets) == 11 and "planner-pcomf mean peak" in capsys.readouterr().out


def test_gate_variants(tmp_path):
    if not SHIPPED["planner-pcomf"].path.is_dir():
        pytest.skip("the shipped planners are not in this checkout")
    out = tmp_path / "g.json"
    argv = ["--episodes", "200", "--variants", "literal", "both-sets", "--json", str(out)]
    assert load_script("gate_variants").main(argv) == 0
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 4 * 2
    literal = next(r for r in rows if r["planner"] == "planner-pcomf" and r["variant"] == "literal")
    # The literal reading reproduces the shipped planner's own gate.
    from planner.catalog import load_pretrained

    assert literal["tau"] == load_pretrained("planner-pcomf").tau


def test_compare_sb3_renders_and_trains(tmp_path, monkeypatch):
    script = load_script("compare_sb3")
    committed = json.loads((ROOT / "docs" / "results" / "sb3_comparison.json").read_text())
    rows = str(tmp_path / "rows.json")
    (tmp_path / "rows.json").write_text(json.dumps(committed["results"]["rows"]))
    assert script.main(["--from-json", rows, "--out", str(tmp_path / "r")]) == 0
    assert "study `main`" in (tmp_path / "r.md").read_text()
    # Every run's settings start from BASE: here tiny ones (the study's own need 1,001+ steps).
    tiny = {"learning_starts": 20, "n_envs": 2, "batch_size": 16, "net_arch": (8,)}
    monkeypatch.setattr(script, "BASE", {**script.BASE, **tiny, "eval_episodes": 10})
    argv = ["--study", "seeds", "--profiles", "comfort", "--timesteps", "60"]
    assert script.main([*argv, "--out", str(tmp_path / "s")]) == 0
    assert len(json.loads((tmp_path / "s.json").read_text())) == 3
    assert not (tmp_path / "s.partial.json").exists()


def test_sb3_report(tmp_path):
    if not SHIPPED["sb3-comfort"].path.is_dir():
        pytest.skip("the shipped agents are not in this checkout")
    argv = ["--agents", str(SHIPPED["sb3-comfort"].path), "--out", str(tmp_path / "a")]
    assert load_script("sb3_report").main([*argv, "--figure", str(tmp_path / "c.png")]) == 0
    assert json.loads((tmp_path / "a.json").read_text())[0]["name"] == "sb3-comfort"
    assert (tmp_path / "c.png").stat().st_size > 0


def test_zoo_yardstick_on_a_run_laid_out_like_the_zoos(tmp_path, capsys):
    from planner.agents.config import Args
    from planner.agents.training import train

    tiny = Args(timesteps=40, n_envs=2, learning_starts=20, batch_size=16, net_arch=(8,),
                eval_freq=40, eval_episodes=5, progress=False)  # fmt: skip
    run = tmp_path / "td3" / "LaneChange-v0_1"
    run.mkdir(parents=True)
    train(tiny).model.save(run / "LaneChange-v0.zip")
    out = tmp_path / "y.json"
    argv = ["--run", str(run), "--algo", "td3", "--profile", "comfort", "--json", str(out)]
    assert load_script("zoo_yardstick").main(argv) == 0
    assert "mean_abs_sx_error" in capsys.readouterr().out
    assert json.loads(out.read_text())["yardstick"]["n"] == 2000
    with pytest.raises(SystemExit, match="no LaneChange-v0.zip"):
        load_script("zoo_yardstick").main(
            ["--run", str(tmp_path), "--algo", "td3", "--profile", "comfort"]
        )


def test_render_frames(tmp_path):
    argv = ["--out", str(tmp_path), "--highway-seed", "11"]
    assert load_script("render_frames").main(argv) == 0
    assert {p.name for p in Path(tmp_path).glob("*.png")} == {
        "highway_frame.png",
        "synthetic_frame.png",
    }


def test_sb3_defaults_with_a_learning_curve(tmp_path, capsys, monkeypatch):
    import planner.agents.policy as policy

    # SB3's default PPO collects 2,048 steps per rollout: 64 here, so that a curve point every
    # 64 steps is one rollout, not a 2,048-step one each (TD3 keeps every default).
    real = policy.algorithm_class
    monkeypatch.setattr(
        policy,
        "algorithm_class",
        lambda algo: functools.partial(real(algo), n_steps=64) if algo == "ppo" else real(algo),
    )
    out = tmp_path / "d.json"
    argv = ["--algos", "td3", "ppo", "--steps", "128", "--curve", "64", "--yardstick", "30"]
    code = load_script("sb3_defaults").main([*argv, "--json", str(out)])
    rows = json.loads(out.read_text())["rows"]
    assert code == (0 if all(r["met"] for r in rows) else 1)
    td3, ppo = rows
    assert td3["algo"] == "td3" and td3["steps"] == 128 and td3["n"] == 30
    assert "| TD3 | 128 |" in capsys.readouterr().out
    assert [p["steps"] for p in ppo["curve"]] == [64, 128]
    assert all(p["action_std"] > 0 for p in ppo["curve"])  # PPO's Gaussian
    assert td3["curve"][-1]["action_std"] is None  # TD3's policy is deterministic
    assert ppo["curve"][-1]["mean_abs_sx_error"] == ppo["mean_abs_sx_error"]


def test_vector_env_speed(tmp_path, capsys):
    out = tmp_path / "v.json"
    argv = ["--num-envs", "8", "32", "--steps", "3", "--single", "50", "--repeat", "1"]
    assert load_script("vector_env_speed").main([*argv, "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [r["num_envs"] for r in doc["rows"]] == [8, 32, 32]
    assert doc["target_met"] is None  # N = 4,096 was not measured
    assert all(r["eps_per_s"] > 0 for r in doc["rows"])
    assert "sb3-native" in capsys.readouterr().out


def test_planning_spread(tmp_path, capsys):
    out = tmp_path / "s.json"
    argv = ["--runs", "2", "--scenarios", "300", "--single-calls", "20", "--repeat", "1"]
    assert load_script("planning_spread").main([*argv, "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["runs"]) == 2 and set(doc["runs"][0]) == {"quiet", "busy"}
    s = doc["summary"]["speedup_vs_exhaustive/quiet"]
    assert s["min"] <= s["median"] <= s["max"] and 0 <= s["met"] <= 2
    assert "runs meeting the target" in capsys.readouterr().out


def test_plan_batch_memory(tmp_path, capsys):
    out = tmp_path / "m.json"
    argv = ["--rows", "3000", "--models", "benchmark-1", "--json", str(out)]
    assert load_script("plan_batch_memory").main(argv) == 0
    assert "| benchmark-1 | 3000 |" in capsys.readouterr().out
    assert json.loads(out.read_text())["rows"][0]["rows"] == 3000


def test_kill_study(_background):
    doc = _background_result(_background, "test_kill_study")
    assert doc["states"] == {"complete": 1} and doc["stray_entries_after_the_next_run"] == []


def test_study_scaling(_background):
    r = _background_result(_background, "test_study_scaling")
    assert all(r["identical"].values()) and set(r["highway"]) >= {"workers_1", "workers_2"}
    assert r["synthetic"]["peak_rss_mib"] > 0 and r["synthetic"]["records_bytes"] > 0


def test_record_reading_memory(tmp_path, capsys):
    out = tmp_path / "m.json"
    argv = ["--rows", "500", "--bad-every", "10", "--json", str(out)]
    assert load_script("record_reading_memory").main(argv) == 0
    r = json.loads(out.read_text())
    assert r["records"] == 450 and r["rejected"] == 50


def test_family_comparison(tmp_path, capsys):
    out = tmp_path / "f.json"
    assert load_script("family_comparison").main(["--episodes", "40", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert set(r["policies"]["oracle-comfort"]) == {"cubic", "quintic"}
    assert all(0.97 < x <= 1.0 for x in r["oracle_duration_ratio"].values())


def test_vehicle_model_speed(tmp_path, capsys):
    pytest.importorskip("vehiclemodels")
    out = tmp_path / "v.json"
    argv = ["--sizes", "10", "40", "--steps", "2", "--loop-max", "20", "--repeat", "1"]
    assert load_script("vehicle_model_speed").main([*argv, "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["n"] for r in rows] == [10, 40] and [r["loop_timed_on"] for r in rows] == [10, 20]
    assert all(r["max_difference"] <= 1e-9 and r["speedup"] > 0 for r in rows)
    assert "| 40 |" in capsys.readouterr().out


def test_tracking_targets(tmp_path, capsys):
    pytest.importorskip("vehiclemodels")
    out = tmp_path / "t.json"
    assert load_script("tracking_targets").main(["--quick", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["args"]["quick"] and doc["args"]["sizes"] == [200]
    r = doc["results"]
    assert {"rows", "targets", "convergence", "speed", "threads"} <= set(r)
    assert r["threads"]["pools"] == [] or {p["num_threads"] for p in r["threads"]["pools"]} == {1}
    (row,) = [x for x in r["rows"] if (x["model"], x["family"], x["profile"], x["actuator_lag"])
              == ("st", "quintic", "baseline", 0.0)]  # fmt: skip
    assert [s["speed_kmh"] for s in row["speeds"]] == [20.0, 120.0]
    for s in row["speeds"]:
        assert abs(s["driven_peak"] / s["planned_peak"] - 1.0) < 0.05, s
        assert s["max_lateral_tracking_error"] <= 0.05, s
        assert s["geometric_ratio"] * s["tracking_ratio"] == pytest.approx(s["ratio"])
    assert len(r["rows"]) == 2 * 3 * 2 + 2 * 3  # ST at two lags, KS without one
    conv = r["convergence"]
    assert conv["chosen_dt"] == 0.01 and set(conv["families"]) == {"cubic", "quintic"}
    speed = r["speed"]
    assert [x["n"] for x in speed["vectorized"]] == [200] and speed["target"]["met"] is None
    assert max(speed["library_matches_track"]["max_relative_difference"].values()) <= 1e-9
    assert speed["library_matches_track"]["same_flags"]
    assert "library loop / this" in capsys.readouterr().out


def test_realism(tmp_path, capsys):
    pytest.importorskip("commonroad")
    out = tmp_path / "r.json"
    assert load_script("realism").main(["--bootstrap", "200", "--json", str(out)]) == 0
    r = json.loads(out.read_text())["results"]
    assert r["counts"]["complete"] == len(r["lane_changes"]) == 7
    assert set(r["implied_limit"]) == {"cubic", "quintic"} and "benchmark-1" in r["policies"]
    cubic = r["implied_limit"]["cubic"]
    assert cubic["low_g"] < cubic["g"] < cubic["high_g"]
    assert r["nearest_profile"]["cubic"] in ("baseline", "comfort", "mobility")
    assert "| benchmark-2 |" in capsys.readouterr().out


def test_quintic_benchmarks(tmp_path, capsys):
    from planner.cli import main as cli

    models = tmp_path / "q"
    argv = ["train", "--models", "benchmark-1", "benchmark-2", "benchmark-3", "--family",
            "quintic", "--n-baseline", "300", "--n-comfort", "200", "--n-mobility", "200",
            "--max-epochs", "2", "--out", str(models), "--no-progress"]  # fmt: skip
    assert cli(argv) == 0
    out = tmp_path / "q.json"
    argv = ["--models", str(models), "--episodes", "50", "--json", str(out)]
    assert load_script("quintic_benchmarks").main(argv) == 0
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 3 * 2 * 2
    # The shipped models were trained on the cubic: their error against it is the smaller.
    shipped = {r["scored_against"]: r for r in rows
               if r["model"] == "benchmark-2" and r["trained_on"] == "cubic"}  # fmt: skip
    assert shipped["cubic"]["mean_abs_sx_error"] < shipped["quintic"]["mean_abs_sx_error"]
    # A model trained on other data is refused by name.
    cubic_dir = tmp_path / "c"
    assert cli(["train", "--models", "benchmark-1", "benchmark-2", "benchmark-3", "--n-baseline",
                "300", "--n-comfort", "200", "--n-mobility", "200", "--max-epochs", "1",
                "--out", str(cubic_dir), "--no-progress"]) == 0  # fmt: skip
    with pytest.raises(ValueError, match="--family quintic"):
        load_script("quintic_benchmarks").main(["--models", str(cubic_dir), "--episodes", "5"])


def test_peer_comparison(tmp_path, capsys):
    from planner.evaluation.commonroad_reactive import reactive_available

    script = load_script("peer_comparison")
    if not reactive_available():
        assert script.main(["--episodes", "2"]) == 2
        assert "commonroad extra" in capsys.readouterr().err
        return
    out, md, fig = tmp_path / "p.json", tmp_path / "p.md", tmp_path / "p.png"
    argv = ["--episodes", "1", "--traffic", "synthetic", "--workers", "1", "--json", str(out),
            "--markdown", str(md), "--figure", str(fig), "--no-progress"]  # fmt: skip
    assert script.main(argv) == 0
    r = json.loads(out.read_text())["traffic"]["synthetic"]
    families = {(row["policy"], row["family"]) for row in r["rows"]}
    assert ("oracle-comfort", "cubic") in families and ("oracle-comfort", "quintic") in families
    assert ("commonroad-reactive", "quintic") in families
    assert set(r["paired"]) == {"commonroad-reactive", "commonroad-reactive-baseline",
                                "commonroad-reactive-comfort", "commonroad-reactive-mobility"}  # fmt: skip
    assert "planned, the policies serving its profile" in md.read_text()
    assert fig.stat().st_size > 10_000
    # The table and figure re-render from the JSON alone.
    md2 = tmp_path / "again.md"
    assert script.main(["--render", str(out), "--markdown", str(md2)]) == 0
    assert md2.read_text() == md.read_text()


def test_peer_control(tmp_path, capsys):
    pytest.importorskip("commonroad_control")
    out = tmp_path / "c.json"
    argv = ["--quick", "--families", "cubic", "--json", str(out)]
    assert load_script("peer_control").main(argv) == 0
    doc = json.loads(out.read_text())
    assert doc["args"]["quick"] and doc["args"]["speeds"] == [60.0]
    r = doc["results"]
    rows = {x["key"]: x for x in r["rows"]}
    assert set(rows) == {"ours-st", "ours-ks", "cr-pid", "cr-mpc", "cr-pid-default"}
    assert all(x["speed_kmh"] == 60.0 and x["family"] == "cubic" for x in r["rows"])
    for x in r["rows"]:
        assert x["max_lateral_tracking_error"] >= 0 and x["peak_lateral_accel"] > 0, x
        assert x["wall_per_lane_change"] > 0 and x["steering_rate_limit"] == 0.4, x
    assert rows["ours-st"]["max_lateral_tracking_error"] < 0.05
    assert not rows["ours-st"]["rate_limit_exceeded"] and not rows["cr-mpc"]["rate_limit_exceeded"]
    assert rows["cr-mpc"]["steps"] == rows["cr-pid"]["steps"] > 0
    # The easy API's PID gains make the steering flip at 60 km/h: far beyond the rate limit.
    assert rows["cr-pid-default"]["rate_limit_exceeded"]
    assert "| commonroad-control MPC | cubic | 60 |" in capsys.readouterr().out
    assert "commonroad-control MPC" in load_script("peer_control").table(r)


def test_artifact_provenance_lists_every_shipped_model(tmp_path, capsys):
    out = tmp_path / "a.json"
    assert load_script("artifact_provenance").main(["--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert {a["name"] for a in doc["artifacts"]} == set(SHIPPED)
    assert all(len(a["sha256"]) == 64 for a in doc["artifacts"]) and doc["retrained"] == []
    with pytest.raises(SystemExit):
        load_script("artifact_provenance").main(["--retrain", "nope"])
    assert "'nope' is not a shipped model" in capsys.readouterr().err


def test_driven_planners_refuse_planners_of_other_labels(tmp_path):
    import shutil

    from planner.catalog import PRETRAINED_DIR
    from planner.tracking import tracking_settings

    module = load_script("driven_planners")
    st = tracking_settings("st", 0.1)
    # NAME-driven first: the shipped directory gives the driven twin, as driven as it says.
    found = module.new_planners(str(PRETRAINED_DIR), ["benchmark-3"], st)
    assert found["benchmark-3-driven"].name == "benchmark-3-driven"
    with pytest.raises(ValueError, match="benchmark-3-driven .* not as --tracking"):
        module.new_planners(str(PRETRAINED_DIR), ["benchmark-3"], tracking_settings("st", 0.0))
    shutil.copytree(PRETRAINED_DIR / "benchmark-3", tmp_path / "benchmark-3")  # planned labels
    with pytest.raises(ValueError, match=r"\(benchmark-3\) was trained on labels driven as None"):
        module.new_planners(str(tmp_path), ["benchmark-3"], st)


def test_driven_study(_background, tmp_path):
    module = load_script("driven_study")
    doc = _background_result(_background, "test_driven_study")
    r = doc["results"]
    studies = r["studies"]
    assert [(s["family"], s["actuator_lag"]) for s in studies] == [("cubic", 0.1), ("quintic", 0.1)]
    names = {"oracle-baseline", "benchmark-1", "always-shortest"}
    for s in studies:
        assert set(s["policies"]) == names and s["tracking"]["controller"]["actuator_lag"] == 0.1
        assert s["command"].startswith("lc-planner benchmark --episodes 40")
        for p in s["policies"].values():
            assert sum(b["n"] for b in p["bands"]) == p["all"]["n"] == 40
            for part in (p["all"], *p["bands"]):
                for key in ("exceeds_rate", "planned_exceeds_rate", "flagged_rate"):
                    assert 0.0 <= part[key] <= 1.0
    cubic, quintic = (s["policies"]["oracle-baseline"]["all"] for s in studies)
    # The quintic is driven as planned; the cubic's steps of a_y at both ends are not, and the
    # 10 Hz filter sees them in its plan's jerk where the closed form between the ends does not.
    assert abs(quintic["peak_ratio"] - 1.0) < 0.05 and cubic["peak_ratio"] > 1.05
    assert cubic["planned_jerk_10hz"] > 5 * cubic["planned_jerk"]
    assert cubic["exceeds_rate"] >= cubic["planned_exceeds_rate"]
    assert r["main_job"]["episodes"] == 40 and r["main_job"]["policies"] == sorted(
        names, key=["oracle-baseline", "benchmark-1", "always-shortest"].index
    )
    text = module.table(r)
    assert "| oracle-baseline | cubic, lag 0.1 s |" in text and "| 20–40 |" in text
    module.figure(studies, str(tmp_path / "f.png"))
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_driven_optimum(_background):
    module = load_script("driven_optimum")
    r = _background_result(_background, "test_driven_optimum")["results"]
    assert r["speeds_kmh"] == [40.0] and set(r["settings"]) == {"st-lag-0.1"}
    rows = {(d["family"], d["profile"]): d for d in r["departure"]}
    assert len(rows) == 6 and all(all(d["feasible"]) for d in rows.values())
    # With a 0.1 s lag the cubic's driven optimum is longer than its closed form; the
    # quintic's stays near its own on the baseline and comfort profiles.
    assert rows["cubic", "baseline"]["ratio_pct"][0] > 3.0
    assert abs(rows["quintic", "comfort"]["ratio_pct"][0]) < 1.0
    assert all(not m["not_monotone_at_kmh"] for m in r["monotonicity"])
    assert "| st-lag-0.1 | cubic | baseline |" in module.table(r)


def test_driven_planners(_background):
    # The shipped driven planners against their planned twins, the closed form and the optimum.
    module = load_script("driven_planners")
    r = _background_result(_background, "test_driven_planners")["results"]
    assert [p["profile"] for p in r["profiles"]] == ["mobility"] and r["models"] == "shipped"
    for p in r["profiles"]:
        rows = {row["policy"]: row for row in p["rows"]}
        assert rows["tracked optimum"]["mean_abs_sx_error"] == 0.0
        # Driven again, the optimum exceeds its limit only where nothing in range meets it.
        assert rows["tracked optimum"]["exceeds_rate"] <= 1.0 - p["feasible_rate"] + 1e-12
        for name in module.PROFILE_POLICIES[p["profile"]]:
            assert {name, name + "-driven"} <= rows.keys()
    assert [t["policy"] for t in r["targets"]["rows"]] == ["benchmark-3-driven"]
    assert "| tracked optimum |" in module.table(r)
    for p in r["profiles"]:
        assert sum(p["band_scenarios"]) == 10 and sum(p["dataset_rows_by_band"]) == 5_000
        for row in p["rows"]:
            rates = [x for x in row["exceeds_by_band"] if x is not None]
            assert len(row["exceeds_by_band"]) == 5 and all(0.0 <= x <= 1.0 for x in rates)
    assert {row["model"] for row in r["training"]} == {
        "planner-pmobi-driven", "planner-pmobi-plus-driven", "benchmark-3-driven",
    }  # fmt: skip
    # Bands are [lo, hi) in km/h.
    speeds = np.array([20.0, 39.99, 40.0, 99.99, 100.0, 120.0]) / 3.6
    assert module.speed_band(speeds).tolist() == [0, 0, 1, 3, 4, 4]
