"""Evaluation in parallel: a vector env of spawned copies plays the same seeded episodes as the
serial loop, with one batched predict per step."""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch
from support.tinyenv import ENV_ID as TINY_ENV_ID

from agents.zoo import agent_class
from leaderboard.harness import cli
from leaderboard.harness.evaluation import make_vector_env, run_episodes, run_episodes_parallel
from leaderboard.harness.factory import make_env

ENV_ID, KWARGS = "NoisySynthetic/Dot-diverse-v0", {"num_distractors": 2}


def _envs(workers: int):
    env = make_env(ENV_ID, "test", None, KWARGS)
    return env, make_vector_env(functools.partial(make_env, ENV_ID, "test", None, KWARGS), workers)


def test_parallel_episodes_match_the_serial_loop() -> None:
    """5 episodes on 2 copies (the last round has a spare episode): the same episodes, returns equal
    up to the float rounding of a batched forward pass."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    env, vector_env = _envs(2)
    try:
        cls = agent_class("ours")
        agent = cls.build(env, cls.config_preset("debug"))
        serial, serial_lengths = run_episodes(agent, env, 0, 3, 5)
        parallel, parallel_lengths = run_episodes_parallel(agent, vector_env, 0, 3, 5, True, 2)
        assert parallel_lengths == serial_lengths == [200] * 5
        np.testing.assert_allclose(parallel, serial, rtol=1e-5)
        assert len(set(np.round(serial, 3))) == 5  # five different episodes, not one repeated
        # A policy without recurrent state, exactly: the random agent's deterministic action.
        random = agent_class("random")
        centre = random.build(env, dataclasses.replace(random.config_preset("debug"), deterministic_action="center"))
        assert run_episodes_parallel(centre, vector_env, 1, 0, 3, True, 2)[0] == run_episodes(centre, env, 1, 0, 3)[0]
        # The sampling random agent too: each episode's actions come from its own stream.
        sampling = functools.partial(random.build, env, random.config_preset("debug"))
        sampled, _ = run_episodes_parallel(sampling(), vector_env, 1, 0, 3, False, 2)
        assert sampled == run_episodes(sampling(), env, 1, 0, 3, False)[0]
        assert len(set(sampled)) == 3
    finally:
        vector_env.close()
        env.close()
        torch.set_num_threads(threads)


def test_harness_evaluates_in_parallel_with_the_serial_returns(tmp_path: Path) -> None:
    rows = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        # 600 env steps: an evaluation before the first update and one after a burst (the smoke
        # protocol's 1000 cost two minutes for the pair, with nothing more to compare).
        argv = ["--protocol", "smoke", "--total-steps", "600", "--eval-every", "300", "--out", str(out),
                "--no-progress", "--eval-workers", str(workers)]  # fmt: skip
        assert cli.main([*argv, "--probe-episodes", "0"]) == 0
        path = next(out.rglob("evals.jsonl"))
        rows[workers] = [json.loads(line) for line in path.read_text().splitlines()]
    assert [r["env_step"] for r in rows[1]] == [r["env_step"] for r in rows[2]]
    for serial, parallel in zip(rows[1], rows[2], strict=True):
        np.testing.assert_allclose(parallel["returns"], serial["returns"], rtol=1e-5)


class _Still:
    """A policy without state: the zero action for every copy."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), None


def test_copies_that_do_not_answer_fail_with_what_was_awaited(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NOISY_EVAL_WORKER_TIMEOUT", "0.5")
    factory = functools.partial(gymnasium.make, TINY_ENV_ID, step_delay=5.0)
    vector_env = make_vector_env(factory, 2)
    try:
        with pytest.raises(TimeoutError, match=r"2 evaluation processes did not answer step within 0.5 s"):
            run_episodes_parallel(_Still(), vector_env, 0, 0, 2)
    finally:
        vector_env.close(terminate=True)
