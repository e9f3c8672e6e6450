"""Griffe extensions for the API reference site (``mkdocs.yml`` loads them by path).

- :class:`SphinxRoles`: the docstrings cross-reference with Sphinx roles (``:mod:`lc_env.actions```,
  ``:func:`~planner.agents.training.train```, ``:class:`Policy```), which mkdocstrings does not
  read; they become autorefs links (``[`train`][planner.agents.training.train]``), each target
  resolved as Sphinx resolves it. A role naming nothing is a warning, so
  ``mkdocs build --strict`` fails on a broken reference.
- :class:`LazyExports`: ``planner``, ``planner.agents``, ``planner.training`` and
  ``planner.personalization`` export their names lazily (``planner._lazy.exports``, PEP 562), so
  their ``__all__`` is computed and griffe cannot read it. This reads the table passed to
  ``exports(__name__, TABLE)`` from the source, and gives the package an alias for each name
  (a subpackage exported by name is its member already) and that ``__all__``, so that the
  package's reference page lists what it exports.
"""

from __future__ import annotations

import ast
import builtins
import functools
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

import griffe

ROLE = re.compile(
    r":(?:py:)?(?:mod|class|func|meth|attr|data|obj|exc|const):`(?P<text>[^`]+)`(?P<call>\(\))?"
)
"""A Sphinx cross-reference role: ``:role:`target```, ``:role:`~target``` (the last name as its
title), ``:role:`title <target>``` or ``:role:`!target``` (no link)."""


OURS = ("lc_env", "planner")
"""The packages the reference documents; a role naming anything else is shown as code."""


def _parse_role(match: re.Match[str]) -> tuple[str, str, bool]:
    """(title, target, whether to link) of a role."""
    text = match["text"].strip()
    explicit = re.fullmatch(r"(?P<title>.+?)\s*<(?P<target>[^<>]+)>", text)
    if explicit:
        return explicit["title"], explicit["target"].strip().lstrip("~"), True
    if text.startswith("!"):
        return text[1:], text[1:], False
    if text.startswith("~"):
        return text[1:].rpartition(".")[2], text[1:], True
    return text, text, True


_BUILTINS = frozenset(dir(builtins)) | sys.stdlib_module_names
"""Names that are neither ours nor nothing: builtins and the standard library's modules."""


@functools.cache
def _bound_names(path: str) -> frozenset[str]:
    """Every name a module's source binds at its top level (``A, B = ...`` included, which
    griffe does not make attributes of)."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).partition(".")[0] for a in node.names)
    return frozenset(names)


def _module_names(module: griffe.Module) -> frozenset[str]:
    path = module.filepath
    return _bound_names(str(path)) if isinstance(path, Path) else frozenset()


def _objects(obj: griffe.Object) -> Iterator[griffe.Object]:
    """``obj`` and everything defined in it (aliases, i.e. imported names, left out)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(cast(griffe.Object, member))


