"""Writes never reach another path through a hard link (a ``cp -al`` snapshot, an ``ln``): rows
are appended to the run's own copy, figures and pages are replaced, not written in place."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.rundirs import make_run

from leaderboard import cli
from noisy_control.fileio import append_jsonl

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


def _hard_link(precious: Path, path: Path) -> None:
    precious.write_text("precious\n")
    path.unlink(missing_ok=True)
    os.link(precious, path)


def test_an_appended_row_reaches_only_its_own_path(tmp_path: Path) -> None:
    rows = tmp_path / "evals.jsonl"
    _hard_link(tmp_path / "snapshot.jsonl", rows)
    append_jsonl(rows, {"env_step": 1})
    assert (tmp_path / "snapshot.jsonl").read_text() == "precious\n"
    assert rows.read_text() == 'precious\n{"env_step": 1}\n'


@pytest.mark.parametrize("flags", [("--plots", "{out}"), ("--format", "html", "--out", "{out}")])
def test_figures_and_pages_replace_a_hard_linked_file_instead_of_writing_through_it(
    tmp_path: Path, flags: tuple[str, ...], capsys: pytest.CaptureFixture
) -> None:
    for seed in range(2):
        make_run(tmp_path / "runs", CHEETAH, "ours", seed, 100.0)
    argv = [str(tmp_path / "runs"), *(flag.format(out=tmp_path / "out") for flag in flags), "--bootstrap-reps", "20"]
    assert cli.main(argv) == 0
    written = sorted(path for path in (tmp_path / "out").rglob("*") if path.is_file())
    assert written
    kept = {}
    for number, path in enumerate(written):  # each file hard-linked to a copy of what it holds (a page's
        precious = tmp_path / f"precious_{number}"  # index.html must still read as one the tool wrote)
        kept[precious] = path.read_bytes()
        path.rename(precious)
        os.link(precious, path)
    assert cli.main(argv) == 0
    capsys.readouterr()
    for number, path in enumerate(written):
        precious = tmp_path / f"precious_{number}"
        assert precious.read_bytes() == kept[precious], path
        assert path.stat().st_nlink == 1 and precious.stat().st_nlink == 1
