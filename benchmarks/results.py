"""Benchmark results as data: one JSON file per measurement under ``benchmarks/results/``.

Every file holds what produced it (the command, the commit, the date, the machine and the library
versions) beside the measured values, so a docs table generated from it says where each number
came from. A new measurement replaces the old file; git keeps the history.

    from results import write_result        # a benchmark script's directory is on its path
    write_result("behaviour", {"agents": {...}})
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from leaderboard.cli_checks import read_result_file, result_path

RESULTS = Path(__file__).resolve().parent / "results"
LIBRARIES = ("torch", "numpy", "mujoco", "dm-control", "gymnasium", "scikit-learn", "noisy-control")


def _commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "-C", str(RESULTS.parent), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None


def _dirty() -> bool | None:
    """Whether tracked files differ from the commit (then the commit alone did not give the numbers)."""
    try:
        out = subprocess.run(
            ["git", "-C", str(RESULTS.parent), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True, text=True, timeout=10,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return None
    return bool(out.stdout.strip()) if out.returncode == 0 else None


def provenance() -> dict[str, Any]:
    """The command, commit (and whether the tree had uncommitted changes), date (UTC), machine and
    library versions of this process."""
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    cpu = platform.processor() or platform.machine()
    try:
        model = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    except (OSError, StopIteration):
        model = cpu
    return {
        "command": " ".join(["python", *sys.argv]),
        "commit": _commit(),
        "dirty": _dirty(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {
            "cpu": model,
            "cores": os.cpu_count(),
            "system": platform.system(),
            "python": sys.version.split()[0],
        },
        "versions": versions,
    }


def write_result(name: str, values: dict[str, Any], folder: Path = RESULTS) -> Path:
    """Write ``folder/name.json``: the provenance and ``values``; ValueError when
    ``name`` is not a plain file name (a path or ``..`` would leave ``folder``) or names a link or
    something else than a regular file (it is not replaced)."""
    path = result_path(folder, name, "result name")
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**provenance(), **values}, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    return path


def read_result(name: str, folder: Path = RESULTS) -> dict[str, Any]:
    """``folder/name.json`` through the checks every reader of result files shares (a regular
    file of at most ``MAX_RESULT_BYTES``, JSON, one object, not nested deep)."""
    return read_result_file(result_path(folder, name, "result name"), f"run the benchmark that writes {name}.json")
