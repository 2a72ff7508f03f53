"""The synthetic env and helpers the ``ours`` training tests share (tests/agents/test_agents_training.py
for the mechanics after a brief training, tests/agents/test_agents_learning.py for what a longer
one learns)."""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np
import torch

ENV_ID = "NoisySynthetic/Dot-diverse-v0"
# Two distractors (default 4): with 4 the world model needs more updates than a test can afford.
ENV_KWARGS = {"num_distractors": 2}


def make_env(**kwargs) -> gym.Env:
    return gym.make(ENV_ID, **{**ENV_KWARGS, **kwargs})


@contextmanager
def one_thread() -> Iterator[None]:
    """One torch intra-op thread for the block, restored afterwards: two threads on a 2-core
    machine shared with other jobs thrash (10x slower)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def train_ours(env_steps: int) -> tuple[Any, torch.nn.Module]:
    """An ``ours`` debug agent trained ``env_steps`` on the tests' env (one thread), and a copy of
    its world model before training."""
    from agents.ours import OursAgent

    with one_thread():
        agent = OursAgent.build(make_env(), OursAgent.config_preset("debug"))
        untrained = copy.deepcopy(agent.world_model)
        agent.learn(env_steps, eval_every=1000)
    return agent, untrained


def mean_return(policy: Callable, env: gym.Env, episodes: int = 5) -> float:
    """Mean return of ``policy(obs, state) -> (action, state)`` on ``env`` over episodes seeded
    1000, 1001, ..."""
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=1000 + i)
        state, done, total = None, False, 0.0
        while not done:
            action, state = policy(obs, state)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))
