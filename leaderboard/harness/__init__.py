"""The evaluation harness behind ``noisy-eval``: the paper's protocol, run directories, backends.

Light to import (no gymnasium, torch or ray until a run starts); the public pieces::

    from leaderboard.harness import Protocol, get_protocol, get_suite, evaluate, episode_seed
    from leaderboard.harness.workers import RunSpec, run_all
"""

from __future__ import annotations

from leaderboard.harness.evaluation import EvalRecord, episode_seed, evaluate, run_episodes
from leaderboard.harness.protocol import PROTOCOLS, Protocol, Suite, get_protocol, get_suite, suites

__all__ = [
    "PROTOCOLS",
    "EvalRecord",
    "Protocol",
    "Suite",
    "episode_seed",
    "evaluate",
    "get_protocol",
    "get_suite",
    "run_episodes",
    "suites",
]
