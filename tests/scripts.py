"""Load a research script of ``benchmarks/research/`` as a module (they are files, not an
installed package), so a test can call its ``main(argv)``."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
RESEARCH = ROOT / "benchmarks" / "research"


def load_script(name: str) -> ModuleType:
    path = RESEARCH / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"research_{name}", path)
    module = importlib.util.module_from_spec(spec)
    # Registered first: dataclasses and typing look the module up by name.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
