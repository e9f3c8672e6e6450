"""Personalization from a handful of records: fitted on all of them, leave-one-out errors, an
interval for the implied limit, and the degree the records support."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lc_env.profiles import G
from planner.catalog import load
from planner.cli import main
from planner.personalization.small_data import (
    MIN_SMALL_RECORDS,
    leave_one_out,
    limit_interval,
    supported_degree,
)
from planner.personalization.synthetic import synthetic_driver
from planner.personalization.workflow import min_records, personalize_from_records
from planner.training.physics import fit_speed_law

US101 = Path(__file__).parent / "data" / "commonroad-us101"


def test_supported_degree_falls_back_to_what_the_records_support():
    wide = synthetic_driver(40, speed_kmh=(40, 120), seed=0).X
    assert supported_degree(wide[:6], 1) == 0  # fewer than ten: one constant limit
    assert supported_degree(wide[:10], 1) == 1 and supported_degree(wide[:10], 3) == 1
    assert supported_degree(wide[:15], 3) == 2 and supported_degree(wide, 0) == 0
    narrow = synthetic_driver(40, speed_kmh=(100, 110), seed=0).X  # a slope is not identifiable
    assert supported_degree(narrow, 2) == 0
    outlier = np.tile([20.0, 5.0, 250.0], (10, 1))
    outlier[-1, 0] = 30.0  # nine at one speed and one elsewhere: still no slope to see
    assert supported_degree(outlier, 1) == 0


def test_leave_one_out_refits_without_each_record():
    ds = synthetic_driver(7, a_lim=0.1 * G, noise_std=2.0, seed=5).to_dataset()
    zeros = np.zeros(len(ds))
    loo = leave_one_out(ds, 0, zeros, {"other": ds.y})
    for i in (0, 3):
        keep = np.arange(len(ds)) != i
        law, _ = fit_speed_law(ds.X[keep], ds.y[keep], 0)
        expect = np.clip(law.sx(ds.X[i, 0]), ds.X[i, 1], ds.X[i, 2])
        assert loo["P"]["pred"][i] == pytest.approx(float(expect), rel=1e-12)
    assert loo["other"] == {"mean": 0.0, "rmse": 0.0, "mae": 0.0}
    assert loo["B"]["mean"] == pytest.approx(-float(ds.y.mean()))


def test_limit_interval_is_seeded_and_narrows_with_more_records():
    def interval(n: int) -> dict:
        ds = synthetic_driver(n, a_lim=0.1 * G, noise_std=6.0, seed=2).to_dataset()
        return limit_interval(ds, 0, seed=1, samples=200)

    few, more = interval(6), interval(60)
    assert few == interval(6)
    for a in (few, more):
        assert a["low_g"] < a["limit_g"] < a["high_g"] and a["failed"] == 0
        assert a["limit_g"] == pytest.approx(0.1, rel=0.1)  # the driver keeps 0.1 g plus noise
    assert few["high_g"] - few["low_g"] > more["high_g"] - more["low_g"]


def test_a_handful_of_records_is_fitted_on_all_and_reported_plainly(tmp_path):
    few = synthetic_driver(8, a_lim=0.06 * G, noise_std=2.0, speed_kmh=(80, 120), seed=1)
    res = personalize_from_records(few, tmp_path / "out", seed=0)
    sd = res.report["small_data"]
    assert res.report["held_out"] is None and res.report["split"]["fitted_on_all"]
    assert sd["n"] == 8 and sd["needed_for_split"] == min_records() == 18
    assert (sd["degree_requested"], sd["degree"]) == (1, 0)
    assert res.planner.law is not None and res.planner.law.degree == 0
    assert set(sd["leave_one_out"]) >= {"P", "B", "benchmark-1", "benchmark-2", "benchmark-3"}
    lim = sd["limit"]
    assert lim["low_g"] <= lim["limit_g"] <= lim["high_g"]
    md = (tmp_path / "out" / "report.md").read_text()
    assert "## Few records: what they can tell" in md and "leave-one-out" in md
    assert "Held-out lane changes" not in md and "cannot" in md and "Left out one at a time" in md
    assert load(tmp_path / "out").plan_batch(few.X).shape == (8,)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["small_data"]["leave_one_out"]["P"]["rmse"] == sd["leave_one_out"]["P"]["rmse"]


def test_too_few_or_a_network_head_with_few_is_refused(tmp_path):
    with pytest.raises(ValueError, match=f"needs at least {MIN_SMALL_RECORDS} .*or 18"):
        personalize_from_records(synthetic_driver(4, seed=1), tmp_path / "a")
    with pytest.raises(ValueError, match="only the physics P head .*p_head='linear'"):
        personalize_from_records(
            synthetic_driver(9, seed=1), tmp_path / "b", config={"p_head": "linear"}
        )
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.slow
def test_personalize_from_the_real_us101_lane_changes(tmp_path, capsys):
    pytest.importorskip("commonroad")
    out = tmp_path / "us101"
    argv = ["personalize", "--format", "commonroad", "--data", str(US101), "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "fitted on all" in printed and "leave-one-out RMSE" in printed
    report = json.loads((out / "report.json").read_text())
    assert report["data"]["format"] == "commonroad" and report["records"]["used"] == 7
    assert len(report["records"]["lane_changes"]) == 7
    assert {"sx_10_90", "duration_10_90"} <= set(report["records"]["lane_changes"][0])
    md = (out / "report.md").read_text()
    assert "S_x 10–90" in md and "obstacle 415" in md and "Benchmark 3" in md
    assert "sx_10_90" in (out / "records.csv").read_text().splitlines()[0]
