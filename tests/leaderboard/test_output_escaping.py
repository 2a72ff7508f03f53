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
# Agent names and env IDs are refused unless they are names (leaderboard.rundir.AGENT_NAME,
# Gymnasium's ID grammar), and a keyword its env does not take skips the run: the strings a run
# can still bring are its string keywords' values (a video class), which label its rows
# (``CheetahRun [video_classes=[...]]``), and an ID's own characters.
PAYLOADS = {
    "markdown": "x|y\n| forged | 1.00 ± 0.00 |\n<script>alert(1)</script>[click](http://example.com)",
    "latex": "^^5cinput{/etc/passwd} $\\input{/etc/passwd}$ # % & ~ _",
}


def _runs(tmp_path: Path, payload: str, env_id: str = ENV) -> Path:
    runs = tmp_path / "runs"
    for seed, final in enumerate([100.0, 200.0]):
        make_run(runs, env_id, "dreamer", seed, final)
        run = make_run(runs, env_id, "ours", seed, final + 50)
        run.config_path.write_text(json.dumps(run.read_config() | {"env_kwargs": {"video_classes": payload}}))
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
    row = next(line for line in out.splitlines() if line.startswith("| Cheetah Run [video_classes="))
    assert row.replace("\\|", "").count(" | ") == header.count(" | ")  # the payload's "|" opens no cell


def test_latex_escapes_every_special_character(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = _board(_runs(tmp_path, PAYLOADS["latex"]), capsys, "--format", "latex")
    assert "^^" not in out and "\\input" not in out
    assert "\\textasciicircum{}\\textasciicircum{}5cinput\\{/etc/passwd\\}" in out
    for escaped in ("\\$", "\\#", "\\%", "\\&", "\\textasciitilde{}", "\\_"):
        assert escaped in out


def test_csv_neutralises_formulas(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    # An ID of another package may start with "-", which a spreadsheet reads as a formula.
    out = _board(_runs(tmp_path, "plain", env_id="-2-v0"), capsys, "--format", "csv")
    tasks = {row["task"] for row in csv.DictReader(io.StringIO(out))}
    assert "'-2-v0" in tasks and not any(task.startswith("-") for task in tasks)


def test_plot_names_stay_in_the_plots_folder_and_links_are_not_copied(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    import cv2

    runs = _runs(tmp_path, "../../outside")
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
    assert len(copies) == 1 and "/" not in copies[0] and ".." not in copies[0], copies
    assert "is a link or not a regular file" in out


def test_runs_naming_an_agent_or_env_that_is_no_name_are_skipped(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = tmp_path / "runs"
    make_run(runs, ENV, "dreamer", 0, 100.0)
    for name, field, value in (
        ("path", "agent", "../../outside"), ("space", "agent", "ours "), ("case", "agent", "Ours"),
        ("markup", "agent", "x|y"), ("missing", "agent", None), ("env space", "env_id", ENV + " "),
        ("env list", "env_id", [ENV]), ("env markup", "env_id", "x|y\n| forged |"),
    ):  # fmt: skip
        run = make_run(runs / name.replace(" ", "_"), ENV, "ours", 0, 150.0)
        config = run.read_config()
        config.pop(field) if value is None else config.update({field: value})
        run.config_path.write_text(json.dumps(config))
    capsys.readouterr()
    assert cli.main([str(runs), "--bootstrap-reps", "50", "--reported", "none"]) == cli.SKIPPED_EXIT
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.startswith("| Task"))
    assert header == "| Task | dreamer |"  # none of the eight became a column or a row
    assert out.count("run skipped") == 8
    assert "not an agent name" in out and "not a Gymnasium env ID" in out and "no agent in the config" in out
    assert "outside" not in {p.name for p in tmp_path.iterdir()}
