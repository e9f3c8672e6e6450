"""Datasets labelled by the tracked optimum: the labels, the recorded tracking model (Dataset,
CSV, data source, artifact metadata), the flags of lc-planner datasets and train."""

from __future__ import annotations

import json
from unittest import mock

import numpy as np
import pytest

from planner.cli import main
from planner.datasets import Dataset, make_dataset, splits_from_source
from planner.tracking import tracking_settings
from planner.training.config import DataSpec

LAGGED = {"controller": {"actuator_lag": 0.1}}


def test_the_tracking_model_is_recorded_in_the_dataset_and_its_csv(tmp_path):
    planned = make_dataset("mobility", n=6, seed=4)
    ds = Dataset(planned.profile, planned.a_lim, planned.lane_width, planned.X.copy(),
                 planned.y.copy(), planned.feasible.copy(), tracking=LAGGED)  # fmt: skip
    assert ds.tracking["model"] == "st" and ds.tracking["vehicle"] == "bmw320i"
    assert ds.tracking["controller"]["actuator_lag"] == 0.1
    ds.to_csv(tmp_path / "m.csv")
    back = Dataset.from_csv(tmp_path / "m.csv")
    assert back.tracking == ds.tracking and np.array_equal(back.y, ds.y)
    assert ds.subset(np.arange(3)).tracking == ds.tracking
    # A planned dataset's file is what it always was: no tracking column.
    planned.to_csv(tmp_path / "p.csv")
    assert "tracking" not in (tmp_path / "p.csv").read_text().splitlines()[0]
    assert Dataset.from_csv(tmp_path / "p.csv").tracking is None
    with pytest.raises(ValueError, match="model must be one of"):
        Dataset(planned.profile, planned.a_lim, planned.lane_width, planned.X.copy(),
                planned.y.copy(), planned.feasible.copy(), tracking={"model": "mb"})  # fmt: skip


def test_a_bad_tracking_column_is_refused_by_name(tmp_path):
    ds = make_dataset("mobility", n=10, seed=1)
    ds.to_csv(tmp_path / "p.csv")
    lines = (tmp_path / "p.csv").read_text().splitlines()
    bad = [lines[0] + ",tracking"] + [line + ',"{""model"": ""mb""}"' for line in lines[1:]]
    (tmp_path / "bad.csv").write_text("\n".join(bad) + "\n")
    with pytest.raises(ValueError, match="column tracking"):
        Dataset.from_csv(tmp_path / "bad.csv")
    (tmp_path / "bad.csv").write_text("\n".join([bad[0], *(b[:-2] for b in bad[1:])]) + "\n")
    with pytest.raises(ValueError, match="column tracking"):
        Dataset.from_csv(tmp_path / "bad.csv")


@pytest.mark.slow
def test_the_data_source_records_the_tracking_and_regenerates_once():
    spec = DataSpec(n_mobility=10, tracking=tracking_settings("st", 0.1))
    source = spec.source("mobility")
    assert source["tracking"]["controller"]["actuator_lag"] == 0.1
    assert "tracking" not in DataSpec(n_mobility=10).source("mobility")
    assert set(spec.record()) - set(DataSpec(label_workers=2).record()) == {"tracking"}
    assert "label_workers" not in spec.record()
    assert json.loads(json.dumps(source)) == source  # JSON-ready, for the artifact metadata
    first = spec.splits("mobility")
    assert splits_from_source(source) is first  # labelled once per process
    assert first[0].tracking == source["tracking"]


def test_flags_need_tracking_for_a_lag(capsys, tmp_path):
    for argv in (["datasets", "--out", str(tmp_path / "d"), "--actuator-lag", "0.1"],
                 ["train", "--out", str(tmp_path / "m"), "--actuator-lag", "0.1"],
                 ["datasets", "--out", str(tmp_path / "d"), "--tracking", "st", "--workers",
                  "0"]):  # fmt: skip
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error" in err[0], err
    with pytest.raises(SystemExit) as exc:  # argparse's own choice check
        main(["datasets", "--out", str(tmp_path / "d"), "--tracking", "mb"])
    assert exc.value.code == 2 and "invalid choice: 'mb'" in capsys.readouterr().err
    assert not (tmp_path / "d").exists() and not (tmp_path / "m").exists()


@pytest.mark.slow
def test_labels_do_not_depend_on_the_workers():
    from planner.labels import tracked_labels

    # Short, fast lane changes (a test's budget), two sharing a speed across the blocks.
    X = np.array([[30.0, 20.0, 90.0], [30.0, 40.0, 60.0], [25.0, 5.0, 80.0], [33.0, 50.0, 70.0]])
    one = tracked_labels(X, 2.94, 3.5, family="cubic", tracking=LAGGED)
    two = tracked_labels(X, 2.94, 3.5, family="cubic", tracking=LAGGED, workers=2)
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])
    # The labels are the tracked optimum's, called with these arguments (a stand-in records
    # them: the real search is seconds per call).
    from lc_env.tracking import optimum

    seen = {}

    def fake(speed, sx_min, sx_max, a_lim, sy, **kw):
        seen.update(a_lim=a_lim, sy=sy, **kw)
        return optimum.TrackedOptimum(*(np.full(len(speed), i) for i in range(6)))

    with mock.patch.object(optimum, "tracked_optimal_sx", fake):
        sx, feasible = tracked_labels(X, 2.94, 3.5, family="quintic", tracking=LAGGED)
    assert seen == {"a_lim": 2.94, "sy": 3.5, "family": "quintic", "tracking": LAGGED}
    assert np.array_equal(sx, np.zeros(4)) and np.array_equal(feasible, np.ones(4))


@pytest.mark.slow
def test_datasets_and_train_on_tracked_labels(tmp_path, capsys):
    out = tmp_path / "d"
    argv = ["datasets", "--tracking", "st", "--actuator-lag", "0.1", "--profiles", "mobility",
            "--n", "10", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "labelled in" in capsys.readouterr().out
    ds = Dataset.from_csv(out / "mobility.csv")
    assert ds.tracking["controller"]["actuator_lag"] == 0.1 and len(ds) == 10
    models = tmp_path / "m"
    argv = ["train", "--models", "benchmark-3", "--tracking", "st", "--actuator-lag", "0.1",
            "--n-mobility", "10", "--max-epochs", "2", "--no-progress", "--out", str(models)]  # fmt: skip
    assert main(argv) == 0
    meta = json.loads((models / "benchmark-3" / "planner.json").read_text())["metadata"]
    assert meta["source"]["tracking"]["controller"]["actuator_lag"] == 0.1
    assert "--tracking st --actuator-lag 0.1" in meta["reproduce"]
