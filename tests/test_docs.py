"""The README and docs/ tell the truth about commands and links.

- Every shell command in a ``bash`` block must start with a program this project provides
  (``.venv/bin/lc-planner``, ``.venv/bin/python``, the setup's ``python3``/``pip``), and its
  flags must parse: ``lc-planner`` commands through the real argument parser, research scripts
  through their ``Args``, ``python -c`` code through the compiler. ``<PLACEHOLDER>`` arguments
  mark templates and are parsed with a dummy value.
- Blocks marked ``<!-- docs: run -->`` are run as written (shell or Python), in a scratch
  working directory that sees the repository's ``benchmarks/`` and ``tests/``; they are the
  cheap examples. Blocks marked ``<!-- docs: run tiny -->`` are run the same way with their
  size flags (:data:`TINY`) made tiny; what those take out (worker processes, seeds) is run by
  the tests of :data:`RUN_ELSEWHERE`. A block marked ``<!-- docs: run by TEST -->`` is what
  ``TEST`` runs (the same subcommand and flags, at a smaller size): it is parsed, and its flags
  are looked up in that test. The others say in their page how long they take.
- Most of an example's time would be importing torch, highway-env and matplotlib, so
  ``python`` and ``lc-planner`` commands run in a fork of one interpreter that has imported
  them (:data:`PRELOAD`, never this project's modules): the console script or the script is
  run as ``python`` runs it, with the command's arguments, working directory and environment
  (a test compares it with ``python`` itself). A command that sets environment variables runs
  in a fresh process, since a preloaded library may have read them already. The selected
  examples are handed to that interpreter when the module's first test starts, so they run
  :data:`JOBS` at a time while the parse tests run; each test then checks its example's result.
- Every relative link points at a file that exists, and every ``#anchor`` at a heading.
"""

from __future__ import annotations

