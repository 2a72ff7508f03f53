"""Load a script of ``benchmarks/`` or ``scripts/`` as a module, for the tests that run or parse it."""

from __future__ import annotations

import importlib.util
import types
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(path: Path, name: str) -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load_benchmark(name: str) -> types.ModuleType:
    """``benchmarks/<name>.py`` executed as a fresh module (the scripts are not a package)."""
    return _load(BENCHMARKS / f"{name}.py", f"{name}_benchmark")


def load_script(name: str) -> types.ModuleType:
    """``scripts/<name>.py`` executed as a fresh module."""
    return _load(BENCHMARKS.parent / "scripts" / f"{name}.py", name)
