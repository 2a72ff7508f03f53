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
Every file is data: reading a run directory never imports or unpickles anything, and a
checkpoint pointer that leads outside its run directory is refused.
"""

from __future__ import annotations

import itertools
import json
import re
import shutil
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from noisy_control.fileio import (
    JsonlProblem,
    append_jsonl,
    atomic_write_json,
    json_default,
    read_json,
    read_jsonl,
    read_jsonl_lines,
    rewrite_jsonl,
)

# Keys of config.json (dotted paths) that may differ between invocations of the same experiment:
# where and when it ran, the protocol's defaults for a set of runs (how many seeds, which envs
# when none is named), which decide nothing of one run, and the final probe's episode count, which
# decides no training step (probe.json records the count it was fitted on).
VOLATILE_KEYS: frozenset[str] = frozenset({
    "created", "package_version", "git_commit", "host", "resumed", "protocol.seeds", "protocol.default_envs",
    "protocol.probe_episodes",
})  # fmt: skip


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


class RunExistsError(RuntimeError):
    """The run directory holds another experiment (or a finished one) and --force was not given."""


class RunDir:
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
        go on, beside --force); ``force`` wipes the directory.
        """
        existing = self.read_config()
        if existing is not None and force:
            for child in self.root.iterdir():  # keep log.txt (this run's logger writes it) and our lock
                if child in (self.log_path, self.lock_path):
                    continue
                if child.is_dir():
                    shutil.rmtree(child)
                else:
                    child.unlink()
            existing = None
        if existing is None and not force and (self.evals_path.exists() or self.pointer_path.exists()):
            raise RunExistsError(
                f"{self.config_path} is missing beside results in {self.root}; nothing was deleted: restore it, "
                "use another --out or pass --force to restart the run"
            )
        if existing is not None:
            diff = config_difference(existing, config)
            if diff:
                raise RunExistsError(
                    f"{self.root} holds a run of another config ({diff}); use another --out or --force"
                )
            if not resume and (self.evals_path.exists() or self.pointer_path.exists()):
                raise RunExistsError(f"{self.root} already has results of this config; {again}, --force restarts")
        pointer = self._resumable() if resume and existing is not None else None
        self.root.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.config_path, dict(config))
        return pointer is not None

    def finished(self, config: Mapping[str, Any] | None, total_steps: int, probe_episodes: int) -> bool:
        """Whether the run of ``config`` is complete on disk, so ``--resume`` only reads it back:
        config.json records this config (any, for ``None``), status.json says done at
        ``total_steps`` or more, the evaluation rows are intact, end at that step and are numbered
        0, 1, ... in step order, each with its ``eval_index``, in lines of increasing env_step
        (``order_problem``, ``numbering_problem``, as a resume checks them: a lost or misplaced row
        is no finished run, and the resume then refuses naming what disagrees), metrics.jsonl
        holds one intact row per evaluation (``metrics_problem``; not for an eval-only run, which
        trains nothing), and the probe the
        protocol asks for is there. Its checkpoints are not needed: a set kept without them (a
        committed result folder, a copy to another machine) resumes its unfinished runs only."""
        try:
            existing = self.read_config()
            if existing is None or (config is not None and config_difference(existing, config)):
                return False
            status = self.read_status()
            numbered, problems = self.read_eval_lines()
        except (OSError, ValueError):
            return False
        if not isinstance(status, dict):
            return False
        step = status.get("env_step")
        if status.get("state") != "done" or not isinstance(step, int) or step < total_steps:
            return False
        if problems or not numbered or numbered[-1][1].get("env_step") != step:
            return False
        steps = [row.get("env_step") for _, row in numbered]
        mean = numbered[-1][1].get("mean")
        if len(set(map(repr, steps))) != len(steps) or isinstance(mean, bool) or not isinstance(mean, int | float):
            return False  # a repeated step or a last mean that is no number: the tables would skip it
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in steps):
            return False
        if self.order_problem(numbered):
            return False  # rows out of line order: the harness appends them in step order
        if self.numbering_problem(numbered, required=True):
            return False  # a row lost (0, 2, 3), renumbered or without its eval_index
        try:
            if not existing.get("eval_only") and self.metrics_problem(steps, step, torn=False):
                return False  # training metrics lost, repeated or deleted beside the rows
        except (OSError, ValueError):
            return False
        return not probe_episodes or self.probe_path.is_file()

    def _resumable(self) -> dict[str, Any] | None:
        """The checkpoint ``--resume`` continues from; None when the run never wrote a pointer (it
        stopped before its first checkpoint, so restarting loses nothing that is not replayed).
        RunExistsError, before anything is changed, when resuming would delete or renumber rows it
        cannot replace: a pointer that is malformed, whose checkpoint is gone, or whose numbers
        disagree with its folder or with the rows on disk (``resume_disagreement``)."""
        way_out = "nothing was deleted; restore the checkpoint or pass --force to restart the run"
        if not self.pointer_path.exists() and not self.pointer_path.is_symlink():
            try:
                rows, _ = self.read_evals()
            except (OSError, ValueError) as error:  # a FIFO or link for evals.jsonl
                raise RunExistsError(f"{error}; {way_out}") from None
            if len(rows) > 1:  # a run killed before its first checkpoint has written at most one
                raise RunExistsError(
                    f"{self.pointer_path} is missing while {self.evals_path} holds {len(rows)} evaluation rows; "
                    f"{way_out}"
                )
            return None
        try:
            pointer = self.read_checkpoint()
            if pointer is None:
                raise ValueError(f"{self.pointer_path}: its checkpoint folder is gone")
            problem = self.resume_disagreement(pointer)
        except (OSError, ValueError) as error:
            raise RunExistsError(f"{error}; {way_out}") from None
        if problem:
            raise RunExistsError(f"{problem}; {way_out}")
        return pointer

    def resume_disagreement(self, pointer: Mapping[str, Any]) -> str:
        """What keeps ``rollback_to(pointer["env_step"])`` from being safe ('' when nothing does).

        The harness writes an evaluation row, then its checkpoint, then the pointer, and numbers
        rows 0, 1, ...: so the pointer's ``env_step`` is the step its folder names, exactly
        ``eval_index + 1`` distinct rows lie at or before it (numbered 0..eval_index where they
        carry a number), and a kill leaves rows of at most one evaluation past it in each JSONL file.
        """
        step, index = int(pointer["env_step"]), int(pointer["eval_index"])
        named = re.fullmatch(r"step_(\d+)", Path(pointer["path"]).name)
        if named is None or int(named.group(1)) != step:
            return (
                f"{self.pointer_path}: env_step {step} but its checkpoint folder {pointer['path']} names another step"
            )
        if index < -1:
            return f"{self.pointer_path}: eval_index {index} is below -1"
        numbered, problems = self.read_eval_lines()
        corrupt = [p for p in problems if "truncated last line" not in p.message]
        if corrupt:  # rollback would rewrite the file without it
            return f"{corrupt[0]}; a resume would delete this line"
        kept: dict[int, tuple[int, dict[str, Any]]] = {}
        past: set[int] = set()
        for line, row in numbered:
            row_step = row.get("env_step")
            if not isinstance(row_step, int) or isinstance(row_step, bool):
                return f"{self.evals_path}:{line}: env_step {row_step!r} is not a whole number"
        order = self.order_problem(numbered)
        if order:
            return order
        for line, row in numbered:
            row_step = row["env_step"]
            if row_step > step:
                past.add(row_step)
            elif row_step in kept:
                return f"{self.evals_path}:{line}: env_step {row_step} repeats line {kept[row_step][0]}"
            else:
                kept[row_step] = (line, row)
        if len(kept) != index + 1:
            held = f"holds {len(kept)}" if self.evals_path.exists() else "is missing"
            return (
                f"{self.pointer_path}: eval_index {index} expects {index + 1} evaluation rows at or before env step "
                f"{step}, {self.evals_path} {held}"
            )
        problem = self.numbering_problem([kept[s] for s in sorted(kept)], required=True)
        if problem:
            return problem
        for path in (self.metrics_path, self.probes_path):  # rewritten by the rollback too
            problem = self._rows_problem(path, step)
            if problem:
                return problem
        problem = self.metrics_problem(sorted(kept), step)
        if problem:
            return problem
        for path in (self.evals_path, self.metrics_path, self.probes_path):
            later = past if path == self.evals_path else self._steps_past(path, step)
            if len(later) > 1:
                return (
                    f"{path} holds rows of {len(later)} evaluations past the checkpoint's env step {step} (a kill "
                    f"leaves at most one): {self.pointer_path} is older than the rows"
                )
        return ""

    def numbering_problem(self, rows: list[tuple[int, dict[str, Any]]], required: bool = False) -> str:
        """What is wrong with the numbering of evaluation rows given in step order as (line, row)
        ('' when nothing is): the harness numbers them 0, 1, ..., so a row whose ``eval_index``
        is not its place has lost one before it. A row without the key is not checked, unless
        ``required`` (a run the harness wrote and resumes: it writes the key on every row; the
        leaderboard still reads older hand-made rows without it)."""
        for expected, (line, row) in enumerate(rows):
            if "eval_index" not in row:
                if required:
                    return f"{self.evals_path}:{line}: no eval_index (noisy-eval numbers every row; {expected} belongs)"
                continue
            index = row["eval_index"]
            if isinstance(index, bool) or not isinstance(index, int) or index != expected:
                return f"{self.evals_path}:{line}: eval_index {index!r} where {expected} belongs"
        return ""

    def order_problem(self, rows: list[tuple[int, dict[str, Any]]]) -> str:
        """What is out of place in evaluation rows given in line order as (line, row), each with a
        whole-number ``env_step`` ('' when nothing is): the harness appends them in increasing
        env_step, so a row at or below the one before it was moved (its last line would not be
        the final evaluation)."""
        for (before, previous), (line, row) in itertools.pairwise(rows):
            if row["env_step"] <= previous["env_step"]:
                return (
                    f"{self.evals_path}:{line}: env_step {row['env_step']} follows env_step {previous['env_step']} "
                    f"of line {before} (noisy-eval writes rows in increasing env_step)"
                )
        return ""

    def metrics_problem(self, eval_steps: list[int], env_step: int, torn: bool = True) -> str:
        """What is wrong with ``metrics.jsonl`` beside evaluation rows at ``eval_steps`` up to
        ``env_step`` ('' when nothing is): the harness writes one training-metrics row after each
        evaluation row, so the file is there once an evaluation is, each row is intact (a torn last
        line too unless ``torn``), and the rows at or before ``env_step`` sit at exactly those
        steps, each once. OSError or ValueError when the file cannot be read (a FIFO, a link)."""
        path = self.metrics_path
        if not path.exists() and not path.is_symlink():
            if not eval_steps:
                return ""
            return f"{path} is missing while {self.evals_path} holds {len(eval_steps)} evaluation rows"
        problem = self._rows_problem(path, env_step)
        if problem:
            return problem
        numbered, problems = read_jsonl_lines(path)
        if problems and not torn:
            return str(problems[0])
        lines = {row["env_step"]: line for line, row in numbered if row["env_step"] <= env_step}
        lost = sorted(set(eval_steps) - set(lines))
        if lost:
            return f"{path}: no row at env step {lost[0]}, where {self.evals_path} has an evaluation"
        extra = sorted(set(lines) - set(eval_steps))
        if extra:
            return f"{path}:{lines[extra[0]]}: env_step {extra[0]} has no evaluation row in {self.evals_path}"
        return ""

    @staticmethod
    def _rows_problem(path: Path, env_step: int) -> str:
        """What keeps a rollback of ``path`` to ``env_step`` from keeping every row it should: a
        corrupt line but a torn last one, an env_step that is no whole number, or a step repeated
        at or before ``env_step`` (the rollback keeps one of them)."""
        numbered, problems = read_jsonl_lines(path)
        corrupt = [p for p in problems if "truncated last line" not in p.message]
        if corrupt:
            return f"{corrupt[0]}; a resume would delete this line"
        seen: dict[int, int] = {}
        for line, row in numbered:
            row_step = row.get("env_step")
            if not isinstance(row_step, int) or isinstance(row_step, bool):
                return f"{path}:{line}: env_step {row_step!r} is not a whole number"
            if row_step <= env_step and row_step in seen:
                return f"{path}:{line}: env_step {row_step} repeats line {seen[row_step]}"
            seen.setdefault(row_step, line)
        return ""

    @staticmethod
    def _steps_past(path: Path, env_step: int) -> set[Any]:
        rows, _ = read_jsonl(path)
        return {
            row["env_step"]
            for row in rows
            if isinstance(row.get("env_step"), int | float) and row["env_step"] > env_step
        }

    # evaluations and metrics ------------------------------------------------------------------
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


def config_difference(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "") -> str:
    """First differing key between two configs (ignoring VOLATILE_KEYS), '' when they match."""
    # Round-trip through JSON so tuples/lists and numpy scalars compare equal.
    old = json.loads(json.dumps(old, default=json_default))
    new = json.loads(json.dumps(new, default=json_default))
    for key in sorted(set(old) | set(new)):
        if f"{prefix}{key}" in VOLATILE_KEYS:
            continue
        a, b = old.get(key, "<missing>"), new.get(key, "<missing>")
        if isinstance(a, dict) and isinstance(b, dict):
            inner = config_difference(a, b, prefix=f"{prefix}{key}.")
            if inner:
                return inner
        elif a != b:
            return f"{prefix}{key}: {a!r} != {b!r}"
    return ""
