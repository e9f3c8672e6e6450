import csv

import numpy as np
import pytest

from lc_env.gap_acceptance import (
    FeasibleRange,
    GapAcceptanceConfig,
    SurroundingVehicles,
    feasible_range,
)
from planner.personalization.highd import ExtractionConfig, read_highd, recording_files
from planner.personalization.highd_extraction import choose_range
from planner.personalization.recordings import RecordsError
from planner.personalization.synthetic import (
    SyntheticLaneChange,
    SyntheticVehicle,
    write_highd_recording,
)

LC = SyntheticLaneChange


def mirrored_pair(offset_id=0):
    """Direction 2 and its mirror image in direction 1: an ego changing lane to the left at
    t = 3 s (S_x = 120 m at 30 m/s) with a slow car ahead in the target lane, plus a second
    lane change back to the right at t = 7 s (S_x = 80 m), 45 m behind the slow car."""
    lcs = (LC(3.0, 120.0, +1), LC(7.0, 80.0, -1))
    return [
        # Lower carriageway: lanes in image-y order 0 (left, by the median), 1, 2.
        SyntheticVehicle(1, 2, 1, 30.0, 0.0, 1, 400, lane_changes=lcs),
        SyntheticVehicle(2, 2, 0, 15.0, 150.0, 1, 400),
        # Upper carriageway, mirrored: the left lane is the one with the largest y.
        SyntheticVehicle(11, 1, 1, 30.0, -420.0, 1, 400, lane_changes=lcs),
        SyntheticVehicle(12, 1, 2, 15.0, -270.0, 1, 400),
    ]


@pytest.mark.parametrize("frame_rate", [25.0, 10.0])
def test_extraction_recovers_known_lane_changes_in_both_directions(tmp_path, frame_rate):
    path = write_highd_recording(tmp_path, mirrored_pair(), frame_rate=frame_rate)
    rec = read_highd(path)
    assert rec.n_read == 4 and len(rec) == 4 and rec.n_rejected == 0
    by_driver = {}
    for i, d in enumerate(rec.driver):
        by_driver.setdefault(d, []).append(i)
    assert sorted(by_driver) == ["1", "11"]
    for d, idx in by_driver.items():
        np.testing.assert_allclose(rec.y[idx], [120.0, 80.0], atol=0.5, err_msg=d)
        np.testing.assert_allclose(rec.speed[idx], 30.0, atol=0.05)
        np.testing.assert_allclose(rec.lane_width[idx], 3.5, atol=0.05)
        # The frame rate sets the clock: starts at 3 s and 9 s after frame 1, durations S_x / V.
        np.testing.assert_allclose(
            rec.timestamp[idx], np.array([3.0, 7.0]) + 1 / frame_rate, atol=0.1
        )
        np.testing.assert_allclose(rec.duration[idx], [4.0, 80 / 30], atol=0.03)
    # Mirror images give the same records.
    a, b = by_driver["1"], by_driver["11"]
    np.testing.assert_allclose(rec.X[a], rec.X[b], atol=0.6)
    np.testing.assert_allclose(rec.y[a], rec.y[b], atol=0.2)


def test_feasible_range_comes_from_the_gap_acceptance_model(tmp_path):
    path = write_highd_recording(tmp_path, mirrored_pair())
    rec = read_highd(path, vehicle_ids=[1, 11])
    # By hand, at the true start (t = 3 s): the slow car is 195 - 90 = 105 m ahead, one lane to
    # the left, at 15 m/s; the ego is 4.5 m x 1.8 m.
    cfg = GapAcceptanceConfig(ego_length=4.5, ego_width=1.8)
    car = SurroundingVehicles(x=[105.0], y=[3.5], speed=[15.0], length=[4.5], width=[1.8])
    expected = feasible_range(30.0, car, 3.5, cfg)
    assert expected.feasible and expected.sx_max < 250  # the car does constrain the range
    first = [i for i, d in enumerate(rec.driver) if rec.timestamp[i] < 5]
    assert len(first) == 2
    for i in first:
        assert rec.range_source[i] == "model"
        assert rec.sx_min[i] == pytest.approx(expected.sx_min, abs=1.0)
        assert rec.sx_max[i] == pytest.approx(expected.sx_max, abs=2.0)


