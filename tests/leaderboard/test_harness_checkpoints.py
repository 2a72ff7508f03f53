"""Checkpoints between evaluations: a world-model run killed just after one resumes from it and
ends with the same bytes as a run that was never stopped (and saved only at its evaluations)."""

from __future__ import annotations

import dataclasses
import shutil
import time
from pathlib import Path

import pytest
import torch

from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, execute_run
from leaderboard.rundir import RunDir
from noisy_control.fileio import atomic_write_json, read_json, read_jsonl

ENV_ID = "NoisySynthetic/Dot-diverse-v0"
# 50-step episodes, evaluations at 300 and 600: episode ends at 350, 400, 450 and 500 lie between.
PROTOCOL = dataclasses.replace(
    get_protocol("smoke"), total_steps=600, eval_every=300, eval_episodes=1, episode_steps=50, probe_episodes=0
)
KILLED_AT = 400
# An update at every episode end from step 200 on, the policy acting from there: the killed run
# must save after its update, so the resumed one trains on the same replay.
OVERRIDES = (("train_steps", "1"), ("train_every", "50"), ("prefill", "200"))


class Killed(BaseException):
    """Stands for SIGKILL: not an Exception, so the harness does not turn it into a failed run."""


def _spec(root: Path, **fields: object) -> RunSpec:
    run_dir = RunDir.for_run(root, ENV_ID, "ours", 0).root
    return RunSpec(
        env_id=ENV_ID, agent="ours", seed=0, run_dir=str(run_dir), agent_preset="debug",
        overrides=OVERRIDES, progress=False, eval_workers=1, **{"protocol": PROTOCOL, **fields},  # type: ignore[arg-type]
    )  # fmt: skip


def _final_weights(spec: RunSpec) -> dict[str, torch.Tensor]:
    run = RunDir(spec.run_dir)
    return torch.load(run.agent_path(run.read_checkpoint()) / "agent.pt", weights_only=True)["world_model"]


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # two intra-op threads on a shared 2-core machine thrash
    yield
    torch.set_num_threads(threads)


