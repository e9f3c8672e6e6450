"""Finite in, finite out: extreme numbers give a finite answer or a clean ValueError, and never a
numpy warning; arrays that are not real numbers are refused by their dtype (issue: refused up
front)."""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import planner
from lc_env.scoring import score_one
from lc_env.vector import make_vector_env
from planner.catalog import SHIPPED_DRIVEN, SHIPPED_PLANNERS
from planner.cli import main

# ±1e-300 to ±1e308, subnormals, ±0.0, values near and inside the bounds, and huge ints.
EXTREME = st.one_of(
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 2.2e-308, 1e-300, -1e-300, 1e308, -1e308,
                     1.7976931348623157e308, 1.0, 100.0, 10_000.0, 0.01, 3.7, 25.0, 180.0]),
    st.floats(min_value=-1e308, max_value=1e308, allow_nan=False, allow_subnormal=True),
    st.floats(min_value=0.5, max_value=2e4),  # around and inside the bounds
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([10**400, -(10**400), 2**1024, 2**63, 0, 1, 100, 10_000]),
)  # fmt: skip

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@functools.cache
def _planner(name: str):
    return planner.load_pretrained(name)


def _finite_or_refused(call):
    """``call()``'s result (None when refused with a ValueError), with every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return call()
        except ValueError:
            return None


@SETTINGS
@given(name=st.sampled_from(SHIPPED_PLANNERS + SHIPPED_DRIVEN), v=EXTREME, lo=EXTREME, hi=EXTREME)
def test_plan_gives_a_finite_answer_or_a_clean_refusal(name, v, lo, hi):
    sx = _finite_or_refused(lambda: _planner(name).plan(v, lo, hi))
    if sx is not None:
        assert isinstance(sx, float) and math.isfinite(sx) and lo <= sx <= hi


@SETTINGS
@given(
    name=st.sampled_from(SHIPPED_PLANNERS + SHIPPED_DRIVEN),
    rows=st.lists(st.tuples(EXTREME, EXTREME, EXTREME), min_size=1, max_size=5),
)
def test_plan_batch_gives_finite_answers_or_a_clean_refusal(name, rows):
    out = _finite_or_refused(lambda: _planner(name).plan_batch(rows))
    if out is not None:
        assert out.shape == (len(rows),) and np.isfinite(out).all()


@SETTINGS
@given(sx=EXTREME, v=EXTREME, lo=EXTREME, hi=EXTREME, a=EXTREME, sy=EXTREME)
def test_score_one_gives_finite_figures_or_a_clean_refusal(sx, v, lo, hi, a, sy):
    scores = _finite_or_refused(lambda: score_one(sx, v, lo, hi, a, sy))
    if scores is not None:
        for key, value in scores.items():
            if isinstance(value, float):
                assert math.isfinite(value), (key, value)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    model=st.sampled_from(("oracle", "planner-pcomf")),
    values=st.tuples(EXTREME, EXTREME, EXTREME, EXTREME),
)
def test_lc_planner_plan_prints_finite_numbers_or_one_line_and_exit_2(model, values):
    flags = ("--speed-kmh", "--sx-min", "--sx-max", "--lane-width")
    argv = ["plan", "--model", model, *(f"{f}={v!r}" for f, v in zip(flags, values))]
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with (
        warnings.catch_warnings(),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        warnings.simplefilter("error")
        code = main(argv)
    if code == 0:
        text = out.getvalue().lower()
        assert "inf" not in text and "nan" not in text and not err.getvalue(), text
    else:
        assert code == 2 and len(err.getvalue().strip().splitlines()) == 1 and not out.getvalue()


NOT_REAL = [
    np.array([[25.0, 40.0, 180.0]]).astype(bool),
    np.array([["2024-01-01", "2024-01-02", "2024-01-03"]], dtype="datetime64[D]"),
    np.array([[25, 40, 180]], dtype="timedelta64[s]"),
    np.array([["25", "40", "180"]]),
    [["25", "40", "180"]],
    np.array([[25.0, 40.0, 180.0]], dtype=object),
    np.ma.masked_array([[25.0, 40.0, 180.0]], mask=[[False, True, False]]),
    np.array([[25 + 0j, 40, 180]]),
]


@pytest.mark.parametrize("X", NOT_REAL, ids=lambda X: str(getattr(X, "dtype", "list of str")))
def test_plan_batch_refuses_what_is_not_real_numbers_naming_the_dtype(X):
    with pytest.raises(ValueError, match=r"X must (hold real numbers|not have masked)"):
        _planner("planner-pcomf").plan_batch(X)


def test_plan_batch_takes_a_masked_array_without_masked_entries_and_integer_arrays():
    p = _planner("planner-pcomf")
    want = p.plan_batch(np.array([[25.0, 40.0, 180.0]]))
    assert p.plan_batch(np.ma.masked_array([[25.0, 40.0, 180.0]], mask=False)) == want
    assert p.plan_batch(np.array([[25, 40, 180]], dtype=np.int16)) == want


@pytest.mark.parametrize(
    "actions", [np.zeros((2, 1), dtype=bool), np.array([["0.5"], ["0.1"]]),
                np.zeros((2, 1), dtype="timedelta64[s]")],
    ids=["bool", "str", "timedelta64"],
)  # fmt: skip
def test_the_vector_env_refuses_actions_that_are_not_real_numbers(actions):
    env = make_vector_env(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions must hold real numbers"):
        env.step(actions)


def test_huge_ints_are_refused_naming_the_argument():
    p = _planner("planner-pcomf")
    with pytest.raises(ValueError, match=r"speed must be in \[1, 100\] m/s"):
        p.plan(10**400, 40.0, 180.0)
    with pytest.raises(ValueError, match=r"speed must be in \[1, 100\] m/s, got 1000000000.0"):
        p.plan(1e9, 1e155, 1e30)


def _corners():
    """Every corner of the bounds box [V_s, S_x,min, S_x,max] (with S_x,min < S_x,max)."""
    from lc_env.bounds import LENGTH, SPEED

    lengths = (LENGTH.minimum, math.nextafter(LENGTH.minimum, 2.0), LENGTH.maximum)
    return [
        (v, lo, hi)
        for v in (SPEED.minimum, SPEED.maximum)
        for lo in lengths
        for hi in lengths
        if lo < hi
    ]


@pytest.mark.parametrize("name", SHIPPED_PLANNERS + SHIPPED_DRIVEN)
def test_every_corner_of_the_bounds_gives_a_finite_plan_without_a_warning(name):
    p = _planner(name)
    corners = _corners()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        batch = p.plan_batch(corners)
        one = [p.plan(*c) for c in corners]
    assert np.isfinite(batch).all() and np.allclose(batch, one, rtol=1e-9, atol=1e-9)


def test_every_corner_of_the_bounds_gives_finite_scores_without_a_warning():
    from lc_env.bounds import ACCEL_LIMIT, LANE_WIDTH

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for v, lo, hi in _corners():
            for sx in (lo, hi):
                for a in (ACCEL_LIMIT.minimum, ACCEL_LIMIT.maximum):
                    for sy in (LANE_WIDTH.minimum, LANE_WIDTH.maximum):
                        s = score_one(sx, v, lo, hi, a, sy)
                        assert all(math.isfinite(x) for x in s.values() if isinstance(x, float)), (
                            sx,
                            v,
                            lo,
                            hi,
                            a,
                            sy,
                            s,
                        )


# -- what a hostile-user pass found ---------------------------------------------------------

ODD_SCALARS = [
    "25", True, np.True_, np.complex128(25), None, 10**400, np.ma.masked, float("inf"),
    np.longdouble("1e4000"),  # (x86-64: 80-bit; beyond float64 it must not warn)
    np.datetime64(25, "s"), np.timedelta64(25, "s"),
]  # fmt: skip


@pytest.mark.parametrize("name", [*SHIPPED_PLANNERS, "sb3-comfort"])
def test_plan_refuses_what_is_not_one_real_number_by_name_without_a_warning(name):
    p = _planner(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for odd in ODD_SCALARS:
            with pytest.raises(ValueError, match="speed"):
                p.plan(odd, 50.0, 200.0)
        with pytest.raises(ValueError, match="speed must be a single number"):
            p.plan(np.array([25.0]), 50.0, 200.0)
        assert type(p.plan(np.float16(25), 50, 200)) is float
        assert p.plan_batch(np.empty((0, 3))).shape == (0,)


@pytest.mark.parametrize(
    "X",
    [[[True, 50, 200]], [np.ma.masked_array([25.0, 50, 200], mask=[1, 0, 0])],
     [[np.ma.masked, 50, 200]], [["25", 50, 200]]],
    ids=["bool in a list", "masked row in a list", "masked value in a list", "str in a list"],
)  # fmt: skip
def test_plan_batch_refuses_odd_elements_inside_lists(X):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="X must"):
            _planner("planner-pcomf").plan_batch(X)


def test_the_oracle_search_checks_the_bounds_on_its_scalar_path_too():
    from planner.oracle import exhaustive_search

    for args, needle in (
        ((1000.0, 5.0, 10.0, 1.0, 3.5), r"speed must be in \[1, 100\] m/s"),
        ((20.0, 5.0, 20000.0, 1.0, 3.5), r"sx_max must be in \[1, 10000\] m"),
        ((20.0, 5.0, 20.0, 1e6, 3.5), r"a_lim must be in \[0.01, 100\]"),
        ((20.0, 5.0, 20.0, 1.0, 50.0), r"sy must be in \[1, 10\] m"),
        ((np.True_, 5.0, 20.0, 1.0, 3.5), "speed must hold real numbers"),
        ((np.str_("25"), 5.0, 20.0, 1.0, 3.5), "speed must hold real numbers"),
        ((10**400, 5.0, 20.0, 1.0, 3.5), "speed must hold real numbers"),
    ):
        with pytest.raises(ValueError, match=needle):
            exhaustive_search(*args)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="resolution"):
            exhaustive_search(np.array([20.0]), 5.0, 20.0, 1.0, 3.5, resolution=1e300)


def test_optimal_sx_one_and_score_one_check_what_they_are_given():
    from lc_env.optimum import optimal_sx_one

    with pytest.raises(ValueError, match=r"speed must be in \[1, 100\]"):
        optimal_sx_one(1000.0, 50.0, 200.0, 1.0)
    with pytest.raises(ValueError, match="a_lim"):
        optimal_sx_one(25.0, 50.0, 200.0, 0.0)
    with pytest.raises(ValueError, match="collision must be a bool"):
        score_one(100.0, 25.0, 50.0, 200.0, 1.0, collision="no")
    with pytest.raises(ValueError, match="speed must be a single number"):
        score_one(100.0, [25.0], 50.0, 200.0, 1.0)
    assert score_one(100.0, 25.0, 50.0, 200.0, 1.0, family="quintic")["duration"] == 4.0


@pytest.mark.parametrize("profile", [1e300, 1e-9, 1000.0])
def test_a_custom_limit_outside_its_bound_is_refused_when_the_env_is_made(profile):
    import gymnasium as gym

    import lc_env  # noqa: F401  (registers LaneChange-v0)

    with pytest.raises(ValueError, match=r"profile must be .* or a limit in \[0.01, 100\]"):
        make_vector_env(2, profile=profile)
    with pytest.raises(ValueError, match=r"profile must be .* or a limit in \[0.01, 100\]"):
        gym.make("LaneChange-v0", profile=profile)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--speed", "50"], "lc-planner plan: error: unrecognized arguments: --speed 50"),
        (["plan", "--speed-kmh", "50", "--speed-kmh", "60"], "--speed-kmh given twice"),
        (["personalize", "--data", "a.csv", "--data", "b.csv", "--out", "o"], "--data given twice"),
    ],
)
def test_abbreviated_and_repeated_flags_are_refused(argv, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_a_negative_value_with_an_exponent_is_a_value_not_a_flag(capsys):
    assert main(["plan", "--sx-min", "-1e5"]) == 2
    assert "--sx-min must be a number in [1, 10000] m, got -100000.0" in capsys.readouterr().err


@pytest.mark.parametrize(
    "changes, needle",
    [({"algo": "sac", "ent_coef": "auto_0"}, "needs a value in"),
     ({"algo": "sac", "ent_coef": "auto_1_0"}, "ent_coef must be 'auto'"),
     ({"algo": "ppo", "batch_size": 1, "n_steps": 8}, "PPO needs batch_size >= 2")],
)  # fmt: skip
def test_agent_settings_sb3_would_assert_on_are_refused_first(changes, needle):
    from planner.agents.config import Args

    with pytest.raises(ValueError, match=needle):
        Args(**changes)


def test_a_huge_baseline_multiple_is_capped_not_an_overflow():
    from planner.personalization.options import baseline_row_count

    assert baseline_row_count("1e308x", 10, 500) == 500 and baseline_row_count("2x", 10, 500) == 20
