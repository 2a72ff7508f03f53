"""Run folders the harness writes and the leaderboard reads: a failure before the harness claims a
folder leaves it as it was, a linked folder is neither written through nor skipped without a word,
and a folder that only happens to be called ``checkpoints`` is read."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.commands import noisy_eval
from support.rundirs import make_run

from leaderboard import cli
from leaderboard.records import load_runs
from leaderboard.rundir import RunDir

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"
DOT = "NoisySynthetic/Dot-diverse-v0"


def test_a_run_that_fails_before_claiming_its_folder_leaves_a_finished_run_done(tmp_path: Path) -> None:
    finished = make_run(tmp_path, CHEETAH, "random", 0, 10.0, protocol_name="smoke")
    finished.write_status("done", env_step=1000)
    result = noisy_eval(
        "--protocol", "smoke", "--agent", "random", "--env", CHEETAH, "--seeds", "1", "--no-progress",
        "--out", str(tmp_path), "--env-kwarg", "video_dir=/nonexistent",
    )  # fmt: skip
    assert result.returncode != 0
    assert finished.read_status()["state"] == "done"


def test_a_linked_run_folder_is_refused_and_a_linked_folder_is_named_by_the_reader(tmp_path: Path) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    out = tmp_path / "runs"
    link = RunDir.for_run(out, DOT, "random", 0).root
    link.parent.mkdir(parents=True)
    link.symlink_to(outside)
    result = noisy_eval(
        "--protocol", "smoke", "--agent", "random", "--env", DOT, "--seeds", "1", "--no-progress", "--out", str(out),
    )  # fmt: skip
    assert result.returncode != 0 and f"{link} is a link" in result.stdout + result.stderr
    assert list(outside.iterdir()) == []  # nothing written through the link
    make_run(outside, DOT, "random", 1, 5.0)
    _, problems = load_runs(out)
    assert any(f"{link}: a link to a folder, not followed" in p for p in problems)


def test_runs_inside_a_folder_called_checkpoints_are_read_and_a_file_argument_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    make_run(tmp_path / "checkpoints", CHEETAH, "ours", 0, 10.0)
    make_run(tmp_path / "more", CHEETAH, "ours", 1, 30.0)
    inner = make_run(tmp_path / "more", CHEETAH, "ours", 2, 50.0)
    (inner.root / "checkpoints" / "step_1" / "agent").mkdir(parents=True)
    (inner.root / "checkpoints" / "step_1" / "agent" / "config.json").write_text('{"protocol": {}}')
    runs, problems = load_runs(tmp_path)
    assert sorted(run.seed for run in runs) == [0, 1, 2] and not problems
    capsys.readouterr()
    assert cli.main([str(tmp_path / "more"), str(inner.config_path), "--bootstrap-reps", "20"]) == 0
    assert f"{inner.config_path}: not a folder" in capsys.readouterr().err


def test_a_failed_resume_of_a_finished_run_leaves_it_done(tmp_path: Path) -> None:
    """Resumed to add its probe, a finished run whose replay is damaged fails; its rows are whole
    and it stays done (it was marked failed and dropped out of the tables)."""
    args = ["--agent", "ours", "--agent-preset", "debug", "--env", DOT, "--protocol", "smoke", "--total-steps", "200",
            "--eval-every", "100", "--eval-episodes", "1", "--seeds", "1", "--no-progress"]  # fmt: skip
    args += ["--out", str(tmp_path)]
    assert noisy_eval(*args, "--probe-episodes", "0").returncode == 0
    (run,) = RunDir.find(tmp_path)
    replay = run.agent_path(run.read_checkpoint()) / "replay.npz"
    replay.write_bytes(b"PK\x03\x04garbage")
    result = noisy_eval(*args, "--probe-episodes", "2", "--resume")
    assert result.returncode != 0 and f"{replay}: not readable as a saved replay" in result.stdout + result.stderr
    assert run.read_status()["state"] == "done" and len(run.read_evals()[0]) == 2


def test_no_output_goes_into_a_run_folder_itself(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 1.0)
    assert cli.main([str(tmp_path), "--plots", str(run.root), "--bootstrap-reps", "20"]) == 2
    assert not list(run.root.glob("*.png"))
    from leaderboard import probe_cli

    before = run.evals_path.read_text()
    assert probe_cli.main([str(run.root), "--grid", str(run.evals_path)]) == 2
    assert run.evals_path.read_text() == before
