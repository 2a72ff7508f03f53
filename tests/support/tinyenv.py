"""A 16x16x3 pixel env for the harness tests.

Made with ``gymnasium.make("support.tinyenv:HarnessTiny-v0", split=..., episode_length=...)``:
Gymnasium imports this module first, so subprocesses and Ray workers find it when ``tests/`` is
on PYTHONPATH. It follows the NoisyDMC conventions the harness relies on (split, episode_length in
env steps, action_repeat, truncation only, Box[-1, 1] actions, uint8 HxWx3 observations).
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

ENV_ID = "support.tinyenv:HarnessTiny-v0"


class TinyDotEnv(gymnasium.Env):
    """Move a dot towards the centre; reward = 1 - distance, summed over the action repeat."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        split: str = "train",
        episode_length: int = 50,
        action_repeat: int = 2,
        step_delay: float = 0.0,
        variant: str = "diverse",
    ) -> None:
        if split not in ("train", "test"):
            raise ValueError(f"split must be train or test, got {split!r}")
        self.split, self.action_repeat, self.step_delay = split, action_repeat, step_delay
        self.max_decisions = max(episode_length // action_repeat, 1)
        self.observation_space = spaces.Box(0, 255, (16, 16, 3), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._pos = np.zeros(2)
        self._t = 0
        self._noise_rng = np.random.default_rng(0)

    def _obs(self) -> np.ndarray:
        # Background "video": noise from a stream that depends on the split (train != test).
        frame = self._noise_rng.integers(0, 60, (16, 16, 3), dtype=np.uint8)
        x, y = np.clip(((self._pos + 1) / 2 * 15).round().astype(int), 0, 15)
        frame[y, x] = 255
        return frame

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        offset = 1 if self.split == "test" else 0
        self._noise_rng = np.random.default_rng([int(self.np_random.integers(2**31)), offset])
        self._pos = self.np_random.uniform(-1, 1, 2)
        self._t = 0
        return self._obs(), {"state": self._pos.copy()}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1, 1)
        reward = 0.0
        for _ in range(self.action_repeat):
            self._pos = np.clip(self._pos + 0.1 * action, -1, 1)
            reward += 1.0 - float(np.linalg.norm(self._pos)) / np.sqrt(2)
        if self.step_delay:
            time.sleep(self.step_delay)  # lets the resume test kill a run mid-way
        self._t += 1
        return self._obs(), reward, False, self._t >= self.max_decisions, {"state": self._pos.copy()}

    def render(self) -> np.ndarray:
        return self._obs()


if "HarnessTiny-v0" not in gymnasium.registry:
    gymnasium.register("HarnessTiny-v0", entry_point=TinyDotEnv, kwargs={"action_repeat": 2})
