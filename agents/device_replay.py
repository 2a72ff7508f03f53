"""The replay kept in the agent's device memory (``replay_on_device=True``): on a GPU each batch is
gathered where it is used, with no host gather and no host-to-device copy of 2,500 frames per
update.

Same layout, windows and file format as ``agents.replay.ReplayBuffer`` (the window indices come
from the same generator draws, so a run gives the same batches either way, and a replay saved by
one loads into the other); arrays are torch tensors: obs (N, H, W, 3) uint8, action (N, A)
float32, reward (N,) float32, is_first (N,) bool, is_terminal (N,) bool. Unlike the host replay,
the whole capacity is allocated up front: 1M 64x64x3 frames take 11.5 GiB of device memory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from agents.replay import ReplayBuffer


class DeviceReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` with tensors on ``device``; ``sample`` returns tensors there."""

    def __init__(
        self, capacity: int, obs_shape: tuple[int, ...], action_size: int, device: torch.device | str = "cpu"
    ) -> None:
        if capacity < 2:
            raise ValueError(f"replay capacity must be >= 2 (got {capacity})")
        self.capacity = int(capacity)
        self.device = torch.device(device)
        zeros = lambda shape, dtype: torch.zeros(shape, dtype=dtype, device=self.device)  # noqa: E731
        self.obs = zeros((self.capacity, *obs_shape), torch.uint8)
        self.action = zeros((self.capacity, action_size), torch.float32)
        self.reward = zeros(self.capacity, torch.float32)
        self.is_first = zeros(self.capacity, torch.bool)
        self.is_terminal = zeros(self.capacity, torch.bool)
        self.position = 0
        self.size = 0

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: float, is_first: bool, is_terminal: bool = False
    ) -> None:
        i = self.position
        self.obs[i] = torch.from_numpy(np.asarray(obs))
        self.action[i] = torch.from_numpy(np.asarray(action, np.float32))
        self.reward[i] = reward
        self.is_first[i] = is_first
        self.is_terminal[i] = is_terminal
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def bytes_per_step(self) -> int:
        arrays = (self.obs, self.action, self.reward, self.is_first, self.is_terminal)
        return sum(a[0].numel() * a.element_size() for a in arrays)

    def gather(self, index: np.ndarray, first: int | tuple) -> dict[str, torch.Tensor]:  # type: ignore[override]
        return super().gather(torch.from_numpy(index).to(self.device), first)

    def save(self, path: str | Path) -> None:
        n = self.size
        host = {
            key: getattr(self, key)[:n].cpu().numpy() for key in ("obs", "action", "reward", "is_first", "is_terminal")
        }
        np.savez(path, **host, capacity=np.int64(self.capacity), position=np.int64(self.position))

    @classmethod
    def load(cls, path: str | Path, device: torch.device | str = "cpu") -> DeviceReplayBuffer:  # type: ignore[override]
        with np.load(path, allow_pickle=False) as data:
            buffer = cls(int(data["capacity"]), data["obs"].shape[1:], data["action"].shape[1], device)
            buffer._fill_from(data)
        return buffer

    def _write(self, key: str, n: int, values: np.ndarray) -> None:
        getattr(self, key)[:n] = torch.from_numpy(values).to(self.device)
