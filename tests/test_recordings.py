import numpy as np
import pytest

from planner.personalization.recordings import (
    RecordsError,
    RecordSet,
    parse_timestamp,
    read_records,
)
from planner.personalization.synthetic import synthetic_driver

GOOD = "speed_kmh,sx_min,sx_max,sx,driver,timestamp\n"


def write(tmp_path, text, name="records.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_reads_a_valid_file_in_si_units(tmp_path):
    path = write(
        tmp_path,
        GOOD
        + "90,40,200,120.5,anna,2024-05-01T08:00:00\n108,10,250,150,anna,2024-05-01T09:00:00\n",
    )
    rec = read_records(path)
    assert len(rec) == 2
    np.testing.assert_allclose(rec.speed, [25.0, 30.0])
    np.testing.assert_array_equal(rec.sx_min, [40, 10])
    np.testing.assert_array_equal(rec.y, [120.5, 150])
    assert rec.driver == ("anna", "anna")
    assert rec.timestamp[1] - rec.timestamp[0] == 3600.0
    assert rec.source[0].endswith("records.csv: row 2")
    ds = rec.to_dataset()
    assert np.isnan(ds.a_lim) and ds.feasible.all() and np.array_equal(ds.y, rec.y)


def test_speed_mps_column_and_both_columns(tmp_path):
    rec = read_records(write(tmp_path, "speed_mps,sx_min,sx_max,sx\n20,30,90,60\n"))
    assert rec.speed[0] == 20.0
    both = write(tmp_path, "speed_mps,speed_kmh,sx_min,sx_max,sx\n20,72,30,90,60\n20,80,30,90,60\n")
    with pytest.raises(RecordsError) as err:
        read_records(both)
    (p,) = err.value.problems
    assert p.where == "row 3" and p.column == "speed_kmh" and p.kind == "speed mismatch"


MALFORMED = (
    "speed_kmh,sx_min,sx_max,sx\n"
    "100,50,200,150\n"  # row 2 fine
    "abc,50,200,150\n"  # row 3 non-numeric
    "-5,50,200,150\n"  # row 4 negative speed
    "100,200,50,150\n"  # row 5 sx_min >= sx_max
    "100,50,200,250\n"  # row 6 sx outside range
    "100,50,inf,100\n"  # row 7 non-finite
    "0,50,,100\n"  # row 8 zero speed and a missing value
    "100,50\n"  # row 9 too few fields (+ missing values)
)


def test_strict_mode_lists_every_problem_one_line_each(tmp_path):
    path = write(tmp_path, MALFORMED)
    with pytest.raises(RecordsError) as err:
        read_records(path)
    lines = str(err.value).splitlines()
    probs = err.value.problems
    assert len(lines) == 1 + len(probs)
    got = {(p.where, p.column, p.kind) for p in probs}
    expected = {
        ("row 3", "speed_kmh", "non-numeric"),
        ("row 4", "speed_kmh", "speed out of range"),
        ("row 5", "sx_min", "sx_min >= sx_max"),
        ("row 6", "sx", "sx outside range"),
        ("row 7", "sx_max", "non-finite"),
        ("row 8", "speed_kmh", "speed out of range"),
        ("row 8", "sx_max", "missing value"),
        ("row 9", None, "field count"),
        ("row 9", "sx_max", "missing value"),
        ("row 9", "sx", "missing value"),
    }
    assert got == expected
    # Each line names the file, the row, the column and the value.
    assert f"{path}: row 3, column speed_kmh: not a number, got 'abc'" in lines
    assert f"{path}: row 6, column sx: outside [sx_min, sx_max] = [50, 200], got '250'" in lines


def test_skip_invalid_drops_and_counts(tmp_path):
    rec = read_records(write(tmp_path, MALFORMED), skip_invalid=True)
    assert len(rec) == 1 and rec.y[0] == 150
    s = rec.summary()
    assert s["read"] == 8 and s["used"] == 1 and s["rejected"] == 7
    assert s["rejection_reasons"]["missing value"] == 3
    assert sum(s["rejection_reasons"].values()) == len(rec.rejected) == 10


@pytest.mark.parametrize(
    "text, column",
    [
        ("speed,sx_min,sx_max,sx\n1,2,3,2\n", "speed_kmh/speed_mps"),
        ("speed_kmh,sx_min,sx\n1,2,2\n", "sx_max"),
        ("speed_kmh,sx_min,sx_max,sx,sx\n1,2,3,2,2\n", "sx"),
    ],
)
def test_missing_column_cannot_be_skipped(tmp_path, text, column):
    with pytest.raises(RecordsError) as err:
        read_records(write(tmp_path, text), skip_invalid=True)
    assert [p.column for p in err.value.problems] == [column]


def test_problems_of_several_files_are_listed_together(tmp_path):
    a = write(tmp_path, "speed_kmh,sx_min,sx_max,sx\n100,50,200,x\n", "a.csv")
    write(tmp_path, "", "empty.csv")
    with pytest.raises(RecordsError) as err:
        read_records([a, tmp_path / "missing.csv", tmp_path / "empty.csv"])
    kinds = [(p.file.rsplit("/", 1)[-1], p.message) for p in err.value.problems]
    assert ("missing.csv", "file not found") in kinds
    assert ("empty.csv", "empty file (no header)") in kinds
    assert any(f == "a.csv" for f, _ in kinds)


def test_driver_and_time_window_select_rows(tmp_path):
    path = write(
        tmp_path,
        GOOD
        + "90,40,200,120,anna,100\n"
        + "90,40,200,bad,ben,100\n"  # other driver: not checked, not used
        + "90,40,200,130,anna,200\n"
        + "90,40,200,140,anna,300\n",
    )
    rec = read_records(path, driver="anna", time_window=(150, 300))
    assert rec.y.tolist() == [130, 140]
    assert rec.n_read == 4 and rec.n_unselected == 2
    with pytest.raises(
        ValueError,
        match=r"no lane-change rows for driver 'carl' \(drivers present: 'anna', 'ben'\)",
    ):
        read_records(path, driver="carl")
    with pytest.raises(RecordsError, match="column driver: missing column"):
        read_records(write(tmp_path, "speed_kmh,sx_min,sx_max,sx\n1,2,3,2\n", "b.csv"), driver="x")


def test_timestamps():
    assert parse_timestamp("12.5") == 12.5
    assert parse_timestamp("1970-01-01T00:01:00") == 60.0
    assert parse_timestamp("1970-01-01T01:01:00+01:00") == 60.0
    with pytest.raises(ValueError, match="timestamp"):
        parse_timestamp("yesterday")


def test_csv_round_trip(tmp_path):
    rec = synthetic_driver(25, seed=4)
    rec.to_csv(tmp_path / "r.csv")
    back = read_records(tmp_path / "r.csv")
    np.testing.assert_array_equal(back.X, rec.X)
    np.testing.assert_array_equal(back.y, rec.y)
    np.testing.assert_array_equal(back.timestamp, rec.timestamp)
    assert back.driver == rec.driver


def test_synthetic_driver_follows_its_rule():
    from planner.oracle import optimal_sx

    rec = synthetic_driver(400, seed=1)
    rule = optimal_sx(rec.speed, rec.sx_min, rec.sx_max, 0.06 * 9.81)
    resid = rec.y - rule
    inside = (rule > rec.sx_min + 10) & (rule < rec.sx_max - 10)
    assert 1.6 < resid[inside].std() < 2.4
    assert (rec.speed * 3.6 >= 80).all() and (rec.speed * 3.6 <= 120).all()
    assert ((rec.y >= rec.sx_min) & (rec.y <= rec.sx_max)).all()
    again = synthetic_driver(400, seed=1)
    assert np.array_equal(again.y, rec.y)


def test_record_set_checks_shapes():
    with pytest.raises(ValueError, match="y must have shape"):
        RecordSet(
            np.zeros((2, 3)), np.zeros(3), np.zeros(2), np.zeros(2), ("", ""), ("", ""), ("", "")
        )


# -- a file named twice, blank rows ---------------------------------------------------------

ONE_ROW = GOOD + "90,40,200,120.5,anna,2024-05-01T08:00:00\n"


def test_a_file_named_twice_is_refused_however_spelt(tmp_path, monkeypatch):
    path = write(tmp_path, ONE_ROW)
    (tmp_path / "link.csv").symlink_to(path)
    monkeypatch.chdir(tmp_path)
    for paths, needle in (
        ([path, path], f"paths names '{path}' twice"),
        (["records.csv", "./records.csv"], "'records.csv' and './records.csv'"),
        (["link.csv", str(path)], f"'link.csv' and '{path}'"),
    ):
        with pytest.raises(ValueError, match=needle):
            read_records(paths)


def test_the_cli_refuses_a_file_named_twice_before_writing(tmp_path, capsys):
    from planner.cli import main

    path = write(tmp_path, ONE_ROW)
    out = tmp_path / "out"
    assert main(["personalize", "--data", str(path), str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--data names" in err[0] and "twice" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["records.csv"]


def test_a_blank_row_is_reported_like_any_bad_row(tmp_path):
    text = GOOD + "90,40,200,120,anna,\n,,,,,\n\n108,10,250,150,anna,\n"
    path = write(tmp_path, text)
    with pytest.raises(RecordsError) as err:
        read_records(path)
    assert [(p.where, p.kind) for p in err.value.problems] == [
        ("row 3", "blank row"),
        ("row 4", "blank row"),
    ]
    assert f"{path}: row 3: blank row (no values)" in str(err.value).splitlines()
    rec = read_records(path, skip_invalid=True)
    s = rec.summary()
    assert len(rec) == 2 and s["read"] == 4 and s["rejected"] == 2
    assert s["rejection_reasons"] == {"blank row": 2}


def test_blank_lines_at_the_end_of_a_file_are_not_rows(tmp_path):
    rec = read_records(write(tmp_path, ONE_ROW + "\n,,,,,\n\n"))
    assert len(rec) == 1 and rec.summary()["read"] == 1 and rec.summary()["rejected"] == 0


def test_record_values_outside_the_bounds_are_refused(tmp_path):
    path = write(tmp_path, "speed_mps,sx_min,sx_max,sx,lane_width\n500,40,200,120,3.7\n"
                 "20,40,20000,120,3.7\n20,40,200,120,50\n")  # fmt: skip
    with pytest.raises(RecordsError) as err:
        read_records(path)
    assert [(p.where, p.column, p.kind) for p in err.value.problems] == [
        ("row 2", "speed_mps", "speed out of range"),
        ("row 3", "sx_max", "sx_max out of range"),
        ("row 4", "lane_width", "lane_width out of range"),
    ]
    assert (
        f"{path}: row 2, column speed_mps: speed must be in [1, 100] m/s, got '500'"
        in str(err.value).splitlines()
    )


@pytest.mark.parametrize("paths", [b"a.csv", 3, [None], [b"a.csv"]])
def test_paths_that_are_not_file_paths_are_refused(paths):
    with pytest.raises(ValueError, match="paths must be"):
        read_records(paths)
