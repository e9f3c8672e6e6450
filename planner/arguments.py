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
``tuple[float, ...]`` / ``tuple[str, ...]`` (one or more values), a fixed-length tuple such as
``tuple[float, float, float]`` (exactly that many values), and ``bool`` (a default of ``False``
gives ``--name``, a default of ``True`` gives ``--no-name``, whose help is "do not" and the
field's help, which says what the field does when True). :func:`arg` says the rest: a
converter for any other type (``type=``), the help section a flag is listed in (``group=``), and
whether its help text ends with the default (``show_default=``). Every ``lc-planner`` subcommand
and every research script declares its flags this way.

Why not tyro (CleanRL's own choice): the flags here join ``lc-planner``'s argparse subcommands,
and a bad value must end as one readable line with exit status 2, which argparse gives.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = ["arg", "add_arguments", "from_namespace", "parse", "command_line"]

T = TypeVar("T", bound="DataclassInstance")


def arg(
    default: Any,
    help: str,
    *,
    choices: Sequence[Any] | None = None,
    metavar: str | tuple[str, ...] | None = None,
    flag: str | None = None,
    required: bool = False,
    const: Any = None,
    type: Callable[[str], Any] | None = None,
    group: str | None = None,
    show_default: bool = True,
) -> Any:
    """A dataclass field with what its command-line flag needs.

    Args:
        default: the field's default, and the flag's; a sequence default must be a tuple.
        help: the help text ("" for none); ``(default: ...)`` is appended unless it already
            says ``(default`` or ``show_default`` is False.
        choices: the values the flag accepts.
        metavar: the value's name in the help (a tuple: one name per value of a fixed-length
            tuple field).
        flag: a flag name other than ``--field-name`` (without the leading ``--``).
        required: the flag must be given.
        const: the value of the flag given without one, for an optional-valued flag such as
            ``--ray [ADDRESS]``.
        type: converts the text of one value, for a field whose annotation is not one of the
            types :func:`add_arguments` reads (``int | str``, say).
        group: the title of the help section the flag is listed in (None: the options).
        show_default: append ``(default: ...)`` to the help text.
    """
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple (immutable) as the default of a sequence field")
    meta: dict[str, Any] = {"help": help, "choices": choices, "metavar": metavar, "flag": flag}
    meta.update(required=required, const=const, type=type, group=group)
    meta["show_default"] = show_default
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


def _value_options(f: dataclasses.Field, tp: Any) -> dict[str, Any]:
    """``type``, ``nargs`` and ``default`` of the flag of the non-bool field ``f`` (type ``tp``)."""
    default: Any = f.default
    kw: dict[str, Any] = {"type": tp, "default": default}
    if typing.get_origin(tp) is tuple:
        items = typing.get_args(tp)
        kw["type"] = items[0]
        kw["nargs"] = "+" if len(items) == 2 and items[1] is Ellipsis else len(items)
        kw["default"] = list(default) if default is not None else None
    if f.metadata.get("type") is not None:
        kw["type"] = f.metadata["type"]
    return kw


def _add_flag(target: argparse._ActionsContainer, f: dataclasses.Field, tp: Any) -> None:
    """Add the flag of field ``f`` (annotation ``tp``, ``| None`` removed) to ``target``."""
    meta = f.metadata
    text = meta.get("help", "")
    if tp is bool:
        # The help says what the field holds when True; a True default gives --no-NAME, whose
        # help then says what typing it does.
        negate = bool(f.default)
        action = "store_false" if negate else "store_true"
        shown = f"do not {text}" if negate and text else text
        target.add_argument(_flag(f, negate), dest=f.name, action=action, help=shown)
        return
    kw = {"dest": f.name, **_value_options(f, tp)}
    for key in ("choices", "metavar"):
        if meta.get(key) is not None:
            kw[key] = list(meta[key]) if key == "choices" else meta[key]
    if meta.get("const") is not None:  # the flag alone means `const`: --ray, --ray ADDRESS
        kw["nargs"] = "?"
        kw["const"] = meta["const"]
    if meta.get("required"):
        kw["required"] = True
    shown = meta.get("show_default", True) and f.default is not None
    if shown and "(default" not in text:
        text = f"{text} (default: %(default)s)" if text else "(default: %(default)s)"
    target.add_argument(_flag(f), help=text, action=_StoreOnce, **kw)


class _StoreOnce(argparse._StoreAction):
    """argparse's ``store``, refusing a flag given twice: argparse keeps the last value, so
    ``--data a.csv --data b.csv`` would read b.csv alone without a word."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        seen = namespace.__dict__.setdefault("_flags_given", set())
        if self.dest in seen:
            parser.error(f"{option_string} given twice; give it once (with all its values)")
        seen.add(self.dest)
        super().__call__(parser, namespace, values, option_string)


def add_arguments(parser: argparse.ArgumentParser, cls: type) -> None:
    """Add one flag per field of the dataclass ``cls`` to ``parser``, in field order (see the
    module notes); the fields of one ``group`` are listed under its title, in the order of
    the group's first field."""
    hints = typing.get_type_hints(cls)
    groups: dict[str, argparse._ArgumentGroup] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        title = f.metadata.get("group")
        if title is not None and title not in groups:
            groups[title] = parser.add_argument_group(title)
        _add_flag(parser if title is None else groups[title], f, _strip_optional(hints[f.name]))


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