import inspect
import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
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
RUN_BY_MARK = r"<!-- docs: run by (tests/\S+\.py::\w+) -->"
TINY = {
    "--episodes": ("2",),
    "--n": ("3",),
    "--timesteps": ("300",),
    "--eval-freq": ("300",),  # one evaluation, at the end
    "--seeds": ("0",),
    "--workers": ("1",),
}
"""Size and parallelism flags a ``docs: run tiny`` block is run with instead of the documented
values (every word after the flag up to the next flag)."""
_TWO_WORKERS_SWEEP = (  # seeds 0 and 1 in two workers, one killed: the other's agent is checked
    "tests/test_sweep.py::"
    "test_a_sweep_in_two_workers_reports_a_run_whose_process_dies_and_finishes_the_other"
)
RUN_ELSEWHERE = {
    "--workers": (
        "tests/test_study_shards.py::test_highway_shards_are_identical_in_every_executor[workers]",
        _TWO_WORKERS_SWEEP,
    ),
    "--seeds": (_TWO_WORKERS_SWEEP,),
}
"""The tests that run what a tiny flag takes out of an example: a study and a sweep in two
worker processes (each a fresh interpreter importing torch, several seconds), several seeds."""


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    lang: str
    text: str
    run: bool
    ci: bool
    tiny: bool = False
    run_by: str = ""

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
        by = re.fullmatch(RUN_BY_MARK, before)
        out.append(
            Block(page, start + 1, lang, text, before in (RUN_MARK, TINY_MARK),
                  before.startswith("<!-- ci:"), before == TINY_MARK, by[1] if by else "")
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
    elif prog == ".venv/bin/mkdocs":  # docs/api.md's `mkdocs build` / `mkdocs serve`
        pytest.importorskip("mkdocs", reason="the docs extra is not installed")
        from mkdocs.__main__ import cli as mkdocs_cli

        command = mkdocs_cli.commands[args[0]]  # KeyError: not an mkdocs subcommand
        command.make_context(args[0], list(args[1:]))  # click's parse only, nothing runs
    elif prog in ("python3", ".venv/bin/pip"):
        pass  # the setup commands, which CI runs from the README
    else:
        raise AssertionError(f"{prog!r} is not a command this project documents")


def _marked(block: Block) -> object:
    """``block`` as a test parameter: slow if it has a ``ray`` command, whose parser is in
    ``ray.scripts.scripts`` and so costs importing ray (seconds)."""
    ray = any(_split_env(argv)[1][:1] == [".venv/bin/ray"] for argv in _commands(block))
    return pytest.param(block, id=str(block), marks=[pytest.mark.slow] if ray else [])


@pytest.mark.parametrize("block", [_marked(b) for b in BASH])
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
    """``argv`` with the values of :data:`TINY`'s flags (every word up to the next flag)
    replaced by the tiny ones."""
    out, i = [], 0
    while i < len(argv):
        out.append(argv[i])
        if argv[i] in TINY:
            out.extend(TINY[argv[i]])
            i += 1
            while i < len(argv) and not argv[i].startswith("--"):
                i += 1
        else:
            i += 1
    return out


def _scratch(tmp_path: Path) -> Path:
    for name in ("benchmarks", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "results").mkdir()
    return tmp_path


PRELOAD = (
    "torch",
    "torch._dynamo",  # imported by the first torch optimizer, i.e. by loading an SB3 agent
    "stable_baselines3",
    "gymnasium",
    "highway_env",
    "matplotlib.pyplot",
    "scipy.stats",
    "sklearn",
)
"""Third-party libraries the examples' interpreter imports once (seconds each), not in every
example: never this project's own modules, so an example that forgets an import of ``planner``
or ``lc_env`` (which registers ``LaneChange-v0``) still fails."""
JOBS = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
"""Examples run at once, each one process."""
TIMEOUT = 600
"""Seconds a command may take."""


def _zygote(preload: tuple[str, ...], jobs: int, timeout: float) -> None:
    """A ``python`` that imports ``preload``, then runs the jobs read from its stdin, ``jobs``
    at once, each command in a fork of itself, and answers each job with its exit statuses.

    A job is a JSON line: ``id``, ``cwd``, ``out`` (a directory for the commands' stdout and
    stderr files) and ``commands``, run in order until one fails. A command is ``{"args": [...]}``,
    what follows ``python`` (``-c CODE ...`` or ``SCRIPT ...``, a console script being a
    script), run as ``python`` would run it, or ``{"exec": [...], "env": {...}}``, a program
    run in a fresh process with those variables added. The reply is ``{"id", "returncodes",
    "timed_out"}``. At the end of stdin, what still runs is killed. The standard library only:
    this function's source is the program of its own ``python -c`` process.
    """
    import atexit
    import collections
    import importlib
    import importlib.machinery
    import json
    import os
    import select
    import signal
    import sys
    import threading
    import time
    import traceback
    import types

    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # what the imports print goes to the log, not into the replies
    for name in preload:
        try:
            importlib.import_module(name)
        except ImportError:  # an extra that is not installed; its examples fail on their own
            pass
    ours = sorted(m for m in sys.modules if m.partition(".")[0] in ("planner", "lc_env"))
    reply.write(json.dumps({"project_modules": ours}) + "\n")

    def python(args: list[str]) -> int:  # in the child, as python's own start-up would
        try:
            if args[0] == "-c":
                sys.argv = ["-c", *args[2:]]
                sys.path[0] = ""
                main = types.ModuleType("__main__")
                sys.modules["__main__"] = main
                exec(compile(args[1], "<string>", "exec", dont_inherit=True), main.__dict__)
            else:
                path = os.path.abspath(args[0])
                sys.argv = list(args)
                sys.path[0] = os.path.dirname(os.path.realpath(path))
                main = types.ModuleType("__main__")
                main.__file__, main.__cached__ = path, None
                main.__loader__ = importlib.machinery.SourceFileLoader("__main__", path)
                sys.modules["__main__"] = main
                with open(path, "rb") as f:
                    exec(compile(f.read(), path, "exec", dont_inherit=True), main.__dict__)
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
            if not isinstance(exc.code, (int, type(None))):
                print(exc.code, file=sys.stderr)
        except BaseException:
            traceback.print_exc()
            code = 1
        threading._shutdown()  # what the interpreter's exit does first
        atexit._run_exitfuncs()
        return code

    def start(job: dict, k: int) -> None:
        command = job["commands"][k]
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid:
            running[pid] = (job, k, time.monotonic() + timeout)
            return
        code = 1
        try:
            os.close(reply.fileno())
            os.chdir(job["cwd"])
            write = os.O_WRONLY | os.O_CREAT | os.O_TRUNC
            for fd, path, flags in ((0, os.devnull, os.O_RDONLY),
                                    (1, f"{job['out']}/{k}.stdout", write),
                                    (2, f"{job['out']}/{k}.stderr", write)):  # fmt: skip
                os.dup2(os.open(path, flags, 0o644), fd)
            if "exec" in command:
                os.execve(command["exec"][0], command["exec"], {**os.environ, **command["env"]})
            code = python(command["args"])
        except BaseException:
            traceback.print_exc()
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)

    pending: collections.deque = collections.deque()
    running: dict[int, tuple[dict, int, float]] = {}
    buffer = b""
    while True:
        while pending and len(running) < jobs:
            start(pending.popleft(), 0)
        if select.select([0], [], [], 0.01)[0]:
            chunk = os.read(0, 1 << 16)
            if not chunk:  # the tests are done: nothing is waited for any more
                for pid in running:
                    os.kill(pid, signal.SIGKILL)
                os._exit(0)  # and skip the teardown of what was imported
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                job = json.loads(line)
                pending.append({**job, "returncodes": [], "timed_out": False})
        for pid, (job, _, deadline) in running.items():
            if time.monotonic() > deadline and not job["timed_out"]:
                os.kill(pid, signal.SIGKILL)
                job["timed_out"] = True
        for pid in list(running):
            done, status = os.waitpid(pid, os.WNOHANG)
            if not done:
                continue
            job, k, _ = running.pop(pid)
            job["returncodes"].append(os.waitstatus_to_exitcode(status))
            if job["returncodes"][-1] == 0 and k + 1 < len(job["commands"]):
                start(job, k + 1)
            else:
                answer = {key: job[key] for key in ("id", "returncodes", "timed_out")}
                reply.write(json.dumps(answer) + "\n")


