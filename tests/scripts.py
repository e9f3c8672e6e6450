"""Load a research script of ``benchmarks/research/`` as a module (they are files, not an
installed package), so a test can call its ``main(argv)``: the loader the docs' renderers use."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESEARCH = ROOT / "benchmarks" / "research"
sys.path.insert(0, str(ROOT / "benchmarks"))

from report_render import load_script  # noqa: E402

__all__ = ["ROOT", "RESEARCH", "load_script"]
