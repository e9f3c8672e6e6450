import csv
import json

import numpy as np
import pytest

from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from planner.cli import main
from planner.evaluation.config import StudyArgs
from planner.evaluation.study import CSV_COLUMNS, episode_seeds, run_study

POLICIES = ("oracle-baseline", "oracle-comfort", "oracle-mobility", "always-longest",
            "always-shortest@baseline", "benchmark-1", "planner-pcomf",
            "tests.study_helpers:ConstantPolicy@comfort")  # fmt: skip


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "run"
    args = StudyArgs(episodes=50, seed=3, policies=POLICIES, out=str(out), progress=False)
    return run_study(args), out


def test_outputs_exist_with_columns_and_policies(small_run):
    result, out = small_run
    names = {p.name for p in out.iterdir()}
    assert {"episodes.csv", "summary.json", "summary.md", "run.json", "fig5_monte_carlo.png",
            "fig4_representative_case.png"} <= names  # fmt: skip
    with open(out / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 50 * len(POLICIES)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["policies"]) == list(POLICIES)
    s = summary["policies"]["benchmark-1"]
    for key in ("duration", "peak_lateral_accel"):
        assert set(s[key]) == {"mean", "std", "p5", "p50", "p95"}
    assert set(s["violation_rate"]) == {"baseline", "comfort", "mobility"}
    assert "p_head_rate" in summary["policies"]["planner-pcomf"]
    md = (out / "summary.md").read_text()
    assert all(f"| {p} |" in md for p in POLICIES)


def test_every_policy_sees_the_same_scenarios(small_run):
    _, out = small_run
    with open(out / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by_policy = {}
    for r in rows:
        by_policy.setdefault(r["policy"], []).append(
            (r["seed"], r["speed"], r["sx_min"], r["sx_max"])
        )
    first = by_policy[POLICIES[0]]
    assert all(v == first for v in by_policy.values())
    # and they are exactly the environment's scenarios for those seeds
    seeds = [int(s) for s, *_ in first]
    X = synthetic_scenarios_for_seeds(seeds)
    got = np.array([[float(v), float(lo), float(hi)] for _, v, lo, hi in first])
    assert np.array_equal(X, got)
    assert np.array_equal(np.array(seeds), episode_seeds(3, 50))


def test_oracle_has_zero_regret(small_run):
    result, _ = small_run
    for prof in ("baseline", "comfort", "mobility"):
        s = result.summary["policies"][f"oracle-{prof}"]
        assert s["mean_abs_sx_error"] == 0.0
        assert s["mean_reward"] == s["mean_oracle_reward"]
    # The oracle violates its own limit exactly where the limit cannot be met inside the range.
    from lc_env.profiles import profile_limit
    from planner.oracle import optimal_sx_with_feasibility

    X = synthetic_scenarios_for_seeds(episode_seeds(3, 50))
    for prof in ("baseline", "comfort", "mobility"):
        _, reachable = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], profile_limit(prof))
        own = result.summary["policies"][f"oracle-{prof}"]["own_violation_rate"]
        assert own == np.mean(~reachable)
    rec = result.records["oracle-comfort"]
    assert np.array_equal(rec["sx"], rec["sx_star"])


def test_trivial_policies_take_a_range_end(small_run):
    result, _ = small_run
    longest, shortest = result.records["always-longest"], result.records["always-shortest@baseline"]
    X = synthetic_scenarios_for_seeds(episode_seeds(3, 50))
    assert np.array_equal(longest["sx"], X[:, 2]) and np.array_equal(shortest["sx"], X[:, 1])
    pol = result.summary["policies"]
    assert pol["always-longest"]["profile"] == "comfort"  # its default yardstick
    assert pol["always-shortest@baseline"]["profile"] == "baseline"
    # Doing nothing clever scores below the profile's own optimum.
    assert pol["always-longest"]["mean_reward"] < pol["oracle-comfort"]["mean_reward"]


