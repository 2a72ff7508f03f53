"""Run directories: atomic writes, crash-tolerant JSONL, config checks, rollback on resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from leaderboard.rundir import RunDir, RunExistsError, config_difference
from noisy_control.fileio import append_jsonl, atomic_write_json, read_jsonl


def test_atomic_write_replaces_whole_file_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "a" / "config.json"
    atomic_write_json(target, {"x": 1})
    atomic_write_json(target, {"x": 2, "y": [1, 2]})
    assert json.loads(target.read_text()) == {"x": 2, "y": [1, 2]}
    assert [p.name for p in target.parent.iterdir()] == ["config.json"]


def test_jsonl_torn_last_line_and_corrupt_middle_line(tmp_path: Path) -> None:
    path = tmp_path / "evals.jsonl"
    append_jsonl(path, {"env_step": 1})
    with open(path, "a") as handle:
        handle.write("{not json}\n")
    append_jsonl(path, {"env_step": 2})
    with open(path, "a") as handle:
        handle.write('{"env_step": 3, "me')  # killed mid-append
    rows, problems = read_jsonl(path)
    assert [r["env_step"] for r in rows] == [1, 2]
    assert [(p.line, "corrupt" in p.message) for p in problems] == [(2, True), (4, False)]
    assert all(p.path == str(path) for p in problems)
    append_jsonl(path, {"env_step": 4})  # the torn line must not swallow the next row
    rows, _ = read_jsonl(path)
    assert [r["env_step"] for r in rows] == [1, 2, 4]


def test_config_difference_ignores_volatile_keys() -> None:
    a = {"agent": "ours", "protocol": {"total_steps": 10}, "git_commit": "abc", "created": "t0"}
    b = {**a, "git_commit": "def", "created": "t1"}
    assert config_difference(a, b) == ""
    c = {**a, "protocol": {"total_steps": 20}}
    assert config_difference(a, c) == "protocol.total_steps: 10 != 20"
    # A set's seed count and default envs decide nothing of one run: a run of seed 0 in a set of
    # one seed continues in a set of three; a "seeds" key elsewhere still counts.
    one, three = ({**a, "protocol": {"total_steps": 10, "seeds": n, "default_envs": []}} for n in (1, 3))
    assert config_difference(one, {**three, "protocol": {**three["protocol"], "default_envs": ["X-v0"]}}) == ""
    assert config_difference({**a, "seeds": 1}, {**a, "seeds": 3}) == "seeds: 1 != 3"
    # Nor does the final probe's episode count decide a training step: a run goes on probed on more.
    ten, thirty = ({**a, "protocol": {"total_steps": 10, "probe_episodes": n}} for n in (10, 30))
    assert config_difference(ten, thirty) == ""


def test_prepare_refuses_other_config_and_existing_results(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    config = {"agent": "random", "seed": 0}
    assert run.prepare(config, resume=False, force=False) is False
    with pytest.raises(RunExistsError, match="another config"):
        run.prepare({"agent": "random", "seed": 1}, resume=False, force=False)
    append_jsonl(run.evals_path, {"env_step": 5})
    with pytest.raises(RunExistsError, match="--resume"):
        run.prepare(config, resume=False, force=False)
    assert run.prepare({"agent": "other"}, resume=False, force=True) is False  # --force wipes
    assert not run.evals_path.exists()


def test_rollback_drops_rows_past_the_checkpoint_and_duplicates(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    run.prepare({"agent": "random"}, resume=False, force=False)
    for step in (100, 200, 200, 300):
        append_jsonl(run.evals_path, {"env_step": step})
        append_jsonl(run.metrics_path, {"env_step": step})
    folder = run.checkpoint_dir(200)
    folder.mkdir(parents=True)
    (folder / "agent").write_text("{}")
    run.commit_checkpoint(200, 1, {})
    assert run.read_checkpoint()["env_step"] == 200
    assert run.rollback_to(200) == 2
    assert [r["env_step"] for r in read_jsonl(run.evals_path)[0]] == [100, 200]
    assert [r["env_step"] for r in read_jsonl(run.metrics_path)[0]] == [100, 200]


def test_force_wipes_results_but_keeps_the_open_log(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    run.prepare({"agent": "random"}, resume=False, force=False)
    append_jsonl(run.evals_path, {"env_step": 5})
    (run.root / "checkpoints").mkdir()
    with open(run.log_path, "a", encoding="utf-8") as log:  # the run's logger holds it open
        log.write("started\n")
        run.prepare({"agent": "random"}, resume=False, force=True)
        log.write("after force\n")
    assert not run.evals_path.exists() and not (run.root / "checkpoints").exists()
    assert run.log_path.read_text() == "started\nafter force\n"