@dataclass
class _Examples:
    """The test's end of :func:`_zygote`."""

    proc: subprocess.Popen
    home: Path
    replies: dict[str, dict] = field(default_factory=dict)
    ready: bool = False

    def submit(self, job: str, commands: list[list[str]], cwd: Path) -> None:
        """Have the shell commands ``commands`` run in order in ``cwd``, as job ``job``."""
        out = self.home / f"job{len(self.replies)}"
        out.mkdir()
        request = {"id": job, "cwd": str(cwd), "out": str(out),
                   "commands": [_command(argv) for argv in commands]}  # fmt: skip
        self.replies[job] = {"argv": commands, "out": out}
        assert self.proc.stdin
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()

    def result(self, job: str) -> list[subprocess.CompletedProcess]:
        """What each command of ``job`` did, up to the first that failed."""
        assert self.proc.stdout
        if not self.ready:
            ready = self.proc.stdout.readline()
            assert ready, f"the examples' interpreter did not start:\n{self._log()}"
            assert json.loads(ready)["project_modules"] == [], "PRELOAD imports this project"
            self.ready = True
        while "returncodes" not in self.replies[job]:
            line = self.proc.stdout.readline()
            assert line, f"the examples' interpreter died:\n{self._log()}"
            reply = json.loads(line)
            self.replies[reply["id"]].update(reply)
        r = self.replies[job]
        assert not r["timed_out"], f"{job}: a command took over {TIMEOUT} s"
        return [
            subprocess.CompletedProcess(argv, code, *(
                (r["out"] / f"{k}.{s}").read_text(errors="replace") for s in ("stdout", "stderr")
            ))
            for k, (argv, code) in enumerate(zip(r["argv"], r["returncodes"]))
        ]  # fmt: skip

    def run(self, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
        job = f"run {len(self.replies)}"
        self.submit(job, [argv], cwd)
        (res,) = self.result(job)
        return res

    def _log(self) -> str:
        return (self.home / "log").read_text()[-2000:]


def _command(argv: list[str]) -> dict:
    """The zygote's command for the shell command ``argv``: ``python`` and ``lc-planner`` run in
    it, unless they set environment variables (which may be read at start-up or by a preloaded
    library's import); the others, and those, run as fresh processes."""
    env_vars, argv = _split_env(argv)
    if argv[0].startswith(".venv/bin/"):
        argv = [str(BIN / Path(argv[0]).name), *argv[1:]]
    if not env_vars and argv[0] == str(BIN / "lc-planner"):
        return {"args": argv}  # the console script, run as its shebang line does
    if not env_vars and argv[0] == str(BIN / "python") and len(argv) > 1:
        if argv[1] == "-c" or not argv[1].startswith("-"):
            return {"args": argv[1:]}
    return {"exec": argv, "env": env_vars}


RUN = [b for b in BLOCKS if b.run]


def _example(block: Block) -> list[list[str]]:
    """The shell commands that run ``block`` (a tiny block's shrunk)."""
    if block.lang == "python":
        return [[".venv/bin/python", "-c", block.text]]
    return [_shrink(argv) if block.tiny else argv for argv in _commands(block)]


@pytest.fixture(scope="module", autouse=True)
def _examples(request, tmp_path_factory):
    """The examples' interpreter, started with this module's first test when a selected test
    needs it; every selected example is handed to it at once, so that its imports overlap the
    parse tests and the examples run :data:`JOBS` at once."""
    items = [i for i in request.session.items if getattr(i, "module", None) is request.module]
    if not any("examples" in i.fixturenames for i in items):
        yield None
        return
    home = tmp_path_factory.mktemp("examples")
    source = f"{inspect.getsource(_zygote)}\n_zygote({PRELOAD!r}, {JOBS}, {TIMEOUT})\n"
    with open(home / "log", "w") as log:
        proc = subprocess.Popen([sys.executable, "-c", source], cwd=home, text=True,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log)  # fmt: skip
    examples = _Examples(proc, home)
    try:
        for item in items:
            if item.originalname != "test_marked_examples_run_as_written":
                continue
            block = item.callspec.params["block"]
            if block.lang in ("bash", "python"):  # the test fails the others
                cwd = _scratch(tmp_path_factory.mktemp("example"))
                examples.submit(str(block), _example(block), cwd)
        yield examples
    finally:
        if proc.stdin:
            proc.stdin.close()  # it kills what still runs and exits
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def examples(_examples):
    return _examples


@pytest.mark.slow
@pytest.mark.parametrize("block", RUN, ids=str)
def test_marked_examples_run_as_written(block, examples):
    assert block.lang in ("bash", "python"), f"{block}: only bash and python blocks can be run"
    for res in examples.result(str(block)):  # in order, up to the first that failed
        assert res.returncode == 0, f"{block}:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"


@pytest.mark.slow
def test_the_examples_interpreter_runs_code_as_python_does(tmp_path, examples):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "helper.py").write_text("VALUE = 'beside the script'\n")
    script = tmp_path / "pkg" / "script.py"
    show = (
        "import os, sys\n"
        "print(__name__, sys.argv, os.getcwd(), os.environ.get('OMP_NUM_THREADS'))\n"
        "print(repr(sys.path[0]), sys.modules['__main__'].__dict__.get('__file__'))\n"
        "print(sorted(m for m in sys.modules if m.partition('.')[0] in ('planner', 'lc_env')))\n"
        "print('to stderr', file=sys.stderr)\n"
        "import threading, time\n"
        "threading.Thread(target=lambda: (time.sleep(0.05), print('a thread, later'))).start()\n"
    )
    script.write_text(show + "from helper import VALUE\nprint(VALUE)\nsys.exit(3)\n")
    cases = [["-c", show + "raise SystemExit('a message')", "an", "argument"],
             ["-c", show + "import lc_env\nraise ValueError('boom')"],
             [str(script), "--flag", "x"], ["pkg/script.py"]]  # fmt: skip
    for args in cases:
        real = subprocess.run([sys.executable, *args], cwd=tmp_path, capture_output=True, text=True)
        here = examples.run([".venv/bin/python", *args], tmp_path)
        assert (here.returncode, here.stdout) == (real.returncode, real.stdout), args
        assert here.stderr.splitlines()[-1] == real.stderr.splitlines()[-1], args
    env = examples.run(["LC_DOCS_TEST=1", ".venv/bin/python", "-c", show + "sys.exit(4)"], tmp_path)
    assert env.returncode == 4 and "to stderr" in env.stderr