def blocked_by_fast_follower():
    # Ego changes left with S_x = 150 m; a much faster car 60 m behind in the target lane makes
    # the gap-acceptance model accept only short lane changes (S_x below about 76 m).
    return [
        SyntheticVehicle(1, 2, 1, 25.0, 0.0, 1, 300, lane_changes=(LC(2.0, 150.0, +1),)),
        SyntheticVehicle(2, 2, 0, 34.0, 50.0 - 60.0 - 2.0 * 34.0, 1, 300),
    ]


def test_observed_sx_outside_the_model_range_is_widened_or_rejected(tmp_path):
    path = write_highd_recording(tmp_path, blocked_by_fast_follower())
    widened = read_highd(path, vehicle_ids=1)
    assert widened.range_source == ("widened",)
    assert widened.sx_max[0] == pytest.approx(widened.y[0]) and widened.y[0] == pytest.approx(
        150, abs=0.5
    )
    assert widened.sx_min[0] == 5.0
    rejected = read_highd(path, vehicle_ids=1, config=ExtractionConfig(out_of_range="reject"))
    assert len(rejected) == 0 and rejected.n_rejected == 1
    (p,) = rejected.rejected
    assert p.kind == "outside model range" and "vehicle 1" in str(p)


def test_range_choice_prefers_the_run_holding_the_observed_sx():
    cfg = GapAcceptanceConfig()
    cand = cfg.candidates()
    mask = ((cand >= 20) & (cand <= 60)) | ((cand >= 100) & (cand <= 200))
    fr = FeasibleRange(True, 100.0, 200.0, cand, mask)
    assert choose_range(150.0, fr, cfg, "widen") == (100.0, 200.0, "model")
    assert choose_range(40.2, fr, cfg, "widen") == (20.0, 60.0, "model-run")
    assert choose_range(80.0, fr, cfg, "widen") == (80.0, 200.0, "widened")
    assert isinstance(choose_range(80.0, fr, cfg, "reject"), str)
    none = FeasibleRange(False, np.nan, np.nan, cand, np.zeros_like(mask))
    assert "no feasible range" in choose_range(80.0, none, cfg, "widen")


def test_rejections_are_counted_with_reasons(tmp_path):
    vehicles = [
        # Enters mid-manoeuvre: the lane change starts before the track.
        SyntheticVehicle(1, 2, 1, 30.0, 0.0, 40, 200, lane_changes=(LC(-1.0, 120.0, +1),)),
        # Two lanes in one go: the second change starts before the first ends.
        SyntheticVehicle(
            2, 2, 2, 30.0, 0.0, 1, 300, lane_changes=(LC(2.0, 120.0, +1), LC(3.5, 120.0, +1))
        ),
        # A clean one.
        SyntheticVehicle(3, 1, 0, 20.0, -400.0, 1, 300, lane_changes=(LC(2.0, 60.0, +1),)),
    ]
    rec = read_highd(write_highd_recording(tmp_path, vehicles))
    assert rec.driver == ("3",)
    assert rec.n_read == 3 and rec.n_rejected == 2
    assert rec.rejection_reasons() == {"starts before track": 1, "multiple switches": 1}


def test_selection_by_vehicle_class_and_time(tmp_path):
    vs = mirrored_pair()
    vs[2] = SyntheticVehicle(
        11, 1, 1, 30.0, -420.0, 1, 400, vehicle_class="Truck", lane_changes=vs[2].lane_changes
    )
    path = write_highd_recording(tmp_path, vs)
    assert set(read_highd(path, classes={"Truck"}).driver) == {"11"}
    late = read_highd(path, time_window=(6.0, 100.0))
    assert len(late) == 2 and (late.timestamp > 6).all() and late.n_unselected == 2
    with pytest.raises(RecordsError, match="no such vehicle"):
        read_highd(path, vehicle_ids=[99])


