"""Keep freed host memory in the process, so an update's large tensors reuse pages already mapped.

An update on a CPU allocates and frees tensors of many MB each (a batch of decoded frames,
(T, B, 4, 64, 64) floats, is 16 MB at the ``debug`` size): above glibc's mmap threshold every one
is a fresh ``mmap`` whose pages fault in one by one on first touch, and each ``free`` returns them
to the OS. Raising the mmap and trim thresholds keeps those pages in malloc's heap for the next
update, which removes most minor page faults and the system time they cost
(``benchmarks/run_profile.py`` measures the run). The process's resident memory then stays
near its peak instead of falling between updates. glibc only; elsewhere a no-op.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 1 << 30
"""Allocations above this still get their own mapping (and are given back when freed)."""
TRIM_THRESHOLD_BYTES = 2**31 - 1
"""Free memory at the heap's top kept before it is given back to the OS."""


@functools.cache
def keep_freed_memory() -> bool:
    """Set glibc's thresholds once per process; True when they were set (False: not glibc)."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):  # musl, macOS, Windows: no mallopt
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )
