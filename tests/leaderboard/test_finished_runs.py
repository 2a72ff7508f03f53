"""A finished run is only read back by ``--resume``, with or without its checkpoints (a set kept in
git without them goes on with its unfinished runs only); anything short of finished is resumed or
refused as before."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from support.tinyenv import ENV_ID

from leaderboard.harness import workers
from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, execute_run
from leaderboard.rundir import CHECKPOINTS, RunDir
from noisy_control.fileio import atomic_write_json

PROTOCOL = get_protocol("smoke", total_steps=200, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=0)


def _spec(run: RunDir, protocol=PROTOCOL, **extra: object) -> RunSpec:
    return RunSpec(ENV_ID, "random", 0, protocol, str(run.root), progress=False, **extra)  # type: ignore[arg-type]


def _finished_without_checkpoints(tmp_path: Path) -> RunDir:
    run = RunDir(tmp_path / "run")
    assert execute_run(_spec(run)).state == "done"
    shutil.rmtree(run.root / CHECKPOINTS)
    return run


def _texts(run: RunDir) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(run.root.iterdir()) if p.is_file() and p.name != "log.txt"}


def test_a_finished_run_without_its_checkpoints_is_read_back_untouched(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = _finished_without_checkpoints(tmp_path)
    before = _texts(run)

    def no_training(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished run was resumed")

    monkeypatch.setattr(workers.RunDir, "prepare", no_training)
    result = execute_run(_spec(run, resume=True))
    assert (result.state, result.env_steps, result.error) == ("done", 200, None), result
    assert result.final_mean == pytest.approx(float(json.loads(before["status.json"])["final_mean"]))
    assert {k: v for k, v in _texts(run).items() if k != "writer.lock"} == {
        k: v for k, v in before.items() if k != "writer.lock"
    }
    assert "read back, nothing trained" in run.log_path.read_text()


def test_a_longer_budget_is_not_finished_and_without_its_checkpoint_is_refused_changing_nothing(
    tmp_path: Path,
) -> None:
    run = _finished_without_checkpoints(tmp_path)
    before = _texts(run)
    longer = get_protocol("smoke", total_steps=300, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=0)
    result = execute_run(_spec(run, protocol=longer, resume=True))
    assert result.state == "refused" and "its checkpoint folder is gone; nothing was deleted" in result.error, result
    assert {k: v for k, v in _texts(run).items() if k != "writer.lock"} == {
        k: v for k, v in before.items() if k != "writer.lock"
    }


@pytest.mark.parametrize(
    "damage",
    [
        "status running",
        "status below budget",
        "last row removed",
        "probe asked for",
        "status a list",
        "last mean no number",
        "last row repeated",
    ],
)
def test_short_of_finished_it_needs_its_checkpoint(tmp_path: Path, damage: str) -> None:
    """Each of these makes the run unfinished: without its checkpoint the resume is refused (nothing
    deleted), where a finished run would have been read back."""
    run = _finished_without_checkpoints(tmp_path)
    protocol = PROTOCOL
    status = json.loads(run.status_path.read_text())
    if damage == "status running":
        atomic_write_json(run.status_path, {**status, "state": "running"})
    elif damage == "status below budget":
        atomic_write_json(run.status_path, {**status, "env_step": 100})
    elif damage == "last row removed":
        run.evals_path.write_text(run.evals_path.read_text().splitlines(keepends=True)[0])
    elif damage == "status a list":
        run.status_path.write_text("[]")
    elif damage == "last mean no number":
        lines = run.evals_path.read_text().splitlines(keepends=True)
        run.evals_path.write_text(lines[0] + json.dumps({**json.loads(lines[-1]), "mean": "abc"}) + "\n")
    elif damage == "last row repeated":
        run.evals_path.write_text(run.evals_path.read_text() + run.evals_path.read_text().splitlines(keepends=True)[-1])
    else:
        protocol = get_protocol(
            "smoke", total_steps=200, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=2
        )  # the probe's episode count is volatile in config.json; a missing probe.json is not
    evals = run.evals_path.read_text()
    result = execute_run(_spec(run, protocol=protocol, resume=True))
    assert result.state == "refused" and "--force" in result.error, result
    assert run.evals_path.read_text() == evals
