"""Strings from result files cannot forge output: each format escapes them, and the plots'
file names are made of slugs (a hostile run's strings, one payload per format)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from support.rundirs import make_run

from leaderboard import cli

ENV = "NoisyDMC/CheetahRun-diverse-v0"
PAYLOADS = {
    "markdown": "x|y\n| forged | 1.00 ± 0.00 |\n<script>alert(1)</script>[click](http://example.com)",
    "latex": "^^5cinput{/etc/passwd} $\\input{/etc/passwd}$ # % & ~ _",
    "csv": '=HYPERLINK("http://example.com","click")',
    "path": "../../outside",
}


def _runs(tmp_path: Path, agent: str) -> Path:
    runs = tmp_path / "runs"
    for seed, final in enumerate([100.0, 200.0]):
        make_run(runs, ENV, "dreamer", seed, final)
        run = make_run(runs, ENV, "ours", seed, final + 50)
        run.config_path.write_text(json.dumps(run.read_config() | {"agent": agent}))
        run.write_probe({"env_step": 1, "split": "test", "supported": True, "r2_state_from_s": 0.5})
    return runs


def _board(runs: Path, capsys: pytest.CaptureFixture, *args: str) -> str:
    capsys.readouterr()
    assert cli.main([str(runs), "--bootstrap-reps", "50", *args]) == 0
    return capsys.readouterr().out


def test_markdown_cannot_forge_rows_or_tags(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = _board(_runs(tmp_path, PAYLOADS["markdown"]), capsys, "--reported", "none")
    assert not any(line.startswith("| forged") for line in out.splitlines())
    assert "<script>" not in out and "&lt;script&gt;" in out and "](http" not in out
    header = next(line for line in out.splitlines() if line.startswith("| Task"))
    assert header.count(" | ") == 2  # Task, the payload agent, dreamer: no extra cell from its "|"


def test_latex_escapes_every_special_character(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = _board(_runs(tmp_path, PAYLOADS["latex"]), capsys, "--format", "latex")
    assert "^^" not in out and "\\input" not in out
    assert "\\textasciicircum{}\\textasciicircum{}5cinput\\{/etc/passwd\\}" in out
    for escaped in ("\\$", "\\#", "\\%", "\\&", "\\textasciitilde{}", "\\_"):
        assert escaped in out


def test_csv_neutralises_formulas(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = _board(_runs(tmp_path, PAYLOADS["csv"]), capsys, "--format", "csv")
    columns = {row["column"] for row in csv.DictReader(io.StringIO(out))}
    assert "'" + PAYLOADS["csv"] in columns and PAYLOADS["csv"] not in columns


def test_plot_names_stay_in_the_plots_folder_and_links_are_not_copied(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    import cv2

    runs = _runs(tmp_path, PAYLOADS["path"])
    grids = sorted(runs.rglob("probe.json"))
    cv2.imwrite(str(grids[0].parent / "reconstruction.png"), np.zeros((4, 4, 3), np.uint8))
    secret = tmp_path / "secret.png"
    cv2.imwrite(str(secret), np.full((4, 4, 3), 9, np.uint8))
    (grids[1].parent / "reconstruction.png").symlink_to(secret)
    plots = tmp_path / "plots"
    out = _board(runs, capsys, "--plots", str(plots))
    written = [p for p in tmp_path.rglob("*.png") if p.parent != plots and p.name != "reconstruction.png"]
    assert written == [secret]  # nothing written outside the plots folder
    copies = sorted(p.name for p in plots.glob("reconstruction_*.png"))
    assert copies == ["reconstruction_NoisyDMC_CheetahRun_diverse_v0_outside_s0.png"]
    assert "is a link or not a regular file" in out
