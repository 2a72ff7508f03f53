"""A replay buffer of uint8 frames stored once, sampling fixed-length sequences.

Step i holds o_i, the action a_{i-1} that led to it (zero at an episode start), the reward r_i
received on arriving at o_i (zero at a start), ``is_first`` and ``is_terminal`` (o_i ended its
episode by termination, not by a time limit). Sequences may cross an episode
boundary: ``is_first`` marks where the world model resets its latent, so no step is wasted and
no padding is stored. Memory: frames plus (A + 1) float32 and two bools per step, e.g. 12,288 +
26 bytes per 64x64x3 frame with 6 action dims (1.002x the raw frames).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from noisy_control.fileio import check_regular_file

# The stored arrays, one row per step, as `save` writes them.
ARRAYS = ("obs", "action", "reward", "is_first", "is_terminal")


class ReplayBuffer:
    """Ring buffer of ``capacity`` steps. Arrays: obs (N, H, W, 3) uint8, action (N, A) float32,
    reward (N,) float32, is_first (N,) bool, is_terminal (N,) bool. ``sample`` returns dict of
    (B, T, ...) arrays."""

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], action_size: int) -> None:
        if capacity < 2:
            raise ValueError(f"replay capacity must be >= 2 (got {capacity})")
        self.capacity = int(capacity)
        # np.zeros maps untouched pages lazily (calloc/mmap): resident memory follows the steps
        # actually stored (1.0x the frames), with no copies; the capacity must fit in RAM.
        self.obs = self._allocate((self.capacity, *obs_shape), np.uint8)
        self.action = self._allocate((self.capacity, action_size), np.float32)
        self.reward = self._allocate((self.capacity,), np.float32)
        self.is_first = self._allocate((self.capacity,), np.bool_)
        self.is_terminal = self._allocate((self.capacity,), np.bool_)
        self.position = 0  # next index written
        self.size = 0

    # -- where the arrays live (``agents.kit.device_replay`` keeps them on a torch device) -----------
    def _allocate(self, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        return np.zeros(shape, dtype)

    def _stored(self, values: np.ndarray) -> np.ndarray:
        """``values`` as the arrays hold them (what ``add`` and ``load`` write)."""
        return values

    def _host(self, array: np.ndarray) -> np.ndarray:
        """A stored slice as a NumPy array (what ``save`` writes)."""
        return array

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: float, is_first: bool, is_terminal: bool = False
    ) -> None:
        i = self.position
        self.obs[i] = self._stored(obs)
        self.action[i] = self._stored(action)
        self.reward[i] = reward
        self.is_first[i] = is_first
        self.is_terminal[i] = is_terminal
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def __len__(self) -> int:
        return self.size

    def bytes_per_step(self) -> int:
        return sum(getattr(self, key)[0].nbytes for key in ARRAYS)

    def sample(
        self, batch_size: int, length: int, rng: np.random.Generator, time_major: bool = False
    ) -> dict[str, np.ndarray]:
        """``batch_size`` windows of ``length`` consecutive steps, uniformly over valid starts:
        arrays (B, T, ...), or (T, B, ...) with ``time_major`` (gathered so, contiguous: no
        transposed copy later).

        The first step of every window is flagged ``is_first`` (the model starts from a zero
        latent there, as Dreamer does). Windows never cross the ring's write position.
        """
        index = self.window_index(batch_size, length, rng, time_major)
        return self.gather(index, 0 if time_major else (slice(None), 0))

    def window_index(
        self, batch_size: int, length: int, rng: np.random.Generator, time_major: bool = False
    ) -> np.ndarray:
        """Ring indices of ``sample``'s windows: (B, T), or (T, B) contiguous with ``time_major``."""
        if self.size < length:
            raise ValueError(f"replay holds {self.size} steps, fewer than the sequence length {length}")
        starts = rng.integers(0, self.size - length + 1, batch_size)
        oldest = self.position if self.size == self.capacity else 0
        index = (oldest + starts[:, None] + np.arange(length)[None]) % self.capacity
        return np.ascontiguousarray(index.T) if time_major else index

    def gather(self, index: np.ndarray, first: int | tuple) -> dict[str, np.ndarray]:
        """The arrays at ``index``, with ``is_first`` set at ``first`` (each window's first step)."""
        is_first = self.is_first[index]  # fancy indexing copies: the stored flags stay as they are
        is_first[first] = True
        return {
            "obs": self.obs[index],
            "action": self.action[index],
            "reward": self.reward[index],
            "is_first": is_first,
            "is_terminal": self.is_terminal[index],
        }

    # -- persistence (npz, no pickle) ---------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write the filled part as stored (views, no copy: the frames can be gigabytes) and the ring's position.

        ``path`` may be a path or an open binary file.
        """
        n = self.size
        arrays = {key: self._host(getattr(self, key)[:n]) for key in ARRAYS}
        np.savez(path, **arrays, capacity=np.int64(self.capacity), position=np.int64(self.position))

    @classmethod
    def load(cls, path: str | Path, **kwargs: object) -> ReplayBuffer:
        """A buffer of ``cls`` (built with ``kwargs`` besides the saved sizes) holding ``save``'s file."""
        check_regular_file(path, max_bytes=None)  # a FIFO there would block the load
        try:
            with np.load(path, allow_pickle=False) as data:
                buffer = cls(int(data["capacity"]), data["obs"].shape[1:], data["action"].shape[1], **kwargs)
                buffer._fill_from(data)
        except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError, IndexError) as error:
            # numpy's own words name no file ("File is not a zip file", "capacity is not a file in the archive")
            first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise ValueError(f"{path}: not readable as a saved replay ({first})") from None
        return buffer

    def _fill_from(self, data: np.lib.npyio.NpzFile) -> None:
        n = len(data["reward"])
        for key in ARRAYS:
            if key == "is_terminal" and key not in data:  # replays from before the flag: no terminations
                continue
            getattr(self, key)[:n] = self._stored(data[key])
        self.position = int(data["position"]) if "position" in data else n % self.capacity
        self.size = n
