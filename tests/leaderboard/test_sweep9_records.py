"""A run whose records contradict each other is skipped naming the file and both values, never
tabled under one of the two readings: a test env of another split or ID than the config's, rows
off the protocol's evaluations, a row of another episode count than the protocol's, and a string
where the env takes a number. What the harness writes itself still reads."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from leaderboard.harness.protocol import get_protocol
from leaderboard.records import Run, read_run
from leaderboard.rundir import RunDir
from noisy_control.fileio import append_jsonl, atomic_write_json

DOT = "NoisySynthetic/Dot-uniform-v0"
Rows = list[tuple[int, list[float]]]
SMOKE_ROWS: Rows = [(500, [10.0, 12.0]), (1000, [20.0, 22.0])]
"""The smoke protocol's rows: evaluations at 500 and 1000 env steps, 2 episodes each."""


def _run(
    tmp_path: Path,
    env_id: str = DOT,
    rows: Rows = SMOKE_ROWS,
    protocol: dict[str, Any] | None = None,
    **config: Any,
) -> RunDir:
    """A smoke-protocol run of ``env_id`` with ``rows`` (env step, returns), as noisy-eval writes
    them, its protocol and config changed by ``protocol`` and ``config``."""
    run = RunDir.for_run(tmp_path, env_id.rsplit(":", 1)[-1], "ours", 0)
    resolved = get_protocol("smoke").to_dict() | (protocol or {})
    atomic_write_json(run.config_path, {"env_id": env_id, "agent": "ours", "seed": 0, "protocol": resolved} | config)
    for step, returns in rows:
        row = {"env_step": step, "mean": sum(returns) / len(returns), "returns": returns}
        append_jsonl(run.evals_path, row | {"episode_lengths": [100] * len(returns)})
    return run


def _spec(env_id: str = DOT, **kwargs: Any) -> dict[str, Any]:
    """A ``test_env_spec`` as ``env_spec_json`` writes it (the keys these checks read)."""
    return {"id": env_id, "kwargs": {"episode_length": 100, "split": "test", **kwargs}}


def _read(run: RunDir) -> Run:
    read, problems = read_run(run)
    assert read is not None, problems
    return read


def _skipped(run: RunDir, *needles: str) -> str:
    read, problems = read_run(run)
    assert read is None
    (problem,) = problems
    assert problem.endswith("run skipped")
    for needle in needles:
        assert needle in problem
    return problem


def test_a_test_env_of_another_split_than_the_protocols_is_skipped(tmp_path: Path) -> None:
    run = _run(tmp_path, protocol={"test_split": "train"}, test_env_spec=_spec(split="test"))
    _skipped(run, str(run.config_path), "split 'test'", "protocol test_split is 'train'")


def test_the_test_split_the_harness_passes_still_reads(tmp_path: Path) -> None:
    _read(_run(tmp_path / "a", protocol={"test_split": "train"}, test_env_spec=_spec(split="train")))
    # make_env passes an env keyword split over the protocol's (older runs could give one)
    run = _run(tmp_path / "b", env_kwargs={"split": "train"}, test_env_spec=_spec(split="train"))
    assert _read(run).setup == "split=train"
    wrong = _run(tmp_path / "c", env_kwargs={"split": "train"}, test_env_spec=_spec(split="test"))
    _skipped(wrong, "split 'test'", "env_kwargs split is 'train'")


def test_a_test_env_of_another_id_than_the_configs_is_skipped(tmp_path: Path) -> None:
    run = _run(tmp_path, test_env_spec=_spec("NoisySynthetic/Dot-diverse-v0"))
    _skipped(run, str(run.config_path), "'NoisySynthetic/Dot-diverse-v0'", f"env_id is {DOT!r}")


