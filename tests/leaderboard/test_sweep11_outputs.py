"""Sweep 11: an output path below a link to nothing is refused naming its flag (making it gave
``[Errno 17] File exists: 'dang'``), for the leaderboard's report and page and noisy-probe's grid."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.rundirs import make_run

from leaderboard import cli, probe_cli


@pytest.mark.parametrize("form", ["markdown", "html"])
def test_a_report_below_a_dangling_link_is_refused_naming_out(
    tmp_path: Path, form: str, capsys: pytest.CaptureFixture[str]
) -> None:
    make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 20.0, protocol_name="smoke")
    dangling = tmp_path / "dang"
    dangling.symlink_to(tmp_path / "nowhere")
    out = dangling / ("t.md" if form == "markdown" else "site")
    assert cli.main([str(tmp_path / "runs"), "--format", form, "--out", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith(f"--out {out}: {dangling} is a link to nothing; remove it or give another path"), line
    assert not (tmp_path / "nowhere").exists()


def test_a_grid_below_a_dangling_link_is_refused_naming_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 20.0, protocol_name="smoke")
    dangling = tmp_path / "dang"
    dangling.symlink_to(tmp_path / "nowhere")
    grid = dangling / "g.png"
    assert probe_cli.main([str(run.root), "--episodes", "2", "--grid", str(grid)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith(f"--grid {grid}: {dangling} is a link to nothing; remove it or give another path"), line
