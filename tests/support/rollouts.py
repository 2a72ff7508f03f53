"""A seeded rollout's fingerprint, for same-seed-same-bytes checks (in this process or another)."""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np


def rollout_digest(env: gym.Env, seed: int, steps: int = 4) -> tuple[str, list[np.ndarray]]:
    """Hash of every observation and the true states of a short seeded rollout."""
    digest = hashlib.sha256()
    obs, info = env.reset(seed=seed)
    action_rng = np.random.default_rng(seed)
    digest.update(obs.tobytes())
    states = [info["state"]]
    for _ in range(steps):
        action = action_rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, _, _, _, info = env.step(action)
        digest.update(obs.tobytes())
        states.append(info["state"])
    return digest.hexdigest(), states