def test_some_examples_are_run():
    pages = {b.page.name for b in RUN}
    assert {"README.md", "personalization.md", "results.md", "cluster.md"} <= pages
    assert any(b.tiny for b in RUN)
    argv = ["x", "--episodes", "10000", "--seeds", "0", "1", "--workers", "2", "--out", "r"]
    assert _shrink(argv) == ["x", "--episodes", "2", "--seeds", "0", "--workers", "1", "--out", "r"]
    assert _command([".venv/bin/python", "benchmarks/report.py", "--list"]) == {
        "args": ["benchmarks/report.py", "--list"]
    }
    assert _command(["PYTHONPATH=tests", ".venv/bin/lc-planner", "benchmark"]) == {
        "exec": [str(BIN / "lc-planner"), "benchmark"],
        "env": {"PYTHONPATH": "tests"},
    }


RUN_BY = [b for b in BLOCKS if b.run_by]


@pytest.mark.parametrize("block", RUN_BY, ids=str)
def test_examples_run_by_another_test_are_run_there_with_their_flags(block):
    # Running such a block would repeat its test at a larger size and add nothing: that test
    # runs the same subcommand with the same flags (and smaller sizes), so it is named here.
    path, _, name = block.run_by.partition("::")
    body = re.search(rf"^def {name}\(.*?(?=^\S|\Z)", (ROOT / path).read_text(), re.M | re.S)
    assert body, f"{block}: no test {block.run_by}"
    for argv in _commands(block):
        _, argv = _split_env(argv)
        assert argv[0] == ".venv/bin/lc-planner", f"{block}: only lc-planner commands"
        for word in [argv[1], *(w for w in argv[2:] if w.startswith("-"))]:
            assert f'"{word}"' in body[0], f"{block}: {block.run_by} does not run {word}"


def test_what_the_tiny_flags_take_out_is_run_elsewhere():
    # Several workers and several seeds cost a process or a run each; these tests run them.
    for flag, tests in RUN_ELSEWHERE.items():
        assert flag in TINY
        for test in tests:
            path, _, name = test.partition("::")
            name = name.partition("[")[0]  # a parametrized test's function
            assert re.search(rf"^def {name}\(", (ROOT / path).read_text(), re.M), test
    shrunk = {w for b in RUN if b.tiny for argv in _commands(b) for w in argv if w in TINY}
    assert {"--workers", "--seeds"} <= shrunk  # so RUN_ELSEWHERE is still needed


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
