"""--resume with a larger --total-steps: a finished run goes on from its checkpoint, as if it had
been given the larger budget from the start; without a checkpoint nothing is changed."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

from support.commands import TESTS, script
from support.tinyenv import ENV_ID

from noisy_control.fileio import read_jsonl

ARGS = (
    "--agent", "random", "--env", ENV_ID, "--allow-env-imports", "--protocol", "smoke", "--eval-every", "200",
    "--eval-episodes", "2", "--episode-steps", "40", "--no-progress",
)  # fmt: skip
RUN = Path("support.tinyenv--HarnessTiny-v0") / "random" / "seed_0"


def _said(result: subprocess.CompletedProcess) -> str:
    return " ".join((result.stderr + result.stdout).split())  # the summary wraps long lines


def _eval(out: Path, total: int, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    command = [*script("noisy-eval", "leaderboard.harness.cli"), *ARGS, "--total-steps", str(total), "--out", str(out)]
    return subprocess.run([*command, *extra], capture_output=True, text=True, env=env, timeout=300)


def test_a_finished_run_given_more_steps_goes_on_as_one_straight_run(tmp_path: Path) -> None:
    assert _eval(tmp_path / "a", 600).returncode == 0
    run = tmp_path / "a" / RUN
    assert json.loads((run / "status.json").read_text())["env_step"] == 600

    extended = _eval(tmp_path / "a", 1200, "--resume")
    assert extended.returncode == 0, extended.stderr[-3000:]
    rows, problems = read_jsonl(run / "evals.jsonl")
    assert not problems and [row["env_step"] for row in rows] == list(range(200, 1201, 200))
    assert [row["eval_index"] for row in rows] == list(range(6))
    config = json.loads((run / "config.json").read_text())
    assert config["protocol"]["total_steps"] == 1200
    assert json.loads((run / "status.json").read_text())["state"] == "done"
    assert "extending the run from 600 to 1200 env steps" in (run / "log.txt").read_text()

    assert _eval(tmp_path / "b", 1200).returncode == 0
    straight, _ = read_jsonl(tmp_path / "b" / RUN / "evals.jsonl")
    assert [row["returns"] for row in rows] == [row["returns"] for row in straight]


def test_a_larger_budget_without_a_checkpoint_or_resume_changes_nothing(tmp_path: Path) -> None:
    assert _eval(tmp_path, 400).returncode == 0
    run = tmp_path / RUN
    before = {path.name: path.read_bytes() for path in run.iterdir() if path.is_file() and path.name != "log.txt"}

    again = _eval(tmp_path, 800)  # no --resume: another config, as before
    assert again.returncode != 0 and "another config" in _said(again)

    shutil.rmtree(run / "checkpoints")  # as a committed run folder holds it: its pointer, no checkpoint
    refused = _eval(tmp_path, 800, "--resume")
    assert refused.returncode != 0 and "its checkpoint folder is gone; nothing was deleted" in _said(refused)
    assert {name: (run / name).read_bytes() for name in before} == before

    shorter = _eval(tmp_path, 200, "--resume")  # a smaller budget is another run, never a cut
    assert shorter.returncode != 0 and "another config" in _said(shorter)


def test_a_budget_off_the_evaluations_schedule_is_not_extended(tmp_path: Path) -> None:
    """Sweep 17: 500 env steps at evaluations every 200 end with a row at 500; going on to 800
    kept it, shifting every later evaluation index and its seeds."""
    assert _eval(tmp_path, 500).returncode == 0
    run = tmp_path / RUN
    before = {path.name: path.read_bytes() for path in run.iterdir() if path.is_file() and path.name != "log.txt"}
    refused = _eval(tmp_path, 800, "--resume")
    said = _said(refused)
    assert refused.returncode != 0 and "its budget of 500 env steps is no multiple of its evaluations' 200" in said
    assert {name: (run / name).read_bytes() for name in before} == before
    assert "extending the run" not in (run / "log.txt").read_text()
