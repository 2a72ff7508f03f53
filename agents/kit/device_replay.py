"""The replay kept in the agent's device memory (``replay_on_device=True``): on a GPU each batch is
gathered where it is used, with no host gather and no host-to-device copy of 2,500 frames per
update.

Same layout, windows and file format as ``agents.kit.replay.ReplayBuffer`` (the window indices come
from the same generator draws, so a run gives the same batches either way, and a replay saved by
one loads into the other); arrays are torch tensors: obs (N, H, W, 3) uint8, action (N, A)
float32, reward (N,) float32, is_first (N,) bool, is_terminal (N,) bool. Unlike the host replay,
the whole capacity is allocated up front: 1M 64x64x3 frames take 11.5 GiB of device memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from agents.kit.replay import ReplayBuffer


class DeviceReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` with tensors on ``device``; ``sample`` returns tensors there."""

    def __init__(
        self, capacity: int, obs_shape: tuple[int, ...], action_size: int, device: torch.device | str = "cpu"
    ) -> None:
        self.device = torch.device(device)
        super().__init__(capacity, obs_shape, action_size)

    def _allocate(self, shape: tuple[int, ...], dtype: type) -> torch.Tensor:  # type: ignore[override]
        return torch.zeros(shape, dtype=torch.from_numpy(np.zeros(0, dtype)).dtype, device=self.device)

    def _stored(self, values: Any) -> torch.Tensor:  # type: ignore[override]
        return torch.as_tensor(np.asarray(values), device=self.device)

    def _host(self, array: torch.Tensor) -> np.ndarray:  # type: ignore[override]
        return array.cpu().numpy()

    def gather(self, index: np.ndarray, first: int | tuple) -> dict[str, torch.Tensor]:  # type: ignore[override]
        return super().gather(torch.from_numpy(index).to(self.device), first)
