"""On-disk cache of decoded or generated clips as uint8 .npy files, plus a small in-memory LRU.

Decoding a 300-frame clip costs 160-370 ms; loading it pre-decoded at 64x64 grey costs ~2.5 ms
which is what keeps a reset that switches video under 5 ms.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from noisy_control.fileio import atomic_save_npy

CACHE_VERSION = 2  # bump when clip bytes change (decoder or procedural generator)
CACHE_ENV_VAR = "NOISY_CONTROL_CACHE_DIR"


def cache_root() -> Path:
    """``$NOISY_CONTROL_CACHE_DIR``, else ``$XDG_CACHE_HOME/noisy-control``, else ``~/.cache/noisy-control``."""
    if os.environ.get(CACHE_ENV_VAR):
        return Path(os.environ[CACHE_ENV_VAR])
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "noisy-control"


def cache_key(**fields: Any) -> str:
    """A stable name for a clip from everything that determines its bytes."""
    text = json.dumps({"cache_version": CACHE_VERSION, **fields}, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:20]


class ClipCache:
    """Clips by key: memory first, then disk, else built by a function and stored in both."""

    def __init__(self, directory: Path, memory_clips: int = 32) -> None:
        self.directory = directory
        self.memory_clips = memory_clips
        self._memory: OrderedDict[str, np.ndarray] = OrderedDict()

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.npy"

    def contains(self, key: str) -> bool:
        return key in self._memory or self.path(key).exists()

    def get(self, key: str, build: Callable[[], np.ndarray]) -> np.ndarray:
        if key in self._memory:
            self._memory.move_to_end(key)
            return self._memory[key]
        path = self.path(key)
        try:
            clip = np.load(path)
        except (FileNotFoundError, ValueError, OSError, EOFError):  # absent, empty or torn: rebuild
            clip = np.ascontiguousarray(build())
            atomic_save_npy(path, clip)
        clip.setflags(write=False)
        self._memory[key] = clip
        if len(self._memory) > self.memory_clips:
            self._memory.popitem(last=False)
        return clip
