"""Command-line flags generated from a typed, frozen ``Args`` dataclass (CleanRL's style).

A script declares its arguments once, as dataclass fields with defaults and a help text::

    @dataclass(frozen=True)
    class Args:
        n: int = arg(300, "episodes per cell")
        out: str | None = arg(None, "JSON file to write", metavar="FILE")

:func:`add_arguments` adds one flag per field to an ``argparse`` parser (``--n``, ``--out``; an
underscore becomes a hyphen) and :func:`from_namespace` builds the validated dataclass from the
parsed flags, so the dataclass's own checks speak for the command line too. Types come from the
annotations: ``int``, ``float``, ``str`` (each optionally ``| None``), ``tuple[int, ...]`` /
``tuple[float, ...]`` / ``tuple[str, ...]`` (one or more values), and ``bool`` (a default of
``False`` gives ``--name``, a default of ``True`` gives ``--no-name``).

Why not tyro (CleanRL's own choice): the flags here join ``lc-planner``'s argparse subcommands,
and a bad value must end as one readable line with exit status 2, which argparse gives.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Sequence
from typing import Any, TypeVar

__all__ = ["arg", "add_arguments", "from_namespace", "parse"]

T = TypeVar("T")


def arg(
    default: Any,
    help: str,
    *,
    choices: Sequence[Any] | None = None,
    metavar: str | tuple[str, ...] | None = None,
    flag: str | None = None,
    required: bool = False,
    const: Any = None,
) -> Any:
    """A dataclass field with what its command-line flag needs (help, choices, metavar, a flag
    name other than ``--field-name``, whether the flag must be given, and ``const``: the value
    of the flag given without one, for an optional-valued flag such as ``--ray [ADDRESS]``)."""
    meta = {"help": help, "choices": choices, "metavar": metavar, "flag": flag}
    meta["required"] = required
    meta["const"] = const
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple (immutable) as the default of a sequence field")
    return dataclasses.field(default=default, metadata=meta)


def _strip_optional(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _flag(f: dataclasses.Field, negate: bool = False) -> str:
    name = f.metadata.get("flag") or f.name.replace("_", "-")
    return f"--no-{name}" if negate else f"--{name}"


def add_arguments(parser: argparse.ArgumentParser, cls: type) -> None:
    """Add one flag per field of the dataclass ``cls`` to ``parser`` (see the module notes)."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = _strip_optional(hints[f.name])
        meta = f.metadata
        text = meta.get("help", "")
        if tp is bool:
            action = "store_false" if f.default else "store_true"
            parser.add_argument(_flag(f, bool(f.default)), dest=f.name, action=action, help=text)
            continue
        kw: dict[str, Any] = {"dest": f.name, "default": f.default}
        if typing.get_origin(tp) is tuple:
            kw["type"] = typing.get_args(tp)[0]
            kw["nargs"] = "+"
            kw["default"] = list(f.default) if f.default is not None else None
        else:
            kw["type"] = tp
        if meta.get("choices") is not None:
            kw["choices"] = list(meta["choices"])
        if meta.get("metavar") is not None:
            kw["metavar"] = meta["metavar"]
        if meta.get("const") is not None:  # the flag alone means `const`: --ray, --ray ADDRESS
            kw["nargs"] = "?"
            kw["const"] = meta["const"]
        if meta.get("required"):
            kw["required"] = True
        if f.default is not None and "(default" not in text:
            text = f"{text} (default: %(default)s)" if text else "(default: %(default)s)"
        parser.add_argument(_flag(f), help=text, **kw)


def command_line(prog: str, args: Any, always: Sequence[str] = ()) -> str:
    """The command that rebuilds ``args`` (an ``Args`` dataclass) through its flags: ``prog``
    and every field that differs from its default, plus the fields named in ``always``."""
    parts = [prog]
    for f in dataclasses.fields(args):
        if not f.init:
            continue
        value = getattr(args, f.name)
        if value == f.default and f.name not in always:
            continue
        if isinstance(value, bool):
            if value != f.default:
                parts.append(_flag(f, bool(f.default)))
            continue
        if value is None:
            continue
        values = value if isinstance(value, (tuple, list)) else (value,)
        parts += [_flag(f), *(str(v) for v in values)]
    return " ".join(parts)


def from_namespace(cls: type[T], ns: argparse.Namespace, **overrides: Any) -> T:
    """The dataclass ``cls`` from parsed flags (sequence flags become tuples), validated by its
    own ``__post_init__``; ``overrides`` replace parsed values."""
    values = {}
    for f in dataclasses.fields(cls):
        if f.init and hasattr(ns, f.name):
            v = getattr(ns, f.name)
            values[f.name] = tuple(v) if isinstance(v, list) else v
    values.update(overrides)
    return cls(**values)


def parse(cls: type[T], argv: Sequence[str] | None = None, description: str | None = None) -> T:
    """Parse ``argv`` (default ``sys.argv[1:]``) into ``cls``; a value its checks refuse
    prints one line and exits with status 2, as argparse does for a malformed flag."""
    parser = argparse.ArgumentParser(description=description or (cls.__doc__ or "").split("\n")[0])
    add_arguments(parser, cls)
    ns = parser.parse_args(argv)
    try:
        return from_namespace(cls, ns)
    except ValueError as exc:
        parser.error(str(exc))
        raise  # pragma: no cover - parser.error exits
