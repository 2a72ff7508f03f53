"""Aggregates on a scale that means something: each final return over its episode's maximum
return (every env of this package pays at most 1 per env step), so the synthetic dot's returns
are fractions and no optimality gap is 0 for every policy; raw returns of an env outside the
package get no optimality gap at all."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.rundirs import make_run

from leaderboard import aggregates, cli, metrics
from leaderboard.records import load_runs
from noisy_control.registry import lookup

DOT = "NoisySynthetic/Dot-diverse-v0"


def test_the_maximum_return_is_the_episode_length_in_env_steps() -> None:
    import gymnasium as gym

    env = gym.make(DOT, episode_length=40, num_distractors=0)
    env.reset(seed=0)
    env.unwrapped._dot[:] = env.unwrapped._target  # on the target from the start: the best episode
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(np.zeros(2, np.float32))
        total, done = total + reward, terminated or truncated
    assert total == pytest.approx(40.0) == metrics.max_return(DOT, 40)
    assert metrics.max_return(DOT) == lookup(DOT)[0].kwargs["episode_length"] == 200
    assert metrics.max_return("NoisyDMC/CheetahRun-diverse-v0") == 1000.0
    assert metrics.max_return("Someone/Else-v0") is None and metrics.score_scale("Someone/Else-v0") == 1.0


def _smoke_runs(tmp_path: Path, env_id: str, finals: dict[str, float]) -> list:
    for agent, final in finals.items():
        make_run(tmp_path / "runs", env_id, agent, 0, final, protocol_name="smoke")
    return load_runs(tmp_path / "runs")[0]


def test_the_smoke_tables_gap_is_each_policys_shortfall_below_the_best_episode(tmp_path: Path) -> None:
    """The smoke protocol's episodes are 100 env steps long: returns of 33 and 72 are 0.33 and 0.72."""
    result = aggregates.compute(_smoke_runs(tmp_path, DOT, {"ours": 72.0, "random": 33.0}), reps=50)
    assert result.unit == "return / maximum return"
    gap = result.values["optimality gap"]
    assert gap["ours"][0] == pytest.approx(0.28) and gap["random"][0] == pytest.approx(0.67)
    assert result.values["mean"]["ours"][0] == pytest.approx(0.72)


def test_the_run_configs_episode_length_decides_the_scale(tmp_path: Path) -> None:
    run = _smoke_runs(tmp_path, DOT, {"ours": 50.0})[0]
    longer = {"test_env_spec": {"kwargs": {"episode_length": 200}}, "env_kwargs": {"episode_length": 200}}
    config = json.loads(run.run_dir.config_path.read_text()) | longer
    run.run_dir.config_path.write_text(json.dumps(config))
    result = aggregates.compute(load_runs(tmp_path / "runs")[0], reps=50)
    assert result.values["mean"]["ours"][0] == pytest.approx(0.25)


def test_raw_returns_get_no_optimality_gap(tmp_path: Path) -> None:
    result = aggregates.compute(_smoke_runs(tmp_path, "Someone/Else-v0", {"ours": 72.0, "random": 33.0}), reps=50)
    assert result.unit == "raw return" and "optimality gap" not in result.values
    assert any("optimality gap left out" in note for note in result.notes)
    assert result.values["mean"]["ours"][0] == pytest.approx(72.0)


def test_the_quick_starts_table_prints_the_scale(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _smoke_runs(tmp_path, DOT, {"ours": 72.0})
    assert cli.main([str(tmp_path / "runs"), "--bootstrap-reps", "50"]) == 0
    out = capsys.readouterr().out
    assert "scores = return / maximum return" in out and "| ours | 0.280 | [0.280, 0.280] |" in out
