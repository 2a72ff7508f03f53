"""``noisy-leaderboard --out`` and ``--results``: a report replaces only a regular file (or fills a
folder the tool made), keeps that file's mode, and every refusal is one line before anything is
written."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import cv2
import numpy as np
import pytest
from support.rundirs import make_run

from leaderboard import cli


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    for seed in range(2):
        make_run(tmp_path / "runs", "NoisyDMC/CheetahRun-diverse-v0", "ours", seed, 100.0 + seed)
    return tmp_path / "runs"


def _refused(capsys: pytest.CaptureFixture, argv: list[str], *words: str) -> None:
    capsys.readouterr()
    assert cli.main([*argv, "--bootstrap-reps", "20"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("noisy-leaderboard: error: "), err
    for word in words:
        assert word in err, err


def test_a_fifo_is_refused_not_replaced(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    fifo = tmp_path / "reader"
    os.mkfifo(fifo)
    _refused(capsys, [str(runs), "--out", str(fifo)], str(fifo), "not a regular file")
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def _existing(target: str, tmp_path: Path) -> Path:
    """/dev/null itself, or a regular file made under tmp_path."""
    path = Path(target) if target.startswith("/") else tmp_path / target
    if not path.exists():
        path.write_text("keep me\n")
    return path


@pytest.mark.parametrize("target", ["/dev/null", "file"])
def test_a_link_is_refused_and_its_target_untouched(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, target: str
) -> None:
    aimed = _existing(target, tmp_path)
    link = tmp_path / "stdout"
    link.symlink_to(aimed)
    before = aimed.read_text() if aimed.is_file() else None
    _refused(capsys, [str(runs), "--out", str(link)], str(link), "link")
    assert link.is_symlink() and (aimed.read_text() if aimed.is_file() else None) == before


def test_a_character_device_is_refused(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    device = tmp_path / "null"  # a copy of /dev/null's node: a failing check replaces only this one
    try:
        os.mknod(device, stat.S_IFCHR | 0o666, os.stat("/dev/null").st_rdev)
    except PermissionError:
        pytest.skip("making a device node needs root")
    _refused(capsys, [str(runs), "--out", str(device)], str(device), "not a regular file")
    assert stat.S_ISCHR(device.lstat().st_mode)


def test_a_folder_is_never_written_as_a_file(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    absent = tmp_path / "report"
    _refused(capsys, [str(runs), "--out", f"{absent}/"], f"{absent}/", "folder")
    assert not absent.exists()
    existing = tmp_path / "existing"
    existing.mkdir()
    _refused(capsys, [str(runs), "--out", str(existing)], str(existing), "folder")
    # The page's folder is made when absent, a trailing slash or not.
    assert cli.main([str(runs), "--format", "html", "--out", f"{absent}/", "--bootstrap-reps", "20"]) == 0
    assert (absent / "index.html").is_file()


def test_a_page_is_not_written_into_a_folder_the_tool_did_not_make(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    home = tmp_path / "home"
    home.mkdir()
    (home / "notes.txt").write_text("mine\n")
    _refused(capsys, [str(runs), "--format", "html", "--out", str(home)], str(home), "notes.txt")
    assert sorted(p.name for p in home.iterdir()) == ["notes.txt"]
    site = tmp_path / "site"
    assert cli.main([str(runs), "--format", "html", "--out", str(site), "--bootstrap-reps", "20"]) == 0
    assert cli.main([str(runs), "--format", "html", "--out", str(site), "--bootstrap-reps", "20"]) == 0  # its own
    outside = tmp_path / "outside.svg"
    outside.write_text("keep me\n")
    (site / "assets" / "curves_0.svg").unlink()
    (site / "assets" / "curves_0.svg").symlink_to(outside)  # writing the page would write through it
    _refused(capsys, [str(runs), "--format", "html", "--out", str(site)], "curves_0.svg", "link")
    assert outside.read_text() == "keep me\n"
    _refused(capsys, [str(runs), "--format", "html", "--out", str(outside)], str(outside), "not a folder")


def test_an_existing_reports_mode_is_kept(runs: Path, tmp_path: Path) -> None:
    report = tmp_path / "report.md"
    report.write_text("old\n")
    report.chmod(0o644)
    assert cli.main([str(runs), "--out", str(report), "--bootstrap-reps", "20"]) == 0
    assert stat.S_IMODE(report.stat().st_mode) == 0o644 and "Cheetah Run" in report.read_text()
    fresh = tmp_path / "fresh.md"
    assert cli.main([str(runs), "--out", str(fresh), "--bootstrap-reps", "20"]) == 0
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o666 & ~umask  # as any new file of this user


def test_results_at_a_missing_folder_or_a_file_is_an_error(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    site = tmp_path / "site"
    for given in (tmp_path / "nowhere", runs / "NoisyDMC__CheetahRun-diverse-v0" / "ours" / "seed_0" / "config.json"):
        _refused(capsys, ["--results", str(given), "--format", "html", "--out", str(site)], str(given), "--results")
    assert not site.exists()


def test_results_with_runs_is_refused(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    site = tmp_path / "site"
    _refused(capsys, [str(runs), "--results", str(folder), "--format", "html", "--out", str(site)], "--results", "RUNS")
    assert not site.exists()
    assert "not both" in cli.build_parser().format_help()


@pytest.mark.parametrize("name", ["curves", "reconstruction"])
def test_plots_are_never_written_through_a_link(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, name: str
) -> None:
    """The sweep's case: a link at a plot's name in --plots had the PNG written into its target."""
    plots = tmp_path / "plots"
    for config in runs.rglob("config.json"):  # each run's reconstruction grid, copied into --plots
        cv2.imwrite(str(config.parent / "reconstruction.png"), np.zeros((4, 4, 3), np.uint8))  # a grid that decodes
        (config.parent / "probe.json").write_text('{"supported": true, "r2_state_from_s": 0.5}')
    assert cli.main([str(runs), "--plots", str(plots), "--bootstrap-reps", "20"]) == 0
    made = sorted(plots.glob(f"{name}_*.png"))
    assert made, sorted(plots.iterdir())
    victim = tmp_path / "victim.txt"
    victim.write_text("mine")
    for png in made:
        png.unlink()
        png.symlink_to(victim)
    _refused(capsys, [str(runs), "--plots", str(plots)], str(made[0]), "link")
    assert victim.read_text() == "mine"


@pytest.mark.parametrize("target", ["/dev/null", "file"])
def test_plots_that_is_no_folder_is_refused_before_reading(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture, target: str
) -> None:
    path = _existing(target, tmp_path)
    _refused(capsys, [str(runs), "--plots", str(path)], "--plots", str(path))


def test_results_folder_without_result_files_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    empty, site = tmp_path / "results", tmp_path / "site"
    empty.mkdir()
    _refused(capsys, ["--results", str(empty), "--format", "html", "--out", str(site)], "holds no result files")
    assert not site.exists()


def test_a_page_of_unreadable_result_files_names_them_and_says_so_in_its_exit(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    folder, site = tmp_path / "results", tmp_path / "site"
    folder.mkdir()
    (folder / "broken.json").write_text("{not json")
    capsys.readouterr()
    assert cli.main(["--results", str(folder), "--format", "html", "--out", str(site), "--bootstrap-reps", "20"]) == 3
    assert f"warning: {folder / 'broken.json'}" in capsys.readouterr().err
    assert "unreadable" in (site / "index.html").read_text(encoding="utf-8")


@pytest.mark.parametrize("reps", ["0", "-5", "10000000000"])
def test_bootstrap_reps_outside_its_range_is_a_flag_error(runs: Path, capsys: pytest.CaptureFixture, reps: str) -> None:
    with pytest.raises(SystemExit) as stop:
        cli.main([str(runs), "--bootstrap-reps", reps])
    assert stop.value.code == 2 and "--bootstrap-reps takes a whole number in [1, 100000]" in capsys.readouterr().err


def test_plots_with_a_page_is_refused_not_ignored(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    argv = [str(runs), "--format", "html", "--out", str(tmp_path / "site"), "--plots", str(tmp_path / "plots")]
    _refused(capsys, argv, "--plots is for markdown and latex")
    assert not (tmp_path / "plots").exists() and not (tmp_path / "site").exists()


@pytest.mark.parametrize("flag", ["--out", "--plots"])
def test_no_output_goes_into_a_run_folder_being_read(tmp_path: Path, flag: str) -> None:
    from support.rundirs import make_run

    from leaderboard import cli

    run = make_run(tmp_path, "NoisyDMC/CheetahRun-diverse-v0", "ours", 0, 1.0)
    before = run.evals_path.read_text()
    target = run.evals_path if flag == "--out" else run.root / "plots"
    assert cli.main([str(tmp_path), flag, str(target), "--bootstrap-reps", "20"]) == 2
    assert run.evals_path.read_text() == before and not (run.root / "plots").exists()


def test_a_sites_own_index_html_beside_an_assets_folder_is_not_overwritten(
    runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """A static site's usual layout is index.html and assets/: the names alone do not make it ours."""
    site = tmp_path / "site"
    (site / "assets").mkdir(parents=True)
    (site / "index.html").write_text("<!doctype html><h1>my own page</h1>\n")
    _refused(capsys, [str(runs), "--format", "html", "--out", str(site)], "index.html", "did not write")
    assert "my own page" in (site / "index.html").read_text()
    assert list((site / "assets").iterdir()) == []


def test_a_page_an_earlier_version_wrote_is_still_the_tools(runs: Path, tmp_path: Path) -> None:
    """Pages before the generator tag began with the same head and title: their folders are rewritten."""
    from leaderboard import outputs, web

    site = tmp_path / "site"
    (site / "assets").mkdir(parents=True)
    earlier = web.page("noisy-control leaderboard", [("runs", "Runs", "")]).replace(outputs.PAGE_MARKER, "")
    (site / "index.html").write_text(earlier)
    assert cli.main([str(runs), "--format", "html", "--out", str(site), "--bootstrap-reps", "20"]) == 0
    assert outputs.PAGE_MARKER in (site / "index.html").read_text()
