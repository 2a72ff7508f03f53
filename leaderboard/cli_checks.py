"""Flag checks and result-file reading shared by the command lines, the scripts and the benchmarks.

``noisy-eval`` (``leaderboard.harness.cli``) checks its flags before anything runs and turns every
error into one line (``noisy_control.clierrors.run_cli``); the scripts of ``scripts/`` and
``benchmarks/`` use the same checks from here, so that a bad value gives the same kind of message
everywhere: the flag or file, what was wrong, and the way out, before anything is written.

What a check here guarantees: the value is of the kind and within the bounds named; a name given
for a file stays inside its folder; a result file read is a regular file of at most
``MAX_RESULT_BYTES``, valid UTF-8 JSON, an object, and nested at most ``MAX_RESULT_DEPTH`` deep.
What it does not: that the numbers inside a result file are right (a table shows what the file says).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from noisy_control.clierrors import DEBUG_HELP, run_cli
from noisy_control.clierrors import home_text as home_text  # the path flags' types, re-exported
from noisy_control.clierrors import path_value as path_value
from noisy_control.fileio import check_regular_file, loads

__all__ = [
    "DEBUG_HELP",
    "MAX_RESULT_BYTES",
    "MAX_RESULT_DEPTH",
    "MAX_SEED",
    "MAX_SEED_COUNT",
    "ResultFileError",
    "check_env_imports",
    "check_no_dangling_parent",
    "check_output_folder",
    "integer",
    "read_result_file",
    "result_path",
    "run_cli",
    "seeds",
]

MAX_SEED = 2**32 - 1  # numpy's SeedSequence entropy and every config's seed field (as noisy-eval)
MAX_SEED_COUNT = 1_000  # each seed is a run of every agent; the paper runs 3
# The committed result files are at most 0.6 MB. Reading and rendering one costs about 25 bytes of
# memory per byte and 0.15 s per MB (a 200 MB file: 30 s and 4.9 GB), so 64 MB is a hundred times
# the largest and costs at most about 10 s and 1.6 GB.
MAX_RESULT_BYTES = 64 * 2**20
# The committed result files nest 7 deep; deeper nesting is no result of ours, and a few hundred
# levels exhaust Python's recursion limit in whoever walks the data.
MAX_RESULT_DEPTH = 32


def integer(flag: str, low: int | None = None, high: int | None = None, why: str = "") -> Callable[[str], int]:
    """An argparse ``type`` for a whole number in [low, high], its error naming ``flag`` (and
    ``why``: what a value outside costs or means)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} takes a whole number, got {text!r}") from None
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = (
                f"in [{low}, {high}]"
                if low is not None and high is not None
                else f">= {low}"
                if low is not None
                else f"<= {high}"
            )
            raise argparse.ArgumentTypeError(
                f"{flag} takes a whole number {bounds}{f' ({why})' if why else ''}, got {value}"
            )
        return value

    parse.__name__ = flag  # argparse names the type in its own messages
    return parse


def seeds(text: str) -> list[int]:
    """``--seeds``: ``noisy-eval``'s rule (``leaderboard.harness.cli.parse_seeds``: ``3`` is seeds
    0, 1, 2, ``0,4,7`` those, each once, in [0, MAX_SEED], a count at most MAX_SEED_COUNT)."""
    from leaderboard.harness.arguments import parse_seeds

    return parse_seeds(text.strip())


ENV_IMPORTS_HELP = "accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)"


def add_env_imports_flag(parser: argparse.ArgumentParser) -> None:
    """``--allow-env-imports``, which ``check_env_imports`` reads: without it a ``module:Name`` ID is refused."""
    parser.add_argument("--allow-env-imports", action="store_true", help=ENV_IMPORTS_HELP)


def check_env_imports(env_ids: Iterable[str], allowed: bool, flag: str = "--allow-env-imports") -> None:
    """ValueError for an env ID of Gymnasium's ``module:Name`` form (making it imports, so runs,
    the module) unless ``allowed``: the rule of ``noisy-eval``, checked before anything is imported."""
    for env_id in env_ids:
        if ":" in env_id and not allowed:
            module = env_id.split(":", 1)[0]
            raise ValueError(
                f"env ID {env_id!r} imports the module {module!r} first (Gymnasium's module:Name form), which "
                f"runs its code; add {flag} to allow it, or use a registered ID (noisy-control list)"
            )