def test_trivial_policy_with_an_unknown_profile_is_refused():
    from planner.evaluation.policies import make_policy

    with pytest.raises(ValueError, match="profile must be one of"):
        make_policy("always-longest@sporty", 3.5)


def test_external_policy_by_import_path(small_run):
    result, _ = small_run
    rec = result.records["tests.study_helpers:ConstantPolicy@comfort"]
    # action 0 is the middle of the range
    assert (
        result.summary["policies"]["tests.study_helpers:ConstantPolicy@comfort"]["profile"]
        == "comfort"
    )
    assert rec["sx"].shape == (50,)


def test_same_seed_reproduces_summary(small_run, tmp_path):
    result, _ = small_run
    again = run_study(StudyArgs(episodes=50, seed=3, policies=POLICIES, out=str(tmp_path / "b"),
                                progress=False, figures=False))  # fmt: skip
    assert again.summary == result.summary
    other = run_study(StudyArgs(episodes=50, seed=4, policies=POLICIES[:1], out=str(tmp_path / "c"),
                                progress=False, figures=False))  # fmt: skip
    assert (
        other.summary["policies"]["oracle-baseline"]
        != result.summary["policies"]["oracle-baseline"]
    )


def test_highway_run_small(tmp_path):
    res = run_study(StudyArgs(episodes=4, traffic="highway", seed=1, out=str(tmp_path / "h"),
                              policies=("oracle-baseline", "benchmark-3"), progress=False,
                              figures=False))  # fmt: skip
    s = res.summary["policies"]["oracle-baseline"]
    assert s["episodes"] == 4
    # Inside the gap-acceptance range the constant-speed prediction never collides.
    assert s["collision_rate"] == 0.0
    assert np.isfinite(res.records["benchmark-3"]["sx"]).all()


def test_failed_run_keeps_previous_results(tmp_path, monkeypatch):
    import planner.evaluation.study as figures

    out = tmp_path / "keep"
    run_study(StudyArgs(episodes=5, policies=("oracle-baseline",), out=str(out), progress=False,
                        figures=False))  # fmt: skip
    before = (out / "summary.json").read_text()

    def broken(*args, **kwargs):
        raise RuntimeError("disk full while drawing")

    # fail half-way through writing the outputs: nothing of the new run may appear
    monkeypatch.setattr(figures, "plot_monte_carlo", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        run_study(StudyArgs(episodes=7, seed=9, policies=("oracle-baseline",), out=str(out),
                            progress=False))  # fmt: skip
    assert (out / "summary.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep"]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["benchmark", "--episodes", "0"], "episodes must be an integer in [1,"),
        (["benchmark", "--policies", "nonsense"], "nonsense"),
        (["benchmark", "--policies", "os:path@sporty"], "profile must be one of"),
        (["benchmark", "--lane-width", "nan"], "lane_width"),
    ],
)
def test_cli_bad_input_one_line(argv, needle, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not (tmp_path / "x").exists()


def test_cli_runs(capsys, tmp_path):
    assert main(["benchmark", "--episodes", "20", "--policies", "oracle-comfort", "benchmark-2",
                 "--out", str(tmp_path / "cli"), "--no-progress", "--no-figures"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "| benchmark-2 | comfort |" in out and "Paper" in out


@pytest.mark.slow
def test_paper_figures_are_regenerated(tmp_path):
    # Figs. 2 and 3 from the shipped gated planners' own recorded data sources.
    from planner.catalog import SHIPPED

    if not SHIPPED["planner-pcomf"].path.is_dir():
        pytest.skip("the shipped planners are not in this checkout")
    out = tmp_path / "run"
    argv = ["benchmark", "--episodes", "5", "--policies", "oracle-comfort", "--paper-figures"]
    assert main([*argv, "--no-figures", "--no-progress", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"fig2_datasets.png", "fig3_planner-pcomf.png", "fig3_planner-pmobi.png"} <= names
