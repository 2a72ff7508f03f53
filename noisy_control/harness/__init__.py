"""The evaluation harness behind ``noisy-eval``: the paper's protocol, run directories, backends.

Light to import (no gymnasium, torch or ray until a run starts); the public pieces::

    from noisy_control.harness import Protocol, get_protocol, get_suite, RunSpec, run_all, evaluate
"""

from __future__ import annotations

from noisy_control.harness.protocol import PROTOCOLS, Protocol, Suite, get_protocol, get_suite, suites
from noisy_control.harness.records import EvalRecord, episode_seed, evaluate, run_episodes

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
