import json

import numpy as np
import pytest

from lc_env.profiles import G
from planner.catalog import load, load_pretrained
from planner.cli import main
from planner.oracle import optimal_sx
from planner.personalization.synthetic import (
    SyntheticLaneChange,
    SyntheticVehicle,
    synthetic_driver,
    synthetic_scenarios,
    write_highd_recording,
)
from planner.personalization.workflow import (
    PersonalizeConfig,
    min_records,
    personalize_from_records,
    split_sizes,
)
from planner.training import TrainConfig

SMALL = TrainConfig(max_epochs=60, patience=15)  # test scale; the command's default is 600/100
RULE = 0.06 * G  # the synthetic driver: oracle at 0.06 g plus 2 m noise, 80-120 km/h only
BASE = "planner-pcomf"  # the shipped base; Benchmark 1 is its stage-1 network


@pytest.fixture(scope="module")
def bench1():
    return load_pretrained("benchmark-1")


@pytest.fixture(scope="module")
def driver_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("driver") / "driver.csv"
    synthetic_driver(300, a_lim=RULE, noise_std=2.0, speed_kmh=(80, 120), seed=0).to_csv(path)
    return path


@pytest.fixture(scope="module")
def personalized(driver_csv, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "me"
    res = personalize_from_records(driver_csv, out, base=BASE, train_config=SMALL, seed=0)
    return res


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


@pytest.mark.slow
def test_personalized_planner_follows_the_driver_where_the_data_lies(bench1, personalized):
    planner = load(personalized.out_dir)
    assert planner.p_head == "physics" and planner.gate.method == "density-ratio"
    fast = synthetic_scenarios(1000, (85, 115), seed=11)
    rule = optimal_sx(fast[:, 0], fast[:, 1], fast[:, 2], RULE)
    ours, theirs = planner.plan_batch(fast) - rule, bench1.plan_batch(fast) - rule
    assert rmse(ours, 0) < 2.0 < 10 * 2.0 < rmse(theirs, 0), (rmse(ours, 0), rmse(theirs, 0))
    assert np.mean(planner.plan_details(fast).head == "P") > 0.95


def test_personalized_planner_stays_with_the_baseline_where_there_is_no_data(bench1, personalized):
    planner = load(personalized.out_dir)
    slow = synthetic_scenarios(1000, (20, 50), seed=12)
    assert np.mean(planner.plan_details(slow).head == "P") < 0.02
    diff = planner.plan_batch(slow) - bench1.plan_batch(slow)
    assert np.mean(np.abs(diff) <= 0.5) >= 0.98 and np.median(np.abs(diff)) == 0.0


def test_backbone_and_b_head_are_reused_unchanged(bench1, personalized):
    base, planner = load_pretrained(BASE), load(personalized.out_dir)
    kept = [k for k in base.weights if not k.startswith("head_p.")]
    assert kept and set(kept) == set(bench1.weights)  # the shipped base is Benchmark 1 + P head
    for k in kept:
        np.testing.assert_array_equal(planner.weights[k], base.weights[k], err_msg=k)


def test_outputs_and_report(personalized):
    out = personalized.out_dir
    assert {p.name for p in out.iterdir()} >= {
        "planner.json",
        "weights.safetensors",
        "report.md",
        "report.json",
        "gate_region.png",
        "records.csv",
    }
    report = json.loads((out / "report.json").read_text())
    assert report["records"] | {"rejection_reasons": {}} == report["records"] | {
        "read": 300,
        "used": 300,
        "rejected": 0,
        "rejection_reasons": {},
    }
    assert report["split"] == {
        "train": 240, "val": 30, "held_out": 30, "seed": 0, "fitted_on_all": False
    }  # fmt: skip
    assert report["small_data"] is None and report["records"]["lane_changes"] == []
    gate = report["gate"]
    assert gate["method"] == "density-ratio" and gate["tau"] == 0.2
    assert gate["baseline_rows"] == 2572  # "all" of the base's baseline validation split
    ho = report["held_out"]
    assert ho["P"]["n"] == 30 and ho["P"]["rmse"] < ho["B"]["rmse"]
    head = report["p_head"]
    assert head["kind"] == "physics" and abs(head["accel_limit_g"]["100 km/h"] - 0.06) < 0.005
    md = (out / "report.md").read_text()
    assert "τ = " in md and "![gate region](gate_region.png)" in md
    assert (out / "gate_region.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_same_seed_same_planner(driver_csv, personalized, tmp_path):
    again = personalize_from_records(driver_csv, tmp_path / "again", base=BASE, train_config=SMALL)
    X = synthetic_scenarios(200, seed=3)
    np.testing.assert_array_equal(again.planner.plan_batch(X), personalized.planner.plan_batch(X))


def test_too_few_records_says_how_many_are_needed(tmp_path):
    few = synthetic_driver(4, seed=1)
    n = min_records()
    with pytest.raises(ValueError, match=f"4 usable lane changes .*needs at least 5 .*or {n} "):
        personalize_from_records(few, tmp_path / "out")
    assert not (tmp_path / "out").exists()


BAD_ROWS = "100,50,200,250\nabc,50,200,150\n90,200,50,100\n"


def test_cli_refuses_malformed_input_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    header = "speed_kmh,sx_min,sx_max,sx\n"
    bad.write_text(header + "100,50,200,150\n" + BAD_ROWS, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["personalize", "--data", str(bad), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[0].startswith("lc-planner personalize: error: 3 problems in the input")
    assert err[1:] == [
        f"{bad}: row 3, column sx: outside [sx_min, sx_max] = [50, 200], got '250'",
        f"{bad}: row 4, column speed_kmh: not a number, got 'abc'",
        f"{bad}: row 5, column sx_min: must be < sx_max = 50, got '200'",
    ]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]  # no temporary directory left either


@pytest.mark.slow
def test_cli_skip_invalid_reports_rejections(driver_csv, tmp_path, capsys):
    data = tmp_path / "data.csv"
    text = driver_csv.read_text()
    header = text.splitlines()[0]
    cols = header.split(",")
    bad = ["" for _ in cols]
    bad[cols.index("speed_mps")] = "-3"
    data.write_text(text + ",".join(bad) + "\n", encoding="utf-8")
    out = tmp_path / "out"
    argv = ["personalize", "--data", str(data), "--out", str(out), "--base", "planner-pmobi"]
    argv += ["--skip-invalid", "--max-epochs", "20", "--patience", "5", "--p-head", "hidden"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "301 read, 0 not selected, 1 rejected, 300 used" in printed
    report = json.loads((out / "report.json").read_text())
    assert report["records"]["rejected"] == 1 and report["p_head"]["p_hidden"] == 16
    assert any(
        "row 302, column speed_mps: speed must be in [1, 100] m/s" in s
        for s in report["records"]["rejected_lines"]
    )
    assert "speed out of range" in (out / "report.md").read_text()
    assert load(out).plan(25.0, 20.0, 200.0) >= 20.0


@pytest.mark.slow
def test_failed_run_leaves_the_earlier_result(personalized, monkeypatch, tmp_path):
    import shutil

    import planner.personalization.workflow as rep

    out = tmp_path / "kept"
    shutil.copytree(personalized.out_dir, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(rep, "write_markdown", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        personalize_from_records(
            synthetic_driver(60, seed=2), out, train_config=TrainConfig(max_epochs=5)
        )
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]


@pytest.mark.slow
def test_cli_highd_recording(tmp_path, capsys):
    """A highD-format recording: 60 cars, each changing lane once like the synthetic driver."""
    rng = np.random.default_rng(0)
    vehicles, first = [], 1
    for i in range(60):
        v = rng.uniform(80, 120) / 3.6
        sx = float(optimal_sx(v, 5.0, 250.0, RULE) + rng.normal(0, 2))
        direction = 1 + i % 2
        vehicles.append(
            SyntheticVehicle(
                i + 1,
                direction,
                1,
                v,
                -400.0 if direction == 1 else 0.0,
                first,
                int(25 * (sx / v + 4)),
                lane_changes=(SyntheticLaneChange(1.5, sx, +1),),
            )
        )
        first += vehicles[-1].n_frames  # one car at a time: nothing constrains the range
    rec_dir = tmp_path / "highd"
    write_highd_recording(rec_dir, vehicles)
    out = tmp_path / "out"
    argv = ["personalize", "--data", str(rec_dir), "--format", "highd", "--out", str(out)]
    argv += ["--max-epochs", "20", "--patience", "5"]
    assert main(argv) == 0, capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    assert report["records"]["used"] == 60 and report["data"]["format"] == "highd"
    assert report["records"]["range_source"] == {"model": 60}


def test_config_validation():
    with pytest.raises(ValueError, match="p_head"):
        PersonalizeConfig(p_head="deep")
    with pytest.raises(ValueError, match="gate"):
        PersonalizeConfig(gate="oracle")
    with pytest.raises(ValueError, match="split"):
        PersonalizeConfig(split=(0.9, 0.1, 0.0))
    for bad in (2, "x", "-1x", "some"):
        with pytest.raises(ValueError, match="baseline_rows"):
            PersonalizeConfig(baseline_rows=bad)
    assert PersonalizeConfig(baseline_rows="0.5x").baseline_rows == "0.5x"


def test_small_data_keeps_five_validation_and_five_held_out_records(tmp_path):
    assert split_sizes(30) == (20, 5, 5) and split_sizes(300) == (240, 30, 30)
    assert min_records() == 18
    for args, needle in (
        ((5,), "n = 5 records cannot be split"),
        ((100, (0.8, 0.1)), "split must be three fractions"),
        ((100, (0.5, 0.6, -0.1)), "split must be three fractions"),
    ):
        with pytest.raises(ValueError, match=needle):
            split_sizes(*args)
    res = personalize_from_records(synthetic_driver(30, seed=3), tmp_path / "o", seed=3)
    assert res.report["split"] | {"seed": 0} == {
        "train": 20, "val": 5, "held_out": 5, "seed": 0, "fitted_on_all": False
    }  # fmt: skip
    fast = synthetic_scenarios(500, (85, 115), seed=4)
    rule = optimal_sx(fast[:, 0], fast[:, 1], fast[:, 2], RULE)
    assert rmse(res.planner.plan_batch(fast), rule) < 5.0
    # 17 records: too few to split, so fitted on all of them (tests/test_personalize_few.py)
    few = personalize_from_records(synthetic_driver(17, seed=3), tmp_path / "p", seed=3)
    assert few.report["split"]["fitted_on_all"] and few.report["small_data"]["n"] == 17


def test_the_papers_gate_and_head_remain_options(tmp_path, capsys):
    csv = tmp_path / "d.csv"
    synthetic_driver(80, seed=5).to_csv(csv)
    argv = ["personalize", "--data", str(csv), "--out", str(tmp_path / "o")]
    argv += ["--p-head", "linear", "--gate", "error-winner", "--max-epochs", "10"]
    assert main(argv) == 0, capsys.readouterr().err
    assert "error-winner gate, tau = " in capsys.readouterr().out
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert report["gate"]["method"] == "error-winner" and report["p_head"]["kind"] == "linear"
    assert report["gate"]["config"]["label_rows"] == "personal"
    assert "Error-winner gate: τ = " in (tmp_path / "o" / "report.md").read_text()
    # The support check is reported whatever the gate.
    assert report["outside_support"]["n"] > 0


def test_cli_unknown_base(driver_csv, tmp_path, capsys):
    code = main(
        ["personalize", "--data", str(driver_csv), "--out", str(tmp_path / "o"), "--base", "nope"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "neither a shipped planner" in err[0]
