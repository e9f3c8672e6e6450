"""Kill ``lc-planner benchmark`` at random moments and check what it leaves (target:
50 SIGKILLs, 0 broken or absent outputs, 0 stray entries after the next run).

    .venv/bin/python benchmarks/research/kill_study.py --kills 50 --json results/kill_study.json
    .venv/bin/python benchmarks/research/kill_study.py --kills 2 --episodes 2000

A complete result is written first. Then each round starts a study into the same ``--out`` and
sends ``--signal`` after a random delay (uniform in ``--delay``, seeded); afterwards the output
must be a complete result (the old one or the new one: its summary parses and its marker lists
exactly its files) and never absent. A last, unkilled run must leave no stray entry beside it.
"""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from lc_env.validation import require_choice, require_int
from planner.arguments import arg, parse
from planner.io import OUTPUT_MARKER, atomic_write_text

SIGNALS = ("SIGKILL", "SIGTERM", "SIGINT")


@dataclass(frozen=True)
class Args:
    """The rounds and where the numbers go."""

    kills: int = arg(50, "killed runs")
    episodes: int = arg(20_000, "episodes of each killed run")
    delay: tuple[float, float] = arg((0.3, 4.0), "range of the delay before the signal, s")
    signal: str = arg("SIGKILL", "signal sent")
    seed: int = arg(0, "seeds the delays")
    json: str | None = arg(None, "write the counts to this JSON file")

    def __post_init__(self) -> None:
        require_int("kills", self.kills, minimum=1)
        require_int("episodes", self.episodes, minimum=1)
        require_choice("signal", self.signal, SIGNALS)
        if len(self.delay) != 2 or not 0 <= self.delay[0] <= self.delay[1]:
            raise ValueError(f"delay must be two numbers 0 <= a <= b, got {self.delay!r}")


def _command(out: Path, episodes: int) -> list[str]:
    return [sys.executable, "-m", "planner.cli", "benchmark", "--episodes", str(episodes),
            "--out", str(out), "--policies", "oracle-comfort", "benchmark-1", "planner-pcomf",
            "--no-figures", "--no-progress"]  # fmt: skip


def _state(out: Path) -> str:
    """ "complete", "absent" or "broken: why"."""
    if not out.exists():
        return "absent"
    try:
        json.loads((out / "summary.json").read_text())
        marker = json.loads((out / OUTPUT_MARKER).read_text())
        files = {p.name for p in out.iterdir() if p.name != OUTPUT_MARKER}
    except (OSError, ValueError) as exc:
        return f"broken: {type(exc).__name__}"
    return "complete" if set(marker["files"]) == files else "broken: files differ from marker"


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    rng = random.Random(args.seed)
    sig = getattr(signal, args.signal)
    with tempfile.TemporaryDirectory(prefix="kill-study-") as work:
        out = Path(work) / "D"
        subprocess.run(_command(out, 200), check=True, capture_output=True)
        states: dict[str, int] = {}
        replaced = 0
        t0 = time.perf_counter()
        for i in range(args.kills):
            before = (out / "run.json").read_text()
            # SIGINT at its default in the child: under a background job it inherits it
            # ignored (POSIX), and a SIGINT would then not stop the study.
            proc = subprocess.Popen(_command(out, args.episodes), stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL,
                                    preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                     signal.SIG_DFL))  # fmt: skip
            time.sleep(rng.uniform(*args.delay))
            proc.send_signal(sig)
            proc.wait(timeout=120)
            state = _state(out)
            states[state] = states.get(state, 0) + 1
            replaced += state == "complete" and (out / "run.json").read_text() != before
            print(f"kill {i + 1}/{args.kills}: {state}", flush=True)  # minutes in all
        strays_after_kills = sorted(p.name for p in Path(work).iterdir() if p.name != "D")
        subprocess.run(_command(out, 200), check=True, capture_output=True)
        strays = sorted(p.name for p in Path(work).iterdir() if p.name != "D")
        result = {"args": asdict(args), "states": states, "runs_that_finished_first": replaced,
                  "entries_beside_out_after_the_kills": len(strays_after_kills),
                  "stray_entries_after_the_next_run": strays, "seconds": time.perf_counter() - t0}  # fmt: skip
    broken = sum(v for k, v in states.items() if k != "complete")
    print(f"{args.kills} x {args.signal}: {states.get('complete', 0)} complete, {broken} broken or "
          f"absent ({replaced} runs finished before the signal); "
          f"{len(strays_after_kills)} entries beside the output after the kills, "
          f"{len(strays)} after the next run")  # fmt: skip
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=1) + "\n")
    return 0 if broken == 0 and not strays else 1


if __name__ == "__main__":
    raise SystemExit(main())
