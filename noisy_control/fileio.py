"""The one home of file writing: atomic replacement and crash-tolerant JSON Lines.

Everything the project writes that a reader (a resumed run, the leaderboard, another process)
may open while or after it is written goes through here: a reader sees either the old file or
the whole new one, and a kill mid-append loses at most the row being written.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np


def _object_without_repeats(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [key for key, _ in pairs]
    if len(set(keys)) != len(keys):
        repeated = next(key for key in keys if keys.count(key) > 1)
        raise ValueError(f"key {repeated[:40]!r} appears twice in one object (which one holds is not ours to pick)")
    return dict(pairs)


def loads(text: str | bytes) -> Any:
    """``json.loads`` that refuses an object with a key given twice (ValueError): Python's parser
    keeps the last silently, so a hand-edited or merged file could say two things and be read
    as one of them; and a number literal beyond a float's range (``1e999``, read as infinity,
    which no writer of ours spells so: ``json.dumps`` writes ``Infinity``)."""
    return json.loads(text, object_pairs_hook=_object_without_repeats, parse_float=_finite_float)


def _finite_float(literal: str) -> float:
    value = float(literal)
    if math.isinf(value):
        raise ValueError(f"the number {literal[:40]} is beyond a float's range")
    return value


def json_default(value: Any) -> Any:
    """JSON for what configs hold besides plain types: numpy values, sets, paths."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    return str(value)


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object]) -> None:
    """Write through ``write(stream)`` into a temporary file beside ``path``, fsync, rename over it.

    Only a regular file is ever replaced (NotReplaceableError for a link, FIFO, device or folder:
    renaming over one would destroy the node a reader or another program relies on), and the new
    file has the old one's permissions, or a new file's (``0o666`` less the umask), not
    ``mkstemp``'s 0600.
    """
    path = Path(path)
    check_replaceable(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = stat.S_IMODE(path.stat().st_mode) if path.exists() else 0o666 & ~_umask()
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fchmod(stream.fileno(), mode)
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class NotReplaceableError(OSError, ValueError):
    """A write would replace a link, FIFO, device or folder. An OSError for writers that handle
    unwritable places (the clip cache), a ValueError for the command lines' one-line errors."""


def check_replaceable(path: str | Path) -> None:
    """NotReplaceableError unless ``path`` is absent or a regular file (not a link to one either):
    what ``atomic_write`` may replace. Looks at the path only: a FIFO is never opened."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = "a link" if path.is_symlink() else "a folder" if path.is_dir() else "a FIFO, device or socket"
        raise NotReplaceableError(f"{path}: not a regular file ({kind}); not replaced: remove it or write elsewhere")


def _umask() -> int:
    """The process's umask (read by setting it back at once: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    """``text`` as UTF-8, atomically."""
    data = text.encode("utf-8")
    atomic_write(path, lambda stream: stream.write(data))


def atomic_write_json(path: str | Path, data: Any) -> None:
    """``data`` as indented, key-sorted JSON, atomically."""
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=json_default) + "\n")


def atomic_save_npy(path: str | Path, array: np.ndarray) -> None:
    """``array`` as a ``.npy`` file (no pickled objects), atomically."""
    atomic_write(path, lambda stream: np.save(stream, array, allow_pickle=False))


def unshare(path: str | Path) -> None:
    """Give a regular file that other paths share (hard links: ``cp -al`` snapshots, ``ln``) an
    inode of its own, so that an append or an in-place write reaches this path only."""
    path = Path(path)
    if path.is_file() and not path.is_symlink() and path.stat().st_nlink > 1:
        data = path.read_bytes()
        atomic_write(path, lambda stream: stream.write(data))


def atomic_save_figure(figure: Any, path: str | Path, **savefig: Any) -> Path:
    """``figure.savefig`` into ``path`` atomically (the format from its suffix): never through a
    link, a hard link or another kind of node (``atomic_write``'s rules)."""
    path = Path(path)
    atomic_write(path, lambda stream: figure.savefig(stream, format=path.suffix.lstrip(".") or "png", **savefig))
    return path


def append_jsonl(path: str | Path, row: Mapping[str, Any]) -> None:
    """Append one row and fsync, so that a kill loses at most the row being written; a file
    shared through hard links is first given its own inode (``unshare``)."""
    path = Path(path)
    line = json.dumps(row, sort_keys=True, default=json_default)
    unshare(path)
    with open(path, "a+b") as handle:
        # A torn last line (a kill mid-write) must not glue itself to the next row.
        handle.seek(0, os.SEEK_END)
        if handle.tell() > 0:
            handle.seek(-1, os.SEEK_END)
            if handle.read(1) != b"\n":
                handle.write(b"\n")
        handle.write(line.encode("utf-8") + b"\n")
        handle.flush()
        os.fsync(handle.fileno())


def rewrite_jsonl(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Atomically replace a JSONL file by ``rows``."""
    atomic_write_text(path, "".join(json.dumps(r, sort_keys=True, default=json_default) + "\n" for r in rows))


@dataclass(frozen=True)
class JsonlProblem:
    """A line of a JSONL file that could not be read (``line`` counts from 1)."""

    path: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.message}"


def read_jsonl(path: str | Path) -> tuple[list[dict[str, Any]], list[JsonlProblem]]:
    """All readable rows and the problems found (see ``read_jsonl_lines``)."""
    numbered, problems = read_jsonl_lines(path)
    return [row for _, row in numbered], problems


def read_jsonl_lines(path: str | Path) -> tuple[list[tuple[int, dict[str, Any]]], list[JsonlProblem]]:
    """All readable rows with their line numbers (from 1), and the problems found; a missing
    file is empty.

    A torn last line (no newline, not JSON) is what a kill mid-append leaves: it is reported too,
    but callers may treat it as benign. Corrupt lines in the middle are skipped, not fatal.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return [], []
    check_regular_file(path)
    rows: list[tuple[int, dict[str, Any]]] = []
    problems: list[JsonlProblem] = []
    lines = path.read_bytes().split(b"\n")
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        torn = number == len(lines)  # the last chunk had no terminating newline
        try:
            row = loads(raw.decode("utf-8"))
            if not isinstance(row, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as error:
            kind = "truncated last line (ignored)" if torn else f"corrupt line skipped ({error})"
            problems.append(JsonlProblem(str(path), number, kind))
            continue
        rows.append((number, row))
    return rows, problems


MAX_READ_BYTES = 256 * 2**20  # a result file beyond this is not one of ours


def check_regular_file(path: str | Path, max_bytes: int | None = MAX_READ_BYTES) -> None:
    """ValueError unless ``path`` is a regular file of at most ``max_bytes`` (None: any size, for
    weights and replays): a FIFO or a device would block the reader (or never end), and a link
    could lead anywhere."""
    path = Path(path)
    if path.is_symlink() or not path.is_file():
        raise ValueError(f"{path}: not a regular file (a link, FIFO, device or folder); not read")
    if max_bytes is not None and path.stat().st_size > max_bytes:
        raise ValueError(f"{path}: larger than {max_bytes // 2**20} MiB; not read")


def read_json(path: str | Path) -> Any:
    """A JSON file's content (ValueError naming the file when it is not JSON, is nested too deep
    to parse, or is not a regular file)."""
    path = Path(path)
    check_regular_file(path)
    try:
        return loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as error:
        raise ValueError(f"{path}: not valid JSON ({type(error).__name__}: {error})") from None
