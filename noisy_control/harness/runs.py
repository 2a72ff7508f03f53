"""One directory per (env, agent, seed): layout, atomic writes and crash-tolerant JSONL.

Layout of ``<out>/<env>/<agent>/seed_<n>/``::

    config.json        resolved config: agent config, protocol, env spec, version, git commit
    evals.jsonl        one row per evaluation (env_step, returns, mean, ...), appended + fsynced
    metrics.jsonl      training metrics, one row per evaluation
    checkpoint.json    pointer to the newest complete checkpoint: {"env_step", "eval_index", "path"}
    checkpoints/step_<n>/   what Agent.save wrote at that step
    status.json        running / done / failed (+ error), rewritten atomically
    log.txt            the run's log (tracebacks of failures end up here)

A checkpoint is written after the evaluation row it follows, and the pointer is replaced last, so
a run killed anywhere has records >= checkpoint; resuming drops the rows past the checkpoint.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# Keys of config.json that may differ between invocations of the same experiment.
VOLATILE_KEYS: frozenset[str] = frozenset({"created", "package_version", "git_commit", "host", "resumed"})


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` so that readers see either the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: str | Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(value: Any) -> Any:
    # numpy scalars/arrays, tuples inside dataclasses, paths: everything a config may hold.
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    return str(value)


def append_jsonl(path: str | Path, row: Mapping[str, Any]) -> None:
    """Append one row and fsync, so that a kill loses at most the row being written."""
    path = Path(path)
    line = json.dumps(row, sort_keys=True, default=_json_default)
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


@dataclass(frozen=True)
class JsonlProblem:
    """A line of a JSONL file that could not be read."""

    path: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.message}"


def read_jsonl(path: str | Path) -> tuple[list[dict[str, Any]], list[JsonlProblem]]:
    """All readable rows and the problems found; a missing file is empty.

    A torn last line (no newline, not JSON) is what a kill mid-append leaves: it is reported too,
    but callers may treat it as benign. Corrupt lines in the middle are skipped, not fatal.
    """
    path = Path(path)
    if not path.exists():
        return [], []
    rows: list[dict[str, Any]] = []
    problems: list[JsonlProblem] = []
    data = path.read_bytes()
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        torn = number == len(lines)  # the last chunk had no terminating newline
        try:
            row = json.loads(raw.decode("utf-8"))
            if not isinstance(row, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as error:
            kind = "truncated last line (ignored)" if torn else f"corrupt line skipped ({error})"
            problems.append(JsonlProblem(str(path), number, kind))
            continue
        rows.append(row)
    return rows, problems


def rewrite_jsonl(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """Atomically replace a JSONL file by ``rows``."""
    text = "".join(json.dumps(r, sort_keys=True, default=_json_default) + "\n" for r in rows)
    atomic_write_text(path, text)


def git_commit() -> str | None:
    """The commit of the source tree the harness runs from (None outside a git checkout)."""
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(
        ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
        timeout=10,
    )
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def env_slug(env_id: str) -> str:
    """A directory name for an env ID ("/" -> "__", ":" -> "--")."""
    return env_id.replace("/", "__").replace(":", "--")


class RunExistsError(RuntimeError):
    """The run directory holds another experiment (or a finished one) and --force was not given."""


class RunDir:
    """Paths and consistent reads/writes of one run directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def for_run(cls, out: str | Path, env_id: str, agent: str, seed: int) -> RunDir:
        return cls(Path(out) / env_slug(env_id) / agent / f"seed_{seed}")

    # paths ------------------------------------------------------------------------------------
    config_path = property(lambda self: self.root / "config.json")
    evals_path = property(lambda self: self.root / "evals.jsonl")
    metrics_path = property(lambda self: self.root / "metrics.jsonl")
    pointer_path = property(lambda self: self.root / "checkpoint.json")
    status_path = property(lambda self: self.root / "status.json")
    log_path = property(lambda self: self.root / "log.txt")
    tensorboard_dir = property(lambda self: self.root / "tensorboard")

    # config -----------------------------------------------------------------------------------
    def read_config(self) -> dict[str, Any] | None:
        if not self.config_path.exists():
            return None
        return json.loads(self.config_path.read_text(encoding="utf-8"))

    def prepare(self, config: Mapping[str, Any], resume: bool, force: bool) -> bool:
        """Claim the directory for ``config``; True when there is a checkpoint to resume from.

        Refuses (RunExistsError) a directory holding a different config, or results of the same
        config when neither ``resume`` nor ``force`` is given; ``force`` wipes the directory.
        """
        existing = self.read_config()
        if existing is not None and force:
            for child in self.root.iterdir():  # keep log.txt: this run's logger already writes to it
                if child == self.log_path:
                    continue
                if child.is_dir():
                    shutil.rmtree(child)
                else:
                    child.unlink()
            existing = None
        if existing is not None:
            diff = config_difference(existing, config)
            if diff:
                raise RunExistsError(
                    f"{self.root} holds a run of another config ({diff}); use another --out or --force"
                )
            if not resume and (self.evals_path.exists() or self.pointer_path.exists()):
                raise RunExistsError(
                    f"{self.root} already has results of this config; --resume continues it, --force restarts"
                )
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.config_path, dict(config))
        return resume and self.read_checkpoint() is not None

    # checkpoints ------------------------------------------------------------------------------
    def read_checkpoint(self) -> dict[str, Any] | None:
        if not self.pointer_path.exists():
            return None
        pointer = json.loads(self.pointer_path.read_text(encoding="utf-8"))
        return pointer if (self.root / pointer["path"]).exists() else None

    def checkpoint_dir(self, env_step: int) -> Path:
        return self.root / "checkpoints" / f"step_{env_step:010d}"

    def commit_checkpoint(self, env_step: int, eval_index: int, extra: Mapping[str, Any]) -> None:
        """Point at the checkpoint just saved under ``checkpoint_dir(env_step)``; drop older ones."""
        folder = self.checkpoint_dir(env_step)
        pointer = {"env_step": env_step, "eval_index": eval_index, "path": str(folder.relative_to(self.root))}
        atomic_write_json(self.pointer_path, {**extra, **pointer})
        for old in (self.root / "checkpoints").iterdir():
            if old != folder:  # the pointer no longer names it: safe to remove
                shutil.rmtree(old, ignore_errors=True)

    def rollback_to(self, env_step: int) -> int:
        """Keep only evaluation/metric rows at or before ``env_step``; returns rows dropped."""
        dropped = 0
        for path in (self.evals_path, self.metrics_path):
            rows, _ = read_jsonl(path)
            kept, seen = [], set()
            for row in rows:
                step = int(row.get("env_step", -1))
                if step <= env_step and step not in seen:  # no duplicate evaluation points
                    kept.append(row)
                    seen.add(step)
            dropped += len(rows) - len(kept) if path == self.evals_path else 0
            if path.exists():
                rewrite_jsonl(path, kept)
        return dropped

    def clear_results(self) -> None:
        """Forget results of a run started over (resume asked for, no checkpoint yet)."""
        for path in (self.evals_path, self.metrics_path, self.pointer_path):
            path.unlink(missing_ok=True)
        shutil.rmtree(self.root / "checkpoints", ignore_errors=True)

    # status -----------------------------------------------------------------------------------
    def write_status(self, state: str, **extra: Any) -> None:
        atomic_write_json(self.status_path, {"state": state, **extra})

    def read_status(self) -> dict[str, Any]:
        if not self.status_path.exists():
            return {"state": "unknown"}
        return json.loads(self.status_path.read_text(encoding="utf-8"))


def config_difference(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "") -> str:
    """First differing key between two configs (ignoring VOLATILE_KEYS), '' when they match."""
    # Round-trip through JSON so tuples/lists and numpy scalars compare equal.
    old = json.loads(json.dumps(old, default=_json_default))
    new = json.loads(json.dumps(new, default=_json_default))
    for key in sorted(set(old) | set(new)):
        if not prefix and key in VOLATILE_KEYS:
            continue
        a, b = old.get(key, "<missing>"), new.get(key, "<missing>")
        if isinstance(a, dict) and isinstance(b, dict):
            inner = config_difference(a, b, prefix=f"{prefix}{key}.")
            if inner:
                return inner
        elif a != b:
            return f"{prefix}{key}: {a!r} != {b!r}"
    return ""
