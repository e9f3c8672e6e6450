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
import sys
import typing
from collections.abc import Sequence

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


class CommandError(Exception):
    """A failure to report to the user in one line (exit status 2)."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose parse errors are one line and exit status 2: argparse's own
    prints the whole usage block first. Subcommand parsers are made of the same class."""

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
    args = parser.parse_args(argv)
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
