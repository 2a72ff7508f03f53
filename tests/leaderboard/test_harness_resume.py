"""--resume after a kill: no evaluation point lost or repeated, and the same numbers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from support.commands import TESTS, script
from support.tinyenv import ENV_ID

from noisy_control.fileio import append_jsonl, read_jsonl

ARGS = (
    "--agent",
    "random",
    "--env",
    ENV_ID,
    "--allow-env-imports",
    "--protocol",
    "smoke",
    "--total-steps",
    "2000",
    "--eval-every",
    "200",
    "--eval-episodes",
    "2",
    "--episode-steps",
    "40",
    "--no-progress",
)


def _run(out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen(
        [*script("noisy-eval", "leaderboard.harness.cli"), *ARGS, "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_resume_after_kill_has_no_gap_or_duplicate(tmp_path: Path) -> None:
    slow = ("--env-kwarg", "step_delay=0.003")  # ~3 s of training: time to kill it mid-way
    killed = _run(tmp_path / "a", *slow)
    run = tmp_path / "a" / "support.tinyenv--HarnessTiny-v0" / "random" / "seed_0"
    deadline = time.time() + 120
    while not (run / "checkpoint.json").exists() and killed.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=30)
    pointer = json.loads((run / "checkpoint.json").read_text())
    assert 200 <= pointer["env_step"] < 2000, "the run finished before it could be killed"
    # As if killed after writing the next record but before its checkpoint: resume must drop it.
    append_jsonl(run / "evals.jsonl", {"env_step": pointer["env_step"] + 200, "mean": -1.0, "returns": []})

    resumed = _run(tmp_path / "a", *slow, "--resume")
    _, err = resumed.communicate(timeout=180)
    assert resumed.returncode == 0, err[-3000:]
    rows, problems = read_jsonl(run / "evals.jsonl")
    assert [r["env_step"] for r in rows] == list(range(200, 2001, 200)) and not problems
    assert [r["eval_index"] for r in rows] == list(range(10))

    # The same experiment without the kill gives the same evaluation returns.
    straight = _run(tmp_path / "b", *slow)
    _, err = straight.communicate(timeout=180)
    assert straight.returncode == 0, err[-3000:]
    reference, _ = read_jsonl(str(run).replace(str(tmp_path / "a"), str(tmp_path / "b")) + "/evals.jsonl")
    assert [r["returns"] for r in rows] == [r["returns"] for r in reference]

    done_again = _run(tmp_path / "a", *slow, "--resume")  # resuming a finished run is a no-op
    _, err = done_again.communicate(timeout=120)
    assert done_again.returncode == 0, err[-3000:]
    assert len(read_jsonl(run / "evals.jsonl")[0]) == 10