def rewrite(path, edit):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    edit(rows)
    with open(path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def test_malformed_recordings_are_refused_one_line_per_problem(tmp_path):
    tracks = write_highd_recording(tmp_path, mirrored_pair())
    ((_, meta, recmeta),) = recording_files(tracks)

    def break_tracks(rows):
        h = rows[0]
        rows[5][h.index("x")] = "abc"
        rows[6][h.index("yVelocity")] = "nan"
        rows[7][h.index("height")] = "-1.8"
        rows[8][h.index("laneId")] = ""

    def break_meta(rows):
        rows[3][rows[0].index("drivingDirection")] = "3"

    rewrite(tracks, break_tracks)
    rewrite(meta, break_meta)
    with pytest.raises(RecordsError) as err:
        read_highd(tracks)
    got = {(p.file.rsplit("/", 1)[-1], p.where, p.column, p.kind) for p in err.value.problems}
    assert got == {
        ("01_tracks.csv", "row 6", "x", "non-numeric"),
        ("01_tracks.csv", "row 7", "yVelocity", "non-finite"),
        ("01_tracks.csv", "row 8", "height", "non-positive"),
        ("01_tracks.csv", "row 9", "laneId", "missing value"),
        ("01_tracksMeta.csv", "row 4", "drivingDirection", "bad direction"),
    }
    assert len(str(err.value).splitlines()) == 6
    assert f"{tracks}: row 6, column x: not a number, got 'abc'" in str(err.value)
    # Skipping drops the affected vehicles (1, whose rows broke, and 11, whose direction is
    # unknown) and keeps the others' lane changes.
    rec = read_highd(tracks, skip_invalid=True)
    assert len(rec) == 0 and len(rec.rejected) == 5 and rec.n_rejected == 2
    rewrite(tracks, lambda rows: [r.pop() for r in rows])  # drop laneId
    recmeta.unlink()
    with pytest.raises(RecordsError) as err:
        read_highd(tracks, skip_invalid=True)
    msgs = sorted(str(p).rsplit("/", 1)[-1] for p in err.value.problems)
    assert msgs == [
        "01_recordingMeta.csv: file not found",
        "01_tracks.csv: column laneId: missing column",
    ]


def test_frame_gaps_are_problems(tmp_path):
    tracks = write_highd_recording(tmp_path, mirrored_pair())
    rewrite(tracks, lambda rows: rows.pop(10))
    with pytest.raises(
        RecordsError, match="vehicle 1, column frame: frames missing between 9 and 11"
    ):
        read_highd(tracks)


def test_config_validation():
    with pytest.raises(ValueError, match="speed_fraction"):
        ExtractionConfig(speed_fraction=1.5)
    with pytest.raises(ValueError, match="out_of_range"):
        ExtractionConfig(out_of_range="clip")


@pytest.mark.parametrize("rate", ["1e-300", "1e300", "0.5"])
def test_absurd_frame_rates_are_refused(tmp_path, rate):
    tracks = write_highd_recording(tmp_path, mirrored_pair())
    ((_, _, recmeta),) = recording_files(tracks)
    rewrite(recmeta, lambda rows: rows[1].__setitem__(rows[0].index("frameRate"), rate))
    with pytest.raises(RecordsError, match="frameRate.*must be in"):
        read_highd(tracks)


def test_a_vehicle_listed_twice_in_tracks_meta_is_refused(tmp_path):
    tracks = write_highd_recording(tmp_path, mirrored_pair())
    ((_, meta, _),) = recording_files(tracks)

    def duplicate(rows):
        dup = list(rows[1])
        col = rows[0].index("drivingDirection")
        dup[col] = "1" if dup[col] == "2" else "2"  # the same id, the other direction
        rows.append(dup)

    rewrite(meta, duplicate)
    with pytest.raises(RecordsError, match="appears more than once in tracksMeta"):
        read_highd(tracks)


def test_one_recording_named_twice_is_refused(tmp_path):
    tracks = write_highd_recording(tmp_path, mirrored_pair())
    for paths in ([tracks, tracks], [tmp_path, tracks]):  # the directory holds the recording
        with pytest.raises(ValueError, match="paths names .*twice"):
            read_highd(paths)
