"""The API reference site builds strictly, and shows every public module and exported name.

``mkdocs build --strict`` (``mkdocs.yml``, docs/api.md) fails on any warning: a reference page
naming a module that does not exist, a docstring cross-reference naming nothing, a docstring
section that does not parse, a page missing from the navigation, a link to a missing heading.
The built site's inventory (``objects.inv``) then lists what the reference shows: every public
module of ``lc_env`` and ``planner`` (the command line aside) and every name of their
``__all__`` must be in it.
"""

from __future__ import annotations

import ast
import importlib
import os
import re
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_mkdocs"))

import griffe_ext  # noqa: E402

PACKAGES = ("lc_env", "planner")
NOT_IN_THE_REFERENCE = ("planner.cli",)
"""Modules the reference leaves out: the command line (``lc-planner COMMAND --help``)."""


def _public_modules() -> dict[str, Path]:
    """Module name → file of every module of the packages with no private part in its name."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            name = ".".join(parts)
            if any(p.startswith("_") for p in parts):
                continue
            if any(name == m or name.startswith(m + ".") for m in NOT_IN_THE_REFERENCE):
                continue
            out[name] = path
    return out


def _all(path: Path) -> list[str] | None:
    """A module's ``__all__``, read from its source (a list literal, or a lazy package's table)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in stmt.targets
        ):
            return list(ast.literal_eval(stmt.value))
    table = griffe_ext._lazy_table(tree)
    return sorted(table) if table is not None else None


def _inventory(path: Path) -> set[str]:
    """The object names of a Sphinx inventory (``objects.inv``, version 2)."""
    data = path.read_bytes()
    header_end = 0
    for _ in range(4):  # four text lines, then the zlib stream
        header_end = data.index(b"\n", header_end) + 1
    assert data.startswith(b"# Sphinx inventory version 2")
    lines = zlib.decompress(data[header_end:]).decode("utf-8").splitlines()
    return {line.split(" ", 1)[0] for line in lines if line.split(" ")[1].startswith("py:")}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # the theme's notice about its successor
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet"]
    cmd += ["--config-file", str(ROOT / "mkdocs.yml"), "--site-dir", str(out)]
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    assert res.returncode == 0, (
        f"mkdocs build --strict failed:\n{res.stdout[-4000:]}\n{res.stderr[-8000:]}"
    )
    return out


@pytest.mark.slow
def test_the_site_builds_strictly(site):
    assert (site / "index.html").is_file()  # the README, as the home page
    assert (site / "reference" / "lc_env.env.html").is_file()
    home = (site / "index.html").read_text(encoding="utf-8")
    assert 'href="environment.html' in home  # the README's docs/ links, relative to the site
    assert 'href="index.html"' in (site / "api.html").read_text(encoding="utf-8")  # ../README.md
    # Generated values are shown as their numbers (docs/_mkdocs/hooks.py): one opening a line
    # would otherwise start a raw HTML block and split its paragraph.
    for page in site.rglob("*.html"):
        assert "<!--v " not in page.read_text(encoding="utf-8"), page


@pytest.mark.slow
def test_the_reference_shows_every_public_module_and_exported_name(site):
    shown = _inventory(site / "objects.inv")
    modules = _public_modules()
    missing = [m for m in modules if m not in shown]
    assert not missing, (
        f"public modules on no reference page: {missing} (add docs/reference/<module>.md "
        "and its mkdocs.yml nav entry, or show it on its package's page)"
    )
    unexported = {
        f"{module}.{name}"
        for module, path in modules.items()
        for name in _all(path) or ()
        if f"{module}.{name}" not in shown
    }
    assert not unexported, f"names in an __all__ that the reference does not show: {unexported}"


@pytest.mark.slow
def test_sphinx_roles_became_links(site):
    page = (site / "reference" / "lc_env.env.html").read_text(encoding="utf-8")
    assert ":mod:" not in page and ":class:" not in page
    assert re.search(r'<a [^>]*href="lc_env\.actions\.html#lc_env\.actions"', page)
    assert 'id="lc_env.env.LaneChangeEnv--action-space"' in page  # its ## Action Space


def test_the_lazy_packages_tables_are_read_as_their_all():
    # The site reads the tables from the source (griffe_ext.LazyExports); here the import says
    # what __all__ really is.
    lazy = ["planner", "planner.agents", "planner.training", "planner.personalization"]
    for name in lazy:
        init = ROOT / Path(*name.split(".")) / "__init__.py"
        table = griffe_ext._lazy_table(ast.parse(init.read_text(encoding="utf-8")))
        assert table is not None, name
        assert sorted(table) == sorted(importlib.import_module(name).__all__), name


def test_sphinx_roles_are_parsed_as_sphinx_writes_them():
    def parse(role: str) -> tuple[str, str, bool]:
        match = griffe_ext.ROLE.fullmatch(role)
        assert match, role
        return griffe_ext._parse_role(match)

    assert parse(":mod:`lc_env.actions`") == ("lc_env.actions", "lc_env.actions", True)
    assert parse(":func:`~planner.catalog.load`") == ("load", "planner.catalog.load", True)
    assert parse(":class:`the policy <planner.Policy>`") == ("the policy", "planner.Policy", True)
    assert parse(":data:`!RESET_OPTIONS`") == ("RESET_OPTIONS", "RESET_OPTIONS", False)
    assert parse(":py:meth:`Policy.plan`") == ("Policy.plan", "Policy.plan", True)


def test_a_role_links_what_the_reference_shows_and_a_broken_one_stays_a_reference(tmp_path):
    import griffe

    package = tmp_path / "fakepkg"
    package.mkdir()
    (package / "__init__.py").write_text(
        '''"""See :func:`helper`, :func:`~fakepkg.helper`, :func:`missing`, :func:`_private`,
        :mod:`os`, :class:`ValueError`, :func:`numpy.loadtxt`, :data:`A`, :func:`fakepkg.nope`."""

        __all__ = ["helper"]
        A, B = 1, 2


        def helper():
            """Help."""


        def _private():
            """Private."""
        '''.replace("\n        ", "\n")
    )
    extensions = griffe.load_extensions(griffe_ext.SphinxRoles(packages=["fakepkg"]))
    loader = griffe.GriffeLoader(extensions=extensions, search_paths=[str(tmp_path)])
    text = loader.load("fakepkg").docstring.value
    assert re.split(r",\s+", text) == [
        "See [`helper`][fakepkg.helper]",  # shown: a link
        "[`helper`][fakepkg.helper]",
        "[`missing`][missing]",  # names nothing: left as a reference, which autorefs reports
        "`_private`",  # exists, not shown: code
        "`os`",
        "`ValueError`",
        "`numpy.loadtxt`",
        "`A`",  # bound by a tuple assignment, which griffe does not model
        "[`fakepkg.nope`][fakepkg.nope].",
    ]


def test_the_dev_extra_brings_the_docs_extra():
    # The README's setup installs dev, and CI runs this file: the site's packages must come
    # with it.
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"][
        "optional-dependencies"
    ]
    assert "lc-planner[docs]" in extras["dev"]
    names = {re.match(r"[A-Za-z0-9._-]+", r)[0].lower() for r in extras["docs"]}
    assert {"mkdocs", "mkdocs-material", "mkdocstrings", "mkdocstrings-python"} <= names
