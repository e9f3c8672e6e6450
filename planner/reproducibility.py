"""``--check``: train twice at a tiny size under the same conditions and compare the outputs
byte for byte (``lc-planner train --check``, ``lc-planner train-agent --check``).

It answers "does this machine, with these libraries and this thread count, reproduce its own
training?", which is the condition under which a shipped artifact's recorded command gives the
shipped weights bit for bit (docs/planner.md#reproducibility). It does not say that another
machine does: float kernels differ between CPUs.
"""

from __future__ import annotations

import hashlib
import tempfile
from collections.abc import Callable
from pathlib import Path

TINY_PLANNERS = {"n_baseline": 400, "n_comfort": 200, "n_mobility": 200, "max_epochs": 3}
"""Sizes ``lc-planner train --check`` uses where the command line gives none."""
TINY_AGENT_STEPS = 400
"""Environment steps of ``lc-planner train-agent --check`` (at most)."""


def _digests(directory: Path) -> dict[str, str]:
    """sha256 of every weights file under ``directory``, by relative path."""
    return {
        p.relative_to(directory).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*.safetensors"))
    }


def train_twice(train: Callable[[Path], None]) -> tuple[dict[str, str], dict[str, str]]:
    """Call ``train(out)`` for two fresh output directories; the weights' digests of each."""
    with tempfile.TemporaryDirectory(prefix="lc-check-") as tmp:
        runs = []
        for i in (1, 2):
            out = Path(tmp) / f"run{i}"
            train(out)
            runs.append(_digests(out))
    return runs[0], runs[1]


def report(first: dict[str, str], second: dict[str, str]) -> tuple[bool, str]:
    """Whether both runs wrote the same files with the same bytes, and a table saying so."""
    lines = ["| weights | run 1 sha256 | run 2 sha256 | |", "|---|---|---|---|"]
    same = bool(first) and first.keys() == second.keys()
    for name in sorted(first.keys() | second.keys()):
        a, b = first.get(name, "—"), second.get(name, "—")
        same = same and a == b
        lines.append(f"| {name} | {a[:16]} | {b[:16]} | {'identical' if a == b else 'DIFFERENT'} |")
    verdict = "identical: training reproduces itself here" if same else "NOT identical"
    return same, "\n".join([*lines, "", verdict])
