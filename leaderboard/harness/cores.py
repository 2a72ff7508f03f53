"""How many CPU cores a run may use, and how runs side by side share them.

``workers`` gives each worker process its share; ``cli`` and the benchmarks size evaluation
workers by ``available_cores``.
"""

from __future__ import annotations

import os
import sys


def available_cores() -> int:
    """The CPU cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def share_cores(threads: int) -> None:
    """Give this worker process ``threads`` intra-op threads (torch, OpenMP, MKL), unless the
    user set them: N runs side by side on C cores each take C // N, as N processes with C threads
    each thrash (measured: a smoke run's updates several times slower)."""
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, str(threads))
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(int(os.environ["OMP_NUM_THREADS"]))
