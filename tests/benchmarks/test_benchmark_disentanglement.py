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


def test_probe_missing_fits_again_a_probe_of_another_step_or_episode_count() -> None:
    stale = load_benchmark("disentanglement").stale_probe
    probe = {"supported": True, "env_step": 100, "episodes": 30.0, "recon_mse_observation": 0.1}
    assert not stale(probe, 100, 30)
    assert stale(None, 100, 30) and stale(probe, 200, 30) and stale(probe, 100, 10)
    # Without the reconstruction numbers: they are added, the fits stand.
    assert not stale({k: v for k, v in probe.items() if k != "recon_mse_observation"}, 100, 30)
    assert not stale({"supported": False, "env_step": 50}, 100, 10)  # no world model: nothing to fit
    assert not stale({**probe, "episodes": 2.0}, 100, 1)  # the probe holds out episodes: 2 at least


def test_a_finished_set_kept_without_checkpoints_is_reported_and_not_trained_again(tmp_path: Path) -> None:
    """A set committed without its checkpoints: ``--probe-missing`` reports its runs, ``--resume``
    reads them back (both exit 0: nothing missing, nothing failed)."""
    import shutil

    from leaderboard.rundir import CHECKPOINTS, RunDir

    script = load_benchmark("disentanglement")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "60"]
    argv += ["--probe-episodes", "2", "--eval-episodes", "1", "--out", str(tmp_path / "runs"), "--workers", "1"]
    assert script.main(argv) == 0
    runs = list(RunDir.find(tmp_path / "runs"))
    assert len(runs) == 2  # ours and the random policy
    for run in runs:
        shutil.rmtree(run.root / CHECKPOINTS)
    before = {run.root: run.evals_path.read_text() for run in runs}
    figures = tmp_path / "figures"
    assert script.main([*argv, "--probe-missing", "--figures", str(figures)]) == 0
    # The learning curves need no checkpoint (the table-5 figures do: none drawn, the report stands).
    assert sorted(path.name for path in figures.iterdir()) == ["learning_Dot-diverse-v0.png"]
    assert script.main([*argv, "--resume"]) == 0
    assert {run.root: run.evals_path.read_text() for run in runs} == before
