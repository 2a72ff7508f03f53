"""Hand-made run directories whose answer is known, for the leaderboard's tests."""

from __future__ import annotations

import json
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


def set_config(run: RunDir, **changes: object) -> None:
    """``run``'s config.json with ``changes`` over it (a hand edit, as a test needs one)."""
    run.config_path.write_text(json.dumps(run.read_config() | changes))


def evaluation_of(run: RunDir, checkpoint: str) -> None:
    """``run`` made an --eval-only run of ``checkpoint``: its last row alone, as noisy-eval writes it."""
    last = run.evals_path.read_text().splitlines()[-1]
    run.evals_path.write_text(last + "\n")
    set_config(run, eval_only={"checkpoint": checkpoint})
