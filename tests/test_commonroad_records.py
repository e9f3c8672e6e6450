"""Lane changes read from CommonRoad scenarios: the shipped NGSIM US-101 files, synthetic
scenarios with known lane changes, bad files, and personalization from a handful of records."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("commonroad", reason="the commonroad extra reads CommonRoad scenarios")

from commonroad_helpers import W, cubic_lane_change, write_scenario  # noqa: E402

from planner.cli import main  # noqa: E402
from planner.personalization.commonroad import (  # noqa: E402
    CommonRoadExtractionConfig,
    extract_lane_changes,
    read_commonroad,
    records_from,
)
from planner.personalization.recordings import RecordsError, RecordSet, read_records  # noqa: E402

US101 = Path(__file__).parent / "data" / "commonroad-us101"

# Measured on the shipped files (scenario, obstacle id, V_s m/s, S_x m, T s); listed in the
# closing note of the issue that added the reader, so a reader can check them against the files.
US101_LANE_CHANGES = (
    ("USA_US101-23_1_T-1", 118, 12.362454787490512, 48.09503523601971, 3.591223466178792),
    ("USA_US101-24_2_T-1", 64, 17.692255559613265, 64.68276216985379, 3.7894479290764873),
    ("USA_US101-24_2_T-1", 69, 13.464586973132185, 82.38865229425197, 5.743449027898877),
    ("USA_US101-24_2_T-1", 74, 12.19269572964246, 94.87129485418353, 7.004475904269509),
    ("USA_US101-26_1_T-1", 35, 11.268588706207991, 51.866440350839234, 3.718896077367965),
    ("USA_US101-6_1_T-1", 396, 15.61837186829625, 65.154960687119, 3.9598588742704806),
    ("USA_US101-6_1_T-1", 415, 16.552229238195128, 52.572650130513765, 3.1407714542035357),
)


@pytest.fixture(scope="module")
def us101():
    return extract_lane_changes(US101)


def _flat(y: float):
    return lambda x: np.full_like(x, y)


def test_us101_lane_changes_are_the_documented_ones(us101):
    got = [(r.scenario, r.obstacle, r.speed, r.sx, r.duration) for r in us101.lane_changes]
    assert [g[:2] for g in got] == [e[:2] for e in US101_LANE_CHANGES]
    for g, e in zip(got, US101_LANE_CHANGES):
        # float64 arithmetic and one small least-squares smoothing: equal to far below a mm
        assert g[2:] == pytest.approx(e[2:], rel=1e-6), g
    assert not us101.file_problems
    assert (us101.n_read, us101.n_incomplete) == (22, 14)
    others = sorted(p.kind for p in us101.rejected if "scenario" not in p.kind)
    assert others == ["no feasible range"]
    for r in us101.lane_changes:
        # congested morning traffic; a lane of US-101 is about 3.7 m wide
        assert 10.0 < r.speed < 20.0 and 2.0 <= r.sy <= 4.5
        # the 10-90 % definition covers the middle of the manoeuvre only
        assert 0.5 * r.sx < r.sx_10_90 < r.sx and 0.5 * r.duration < r.duration_10_90 < r.duration
        assert r.sx_min <= r.sx <= r.sx_max


def test_record_set_carries_both_definitions(us101, tmp_path):
    rs = records_from(us101)
    assert len(rs) == len(us101.lane_changes) and set(rs.extra) == {"sx_10_90", "duration_10_90"}
    assert rs.extra["sx_10_90"].tolist() == [r.sx_10_90 for r in us101.lane_changes]
    assert rs.driver == tuple(f"{r.scenario}:{r.obstacle}" for r in us101.lane_changes)
    rs.to_csv(tmp_path / "r.csv")
    header = (tmp_path / "r.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["sx_10_90", "duration_10_90"]
    back = read_records(tmp_path / "r.csv")  # the CSV reader ignores the extra columns
    assert np.array_equal(back.X, rs.X) and np.array_equal(back.y, rs.y)
    both = RecordSet.concatenate([rs, back])
    assert np.isnan(both.extra["sx_10_90"][len(rs) :]).all()


def test_a_known_cubic_is_recovered_either_way(tmp_path):
    path = write_scenario(
        tmp_path / "s.xml",
        [
            (1, 0.0, 20.0, cubic_lane_change(80.0, 80.0, 0.0, W), 110),  # to the left
            (2, 300.0, 15.0, cubic_lane_change(360.0, 60.0, W, -W), 110),  # to the right
        ],
    )
    ex = extract_lane_changes(path)
    assert [r.direction for r in ex.lane_changes] == [1, -1] and not ex.rejected
    for r, (v, sx) in zip(ex.lane_changes, ((20.0, 80.0), (15.0, 60.0))):
        assert r.speed == pytest.approx(v, abs=0.01)
        # the 1 s smoothing widens the lateral-speed profile a little
        assert r.sx == pytest.approx(sx, rel=0.03) and r.duration == pytest.approx(sx / v, rel=0.03)
        assert r.sy == pytest.approx(W, abs=0.05)
        # for a cubic, 10 % and 90 % of the offset sit at progress 0.196 and 0.804
        assert r.sx_10_90 == pytest.approx(0.608 * sx, rel=0.03)
        assert r.t == pytest.approx((80.0 if v == 20.0 else 60.0) / v, abs=0.3)


def test_gzip_and_plain_xml_read_alike(tmp_path):
    vehicles = [(1, 0.0, 20.0, cubic_lane_change(80.0, 80.0, 0.0, W), 110)]
    plain = write_scenario(tmp_path / "a.xml", vehicles)
    packed = tmp_path / "b.xml.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    a, b = extract_lane_changes(plain), extract_lane_changes(packed)
    assert [r.sx for r in a.lane_changes] == [r.sx for r in b.lane_changes]


def test_a_converging_on_ramp_is_no_lane_change(tmp_path):
    # The ramp's centre moves 0.75 lane widths (2.6 m) towards the main lanes over 300 m: a
    # fixed reference line would see a lateral displacement inside the accepted 2-6 m.
    def ramp_centre(x):
        u = np.clip(x / 300.0, 0.0, 1.0)
        return -1.75 * W + 0.75 * W * (3 * u**2 - 2 * u**3)

    assert 2.0 < ramp_centre(np.array([300.0]))[0] - ramp_centre(np.array([0.0]))[0] < 6.0
    path = write_scenario(tmp_path / "ramp.xml", [(7, 1.0, 20.0, ramp_centre, 140)], ramp=True)
    ex = extract_lane_changes(path)
    assert ex.lane_changes == () and ex.rejected == () and ex.n_read == 0


def test_riding_the_line_is_no_lane_change(tmp_path):
    def wobble(x):  # over the lane marking for 2/3 s at a time, every 2 s
        return 0.5 * W - 0.15 + 0.3 * np.sin(2 * math.pi * x / 40.0)

    ex = extract_lane_changes(write_scenario(tmp_path / "w.xml", [(3, 0.0, 20.0, wobble, 60)]))
    assert ex.lane_changes == () and ex.n_read == 0


def test_cut_off_lane_changes_are_counted_never_records(tmp_path, capsys):
    path = write_scenario(
        tmp_path / "cut.xml",
        [
            (1, 0.0, 20.0, cubic_lane_change(-20.0, 80.0, 0.0, W), 60),  # starts before
            (2, 300.0, 20.0, cubic_lane_change(360.0, 80.0, 0.0, W), 55),  # ends after
        ],
    )
    ex = extract_lane_changes(path)
    assert ex.lane_changes == ()
    assert sorted(p.kind for p in ex.rejected) == [
        "ends after the scenario",
        "starts before the scenario",
    ]
    out = tmp_path / "out"
    code = main(["personalize", "--format", "commonroad", "--data", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not out.exists()
    assert len(err) == 1 and "no complete lane change" in err[0] and "2 incomplete" in err[0]


def test_static_obstacles_and_odd_shapes_count_as_neighbours(tmp_path):
    change = [(1, 0.0, 20.0, cubic_lane_change(80.0, 80.0, 0.0, W), 110)]
    free = extract_lane_changes(write_scenario(tmp_path / "free.xml", change)).lane_changes
    # A parked car in the target lane, 30 m after the lane change starts
    parked = write_scenario(tmp_path / "parked.xml", change, parked=[(110.0, W)])
    blocked = extract_lane_changes(parked).lane_changes
    assert (free[0].sx_min, free[0].sx_max) == (5.0, 250.0)
    # short lane changes would reach the target lane before passing it: refused by the model
    assert blocked[0].sx_min > 50.0 and blocked[0].sx == free[0].sx


def test_the_same_scenario_twice_is_refused(tmp_path):
    vehicles = [(1, 0.0, 20.0, cubic_lane_change(80.0, 80.0, 0.0, W), 110)]
    plain = write_scenario(tmp_path / "a.xml", vehicles)
    (tmp_path / "a.xml.gz").write_bytes(gzip.compress(plain.read_bytes()))
    ex = extract_lane_changes(tmp_path)
    assert len(ex.lane_changes) == 1
    assert [p.kind for p in ex.file_problems] == ["repeated scenario"]
    assert "the same scenario" in str(ex.file_problems[0])
    with pytest.raises(RecordsError, match="the same scenario"):
        read_commonroad(tmp_path)


@pytest.mark.slow
def test_an_upper_case_suffix_reads_and_ids_name_their_scenario(tmp_path, us101):
    vehicles = [(1, 0.0, 20.0, cubic_lane_change(80.0, 80.0, 0.0, W), 110)]
    plain = write_scenario(tmp_path / "a.xml", vehicles)
    upper = tmp_path / "B.XML"
    upper.write_bytes(plain.read_bytes())
    assert len(extract_lane_changes(upper).lane_changes) == 1
    rs = records_from(us101)
    assert rs.driver[0] == "USA_US101-23_1_T-1:118"
    one = extract_lane_changes(US101, obstacle_ids=["USA_US101-24_2_T-1:64"])
    assert [(r.scenario, r.obstacle) for r in one.lane_changes] == [("USA_US101-24_2_T-1", 64)]


def test_a_time_window_selects_cut_off_lane_changes_by_their_switch(tmp_path):
    path = write_scenario(
        tmp_path / "cut.xml", [(1, 0.0, 20.0, cubic_lane_change(-20.0, 80.0, 0.0, W), 60)]
    )
    assert [p.kind for p in extract_lane_changes(path).rejected] == ["starts before the scenario"]
    late = extract_lane_changes(path, time_window=(100.0, 200.0))
    assert late.rejected == () and late.n_unselected == late.n_read == 1


def test_extraction_settings_are_bounded():
    with pytest.raises(ValueError, match="settle_hold must be at most 10"):
        CommonRoadExtractionConfig(settle_hold=1e9)
    with pytest.raises(ValueError, match="lateral_displacement_range must be"):
        CommonRoadExtractionConfig(lateral_displacement_range=(2.0, 3.0, 4.0))


def _bad_files(tmp: Path) -> dict[str, Path]:
    text = tmp / "notes.xml"
    text.write_text("just some notes, not XML\n")
    foreign = tmp / "foreign.xml"
    foreign.write_text('<?xml version="1.0"?><osm version="0.6"><node id="1"/></osm>\n')
    single = write_scenario(tmp / "single.xml", [], lanes=1)
    slow = write_scenario(tmp / "slow.xml", [], dt=0.1)
    slow.write_text(slow.read_text().replace('timeStepSize="0.1"', 'timeStepSize="5.0"'))
    empty = tmp / "empty.xml.gz"
    empty.write_bytes(b"")
    bare = write_scenario(tmp / "bare.xml", [], lanes=0)
    return {"notes": text, "foreign": foreign, "single": single, "slow": slow, "empty": empty,
            "bare": bare}  # fmt: skip


def test_bad_files_give_one_line_each(tmp_path, capsys):
    bad = _bad_files(tmp_path)
    with pytest.raises(RecordsError) as info:
        read_commonroad(list(bad.values()))
    lines = str(info.value).splitlines()
    for name, needle in (
        ("notes", "not a CommonRoad scenario"),
        ("foreign", "not a CommonRoad scenario"),
        ("single", "a single lane"),
        ("slow", "time step 5.0 s is outside"),
        ("empty", "empty file"),
        ("bare", "no lanelets"),
    ):
        assert sum(str(bad[name]) in ln and needle in ln for ln in lines) == 1, (name, lines)
    out = tmp_path / "out"
    argv = ["personalize", "--format", "commonroad", "--out", str(out), "--data"]
    assert main([*argv, *map(str, bad.values())]) == 2
    err = capsys.readouterr().err
    assert not out.exists() and "Traceback" not in err
    assert sum(str(p) in err for p in bad.values()) == len(bad)


def test_bad_paths_and_options_are_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="no CommonRoad scenario"):
        extract_lane_changes(tmp_path)
    with pytest.raises(ValueError, match="does not exist"):
        extract_lane_changes(tmp_path / "missing.xml")
    with pytest.raises(ValueError, match="paths names .*USA_US101-6_1_T-1.xml.gz' twice"):
        extract_lane_changes([US101, US101 / "USA_US101-6_1_T-1.xml.gz"])
    with pytest.raises(ValueError, match="settle_speed"):
        CommonRoadExtractionConfig(settle_speed=0.0)
    with pytest.raises(ValueError, match="lateral_displacement_range"):
        CommonRoadExtractionConfig(lateral_displacement_range=(3.0, 2.0))
    with pytest.raises(ValueError, match="obstacle_ids"):
        extract_lane_changes(US101, obstacle_ids=["x"])
    argv = [
        "personalize",
        "--format",
        "commonroad",
        "--data",
        str(US101),
        "--out",
        str(tmp_path / "o"),
    ]
    assert main([*argv, "--skip-invalid"]) == 2
    assert main([*argv, "--vehicle-class", "Car"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--skip-invalid" in err[0] and "--vehicle-class" in err[1]


@pytest.mark.slow
def test_selection_by_obstacle_and_time(us101):
    one = US101 / "USA_US101-24_2_T-1.xml.gz"
    ex = extract_lane_changes(one, obstacle_ids=[64, "74"])
    assert [r.obstacle for r in ex.lane_changes] == [64, 74]
    first = next(r for r in us101.lane_changes if r.obstacle == 69)
    ex = extract_lane_changes(one, time_window=(first.t - 0.01, first.t + 0.01))
    assert [r.obstacle for r in ex.lane_changes] == [69] and ex.n_unselected > 0
