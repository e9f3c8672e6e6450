"""The ``lc-planner`` command line.

Each subcommand lives in its own module of this package and exposes ``register(subparsers)``
and ``run(args)``: argument parsing, then one call into the layers below. Heavy imports happen
inside ``run``, so ``--help`` is quick. A user's mistake prints one line and exits with status 2,
before any output is written: a flag argparse cannot parse, a numeric flag outside its range
(:mod:`planner.limits`, checked before the command runs), a ``ValueError`` or a missing file
from the command, a missing extra (:class:`lc_env.extras.MissingExtra`). The usage stays on
``--help``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import typing
from collections.abc import Sequence
from typing import Any

# Order is the order shown by --help.
COMMAND_MODULES = (
    "planner.cli.plan",
    "planner.cli.train",
    "planner.cli.train_agent",
    "planner.cli.sweep",
    "planner.cli.datasets",
    "planner.cli.scenarios",
    "planner.cli.personalize",
    "planner.cli.benchmark",
    "planner.cli.render",
    "planner.cli.perf",
)


_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
)
"""What argparse reads as a negative number, not a flag (its own pattern has no exponent)."""


class CommandError(Exception):
    """A failure to report to the user in one line (exit status 2)."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose parse errors are one line and exit status 2: argparse's own
    prints the whole usage block first. Subcommand parsers are made of the same class.

    Also: no abbreviated flags (``--speed 50`` is not ``--speed-kmh 50``: a user meaning m/s
    would get km/h without a word), and a value such as ``-1e5`` or ``-inf`` after a flag is a
    value, as ``-5`` is (argparse took it for an unknown flag)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="lc-planner",
        description="Personalized lane-change trajectory planning (cubic model + dual-head gated MLP).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # told by the subcommand's parser, whose --help lists its flags
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    from lc_env.extras import MissingExtra
    from planner.io.atomic import claims_released

    try:
        from planner.limits import check_flags

        check_flags(args.command, args)  # every numeric flag in range, before any work
        with claims_released():  # a command holds its output paths until it returns
            return int(args.func(args) or 0)
    except (CommandError, ValueError, MissingExtra) as exc:
        print(f"lc-planner {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a missing input, a full disk, a path the system refuses
        where = f": {exc.filename}" if exc.filename else ""
        print(f"lc-planner {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lc-planner {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
