"""The run directory: the one contract between the harness (writer) and the tables (reader).

Layout of ``<out>/<env>/<agent>/seed_<n>/``::

    config.json        resolved config: agent config, protocol, env spec and noise setup, version, commit
    evals.jsonl        one row per evaluation (env_step, returns, mean, ...), appended + fsynced
    metrics.jsonl      training metrics, one row per evaluation
    checkpoint.json    pointer to the newest complete checkpoint: {"env_step", "eval_index", "path"}
    checkpoints/step_<n>/agent   what Agent.save wrote at that step (its own agent_config.json inside)
    probe.json         the disentanglement probe of the final agent (agents.probe)
    probes.jsonl       the probe at each checkpoint, when asked for
    reconstruction.png the reconstruction grid of the final agent (world-model agents)
    status.json        running / done / failed (+ error), rewritten atomically
    log.txt            the run's log (tracebacks of failures end up here)
    writer.lock        while a noisy-eval process writes here: its pid, host and start time

A checkpoint is written after the evaluation row it follows (or, between evaluations, at a
training episode's end; its pointer's ``eval_index`` is then the last evaluation's, -1 before the
first, and ``seconds_since_eval`` the training seconds since it), and the pointer is replaced last,
so a run killed anywhere has records >= checkpoint; resuming drops the rows past the checkpoint,
once the pointer, its checkpoint and the rows agree (``RunDir.resume_disagreement``).
A finished run (``RunDir.finished``) is only read back by a resume and needs no checkpoint.
Those checks on what the files record live in ``leaderboard.run_records``.
Every file is data: reading a run directory never imports or unpickles anything, and a
checkpoint pointer that leads outside its run directory is refused.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from leaderboard.run_records import RunExistsError, RunRecords, budget_off_schedule, config_difference, longer_budget
from noisy_control.fileio import (
    JsonlProblem,
    append_jsonl,
    atomic_write_json,
    read_json,
    read_jsonl,
    read_jsonl_lines,
    rewrite_jsonl,
)


def git_commit() -> str | None:
    """The commit of the source tree the harness runs from (None outside a git checkout)."""
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if out.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def env_slug(env_id: str) -> str:
    """A directory name for an env ID ("/" -> "__", ":" -> "--")."""
    return env_id.replace("/", "__").replace(":", "--")


class RunDir(RunRecords):
    """Paths and consistent reads/writes of one run directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def for_run(cls, out: str | Path, env_id: str, agent: str, seed: int) -> RunDir:
        return cls(Path(out) / env_slug(env_id) / agent / f"seed_{seed}")

    @classmethod
    def find(cls, top: str | Path) -> Iterator[RunDir]:
        """Every directory under ``top`` (any depth, ``top`` included) holding a ``config.json``,
        in sorted order; checkpoints are never entered (``is_run`` tells runs from other folders)."""
        top = Path(top)
        for config in sorted(top.rglob(CONFIG)):
            parts = config.parent.relative_to(top).parts
            # Inside a run's own checkpoints only: a folder that happens to be called so holds runs.
            if any(
                part == CHECKPOINTS and (top.joinpath(*parts[:i]) / CONFIG).exists() for i, part in enumerate(parts)
            ):
                continue
            yield cls(config.parent)

    def folder_problem(self) -> str:
        """What makes the folder unsafe to create or write as a run ('' when nothing does): it, or
        one of the two folders above it that the harness names (the env's and the agent's), is a
        link, or exists and is no folder; a run written through a link lands outside ``--out``
        and is never read back (``find`` does not follow links)."""
        for folder in (self.root, self.root.parent, self.root.parent.parent):
            if folder.is_symlink():
                return f"{folder} is a link"
            if folder.exists() and not folder.is_dir():
                return f"{folder} is not a folder"
        return ""

    def __repr__(self) -> str:
        return f"RunDir({str(self.root)!r})"

    # paths ------------------------------------------------------------------------------------
    config_path = property(lambda self: self.root / CONFIG)
    evals_path = property(lambda self: self.root / "evals.jsonl")
    metrics_path = property(lambda self: self.root / "metrics.jsonl")
    pointer_path = property(lambda self: self.root / "checkpoint.json")
    probe_path = property(lambda self: self.root / "probe.json")
    probes_path = property(lambda self: self.root / "probes.jsonl")
    grid_path = property(lambda self: self.root / "reconstruction.png")
    status_path = property(lambda self: self.root / "status.json")
    log_path = property(lambda self: self.root / "log.txt")
    lock_path = property(lambda self: self.root / "writer.lock")
    tensorboard_dir = property(lambda self: self.root / "tensorboard")

    def entry_problem(self) -> str:
        """What makes this folder unsafe to write into ('' when nothing does): one of the names the
        harness writes is a link, or a file name is not a regular file (a FIFO, a device, a
        folder), or a folder name is not a folder; writing there would go through the link (outside
        the run directory) or block on the FIFO."""
        files = (self.config_path, self.evals_path, self.metrics_path, self.pointer_path, self.probe_path,
                 self.probes_path, self.grid_path, self.status_path, self.log_path)  # fmt: skip
        for path in files:
            if path.is_symlink() or (path.exists() and not path.is_file()):
                kind = "a link" if path.is_symlink() else "not a regular file"
                return f"{path} is {kind}"
        for path in (self.root / CHECKPOINTS, self.tensorboard_dir):
            if path.is_symlink() or (path.exists() and not path.is_dir()):
                kind = "a link" if path.is_symlink() else "not a folder"
                return f"{path} is {kind}"
        return ""

    # config -----------------------------------------------------------------------------------
    def read_config(self) -> dict[str, Any] | None:
        """The run's resolved config (None if absent; ValueError if it is not a JSON object)."""
        if not self.config_path.exists():
            return None
        config = read_json(self.config_path)
        if not isinstance(config, dict):
            raise ValueError(f"{self.config_path}: not a JSON object")
        return config

    def is_run(self) -> bool:
        """True when ``config.json`` is a noisy-eval config (other tools write config.json too)."""
        try:
            config = self.read_config()
        except (OSError, ValueError):
            return True  # unreadable: a run, but a broken one (the reader reports it)
        return config is not None and "protocol" in config

    def prepare(
        self, config: Mapping[str, Any], resume: bool, force: bool, again: str = "--resume continues it"
    ) -> bool:
        """Claim the directory for ``config``; True when there is a checkpoint to resume from.

        Refuses (RunExistsError) a directory holding a different config, or results of the same
        config when neither ``resume`` nor ``force`` is given (``again``: how the refusal says to
        go on, beside --force); ``force`` wipes the directory. With ``resume``, a run of the same
        config at a smaller budget (``longer_budget``) goes on from its newest checkpoint; without one
        its rows are kept and the resume refused, as for any run.
        """
        existing = self.read_config()
        if existing is not None and force:
            self._wipe()
            existing = None
        if existing is None and not force and (self.evals_path.exists() or self.pointer_path.exists()):
            raise RunExistsError(
                f"{self.config_path} is missing beside results in {self.root}; nothing was deleted: restore it, "
                "use another --out or pass --force to restart the run"
            )
        if existing is not None:
            diff = config_difference(existing, config)
            extended = bool(diff) and resume and longer_budget(existing, config)
            if extended and (off := budget_off_schedule(existing)):
                raise RunExistsError(
                    f"{self.root} holds this run at a smaller budget, but {off}: a larger budget would evaluate "
                    "off a fresh run's schedule; nothing was changed: use another --out, or --force restarts it"
                )
            if diff and not extended:
                raise RunExistsError(
                    f"{self.root} holds a run of another config ({diff}); use another --out or --force"
                )
            if not resume and (self.evals_path.exists() or self.pointer_path.exists()):
                raise RunExistsError(f"{self.root} already has results of this config; {again}, --force restarts")
        pointer = self._resumable() if resume and existing is not None else None
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.config_path, dict(config))
        return pointer is not None

    def _wipe(self) -> None:
        """Delete everything but log.txt (this run's logger writes it) and our lock. The status
        and the config go first: a wipe stopped part-way (a file this user may not delete) leaves
        no folder that reads as a finished run. A link is removed, never followed: its target lies
        outside the run and is not ours."""
        keep = (self.log_path, self.lock_path)
        first = [path for path in (self.status_path, self.config_path) if path.is_symlink() or path.exists()]
        rest = sorted(child for child in self.root.iterdir() if child not in (*keep, *first))
        for child in (*first, *rest):
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)  # removes the links inside it, not what they point to
            else:
                child.unlink()

    def append_eval(self, row: Mapping[str, Any]) -> None:
        append_jsonl(self.evals_path, row)

    def append_metrics(self, row: Mapping[str, Any]) -> None:
        append_jsonl(self.metrics_path, row)

    def read_evals(self) -> tuple[list[dict[str, Any]], list[JsonlProblem]]:
        return read_jsonl(self.evals_path)

    def read_eval_lines(self) -> tuple[list[tuple[int, dict[str, Any]]], list[JsonlProblem]]:
        """Evaluation rows with their line numbers in ``evals.jsonl`` (for warnings that point)."""
        return read_jsonl_lines(self.evals_path)

    # checkpoints ------------------------------------------------------------------------------
    def read_checkpoint(self) -> dict[str, Any] | None:
        """The pointer to the newest complete checkpoint, or None (absent, or its folder is gone).

        ValueError when the pointer is malformed or leads outside the run directory.
        """
        if not self.pointer_path.exists():
            return None
        pointer = read_json(self.pointer_path)
        valid = (
            isinstance(pointer, dict)
            and isinstance(pointer.get("path"), str)
            and all(
                isinstance(pointer.get(k), int) and not isinstance(pointer.get(k), bool)
                for k in ("env_step", "eval_index")
            )
        )
        if not valid:
            raise ValueError(f"{self.pointer_path}: not a checkpoint pointer (env_step, eval_index, path)")
        for key in ("elapsed_seconds", "seconds_since_eval", "cpu_seconds"):  # read on resume, after the rollback
            value = pointer.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
                raise ValueError(f"{self.pointer_path}: {key} {str(value)[:40]!r} is not a number of seconds")
        folder = self._inside(pointer["path"])
        return pointer if folder.exists() else None

    def _inside(self, relative: str) -> Path:
        """``root / relative``, refused unless it stays inside the run directory (links resolved)."""
        root = self.root.resolve()
        target = (root / relative).resolve()
        if Path(relative).is_absolute() or not target.is_relative_to(root / CHECKPOINTS):
            raise ValueError(f"{self.pointer_path}: checkpoint path {relative!r} leads outside {root / CHECKPOINTS}")
        return target

    def agent_path(self, pointer: Mapping[str, Any]) -> Path:
        """Where ``Agent.save`` wrote the checkpoint a pointer names (inside the run directory)."""
        return self._inside(pointer["path"]) / AGENT

    def checkpoint_dir(self, env_step: int) -> Path:
        return self.root / CHECKPOINTS / f"step_{env_step:010d}"

    def commit_checkpoint(self, env_step: int, eval_index: int, extra: Mapping[str, Any]) -> None:
        """Point at the checkpoint just saved under ``checkpoint_dir(env_step)``; drop older ones."""
        folder = self.checkpoint_dir(env_step)
        pointer = {"env_step": env_step, "eval_index": eval_index, "path": str(folder.relative_to(self.root))}
        atomic_write_json(self.pointer_path, {**extra, **pointer})
        for old in (self.root / CHECKPOINTS).iterdir():
            if old != folder:  # the pointer no longer names it: safe to remove
                shutil.rmtree(old, ignore_errors=True)

    def rollback_to(self, env_step: int) -> int:
        """Keep only evaluation/metric/probe rows at or before ``env_step``; returns eval rows dropped."""
        dropped = 0
        for path in (self.evals_path, self.metrics_path, self.probes_path):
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
        for path in (self.evals_path, self.metrics_path, self.pointer_path, self.probe_path, self.probes_path):
            path.unlink(missing_ok=True)
        self.grid_path.unlink(missing_ok=True)
        shutil.rmtree(self.root / CHECKPOINTS, ignore_errors=True)

    # probes -----------------------------------------------------------------------------------
    def write_probe(self, result: Mapping[str, Any], final: bool = True) -> None:
        """``probe.json`` (the final agent's probe) or, with ``final=False``, a ``probes.jsonl`` row."""
        if final:
            atomic_write_json(self.probe_path, dict(result))
        else:
            append_jsonl(self.probes_path, result)

    def read_probe(self) -> dict[str, Any] | None:
        if not self.probe_path.exists():
            return None
        probe = read_json(self.probe_path)
        if not isinstance(probe, dict):
            raise ValueError(f"{self.probe_path}: not a JSON object")
        return probe

    # status -----------------------------------------------------------------------------------
    def write_status(self, state: str, **extra: Any) -> None:
        atomic_write_json(self.status_path, {"state": state, **extra})

    def read_status(self) -> dict[str, Any]:
        if not self.status_path.exists():
            return {"state": "unknown"}
        return read_json(self.status_path)


AGENT_NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")
"""What an agent name may be: it names a run's folder and a table's column, so no path part, no
space and one spelling (``Ours`` and ``ours`` would be two columns of one agent)."""


def check_agent_name(name: object, where: str = "--agent") -> str:
    """``name`` if it is an agent name (``AGENT_NAME``), else a one-line ValueError naming ``where``."""
    if not isinstance(name, str) or not AGENT_NAME.fullmatch(name):
        raise ValueError(
            f"{where} {str(name)[:64]!r} is not an agent name: lowercase letters, digits, '-' and '_', "
            "at most 64, starting with a letter or digit (it names the run's folder and its table column)"
        )
    return name


CONFIG = "config.json"
CHECKPOINTS = "checkpoints"
AGENT = "agent"
