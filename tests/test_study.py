import csv
import json
import os
import time

import numpy as np
import pytest

from lc_env.scenarios.synthetic import synthetic_scenarios_for_seeds
from planner.cli import main
from planner.evaluation.config import StudyArgs
from planner.evaluation.executors import ShardError
from planner.evaluation.study import CSV_COLUMNS, episode_seeds, read_episodes, run_study
from tests.study_helpers import child_pids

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
        (
            ["benchmark", "--lane-width", "nan"],
            "--lane-width must be a number in [1, 10] m, got nan",
        ),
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


# --- Which policies a study may leave out: decided by the error's type and the catalog's kind.


@pytest.fixture
def loader(monkeypatch):
    """``loader(name, exc)``: loading the shipped ``name`` raises ``exc`` for the test."""
    from planner import catalog

    names = []

    def install(name, exc):
        def fail(_name):
            raise exc

        catalog.register_pretrained(name, fail, replace=True)
        names.append(name)

    yield install
    for name in names:
        catalog.unregister_pretrained(name)


def _tiny(tmp_path, *policies):
    return StudyArgs(episodes=5, policies=policies, out=str(tmp_path / "s"), progress=False,
                     figures=False)  # fmt: skip


def test_a_missing_agent_is_skipped_because_of_its_type(tmp_path, monkeypatch, loader):
    from planner import catalog
    from planner.catalog import ModelNotInstalled

    monkeypatch.setattr(catalog, "PRETRAINED_DIR", tmp_path / "none")  # nothing installed
    res = run_study(_tiny(tmp_path, "oracle-comfort", "sb3-comfort"))
    assert list(res.summary["policies"]) == ["oracle-comfort"]
    assert "is not installed" in res.skipped["sb3-comfort"]
    # The type decides, whatever the message says; a missing library (an extra) is skipped too.
    loader("sb3-mobility", ModelNotInstalled("gone"))
    loader("sb3-baseline", ModuleNotFoundError("no stable_baselines3", name="stable_baselines3"))
    res = run_study(_tiny(tmp_path, "oracle-comfort", "sb3-mobility", "sb3-baseline"))
    assert res.skipped == {"sb3-mobility": "gone", "sb3-baseline": "no stable_baselines3"}
    assert json.loads((tmp_path / "s" / "run.json").read_text())["skipped_policies"] == res.skipped


def test_only_the_catalogs_agents_are_optional(tmp_path, monkeypatch):
    from planner import catalog

    monkeypatch.setattr(catalog, "PRETRAINED_DIR", tmp_path / "none")
    # A missing planner is an error: the study is about it.
    with pytest.raises(ValueError, match=r"^--policies: benchmark-1: .*is not installed"):
        run_study(_tiny(tmp_path, "oracle-comfort", "benchmark-1"))
    # A name that merely looks like an agent's is no shipped agent: an unknown name.
    with pytest.raises(ValueError, match="'sb3-sporty' is not a policy name"):
        run_study(_tiny(tmp_path, "oracle-comfort", "sb3-sporty"))
    assert not (tmp_path / "s").exists()


def test_a_message_saying_not_installed_is_not_misclassified(tmp_path, loader):
    from planner.evaluation.policies import make_policy

    loader("sb3-comfort", ValueError("the agent's weights are not installed right: bad shape"))
    with pytest.raises(ValueError, match="not installed right") as err:
        make_policy("sb3-comfort", 3.5)
    assert not isinstance(err.value, LookupError)  # a broken agent, not an absent one
    with pytest.raises(ValueError, match="not installed right"):
        run_study(_tiny(tmp_path, "oracle-comfort", "sb3-comfort"))  # not skipped
    assert not (tmp_path / "s").exists()


