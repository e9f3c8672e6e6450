"""The import contract: layers import downward only (docs/architecture.md).

    lc_env  ←  planner  ←  benchmarks/ (scripts, not installed)

and inside ``planner`` the plan-time code (what ``import planner`` + ``load_pretrained`` +
``plan`` run) needs numpy alone. Every ``import`` statement is read from the source, those
inside functions included, so a lazy import cannot hide a broken rule.
"""

from __future__ import annotations

import ast
import functools
import re
import subprocess
import sys
from pathlib import Path

import pytest

from lc_env.extras import DISTRIBUTIONS, EXTRAS

ROOT = Path(__file__).resolve().parents[1]

HEAVY = ("torch", "sklearn", "stable_baselines3", "matplotlib", "rl_zoo3", "tensorboard")
"""Third-party packages plan-time code must not import."""

PLAN_TIME = (
    "planner",
    "planner._lazy",
    "planner.catalog",
    "planner.columns",
    "planner.io",
    "planner.inference",
    "planner.oracle",
)
"""Modules (and packages, with everything in them) that planning runs."""

UPPER_PLANNER = (
    "planner.training",
    "planner.agents",
    "planner.personalization",
    "planner.evaluation",
    "planner.perf",
    "planner.cli",
)


def _modules() -> dict[str, Path]:
    out = {}
    for package in ("lc_env", "planner"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


@functools.cache
def _tree(path: Path) -> ast.Module:
    """The parsed file, parsed once for all the rules."""
    return ast.parse(path.read_text(encoding="utf-8"))


@functools.cache
def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, wherever it stands."""
    found = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
            # "from planner import training" imports planner.training.
            found += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
    return found


def _within(name: str, prefixes: tuple[str, ...] | str) -> bool:
    prefixes = (prefixes,) if isinstance(prefixes, str) else prefixes
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _is_plan_time(module: str) -> bool:
    return any(module == p or (p != "planner" and module.startswith(p + ".")) for p in PLAN_TIME)


def _violations(rule) -> list[str]:
    bad = []
    for module, path in MODULES.items():
        for line, imported in _imports(path):
            why = rule(module, imported)
            if why:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {imported}: {why}")
    return bad


def test_the_module_list_is_complete():
    assert "planner.inference.planners" in MODULES and "lc_env.env" in MODULES
    assert all(_is_plan_time(m) for m in ("planner", "planner.io.atomic", "planner.catalog"))
    assert not _is_plan_time("planner.training.stages")


def test_lc_env_never_imports_planner():
    def rule(module, imported):
        if _within(module, "lc_env") and _within(imported, "planner"):
            return "lc_env is the bottom layer"

    assert _violations(rule) == []


def test_nothing_installed_imports_benchmarks():
    assert _violations(lambda m, i: "benchmarks/ is not installed" * _within(i, "benchmarks")) == []


def test_plan_time_code_imports_no_heavy_package_and_no_upper_layer():
    def rule(module, imported):
        if not _is_plan_time(module):
            return None
        if _within(imported, HEAVY):
            return "plan time is numpy only"
        if _within(imported, UPPER_PLANNER):
            return "plan-time code must not depend on an upper layer"
        if _within(imported, "planner") and not _is_plan_time(imported):
            if imported not in MODULES:  # a name imported from a plan-time module
                return None
            return f"{imported} is not plan-time code"

    assert _violations(rule) == []


def test_no_layer_imports_the_command_line():
    def rule(module, imported):
        if _within(imported, "planner.cli") and not _within(module, "planner.cli"):
            return "the CLI is the top of the house"

    assert _violations(rule) == []


def test_training_and_inference_know_nothing_of_agents_study_or_personalization():
    lower = ("planner.inference", "planner.io", "planner.training", "planner.catalog")
    upper = ("planner.agents", "planner.evaluation", "planner.personalization", "planner.perf")

    def rule(module, imported):
        if _within(module, lower) and _within(imported, upper):
            return "a lower layer importing an upper one"

    assert _violations(rule) == []


def test_the_rule_detects_a_violation(tmp_path):
    # The checker itself can fail: an in-function torch import in plan-time code is caught.
    source = tmp_path / "m.py"
    source.write_text("def f():\n    import torch\n    from planner.training import x\n")
    found = [name for _, name in _imports(source)]
    assert "torch" in found and "planner.training" in found


def test_benchmarks_is_not_importable_outside_the_repository(tmp_path):
    # Outside the repository root nothing named benchmarks is importable: it is not installed.
    res = subprocess.run(
        [sys.executable, "-c", "import benchmarks"], cwd=tmp_path, capture_output=True, text=True
    )
    assert res.returncode != 0 and "No module named 'benchmarks'" in res.stderr


def test_building_the_command_line_imports_no_heavy_package():
    # lc-planner --help stays quick: each command imports its layer only when it runs.
    code = (
        "import sys; from planner.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('torch', 'sklearn', 'stable_baselines3', 'matplotlib') "
        "if m in sys.modules))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


# ----------------------------------------------------------- what the install brings
# pyproject.toml's dependencies are what the base install imports, each optional import sits
# behind `with requires(EXTRA, ...)` (lc_env.extras), and the extras bring what that says.

BASE_ENTRIES = (
    *PLAN_TIME,
    "planner.datasets",
    "planner.oracle",
    "lc_env",
    "lc_env.env",
    "lc_env.vector",
    "lc_env.scenarios.synthetic",
)
"""What the base install runs: planning, the top-level ``planner`` names but personalization
(which trains), the paper's datasets, and ``LaneChange-v0`` (on synthetic traffic)."""


def _project() -> dict:
    tomllib = pytest.importorskip("tomllib")
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def _distributions(requirements: list[str], extras: dict[str, list[str]]) -> set[str]:
    """Distribution names of ``requirements``, the package's own extras resolved."""
    out = set()
    for req in requirements:
        m = re.match(r"\s*([A-Za-z0-9._-]+)\s*(?:\[([^\]]*)\])?", req)
        name = m[1].lower().replace("_", "-")
        if name == "lc-planner":
            for extra in m[2].split(","):
                out |= _distributions(extras[extra.strip()], extras)
        else:
            out.add(name)
    return out


def _distribution(module: str) -> str:
    return DISTRIBUTIONS.get(module, module).lower().replace("_", "-")


def _guards(tree: ast.AST) -> list[tuple[str, int, int]]:
    """(extra, first line, last line) of each ``with requires(EXTRA, ...)`` block."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.With):
            for item in node.items:
                call = item.context_expr
                if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "requires":
                    found.append((call.args[0].value, node.lineno, node.end_lineno))
    return found


def _guarded_imports(path: Path) -> tuple[list[tuple[int, str, str | None, bool]], set[str]]:
    """((line, module, the extra of its requires block or None, at module level) of every
    import, the extras the file guards)."""
    tree = _tree(path)
    guards = _guards(tree)
    top = {  # statements at module level, those of a module-level with block included
        id(node)
        for stmt in tree.body
        for node in (stmt.body if isinstance(stmt, ast.With) else [stmt])
    }
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        else:
            continue
        extra = next((e for e, a, b in guards if a <= node.lineno <= b), None)
        out += [(node.lineno, name, extra, id(node) in top) for name in names]
    return out, {e for e, _, _ in guards}


def _third_party(name: str) -> str | None:
    root = name.partition(".")[0]
    if root in sys.stdlib_module_names or root in ("__future__", "lc_env", "planner"):
        return None
    return root


def test_the_base_dependencies_are_what_the_base_install_imports():
    # Follow first-party imports from the base entries (not into requires blocks); the
    # third-party modules met on the way, outside requires blocks, are the base dependencies.
    seen, todo, imported = set(), list(BASE_ENTRIES), {}
    while todo:
        module = todo.pop()
        if module in seen or module not in MODULES:
            continue
        seen.add(module)
        found, guarded = _guarded_imports(MODULES[module])
        for line, name, extra, _ in found:
            root = _third_party(name)
            if extra is not None:
                continue
            if root is None:
                parts = name.split(".")
                todo += [".".join(parts[:i]) for i in range(1, len(parts) + 1)]
            elif not any(root in EXTRAS[e] for e in guarded):  # behind the file's own guard
                imported.setdefault(_distribution(root), f"{module}:{line}")
    base = _distributions(_project()["dependencies"], {})
    assert "planner.inference" in seen and "lc_env.env" in seen
    assert set(imported) == base, {"imported": imported, "declared": sorted(base)}


def test_each_extra_brings_what_lc_env_extras_says():
    extras = _project()["optional-dependencies"]
    for extra, modules in EXTRAS.items():
        declared = _distributions(extras[extra], extras)
        assert declared == {_distribution(m) for m in modules}, extra
    # all: every extra lc_env.extras knows; the base declares none of them.
    assert _distributions(extras["all"], extras) == {
        _distribution(m) for modules in EXTRAS.values() for m in modules
    }
    assert not _distributions(_project()["dependencies"], {}) & _distributions(
        extras["all"], extras
    )


def test_every_optional_import_is_behind_a_requires_guard():
    # An optional module is imported inside `with requires(EXTRA, ...)`, EXTRA bringing it, or
    # inside a function whose file guards that extra elsewhere (rendering: in the renderer's
    # __init__) or imports at module level a module that does (agents.artifact: the policy).
    optional = {m for modules in EXTRAS.values() for m in modules}
    files = {module: _guarded_imports(path) for module, path in MODULES.items()}
    bad = []
    for module, (found, guarded) in files.items():
        where = MODULES[module].relative_to(ROOT).as_posix()
        for _, name, extra, top in found:
            if top and extra is None and name in MODULES:
                guarded = guarded | files[name][1]  # imported before any function runs
        for line, name, extra, top in found:
            root = _third_party(name)
            if root not in optional:
                continue
            if extra is not None:
                ok = root in EXTRAS[extra]
            else:
                ok = not top and any(root in EXTRAS[e] for e in guarded)
            if not ok:
                bad.append(f"{where}:{line} imports {name} outside a requires block for it")
    assert bad == []


def _first_party_graph() -> dict[str, set[str]]:
    """Module → the first-party modules it imports anywhere in its file (functions included)."""

    def resolve(name: str) -> str | None:
        parts = name.split(".")
        while parts and ".".join(parts) not in MODULES:
            parts.pop()
        return ".".join(parts) or None

    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for module, path in MODULES.items():
        for _, name in _imports(path):
            target = resolve(name)
            if target is not None and target != module:
                graph[module].add(target)
    return graph


def test_no_module_imports_itself_through_others():
    # An import circle, even one held open by an import inside a function, means two modules
    # share a piece that belongs below both.
    graph = _first_party_graph()
    circles = []
    for start in graph:
        stack, seen = [(start, (start,))], set()
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    circles.append(" -> ".join((*path, start)))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, (*path, nxt)))
    assert circles == []


FUNCTION_LINES_MAX = 100
"""Longest function (decorators excluded, docstring included) any installed module may hold."""


def test_no_function_is_longer_than_the_limit():
    # A function that long holds several steps that want names of their own; the limit keeps
    # each rule in a piece one can read whole.
    long = [
        f"{path.relative_to(ROOT)}:{node.lineno} {node.name} has {length} lines"
        for path in MODULES.values()
        for node in ast.walk(_tree(path))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and (length := node.end_lineno - node.lineno + 1) > FUNCTION_LINES_MAX
    ]
    assert long == []
