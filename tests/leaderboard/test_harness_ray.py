"""The Ray backend gives the same results as local processes; a failing run stops nothing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.commands import TESTS
from support.tinyenv import ENV_ID

from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.rundir import RunDir
from noisy_control.fileio import read_jsonl

WORKER_START_S = 600


def _specs(out: Path) -> list[RunSpec]:
    protocol = get_protocol("smoke", total_steps=300, eval_every=100, eval_episodes=2, episode_steps=20)
    specs = [
        RunSpec(
            ENV_ID,
            "random",
            seed,
            protocol,
            str(RunDir.for_run(out, ENV_ID, "random", seed).root),
            progress=False,
        )
        for seed in (0, 1)
    ]
    bad = RunSpec(
        ENV_ID,
        "random",
        7,
        protocol,
        str(RunDir.for_run(out, ENV_ID, "random", 7).root),
        env_kwargs=(("split", "nope"),),
        progress=False,
    )
    return [specs[0], bad, specs[1]]


def _returns(result_dir: str) -> list[list[float]]:
    return [r["returns"] for r in read_jsonl(Path(result_dir) / "evals.jsonl")[0]]


def test_ray_backend_matches_local(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ray = pytest.importorskip("ray")
    # Ray workers import the test env by module name: give them tests/ on their path.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    # Ray gives a starting worker 60 s to register before it calls the task failed; a loaded
    # 2-core machine can take longer to start two Python processes that import torch.
    monkeypatch.setenv("RAY_worker_register_timeout_seconds", str(WORKER_START_S))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_all(_specs(tmp_path / "ray"), backend="ray", workers=2)
    finally:
        ray.shutdown()
    local = run_all(_specs(tmp_path / "local"), backend="local", workers=1)
    states = [r.state for r in remote], [r.state for r in local]
    errors = [r.error for r in (*remote, *local) if r.error]
    assert states == (["done", "failed", "done"],) * 2, f"Ray's and the local runs' states {states}: {errors}"
    assert "split must be train or test" in (remote[1].error or "")
    assert "ValueError" in Path(remote[1].log_path or "").read_text()
    for a, b in zip(remote, local, strict=True):
        if a.state == "done":
            assert a.final_mean == b.final_mean and _returns(a.run_dir) == _returns(b.run_dir)
            assert len(_returns(a.run_dir)) == 3
