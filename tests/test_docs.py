"""The README and docs/ tell the truth about commands and links.

- Every shell command in a ``bash`` block must start with a program this project provides
  (``.venv/bin/lc-planner``, ``.venv/bin/python``, the setup's ``python3``/``pip``), and its
  flags must parse: ``lc-planner`` commands through the real argument parser, research scripts
  through their ``Args``, ``python -c`` code through the compiler. ``<PLACEHOLDER>`` arguments
  mark templates and are parsed with a dummy value.
- Blocks marked ``<!-- docs: run -->`` are run as written (shell or Python), in a scratch
  working directory that sees the repository's ``benchmarks/`` and ``tests/``; they are the
  cheap examples. Blocks marked ``<!-- docs: run tiny -->`` are run the same way with their
  size flags (:data:`TINY`) made tiny. The others say in their page how long they take.
- Every relative link points at a file that exists, and every ``#anchor`` at a heading.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from scripts import load_script

from planner.arguments import add_arguments, from_namespace
from planner.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted(
    [ROOT / "README.md", ROOT / "benchmarks" / "README.md", *(ROOT / "docs").glob("*.md")]
)
BIN = Path(sys.executable).parent
RUN_MARK = "<!-- docs: run -->"
TINY_MARK = "<!-- docs: run tiny -->"
TINY = {"--episodes": "8", "--n": "3", "--timesteps": "300", "--eval-freq": "150"}
"""Size flags a ``docs: run tiny`` block is run with instead of the documented values."""


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    lang: str
    text: str
    run: bool
    ci: bool
    tiny: bool = False

    def __str__(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def _blocks(page: Path) -> list[Block]:
    lines = page.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        m = re.match(r"\s*```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1)
        j = i + 1
        while j < len(lines) and not re.match(r"\s*```\s*$", lines[j]):
            j += 1
        before = next((lines[k].strip() for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        text = "\n".join(line.strip() if lang == "bash" else line for line in lines[start + 1 : j])
        if lang == "python":  # a block indented under a list item
            indent = min(
                (len(x) - len(x.lstrip()) for x in lines[start + 1 : j] if x.strip()), default=0
            )
            text = "\n".join(x[indent:] for x in lines[start + 1 : j])
        out.append(
            Block(page, start + 1, lang, text, before in (RUN_MARK, TINY_MARK),
                  before.startswith("<!-- ci:"), before == TINY_MARK)
        )  # fmt: skip
        i = j + 1
    return out


BLOCKS = [b for page in PAGES for b in _blocks(page)]
BASH = [b for b in BLOCKS if b.lang == "bash" and not b.ci]


def _commands(block: Block) -> list[list[str]]:
    joined = block.text.replace("\\\n", " ")
    return [shlex.split(line, comments=True) for line in joined.splitlines() if line.strip()]


def _split_env(argv: list[str]) -> tuple[dict[str, str], list[str]]:
    env = {}
    while argv and re.match(r"^[A-Z_]+=", argv[0]):
        key, _, value = argv[0].partition("=")
        env[key] = value
        argv = argv[1:]
    return env, argv


def _dummy(arg: str) -> str:
    return re.sub(r"<[A-Z_]+>", "placeholder", arg)


def _check_parses(argv: list[str]) -> None:
    """Fail unless ``argv`` is a project command whose flags its own parser accepts."""
    _, argv = _split_env(argv)
    argv = [_dummy(a) for a in argv]
    prog, args = argv[0], argv[1:]
    if prog == ".venv/bin/lc-planner":
        ns = build_parser().parse_args(args)  # SystemExit (a failure) on a bad flag
        assert callable(ns.func)
    elif prog == ".venv/bin/python" and args[:1] == ["-c"]:
        compile(args[1], "<docs>", "exec")
    elif prog == ".venv/bin/python" and args[:2] in (
        ["-m", "pytest"],
        ["-m", "rl_zoo3.train"],
        ["-m", "rl_zoo3.enjoy"],
    ):
        pass  # the test command itself; rl_zoo3's parsers are its own (tested with rl-zoo3)
    elif prog == ".venv/bin/python" and args and args[0].startswith("benchmarks/research/"):
        module = load_script(Path(args[0]).stem)
        import argparse

        parser = argparse.ArgumentParser()
        add_arguments(parser, module.Args)
        from_namespace(module.Args, parser.parse_args(args[1:]))
    elif prog == ".venv/bin/python" and args[:1] == ["benchmarks/report.py"]:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import argparse

        import report

        parser = argparse.ArgumentParser()
        add_arguments(parser, report.Args)
        from_namespace(report.Args, parser.parse_args(args[1:]))
    elif prog == ".venv/bin/ray":  # the cluster page's `ray start` / `ray stop`
        pytest.importorskip("ray", reason="the ray extra is not installed")
        from ray.scripts.scripts import cli

        command = cli.commands[args[0]]  # KeyError: not a ray subcommand
        command.make_context(args[0], list(args[1:]))  # click's parse only, nothing runs
    elif prog in ("python3", ".venv/bin/pip"):
        pass  # the setup commands, which CI runs from the README
    else:
        raise AssertionError(f"{prog!r} is not a command this project documents")


@pytest.mark.parametrize("block", BASH, ids=str)
def test_every_documented_command_parses(block):
    commands = _commands(block)
    assert commands, f"{block}: empty bash block"
    for argv in commands:
        try:
            _check_parses(argv)
        except SystemExit as exc:
            if exc.code != 0:  # --help exits with 0
                pytest.fail(f"{block}: {' '.join(argv)} does not parse (exit {exc.code})")


def _shrink(argv: list[str]) -> list[str]:
    """``argv`` with the values of :data:`TINY`'s size flags replaced by tiny ones."""
    out = list(argv)
    for i, word in enumerate(out[:-1]):
        if word in TINY:
            out[i + 1] = TINY[word]
    return out


