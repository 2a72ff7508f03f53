"""benchmarks/disentanglement.py draws the table-5 figures of the runs it reports (``--figures``)."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark


def test_figures_are_drawn_from_the_runs_folder_into_the_given_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn = []
    fake = types.ModuleType("table5_figures")
    fake.write_figures = lambda runs, out: drawn.append((runs, out)) or []
    monkeypatch.setitem(sys.modules, "table5_figures", fake)
    script = load_benchmark("disentanglement")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "100"]
    argv += ["--out", str(tmp_path / "runs"), "--probe-missing", "--figures", str(tmp_path / "figures")]
    assert script.main(argv) == 1  # no finished run: reported as missing, and the figures still asked for
    assert drawn == [(tmp_path / "runs", tmp_path / "figures")]
    assert script.main(argv[:-2]) == 1 and len(drawn) == 1  # without the flag: no figures
