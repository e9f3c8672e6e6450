"""Every numeric flag has a range in planner.limits, the CLI refuses each bound ± one step before
any output is written, and a parse error is one line (issue: refused up front)."""

from __future__ import annotations

import argparse
import math

import pytest

from planner.cli import build_parser, main
from planner.limits import FLAG_RANGES, check_flags, dest, ranges_of

# The flags each command needs to get past argparse (their values are never read: the range
# check runs first).
REQUIRED = {
    "personalize": ["--data", "d.csv", "--out", "o"],
    "render": ["--out", "a.gif"],
    "datasets": ["--out", "d"],
    "scenarios": ["--out", "s.csv"],
}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _numeric(action: argparse.Action) -> bool:
    """Whether a flag takes numbers: int or float, or a converter that gives an int for '5'."""
    if action.type in (int, float):
        return True
    return callable(action.type) and isinstance(action.type("5"), int)


WORD_OR_NUMBER = {("train-agent", "--ent-coef")}  # str flags that take a number too


def _numeric_flags() -> set[tuple[str, str]]:
    return WORD_OR_NUMBER | {
        (name, a.option_strings[0])
        for name, sp in _subparsers().items()
        for a in sp._actions
        if a.option_strings and a.type not in (None, str) and _numeric(a)
    }


def _table() -> dict[tuple[str, str], object]:
    return {(c, f): r for r in FLAG_RANGES for c in r.commands for f in r.flags}


def test_every_numeric_flag_of_every_subcommand_has_a_range():
    flags, table = _numeric_flags(), _table()
    assert len(flags) > 60
    assert flags - set(table) == set(), "flags without a range"
    assert set(table) - flags == set(), "ranges of flags that do not exist"
    assert sum(1 for r in FLAG_RANGES for _ in r.commands for _ in r.flags) == len(table)


def test_each_range_matches_its_flags_type_and_destination():
    subs = _subparsers()
    for (command, flag), r in _table().items():
        action = next(a for a in subs[command]._actions if flag in a.option_strings)
        assert action.dest == dest(flag), (command, flag)
        integer = action.type not in (float, str)  # int, or a converter giving ints
        assert r.integer == integer, (command, flag)


def _steps_outside(r) -> list[float]:
    if r.integer:
        return [r.minimum - 1, r.maximum + 1]
    return [math.nextafter(r.minimum, -math.inf), math.nextafter(r.maximum, math.inf)]


def _argv(command: str, flag: str, value: float) -> list[str]:
    action = next(a for a in _subparsers()[command]._actions if flag in a.option_strings)
    if isinstance(action.nargs, int):  # a fixed number of values (--split)
        return [command, *REQUIRED.get(command, []), flag, *[repr(value)] * action.nargs]
    # FLAG=VALUE: argparse would read "-5e-324" after a space as a flag of its own.
    return [command, *REQUIRED.get(command, []), f"{flag}={value!r}"]


CASES = [(c, f, v) for (c, f), r in sorted(_table().items()) for v in _steps_outside(r)]


@pytest.mark.parametrize("command, flag, value", CASES, ids=[f"{c}{f}={v!r}" for c, f, v in CASES])
def test_the_cli_refuses_each_bound_plus_or_minus_one_step(
    command, flag, value, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(_argv(command, flag, value)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"lc-planner {command}: error: {flag} must be")
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a temporary file


@pytest.mark.parametrize("end", ["minimum", "maximum"])
def test_each_bound_itself_passes_the_range_check(end):
    subs = _subparsers()
    for (command, flag), r in _table().items():
        ns = subs[command].parse_args(REQUIRED.get(command, []))
        value = getattr(r, end)
        action = next(a for a in subs[command]._actions if flag in a.option_strings)
        setattr(ns, dest(flag), [value] * action.nargs if isinstance(action.nargs, int) else value)
        check_flags(command, ns)  # no error


def test_a_range_error_names_the_flag_the_value_and_the_range(capsys):
    assert main(["perf", "--repeat", str(2**60)]) == 2
    assert capsys.readouterr().err == (
        f"lc-planner perf: error: --repeat must be an integer in [1, 1,000] runs, got {2**60}\n"
    )
    assert dict(ranges_of("perf"))["--repeat"].maximum == 1_000
    assert main(["render", "--out", "a.gif", "--seed", str(10**400)]) == 2
    assert capsys.readouterr().err.endswith("got an integer of 401 digits\n")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--speed-kmh", "fast"], "argument --speed-kmh: invalid float value: 'fast'"),
        (["plan", "--no-such-flag"], "unrecognized arguments: --no-such-flag"),
        (["plam"], "argument COMMAND: invalid choice: 'plam'"),
        (["personalize", "--out", "o"], "the following arguments are required: --data"),
        ([], "the following arguments are required: COMMAND"),
    ],
)
def test_a_parse_error_is_one_line_and_exit_2(argv, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and err[0].endswith("--help)"), err


def test_help_still_shows_the_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--help"])
    assert exc.value.code == 0
    assert "usage: lc-planner plan" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["plan", "--speed-kmh", "1e308"], "--speed-kmh must be a number in [3.6, 360] km/h"),
        (["plan", "--speed-kmh", "1e300"], "--speed-kmh must be a number in [3.6, 360] km/h"),
        (["plan", "--lane-width", "1e308"], "--lane-width must be a number in [1, 10] m"),
        (["plan", "--model", "planner-pcomf", "--sx-max", "1e308"], "--sx-max must be a number"),
        (["benchmark", "--lane-width", "1e308"], "--lane-width must be a number in [1, 10] m"),
        (["personalize", "--data", "d.csv", "--out", "o", "--baseline-rows", str(10**30)],
         "--baseline-rows must be an integer in [5, 10,000,000] rows"),
        (["train", "--n-comfort", "1"], "--n-comfort must be an integer in [10, 10,000,000]"),
    ],
)  # fmt: skip
def test_the_cases_of_the_issue_are_refused_up_front(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert list(tmp_path.iterdir()) == []
