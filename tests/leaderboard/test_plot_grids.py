"""The reconstruction grids ``noisy-leaderboard --plots`` copies: named by the run's setup and
budget, never written over each other (names that slug alike are numbered), and copied only when
they decode, as the page copies them (``leaderboard.grids``)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from support.rundirs import make_run, set_config

from leaderboard import cli


def _board(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = cli.main([*argv, "--bootstrap-reps", "20"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_probe_lines_and_grids_say_the_setup_and_budget_and_never_overwrite_each_other(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    for name, kwargs in (("plain", {}), ("two", {"num_distractors": 2})):
        run = make_run(tmp_path / name, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
        set_config(run, env_kwargs=kwargs)
        run.write_probe({"env_step": 1, "split": "test", "supported": True, "r2_state_from_s": 0.5})
        cv2.imwrite(str(run.grid_path), np.full((4, 4, 3), len(name), np.uint8))
    plots = tmp_path / "plots"
    _, out, _ = _board(capsys, str(tmp_path / "plain"), str(tmp_path / "two"), "--plots", str(plots))
    assert "- probe NoisySynthetic/Dot-diverse-v0 ours seed 0, budget" in out
    assert "- probe NoisySynthetic/Dot-diverse-v0 [num_distractors=2] ours seed 0, budget" in out
    grids = sorted(plots.glob("reconstruction_*.png"))
    assert len(grids) == 2 and {int(cv2.imread(str(g))[0, 0, 0]) for g in grids} == {5, 3}


def test_grids_of_agents_whose_names_slug_alike_are_both_copied(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Sweep 11's suspicion: ``ours-x`` and ``ours_x`` give one file name after slugging; the
    later grid is numbered, never written over the first."""
    for shade, agent in enumerate(("ours-x", "ours_x"), start=10):
        run = make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", agent, 0, 50.0)
        run.write_probe({"env_step": 1, "split": "test", "supported": True, "r2_state_from_s": 0.5})
        cv2.imwrite(str(run.grid_path), np.full((4, 4, 3), shade, np.uint8))
    plots = tmp_path / "plots"
    _, out, _ = _board(capsys, str(tmp_path / "runs"), "--plots", str(plots))
    grids = sorted(plots.glob("reconstruction_*.png"))
    assert len(grids) == 2 and {int(cv2.imread(str(g))[0, 0, 0]) for g in grids} == {10, 11}
    assert all(f"seed 0, budget 1M steps, eval 10x1000 every 5k: {g}" in out for g in grids)


def test_plots_copy_only_a_grid_that_decodes_as_the_page_does(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Sweep 12, finding 5: ``--plots`` copied a reconstruction.png of random bytes and listed it
    as a grid, where the page refused it; both now decode it (``leaderboard.grids``)."""
    run = make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
    run.write_probe({"env_step": 1, "split": "test", "supported": True, "r2_state_from_s": 0.5})
    run.grid_path.write_bytes(b"\x89PNG not really")
    plots = tmp_path / "plots"
    _, out, _ = _board(capsys, str(tmp_path / "runs"), "--plots", str(plots))
    assert "reconstruction grid of " in out and "skipped:" in out and "reconstruction.png is no PNG" in out
    assert not list(plots.glob("reconstruction_*.png"))


def test_a_grid_too_large_to_copy_is_refused_from_its_header(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Sweep 15: a 420 KB PNG of 12000 x 12000 px took 1.1 GB to decode and reached the page at
    full size; its header says so before any pixel is read."""
    import struct
    import zlib

    from leaderboard.grids import MAX_GRID_SIDE, copy_grid

    run = make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
    wide = MAX_GRID_SIDE + 1
    cv2.imwrite(str(run.grid_path), np.zeros((1, wide, 3), np.uint8))  # a real PNG, one pixel past the bound
    assert copy_grid(run, tmp_path / "copy.png") == (
        f"reconstruction.png is {wide} x 1 px, over the {MAX_GRID_SIDE} px a side reports copy"
    )
    header = struct.pack(">IIBBBBB", 12000, 12000, 8, 2, 0, 0, 0)  # only the header: decoding it would fail late
    chunk = struct.pack(">I", len(header)) + b"IHDR" + header + struct.pack(">I", zlib.crc32(b"IHDR" + header))
    run.grid_path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk)
    assert "12000 x 12000 px" in copy_grid(run, tmp_path / "copy.png")
    small = struct.pack(">IIBBBBB", 4, 4, 8, 2, 0, 0, 0)  # a header within the bound, and no pixels after it
    chunk = struct.pack(">I", len(small)) + b"IHDR" + small + struct.pack(">I", zlib.crc32(b"IHDR" + small))
    run.grid_path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk)
    assert copy_grid(run, tmp_path / "copy.png") == "reconstruction.png is no image OpenCV can read"
    assert not (tmp_path / "copy.png").exists()
    cv2.imwrite(str(run.grid_path), np.zeros((990, 1644, 3), np.uint8))  # the probe's own size is copied
    assert copy_grid(run, tmp_path / "copy.png") == ""


def test_plots_copy_the_grid_of_a_run_without_a_probe_as_the_page_shows_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Sweep 15: a grid beside a probe of ``supported: false`` was on the page and not in --plots."""
    run = make_run(tmp_path / "runs", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
    run.write_probe({"env_step": 1, "split": "test", "supported": False, "reason": "no latent"})
    cv2.imwrite(str(run.grid_path), np.full((4, 4, 3), 7, np.uint8))
    plots = tmp_path / "plots"
    _, out, _ = _board(capsys, str(tmp_path / "runs"), "--plots", str(plots))
    grids = sorted(plots.glob("reconstruction_*.png"))
    assert len(grids) == 1 and "reconstruction grid of NoisySynthetic/Dot-diverse-v0 ours seed 0" in out
    assert "probes not available for agent ours: no latent" in out