def result_path(folder: Path, name: str, flag: str = "--results") -> Path:
    """``folder/name.json`` for a plain file name: no folder part, no ``..``, not absolute, so
    that the file lands in ``folder`` and nowhere else; ValueError naming ``flag`` otherwise."""
    plain = name and name not in (".", "..") and "/" not in name and "\\" not in name and "\0" not in name
    if plain and name != name.strip():  # " " wrote " .json", a name no command line gives back
        raise ValueError(f"{flag} takes a plain file name without spaces around it, got {name!r}")
    if not plain or Path(name).is_absolute() or name.startswith("."):
        raise ValueError(
            f"{flag} takes a plain file name (written as {folder}/NAME.json), got {name!r}; "
            "a path, '..' or a leading dot would leave that folder"
        )
    name = name.removesuffix(".json")
    path = folder / f"{name}.json"
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise ValueError(f"{flag} {name}: {path} is a link or not a regular file; not replaced (remove it first)")
    return path


def check_no_dangling_parent(given: str | Path, flag: str, what: str = "path") -> None:
    """No folder above ``given`` is a link to nothing: making it would fail with "File exists"
    after the other checks, naming no flag (``what``: the kind of output the way out names)."""
    for parent in Path(given).parents:
        if parent.is_symlink() and not parent.exists():
            raise ValueError(f"{flag} {given}: {parent} is a link to nothing; remove it or give another {what}")


def check_output_folder(path: Path, flag: str) -> Path:
    """``path`` as a folder that exists or can be made and that this user can write, and that is
    no link (a folder above it may be one, if it leads somewhere: ``/tmp`` is one on some
    systems); ValueError naming ``flag`` otherwise (checked before anything is computed, so
    nothing is lost)."""
    try:
        out = path.expanduser()
    except RuntimeError as error:  # "~nosuchuser/..."
        raise ValueError(f"{flag} {path}: {error}") from None
    if out.is_symlink():  # what is written lands where it leads, outside the folder named
        target = f"the folder itself ({out.resolve()})" if out.exists() else "a folder of your own"
        raise ValueError(f"{flag} {out} is a link{'' if out.exists() else ' to nothing'}; give {target}")
    if out.exists() and not out.is_dir():
        raise ValueError(f"{flag} {out} is a file, not a folder; give a folder (it is made if missing)")
    check_no_dangling_parent(out, flag, "folder")
    for parent in (out, *out.parents):
        if parent.exists():
            if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
                raise ValueError(f"{flag} {out}: {parent} is not a folder this user can write")
            try:  # root passes os.access everywhere, yet /proc or a read-only mount takes no folder
                os.rmdir(tempfile.mkdtemp(prefix=".noisy-check-", dir=parent))
            except OSError as error:
                raise ValueError(f"{flag} {out}: {parent} takes no new folder ({error.strerror})") from None
            break
    return out


class ResultFileError(ValueError):
    """A result file that cannot be read; the message names the file and the way out."""


def _too_deep(value: Any, limit: int) -> bool:
    """Whether ``value`` nests more than ``limit`` containers deep (iteratively: no recursion)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, list) else None
        if children is None:
            continue
        if depth > limit:
            return True
        stack.extend((child, depth + 1) for child in children)
    return False


def read_result_file(path: Path, how_to_make: str = "", max_bytes: int = MAX_RESULT_BYTES) -> dict[str, Any]:
    """A result file's JSON object; ValueError naming the file and the way out when it is
    missing, not a regular file (a link, FIFO, device or folder), larger than ``max_bytes``,
    not UTF-8 JSON, nested deeper than ``MAX_RESULT_DEPTH`` or not an object.

    ``how_to_make``: the command that writes the file, named in the errors."""
    remedy = f"; {how_to_make}" if how_to_make else ""
    if not path.exists() and not path.is_symlink():
        raise ResultFileError(f"{path}: no such result file{remedy}")
    try:
        check_regular_file(path, None)
    except ValueError as error:
        raise ResultFileError(f"{error}{remedy}") from None
    size = path.stat().st_size
    if size == 0:
        raise ResultFileError(f"{path}: empty, not a result file{remedy}")
    if size > max_bytes:
        raise ResultFileError(
            f"{path}: {size / 2**20:.0f} MiB, larger than the {max_bytes // 2**20} MiB a result file may be "
            f"(reading one costs about 25 MB of memory and 0.15 s per MiB); not read{remedy}"
        )
    try:
        data = loads(path.read_bytes().decode("utf-8"))
    except RecursionError:
        raise ResultFileError(f"{path}: nested too deep to read (at most {MAX_RESULT_DEPTH} levels){remedy}") from None
    except (ValueError, UnicodeDecodeError) as error:
        raise ResultFileError(f"{path}: not valid JSON ({type(error).__name__}: {error}){remedy}") from None
    if not isinstance(data, dict):
        raise ResultFileError(f"{path}: a result file holds one JSON object, this one a {type(data).__name__}{remedy}")
    if _too_deep(data, MAX_RESULT_DEPTH):
        raise ResultFileError(f"{path}: nested deeper than the {MAX_RESULT_DEPTH} levels a result file may be{remedy}")
    return data
