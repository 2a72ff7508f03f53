"""Sweep 9 of ``noisy-leaderboard``: every output path is checked, naming its flag, before any
figure or report is written; a link given as ``--out`` is refused as a link (not judged by where
it leads); a seed folder linked to its sibling is read once, with a warning naming the link."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.rundirs import make_run

from leaderboard import cli, outputs
from leaderboard.records import load_runs

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"
QUICK = ["--no-aggregates", "--no-probes", "--bootstrap-reps", "20"]


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    for seed in range(2):
        make_run(tmp_path / "runs", CHEETAH, "ours", seed, 100.0 + seed)
        make_run(tmp_path / "runs", "NoisyDMC/CheetahRun-noiseless-v0", "ours", seed, 200.0 + seed)
    return tmp_path / "runs"


def _refused(capsys: pytest.CaptureFixture, argv: list[str], *words: str) -> str:
    """Exit 2 with one line of error holding each of ``words``; the line."""
    capsys.readouterr()
    assert cli.main([*argv, *QUICK]) == 2
    err = capsys.readouterr().err
    line = err.splitlines()[-1]
    assert line.startswith("noisy-leaderboard: error: "), err
    for word in words:
        assert word in line, err
    return line


def _files(folder: Path) -> list[Path]:
    return sorted(path for path in folder.rglob("*") if path.is_file() or path.is_symlink())


@pytest.mark.parametrize("layout", ["same new path", "same existing folder", "plots under out"])
def test_out_and_plots_that_overlap_are_refused_before_any_figure(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, layout: str
) -> None:
    """The sweep's case: --out and --plots at one path wrote curves_*.png, then failed to write
    the report over the folder they made, with an error naming no flag."""
    same = tmp_path / "x" / "same"
    same.parent.mkdir()
    if layout == "same existing folder":
        same.mkdir()
    plots = same / "figures" if layout == "plots under out" else same
    _refused(capsys, [str(runs), "--out", str(same), "--plots", str(plots)], f"--out {same}")
    assert _files(tmp_path / "x") == []


def test_a_report_named_as_a_figure_is_refused(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    plots = tmp_path / "plots"
    assert cli.main([str(runs), "--plots", str(plots), *QUICK]) == 0
    figure = sorted(plots.glob("curves_*.png"))[0]
    before = figure.read_bytes()
    _refused(capsys, [str(runs), "--plots", str(plots), "--out", str(figure)], f"--out {figure}", "--plots")
    assert figure.read_bytes() == before


def test_a_link_at_a_later_figure_is_refused_before_the_first_is_written(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Which figures are written is known only once the runs are read: a link at the second
    table's name stopped the command after the first table's figure was written."""
    plots = tmp_path / "plots"
    assert cli.main([str(runs), "--plots", str(plots), *QUICK]) == 0
    first, later = sorted(plots.glob("curves_*.png"))  # one per table: diverse, noiseless
    first.unlink()
    later.unlink()
    later.symlink_to(tmp_path / "victim.png")
    _refused(capsys, [str(runs), "--plots", str(plots)], f"--plots {plots}", str(later), "link")
    assert _files(plots) == [later] and not (tmp_path / "victim.png").exists()


@pytest.mark.parametrize("fmt", ["markdown", "html"])
def test_a_dangling_link_as_out_is_refused_as_a_link(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch, fmt: str
) -> None:
    """The sweep's case: w4 -> outside/nothere, outside/ holding a run's config.json, was refused
    as "in the run folder outside": the link is the problem, whatever it leads to."""
    outside = tmp_path / "outside"
    outside.mkdir()
    config = runs / "NoisyDMC__CheetahRun-diverse-v0" / "ours" / "seed_0" / "config.json"
    (outside / "config.json").write_bytes(config.read_bytes())
    monkeypatch.chdir(tmp_path)
    Path("w4").symlink_to("outside/nothere")
    line = _refused(capsys, [str(runs), "--format", fmt, "--out", "w4"], "--out w4 is a link (to nothing)")
    assert "run folder" not in line
    assert not (outside / "nothere").exists() and Path("w4").is_symlink()


def test_the_report_write_names_out_when_the_path_changed_after_the_checks(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A folder made at --out after the checks (by another program): the error still names --out."""
    report = tmp_path / "report.md"
    real = cli.atomic_write_text

    def folder_first(path: str | Path, text: str) -> None:
        Path(path).mkdir()
        real(path, text)

    monkeypatch.setattr(cli, "atomic_write_text", folder_first)
    _refused(capsys, [str(runs), "--out", str(report)], f"--out {report}: not a regular file (a folder)")


def test_a_seed_folder_linked_to_its_sibling_is_read_once_and_named(tmp_path: Path) -> None:
    """seed_1 -> seed_0 (a relative link): the run behind it is read once, and the link is named
    as env folders' links are (load_runs already did so: this keeps it)."""
    run = make_run(tmp_path / "runs", CHEETAH, "random", 0, 10.0)
    link = run.root.parent / "seed_1"
    os.symlink("seed_0", link)
    found, problems = load_runs(tmp_path / "runs")
    assert [r.path for r in found] == [run.root]
    assert problems == [f"{link}: a link to a folder, not followed (its runs are not read: give its target instead)"]


def test_check_apart_allows_a_report_beside_or_in_the_plots_folder(tmp_path: Path) -> None:
    plots = tmp_path / "plots"
    outputs.check_apart(str(tmp_path / "report.md"), str(plots))
    outputs.check_apart(str(plots / "report.md"), str(plots))
    outputs.check_apart(str(plots / "curves.md"), str(plots))
