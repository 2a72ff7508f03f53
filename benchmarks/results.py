"""Benchmark results as data: one JSON file per measurement under ``benchmarks/results/``.

Every file holds what produced it (the command, the commit, the date, the machine and the library
versions) beside the measured values, so a docs table generated from it says where each number
came from. A new measurement replaces the old file; git keeps the history.

    from results import write_result        # a benchmark script's directory is on its path
    write_result("behaviour", {"agents": {...}})
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shlex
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
        "command": shlex.join(["python", *sys.argv]),  # a value with a space or a quote reruns as given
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


def writer_of(command: object) -> str:
    """The script a result file's ``command`` ran (``python benchmarks/x.py ...`` -> ``x.py``;
    ``python -m benchmarks.x ...`` -> ``x.py``)."""
    words = command.split() if isinstance(command, str) else []
    if len(words) > 2 and words[1] == "-m":
        return words[2].rsplit(".", 1)[-1] + ".py"
    return Path(words[1]).name if len(words) > 1 else ""


def check_result_name(name: str, folder: Path = RESULTS, flag: str = "--results") -> Path:
    """``result_path``, and refused when the file there holds another script's results (its
    recorded command ran another script): replacing it would turn, say, the eval-speed table's
    file into a learning curve's, and every reader of it would fail or misread it."""
    try:
        path = result_path(folder, name, flag)
        there = path.is_file()
    except OSError as error:  # a name too long for the file system, say
        raise ValueError(f"{flag} {name[:60]!r}: {error.strerror}; give a shorter plain file name") from None
    if there:
        try:
            recorded = writer_of(read_result_file(path).get("command"))
        except (OSError, ValueError):
            recorded = ""  # unreadable (too deep, too large, no object): replacing it loses nothing a reader could use
        mine = Path(sys.argv[0]).name  # a benchmark run as a script; not `python -m` (pytest, say)
        if recorded and mine.endswith(".py") and mine != "__main__.py" and recorded != mine:
            raise ValueError(
                f"{flag} {name}: {path} holds the results of {recorded}, not {mine}; give another name "
                "(or remove that file first)"
            )
    return path


def add_results_flag(parser: argparse.ArgumentParser, help: str = "also write benchmarks/results/NAME.json") -> None:
    """``--results NAME`` on ``parser``, checked as it is parsed (so before any measurement): a name
    that is not a plain file name, ``''`` included, or that names another script's results is a
    usage error naming the flag, not a file written elsewhere or a flag silently ignored."""
    parser.add_argument("--results", metavar="NAME", type=_checked_result_name, help=help)


def _checked_result_name(name: str) -> str:
    try:
        check_result_name(name)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return name


def write_result(name: str, values: dict[str, Any], folder: Path = RESULTS) -> Path:
    """Write ``folder/name.json``: the provenance and ``values``; ValueError when
    ``name`` is not a plain file name (a path or ``..`` would leave ``folder``), names a link or
    something else than a regular file (it is not replaced), or another script's results."""
    path = check_result_name(name, folder, "result name")
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**provenance(), **values}, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    return path


def read_result(name: str, folder: Path = RESULTS) -> dict[str, Any]:
    """``folder/name.json`` through the checks every reader of result files shares (a regular
    file of at most ``MAX_RESULT_BYTES``, JSON, one object, not nested deep)."""
    return read_result_file(result_path(folder, name, "result name"), f"run the benchmark that writes {name}.json")
