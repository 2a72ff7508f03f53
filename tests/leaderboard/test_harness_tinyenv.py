"""The tiny pixel env of the harness tests follows the conventions the harness relies on."""

from __future__ import annotations

import gymnasium
import numpy as np
from support.tinyenv import ENV_ID


def test_tiny_env_follows_the_conventions() -> None:
    env = gymnasium.make(ENV_ID, split="test", episode_length=10)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (16, 16, 3) and obs.dtype == np.uint8
    steps = 0
    while True:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        assert not terminated
        if truncated:
            break
    assert steps == 5  # 10 env steps at action repeat 2
