"""``lc-planner benchmark --tracking``: every planned lane change driven on a vehicle model.

Without tracking the study's files are exactly what they were (``--tracking none`` changes no
byte); with it, ``episodes.csv`` carries the driven columns after the usual ones, each equal to
:func:`lc_env.tracking.simulate.track` on the row's lane change, the summary the driven figures
and ``summary.md`` the *Planned against driven* table; worker processes change no byte, the
shard size at most a hair of the tracking error.
"""

import json
from dataclasses import fields

import numpy as np
import pytest

from lc_env.families import CUBIC
from lc_env.profiles import profile_limit
from lc_env.scoring import RewardConfig
from lc_env.tracking.scores import DRIVEN_KEYS, driven_reward
from lc_env.tracking.simulate import Driven, track, tracking_config
from planner.cli import main
from planner.evaluation.config import StudyArgs
from planner.evaluation.shards import CSV_COLUMNS, TRACKING_COLUMNS
from planner.evaluation.study import read_episodes, run_study

POLICIES = ("oracle-baseline", "benchmark-1", "always-shortest")
OUTPUTS = ("episodes.csv", "summary.json", "summary.md")


def _study(out, **kw):
    base = dict(episodes=40, seed=5, policies=POLICIES, out=str(out), progress=False,
                figures=False, shard_episodes=20)  # fmt: skip
    return run_study(StudyArgs(**(base | kw)))


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    """The study driven on the single-track model, with a 0.1 s steering lag: (result, dir)."""
    out = tmp_path_factory.mktemp("tracked") / "st"
    return _study(out, tracking="st", actuator_lag=0.1), out


def test_tracking_none_changes_no_byte(tmp_path):
    _study(tmp_path / "plain")
    _study(tmp_path / "none", tracking="none")
    for name in OUTPUTS:
        assert (tmp_path / "plain" / name).read_bytes() == (tmp_path / "none" / name).read_bytes()
    header = (tmp_path / "plain" / "episodes.csv").read_text().splitlines()[0]
    assert header == ",".join(CSV_COLUMNS)
    summary = json.loads((tmp_path / "plain" / "summary.json").read_text())
    assert "tracking" not in summary["meta"]
    assert not any(k.startswith("driven") for s in summary["policies"].values() for k in s)