def test_the_id_gymnasium_resolves_still_reads(tmp_path: Path) -> None:
    """The module form names the ID after its ``module:``; an ID without a version gets the
    highest registered one (what ``gymnasium.make`` does with both)."""
    module = "gymnasium.envs.classic_control:CartPole"
    _read(_run(tmp_path / "a", module + "-v1", test_env_spec=_spec("CartPole-v1")))
    _read(_run(tmp_path / "b", module, test_env_spec=_spec("CartPole-v1")))
    _skipped(_run(tmp_path / "c", module + "-v0", test_env_spec=_spec("CartPole-v1")), "'CartPole-v1'")
    _skipped(_run(tmp_path / "d", module, test_env_spec=_spec("Acrobot-v1")), "'Acrobot-v1'")


def test_rows_off_the_protocols_evaluations_are_skipped(tmp_path: Path) -> None:
    run = _run(tmp_path / "a", protocol={"eval_every": 300})
    _skipped(run, f"{run.evals_path}:1", "env_step 500", "every 300 env steps")
    between = _run(tmp_path / "b", rows=[SMOKE_ROWS[0], (750, [15.0, 15.0]), SMOKE_ROWS[1]])
    _skipped(between, f"{between.evals_path}:2", "env_step 750", "every 500 env steps, and at 1000")
    at_zero = _run(tmp_path / "c", rows=[(0, [1.0, 1.0]), *SMOKE_ROWS])  # agents never call back at 0
    _skipped(at_zero, f"{at_zero.evals_path}:1", "env_step 0")


def test_the_harness_evaluations_still_read(tmp_path: Path) -> None:
    """Every ``eval_every``, and once at a budget that is none of its multiples; an --eval-only
    row lies at its policy's steps, which no protocol's cadence bounds."""
    rows: Rows = [(step, [10.0, 10.0]) for step in (300, 600, 900, 1000)]
    assert list(_read(_run(tmp_path / "a", rows=rows, protocol={"eval_every": 300})).steps) == [300, 600, 900, 1000]
    evaluation = _run(tmp_path / "b", rows=[(750, [10.0, 10.0])], eval_only={"checkpoint": "/c/750"})
    assert _read(evaluation).policy_steps == 750


def test_a_row_of_another_episode_count_than_the_protocols_is_skipped(tmp_path: Path) -> None:
    run = _run(tmp_path, rows=[(500, [10.0, 10.0]), (1000, [20.0, 20.0])], protocol={"eval_episodes": 1})
    _skipped(run, f"{run.evals_path}:1", "2 returns", "eval_episodes is 1")


def test_a_string_where_the_env_takes_a_number_is_skipped(tmp_path: Path) -> None:
    """``gymnasium.make`` refuses ``num_distractors="5"`` (an integer keyword): no such run ran."""
    run = _run(tmp_path / "a", env_kwargs={"num_distractors": "5"})
    _skipped(run, str(run.config_path), "num_distractors '5' is a string", "takes a number (4)")
    assert _read(_run(tmp_path / "b", env_kwargs={"num_distractors": 5})).setup == "num_distractors=5"
    # a noise axis takes its level's name
    cheetah = _run(tmp_path / "c", "NoisyDMC/CheetahRun-diverse-v0", env_kwargs={"camera_noise": "hard"})
    assert _read(cheetah).setup == "camera_noise=0.3"


def test_a_string_never_shares_a_numbers_label(tmp_path: Path) -> None:
    """An ID from outside this package takes whatever its env takes: "5" and 5 are two setups."""
    module = "gymnasium.envs.classic_control:CartPole-v1"
    text = _read(_run(tmp_path / "a", module, env_kwargs={"sutton_barto_reward": "5"})).setup
    number = _read(_run(tmp_path / "b", module, env_kwargs={"sutton_barto_reward": 5})).setup
    assert (text, number) == ('sutton_barto_reward="5"', "sutton_barto_reward=5")
    assert _read(_run(tmp_path / "c", module, env_kwargs={"name": "fast"})).setup == "name=fast"
