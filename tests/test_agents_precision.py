"""The mixed-precision path (bf16 autocast, what CUDA runs use) also runs on the CPU."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from agents.zoo import agent_class


@pytest.mark.parametrize("name", ["ours", "dreamer"])
def test_bf16_autocast_training_gives_finite_losses(name: str) -> None:
    env = gym.make("NoisySynthetic/Dot-diverse-v0")
    cls = agent_class(name)
    agent = cls.build(env, dataclasses.replace(cls.config_preset("debug"), precision="bf16", device="cpu"))
    assert agent.use_bf16
    agent.learn(600)  # 500 random prefill steps, then real updates under autocast
    assert agent.updates > 0
    assert all(np.isfinite(float(value)) for value in agent.metrics().values())
    action, _ = agent.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.dtype == np.float32 and np.all(np.abs(action) <= 1)