@pytest.mark.slow  # the tracked study fixture: seconds
def test_the_driven_columns_are_tracks_figures(tracked):
    res, out = tracked
    header = (out / "episodes.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == CSV_COLUMNS + TRACKING_COLUMNS
    cfg = tracking_config(res.summary["meta"]["tracking"])
    assert cfg is not None and cfg.model == "st" and cfg.vehicle.name == "bmw320i"
    assert cfg.controller.actuator_lag == 0.1
    recs = res.records
    assert all(rec["planned"].all() for rec in recs.values())  # (no peer planner here)
    # One call for every policy's rows (the study drove them together too)
    both = {c: np.concatenate([rec[c] for rec in recs.values()]) for c in ("speed", "sx")}
    driven = track(both["speed"], both["sx"], 3.5, "cubic", cfg)
    for j, (name, rec) in enumerate(recs.items()):
        rows = slice(j * 40, (j + 1) * 40)
        for key, field in DRIVEN_KEYS.items():
            want = getattr(driven, field)[rows]
            if want.dtype == bool:
                assert np.array_equal(rec[key], want), (name, key)
            else:
                np.testing.assert_allclose(rec[key], want, rtol=1e-9, atol=1e-12, err_msg=key)
        d = driven_rows(driven, rows)
        a_lim = profile_limit(rec["profile"][0])
        reward = driven_reward(d, a_lim, 3.5, rec["collision"], RewardConfig(), CUBIC)
        np.testing.assert_allclose(rec["driven_reward"], reward, rtol=1e-9)
        assert np.array_equal(rec["driven_exceeds"], d.peak_lateral_accel > 1.05 * a_lim)
        assert rec["driven_exceeds"].dtype == bool and rec["tracking_ok"].dtype == bool
        # reward stays the planned curve's
        assert not np.allclose(rec["reward"], rec["driven_reward"])


def driven_rows(d: Driven, rows: slice) -> Driven:
    return Driven(**{f.name: getattr(d, f.name)[rows] for f in fields(Driven)})


@pytest.mark.slow  # the tracked study fixture: seconds
def test_the_summary_and_the_markdown_carry_the_driven_figures(tracked):
    res, out = tracked
    summary = json.loads((out / "summary.json").read_text())
    assert summary == res.summary
    assert summary["meta"]["tracking"]["controller"]["actuator_lag"] == 0.1
    for name, s in summary["policies"].items():
        rec = res.records[name]
        assert s["driven_peak_lateral_accel"]["mean"] == pytest.approx(
            rec["driven_peak_lateral_accel"].mean(), rel=1e-12
        )
        assert s["driven_peak_lateral_accel"]["p95"] > 0
        for key in ("driven_duration", "driven_lateral_jerk", "max_lateral_tracking_error"):
            assert set(s[key]) == {"mean", "std", "p5", "p50", "p95"}
        assert s["driven_exceeds_rate"] == pytest.approx(rec["driven_exceeds"].mean())
        assert s["tracking_failed_rate"] == pytest.approx(1 - rec["tracking_ok"].mean())
        for key in ("steering_saturated_rate", "tracking_unphysical_rate", "mean_driven_reward"):
            assert key in s
    md = (out / "summary.md").read_text()
    assert "Planned against driven" in md and "steering lag 0.1 s" in md
    assert "| policy | planned peak a_y (m/s²) | driven peak a_y |" in md
    row = next(line for line in md.splitlines() if line.startswith("| oracle-baseline | 0."))
    s = summary["policies"]["oracle-baseline"]
    assert f"| {s['driven_peak_lateral_accel']['mean']:.3f} |" in row


@pytest.mark.slow
def test_workers_change_no_byte_with_tracking(tracked, tmp_path):
    _study(tmp_path / "two", tracking="st", actuator_lag=0.1, workers=2)
    for name in OUTPUTS:
        assert (tracked[1] / name).read_bytes() == (tmp_path / "two" / name).read_bytes()


@pytest.mark.slow
def test_the_shard_size_changes_at_most_a_hair_of_the_tracking_error(tracked, tmp_path):
    # A batch of lane changes runs until all have settled: a settled one's error can still
    # creep up by ~1e-5 m meanwhile, so its batch-mates (the shard) can change that figure.
    res = _study(tmp_path / "one-shard", tracking="st", actuator_lag=0.1, shard_episodes=40)
    for name, rec in tracked[0].records.items():
        for c in TRACKING_COLUMNS:
            if c == "max_lateral_tracking_error":
                np.testing.assert_allclose(res.records[name][c], rec[c], rtol=0, atol=1e-4)
            else:
                assert np.array_equal(res.records[name][c], rec[c]), (name, c)


@pytest.mark.slow
def test_parquet_records_carry_the_driven_columns(tracked, tmp_path):
    pytest.importorskip("pyarrow")
    _study(tmp_path / "pq", tracking="st", actuator_lag=0.1, records="parquet")
    back = read_episodes(tmp_path / "pq" / "episodes.parquet")
    for name, rec in tracked[0].records.items():
        assert list(back[name]) == list(CSV_COLUMNS + TRACKING_COLUMNS)
        for c in TRACKING_COLUMNS:
            assert np.array_equal(back[name][c], rec[c]), c
            assert back[name][c].dtype == rec[c].dtype, c


def _status(argv: list[str]) -> int:
    """``lc-planner`` 's exit status for ``argv`` (argparse's own errors exit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--actuator-lag", "0.1"], "--actuator-lag 0.1 needs --tracking ks or st"),
        (["--tracking", "mb"], "argument --tracking: invalid choice: 'mb'"),
        (
            ["--tracking", "st", "--actuator-lag", "1.5"],
            "--actuator-lag must be a number in [0, 1] s",
        ),
        (["--tracking", "ks", "--actuator-lag", "-0.1"], "--actuator-lag must be a number in"),
    ],
)
def test_bad_tracking_flags_are_refused_in_one_line(argv, needle, capsys, tmp_path):
    assert _status(["benchmark", *argv, "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "x").exists()