def test_a_run_killed_after_a_checkpoint_between_evaluations_resumes_exactly(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    straight = _spec(tmp_path / "straight", checkpoint_minutes=0.0)
    assert execute_run(straight).state == "done"
    assert "between evaluations" not in Path(straight.run_dir, "log.txt").read_text()

    commit = RunDir.commit_checkpoint

    def commit_then_die(self: RunDir, env_step: int, eval_index: int, extra: dict) -> None:
        commit(self, env_step, eval_index, extra)
        if env_step == KILLED_AT:
            raise Killed

    killed = _spec(tmp_path / "killed", checkpoint_minutes=1e-9)  # every episode end is due
    with monkeypatch.context() as patch:
        patch.setattr(RunDir, "commit_checkpoint", commit_then_die)
        with pytest.raises(Killed):
            execute_run(killed)
    run = RunDir(killed.run_dir)
    pointer = run.read_checkpoint()
    assert (pointer["env_step"], pointer["eval_index"]) == (KILLED_AT, 0)  # evaluation 0 (step 300) is in
    assert pointer["seconds_since_eval"] > 0
    assert [p.name for p in (run.root / "checkpoints").iterdir()] == [f"step_{KILLED_AT:010d}"]

    # A copy whose pointer predates the CPU count: its later rows say "unknown", never a part.
    unknown = _spec(tmp_path / "unknown", checkpoint_minutes=1e-9, resume=True)
    shutil.copytree(killed.run_dir, unknown.run_dir)
    old_pointer = {k: v for k, v in pointer.items() if k != "cpu_seconds"}
    atomic_write_json(RunDir(unknown.run_dir).pointer_path, old_pointer)
    assert execute_run(unknown).state == "done"
    assert [r["cpu_seconds"] for r in read_jsonl(RunDir(unknown.run_dir).evals_path)[0]][1:] == [None]

    # The seconds before the kill carry over: the pointer's set far above anything measured here.
    assert pointer["cpu_seconds"] > 0
    carried = {k: pointer[k] + 1000.0 for k in ("cpu_seconds", "elapsed_seconds", "seconds_since_eval")}
    atomic_write_json(run.pointer_path, {**pointer, **carried})
    cpu_clock, wall_clock = time.process_time(), time.perf_counter()
    resumed = execute_run(dataclasses.replace(killed, resume=True))
    used, took = time.process_time() - cpu_clock, time.perf_counter() - wall_clock
    assert resumed.state == "done", resumed.error
    log = Path(killed.run_dir, "log.txt").read_text()
    assert f"resuming from env step {KILLED_AT}" in log

    rows, problems = read_jsonl(run.evals_path)
    reference, _ = read_jsonl(RunDir(straight.run_dir).evals_path)
    assert not problems and [r["eval_index"] for r in rows] == [0, 1]
    assert [(r["env_step"], r["returns"]) for r in rows] == [(r["env_step"], r["returns"]) for r in reference]
    metrics, _ = read_jsonl(run.metrics_path)
    reference_metrics, _ = read_jsonl(RunDir(straight.run_dir).metrics_path)
    losses = [{k: v for k, v in m.items() if "loss" in k} for m in metrics]
    assert losses == [{k: v for k, v in m.items() if "loss" in k} for m in reference_metrics] and losses[-1]
    # The interval's training seconds before the kill count in its metrics row after the resume,
    # the run's wall and CPU seconds in its evaluation row.
    since, cpu = carried["seconds_since_eval"], carried["cpu_seconds"]
    assert since < metrics[-1]["train_seconds"] <= since + took
    elapsed = carried["elapsed_seconds"] + since  # up to the last evaluation, then since it
    assert elapsed < rows[1]["elapsed_seconds"] <= elapsed + took
    assert 0 < rows[0]["cpu_seconds"] <= pointer["cpu_seconds"] and cpu < rows[1]["cpu_seconds"] <= cpu + used
    final = read_json(run.pointer_path)
    assert final["env_step"] == 600 and rows[1]["cpu_seconds"] <= final["cpu_seconds"] <= cpu + used

    weights, reference_weights = _final_weights(killed), _final_weights(straight)
    assert weights.keys() == reference_weights.keys()
    assert all(torch.equal(weights[k], reference_weights[k]) for k in weights)


def test_no_checkpoint_between_evaluations_at_the_budgets_last_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """650 env steps, evaluations at 300, 600 and the final 650: the episode end at 650 leaves the
    checkpoint to the final evaluation, whose save would otherwise replace the folder the
    between-evaluations pointer names (a kill in that save left no checkpoint to resume from)."""
    commits: list[tuple[int, int]] = []
    commit = RunDir.commit_checkpoint

    def recorded(self: RunDir, env_step: int, eval_index: int, extra: dict) -> None:
        commits.append((env_step, eval_index))
        commit(self, env_step, eval_index, extra)

    monkeypatch.setattr(RunDir, "commit_checkpoint", recorded)
    spec = _spec(tmp_path, checkpoint_minutes=1e-9, protocol=dataclasses.replace(PROTOCOL, total_steps=650))
    assert execute_run(spec).state == "done"
    assert [c for c in commits if c[0] >= 600] == [(600, 1), (650, 2)]
    assert (350, 0) in commits  # episode ends between evaluations did checkpoint


def test_a_runs_wall_and_cpu_seconds_count_its_setup_and_its_saves(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The envs' build (and a resume's load) and each evaluation's checkpoint save are part of
    what a run costs: both clocks jump while they run, and the jumps land in the rows, not in an
    interval's training seconds."""
    from leaderboard.harness import workers

    offset = [0.0]
    wall, cpu = time.perf_counter, time.process_time
    monkeypatch.setattr(time, "perf_counter", lambda: wall() + offset[0])
    monkeypatch.setattr(time, "process_time", lambda: cpu() + offset[0])
    prepare, save = RunDir.prepare, workers._save_agent

    def slow_prepare(self: RunDir, *args: object, **kwargs: object) -> bool:
        offset[0] += 1000.0
        return prepare(self, *args, **kwargs)

    def slow_save(*args: object) -> None:
        offset[0] += 100.0
        save(*args)

    monkeypatch.setattr(RunDir, "prepare", slow_prepare)
    monkeypatch.setattr(workers, "_save_agent", slow_save)
    spec = _spec(tmp_path / "run", checkpoint_minutes=0.0)
    assert execute_run(spec).state == "done"
    rows, _ = read_jsonl(RunDir(spec.run_dir).evals_path)
    metrics, _ = read_jsonl(RunDir(spec.run_dir).metrics_path)
    assert [m["train_seconds"] < 100.0 for m in metrics] == [True, True]
    assert 1000.0 < rows[0]["elapsed_seconds"] < 1100.0 and 1000.0 < rows[0]["cpu_seconds"] < 1100.0
    assert 100.0 < rows[1]["elapsed_seconds"] - rows[0]["elapsed_seconds"] < 200.0
    assert 100.0 < rows[1]["cpu_seconds"] - rows[0]["cpu_seconds"] < 200.0
    final = read_json(RunDir(spec.run_dir).pointer_path)
    assert final["elapsed_seconds"] > rows[1]["elapsed_seconds"] + 100.0  # the last save too
