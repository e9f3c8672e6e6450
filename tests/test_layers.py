"""The import contract: layers import downward only (docs/architecture.md).

    lc_env  ←  planner  ←  benchmarks/ (scripts, not installed)

and inside ``planner`` the plan-time code (what ``import planner`` + ``load_pretrained`` +
``plan`` run) needs numpy alone. Every ``import`` statement is read from the source, those
inside functions included, so a lazy import cannot hide a broken rule.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

HEAVY = ("torch", "sklearn", "stable_baselines3", "matplotlib", "rl_zoo3", "tensorboard")
"""Third-party packages plan-time code must not import."""

PLAN_TIME = (
    "planner",
    "planner._lazy",
    "planner._deprecated",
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


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, wherever it stands."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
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
