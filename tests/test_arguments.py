"""Command-line flags generated from typed Args dataclasses."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import pytest

from lc_env.validation import require_int
from planner.arguments import add_arguments, arg, from_namespace, parse


@dataclass(frozen=True)
class Args:
    n: int = arg(3, "how many")
    name: str = arg("a", "a name", choices=("a", "b"))
    widths: tuple[int, ...] = arg((64, 64), "widths")
    out: str | None = arg(None, "where", metavar="PATH")
    progress: bool = arg(True, "hide the bar")
    verbose: bool = arg(False, "say more")
    run: str | None = arg(None, "the run", required=True)

    def __post_init__(self) -> None:
        require_int("n", self.n, minimum=1)


def test_fields_become_flags_with_their_types():
    a = parse(Args, ["--run", "r", "--n", "5", "--widths", "8", "9", "--no-progress", "--verbose"])
    assert a == Args(n=5, widths=(8, 9), progress=False, verbose=True, run="r")
    assert parse(Args, ["--run", "r"]) == Args(run="r")


def test_help_shows_defaults(capsys):
    with pytest.raises(SystemExit):
        parse(Args, ["--help"])
    text = capsys.readouterr().out
    assert "--no-progress" in text and "--widths" in text and "(default: 3)" in text


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--run", "r", "--n", "0"], "n must be an integer >= 1, got 0"),
        (["--run", "r", "--name", "c"], "invalid choice"),
        ([], "the following arguments are required: --run"),
    ],
)
def test_a_bad_value_is_one_line_and_exit_2(argv, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(Args, argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert needle in err[-1]


def test_from_namespace_overrides():
    p = argparse.ArgumentParser()
    add_arguments(p, Args)
    ns = p.parse_args(["--run", "r"])
    assert from_namespace(Args, ns, out="x").out == "x"


def test_a_mutable_default_is_refused():
    with pytest.raises(TypeError, match="tuple"):
        arg([1, 2], "widths")