def _scratch(tmp_path: Path) -> Path:
    for name in ("benchmarks", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "results").mkdir()
    return tmp_path


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env_vars, argv = _split_env(argv)
    if argv[0].startswith(".venv/bin/"):
        argv = [str(BIN / Path(argv[0]).name), *argv[1:]]
    env = {**os.environ, **env_vars}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


RUN = [b for b in BLOCKS if b.run]


@pytest.mark.slow
@pytest.mark.parametrize("block", RUN, ids=str)
def test_marked_examples_run_as_written(block, tmp_path):
    cwd = _scratch(tmp_path)
    if block.lang == "python":
        results = [
            subprocess.run(
                [sys.executable, "-c", block.text],
                cwd=cwd,
                capture_output=True,
                text=True,
                timeout=600,
            )
        ]
    else:
        assert block.lang == "bash", f"{block}: only bash and python blocks can be run"
        commands = _commands(block)
        if block.tiny:
            commands = [_shrink(argv) for argv in commands]
        results = [_run(argv, cwd) for argv in commands]
    for res in results:
        assert res.returncode == 0, f"{block}:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"


def test_some_examples_are_run():
    pages = {b.page.name for b in RUN}
    assert {"README.md", "personalization.md", "results.md", "cluster.md"} <= pages
    assert any(b.tiny for b in RUN)
    assert _shrink(["x", "--episodes", "10000", "--out", "r"]) == [
        "x",
        "--episodes",
        "8",
        "--out",
        "r",
    ]


def _slug(heading: str) -> str:
    text = re.sub(r"[`*]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+ (.+)$", text, flags=re.M)}


LINKS = [
    (page, target)
    for page in PAGES
    for target in re.findall(
        r"\]\(([^)\s]+)\)", re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    )
    if not target.startswith(("http://", "https://", "mailto:"))
]


@pytest.mark.parametrize("page, target", LINKS, ids=lambda x: str(x).replace(str(ROOT), ""))
def test_links_point_at_files_and_headings(page, target):
    path, _, anchor = target.partition("#")
    dest = (page.parent / path).resolve() if path else page
    assert dest.exists(), f"{page.relative_to(ROOT)}: {target} does not exist"
    if anchor and dest.suffix == ".md":
        assert anchor in _anchors(dest), (
            f"{page.relative_to(ROOT)}: no heading #{anchor} in {dest.name}"
        )


def test_the_checks_can_fail():
    with pytest.raises(AssertionError):
        _check_parses(["lc-planner", "plan"])  # without .venv/bin/: not as a user runs it
    with pytest.raises(SystemExit):
        _check_parses([".venv/bin/lc-planner", "plan", "--no-such-flag"])
    assert _slug("The gate's baseline rows (a design decision)") == (
        "the-gates-baseline-rows-a-design-decision"
    )
