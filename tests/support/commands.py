"""The console scripts as subprocesses, with ``tests/`` on the child's path (for the tiny env)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def script(name: str, module: str) -> list[str]:
    """The installed console script, else its module (an uninstalled checkout)."""
    found = shutil.which(name)
    return [found] if found else [sys.executable, "-m", module]


def noisy_eval(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [*script("noisy-eval", "leaderboard.harness.cli"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def leaderboard(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*script("noisy-leaderboard", "leaderboard.cli"), *args], capture_output=True, text=True, timeout=240
    )