def test_the_negated_flags_help_says_what_typing_them_does(capsys):
    # A True-default bool field says what it does when True; its flag is --no-NAME, whose help
    # says what typing it does.
    assert StudyArgs.__dataclass_fields__["figures"].metadata["help"].startswith("write")
    with pytest.raises(SystemExit):
        main(["benchmark", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--no-figures do not write the Fig. 4 and 5 analogues" in text
    assert "--no-progress do not show progress bars" in text
    assert "--paper-figures also regenerate" in text


# --- Reading the records back: numpy's parser, a chunk at a time; every episodes.csv so far.


def _rewrite(src, dst, edit):
    """``src`` (a CSV) edited by ``edit(header, body) -> (header, body)`` into ``dst``."""
    with open(src, newline="") as fh:
        header, *body = list(csv.reader(fh))
    header, body = edit(header, body)
    with open(dst, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([header, *body])


def _same_records(got, want, except_columns=()):
    assert list(got) == list(want)
    for name, cols in want.items():
        for c, values in cols.items():
            if c not in except_columns:
                assert got[name][c].dtype == values.dtype, (name, c)
                np.testing.assert_array_equal(got[name][c], values, err_msg=f"{name} {c}")


def test_an_episodes_csv_from_before_family_and_planned_still_reads(small_run, tmp_path):
    _, out = small_run
    new = read_episodes(out / "episodes.csv")
    _rewrite(out / "episodes.csv", tmp_path / "old.csv",
             lambda header, body: (header[:-2], [row[:-2] for row in body]))  # fmt: skip
    with open(tmp_path / "old.csv") as fh:
        assert fh.readline().strip().split(",") == list(CSV_COLUMNS[:-2])
    old = read_episodes(tmp_path / "old.csv")
    _same_records(old, new, except_columns=("family",))
    for cols in old.values():
        assert list(cols) == list(CSV_COLUMNS)
        assert cols["family"].dtype == np.dtype("<U1") and (cols["family"] == "").all()
        assert cols["planned"].dtype == bool and cols["planned"].all()


def test_records_are_read_in_chunks_whatever_the_row_order_and_policy_name(
    small_run, tmp_path, monkeypatch
):
    from planner.evaluation import records

    _, out = small_run
    whole = read_episodes(out / "episodes.csv")
    name = "x" * 150 + ',"a quoted name"'  # longer than the parser's first width, CSV-quoted

    def edit(header, body):
        at = header.index("policy")
        for row in body:
            row[at] = name if row[at] == "oracle-comfort" else row[at]
        return header, sorted(body, key=lambda row: int(row[0]))  # episodes interleaved

    _rewrite(out / "episodes.csv", tmp_path / "mixed.csv", edit)
    monkeypatch.setattr(records, "READ_CHUNK_ROWS", 7)  # policies split across many chunks
    got = read_episodes(tmp_path / "mixed.csv")
    want = {name if k == "oracle-comfort" else k: v for k, v in whole.items()}
    _same_records(got, want, except_columns=("policy",))
    assert got[name]["policy"].dtype == np.dtype(f"<U{len(name)}")
    assert (got[name]["policy"] == name).all()


def test_a_file_that_is_no_episode_record_says_where(small_run, tmp_path):
    _, out = small_run
    with open(out / "episodes.csv") as fh:
        header, first = fh.readline(), fh.readline()
    bad = tmp_path / "bad.csv"
    bad.write_text(header + first + "1,2,3\n")
    with pytest.raises(ValueError, match=r"bad.csv: a row in lines 2–3 is not an episode record"):
        read_episodes(bad)
    for text in ("", "a,b,c\n1,2,3\n"):
        bad.write_text(text)
        with pytest.raises(ValueError, match="not a study's episodes.csv"):
            read_episodes(bad)


# --- The worker processes: a failed shard ends the study at once, its other workers stopped.


class FailsFirstThenHangs:
    """In the first process to plan, fails at once; in any other, hangs for two minutes."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        try:
            os.close(os.open(os.environ["LC_TEST_FLAG"], os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            time.sleep(120)
            return np.zeros((len(observation), 1), dtype=np.float32), state
        raise RuntimeError("the first shard fails")


@pytest.mark.slow
def test_a_failed_shard_stops_the_other_workers_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("LC_TEST_FLAG", str(tmp_path / "flag"))
    before = set(child_pids(os.getpid(), "spawn_main"))
    t0 = time.monotonic()
    with pytest.raises(ShardError, match=r"failed: RuntimeError: the first shard fails"):
        run_study(StudyArgs(episodes=20, shard_episodes=5, workers=2, out=str(tmp_path / "s"),
                            policies=("tests.test_study:FailsFirstThenHangs",), progress=False,
                            figures=False))  # fmt: skip
    assert time.monotonic() - t0 < 60  # the hanging shard was not waited for
    deadline = time.monotonic() + 10
    while set(child_pids(os.getpid(), "spawn_main")) - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert set(child_pids(os.getpid(), "spawn_main")) - before == set()
    assert not (tmp_path / "s").exists()
