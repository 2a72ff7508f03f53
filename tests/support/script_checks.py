"""What the tests of ``scripts/`` and ``benchmarks/`` share: the one-line error check and a copy
of the committed result files to damage."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
RUN_SETS = RESULTS.parent / "run_sets"


def run_set_copy(relative: str, destination: Path) -> Path:
    """A copy of ``benchmarks/run_sets/<relative>`` at ``destination`` as a clean clone holds it:
    without checkpoints or locks (git keeps neither)."""
    shutil.copytree(RUN_SETS / relative, destination, ignore=shutil.ignore_patterns("checkpoints", "writer.lock"))
    return destination


def one_line_error(capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    """The captured stderr's error: one line (no traceback) holding every needle."""
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if "error" in line]
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], err
    return lines[0]


def exit_code(main: Callable[[list[str]], int], argv: list[str]) -> object:
    """What ``main(argv)`` ends with as a command: its return value, or the code of the usage
    error argparse exits with."""
    try:
        return main(argv)
    except SystemExit as exit:
        return exit.code


def results_copy(tmp_path: Path) -> Path:
    """``tmp_path/results``: a copy of every committed result file."""
    folder = tmp_path / "results"
    folder.mkdir()
    for path in RESULTS.glob("*.json"):
        (folder / path.name).write_bytes(path.read_bytes())
    return folder