class SphinxRoles(griffe.Extension):
    """Sphinx cross-reference roles in docstrings → autorefs links (see the module).

    A role's target is looked up as Sphinx does: as an absolute path first, then in the scope of
    the documented object (its class, its module, their imports). What it names decides the
    output:

    - an object the reference shows (public, in a module of :data:`OURS` not under ``hidden``):
      a link to it;
    - an object the reference does not show (private, not exported, another package's, a
      builtin or standard module, a name the module binds that griffe does not model): its
      title as code;
    - nothing (a name of ours that does not exist, or a bare name neither the object's scope nor
      its module binds): a link to it, which autorefs reports and ``--strict`` fails on.
    """

    def __init__(self, hidden: list[str] | None = None, packages: list[str] | None = None) -> None:
        super().__init__()
        self.hidden = tuple(hidden or ())
        """Modules left out of the reference (with what they hold)."""
        self.packages = tuple(packages or OURS)
        """The packages documented."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        if pkg.name not in self.packages:
            return
        for obj in _objects(pkg):
            if obj.docstring is not None and ":`" in obj.docstring.value:
                obj.docstring.value = ROLE.sub(
                    lambda m, obj=obj: self._replace(m, obj, loader), obj.docstring.value
                )

    def _replace(
        self, match: re.Match[str], obj: griffe.Object, loader: griffe.GriffeLoader
    ) -> str:
        title, target, link = _parse_role(match)
        title += match["call"] or ""
        if not link:
            return f"`{title}`"
        path = self._resolve(target, obj)
        if path.partition(".")[0] not in self.packages:
            if "." in path or path in _BUILTINS or path in _module_names(obj.module):
                return f"`{title}`"  # another package's, or a name griffe does not model
            return f"[`{title}`][{path}]"  # nothing by that name: autorefs reports it
        found = self._lookup(path, loader)
        if found is None:
            return f"[`{title}`][{path}]"  # nothing by that name: autorefs reports it
        candidates = [found]
        if found.is_alias:  # imported: where it is defined, or where it is re-exported
            try:
                candidates.insert(0, found.final_target)
            except (griffe.AliasResolutionError, griffe.CyclicAliasError):
                pass  # from another package
        for candidate in candidates:
            if candidate.name == "__init__" and candidate.parent is not None:  # in its class
                candidate = candidate.parent
            if candidate.path.partition(".")[0] in self.packages and self._shown(candidate):
                return f"[`{title}`][{candidate.path}]"
        return f"`{title}`"

    def _resolve(self, target: str, obj: griffe.Object) -> str:
        first, dot, rest = target.partition(".")
        if first in self.packages:
            return target
        try:
            return obj.resolve(first) + dot + rest
        except griffe.NameResolutionError:
            return target

    @staticmethod
    def _lookup(path: str, loader: griffe.GriffeLoader) -> griffe.Object | griffe.Alias | None:
        top = path.partition(".")[0]
        collection = loader.modules_collection
        if top not in collection.members:
            try:
                loader.load(top)
            except (ImportError, griffe.LoadingError):
                return None
        try:
            return collection.get_member(path)
        except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None

    def _shown(self, obj: griffe.Object) -> bool:
        if any(obj.path == h or obj.path.startswith(h + ".") for h in self.hidden):
            return False
        node: griffe.Object | None = obj
        while node is not None and node.parent is not None:
            if not node.is_public:
                return False
            node = node.parent
        return True


def _lazy_table(tree: ast.Module) -> dict[str, str] | None:
    """The ``{name: "module" | "module:attribute"}`` a module passes to ``exports(__name__, …)``,
    read statically (string constants assigned at module level are substituted)."""
    strings: dict[str, str] = {}
    dicts: dict[str, ast.expr] = {}
    for stmt in tree.body:
        if not isinstance(stmt, ast.Assign):
            continue
        names = [t for t in stmt.targets if isinstance(t, ast.Name)]
        tuples = [t for t in stmt.targets if isinstance(t, ast.Tuple)]
        if len(names) == 1 and isinstance(stmt.value, ast.Constant):
            if isinstance(stmt.value.value, str):
                strings[names[0].id] = stmt.value.value
        elif len(names) == 1 and isinstance(stmt.value, ast.Dict):
            dicts[names[0].id] = stmt.value
        elif len(tuples) == 1 and isinstance(stmt.value, ast.Tuple):  # _C, _G = "…", "…"
            for target, value in zip(tuples[0].elts, stmt.value.elts):
                if isinstance(target, ast.Name) and isinstance(value, ast.Constant):
                    strings[target.id] = value.value
        call = stmt.value
        if (
            tuples
            and isinstance(call, ast.Call)
            and getattr(call.func, "id", getattr(call.func, "attr", None)) == "exports"
            and len(call.args) == 2
        ):
            table = call.args[1]
            if isinstance(table, ast.Name):
                table = dicts[table.id]
            if not isinstance(table, ast.Dict):
                return None

            def value(node: ast.expr | None) -> str:
                if isinstance(node, ast.Constant) and isinstance(node.value, str):
                    return node.value
                if isinstance(node, ast.Name) and node.id in strings:
                    return strings[node.id]
                raise ValueError(f"not a string constant: {ast.dump(node) if node else None}")

            return {value(k): value(v) for k, v in zip(table.keys, table.values)}
    return None


class LazyExports(griffe.Extension):
    """A lazily exporting package's names as aliases and its ``__all__`` (see the module)."""

    def on_module_members(self, *, node: ast.AST | griffe.ObjectNode, mod: griffe.Module,
                          **kwargs: Any) -> None:  # fmt: skip
        if not isinstance(node, ast.Module):
            return
        table = _lazy_table(node)
        if table is None:
            return
        for name, where in table.items():
            module, _, attribute = where.partition(":")
            if module == f"{mod.path}.{name}" and not attribute:
                continue  # the subpackage itself, which is a member already
            mod.set_member(name, griffe.Alias(name, f"{module}.{attribute or name}", parent=mod))
        mod.exports = sorted(table)
