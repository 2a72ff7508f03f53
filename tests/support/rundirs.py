"""Hand-made run directories whose answer is known, for the leaderboard's tests."""

from __future__ import annotations

from pathlib import Path

from leaderboard.harness.protocol import get_protocol
from leaderboard.rundir import RunDir
from noisy_control.fileio import append_jsonl, atomic_write_json


def make_run(
    out: Path,
    env_id: str,
    agent: str,
    seed: int,
    final: float,
    protocol_name: str = "paper",
    last_step: int | None = None,
) -> RunDir:
    protocol = get_protocol(protocol_name)
    run = RunDir.for_run(out, env_id, agent, seed)
    atomic_write_json(
        run.config_path,
        {
            "env_id": env_id,
            "agent": agent,
            "seed": seed,
            "protocol": protocol.to_dict(),
            "budget": protocol.label,
        },
    )
    last = last_step or protocol.total_steps
    for step, mean in ((last // 2, final / 2), (last, final)):
        append_jsonl(run.evals_path, {"env_step": step, "mean": mean, "returns": [mean] * protocol.eval_episodes})
    return run
