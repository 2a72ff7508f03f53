"""What a run folder's records say: whether its run finished, whether a resume may go on, and
whether two configs are one experiment's. ``RunDir`` inherits these checks; the files they read
and the layout are ``leaderboard.rundir``'s.

Every check reads data only (JSON and JSONL through ``noisy_control.fileio``), never imports or
unpickles anything, and answers with a problem string ('' when there is none), a bool, or a
``RunExistsError`` naming what disagrees before anything is changed.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from noisy_control.fileio import json_default, read_jsonl, read_jsonl_lines

# Keys of config.json (dotted paths) that may differ between invocations of the same experiment:
# where and when it ran, the protocol's defaults for a set of runs (how many seeds, which envs
# when none is named), which decide nothing of one run, and the final probe's episode count, which
# decides no training step (probe.json records the count it was fitted on).
VOLATILE_KEYS: frozenset[str] = frozenset({
    "created", "package_version", "git_commit", "host", "resumed", "protocol.seeds", "protocol.default_envs",
    "protocol.probe_episodes",
})  # fmt: skip


class RunExistsError(RuntimeError):
    """The run directory holds another experiment (or a finished one) and --force was not given."""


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


def longer_budget(old: Mapping[str, Any], new: Mapping[str, Any]) -> bool:
    """Whether config ``new`` is ``old`` with a larger ``protocol.total_steps`` and nothing else
    changed: the same run with more env steps to go, which a resume continues from its checkpoint
    (when ``budget_off_schedule`` finds nothing against it)."""
    old_protocol, new_protocol = old.get("protocol"), new.get("protocol")
    if not isinstance(old_protocol, Mapping) or not isinstance(new_protocol, Mapping):
        return False
    old_total, new_total = old_protocol.get("total_steps"), new_protocol.get("total_steps")
    if not all(isinstance(t, int) and not isinstance(t, bool) for t in (old_total, new_total)):
        return False
    if new_total <= old_total:
        return False
    # ``budget`` is the protocol's label, which names the total too.
    widened = {**old, "protocol": {**old_protocol, "total_steps": new_total}, "budget": new.get("budget")}
    return not config_difference(widened, new)


def budget_off_schedule(old: Mapping[str, Any]) -> str:
    """Why a run of config ``old`` cannot go on to a larger budget ('' when it can): its budget is
    no multiple of its ``eval_every``, so its last evaluation (at the budget) is off the larger
    budget's schedule, and every later evaluation index (and the seeds drawn from it) would differ
    from a run given the larger budget from the start."""
    protocol = old.get("protocol")
    total = protocol.get("total_steps") if isinstance(protocol, Mapping) else None
    every = protocol.get("eval_every") if isinstance(protocol, Mapping) else None
    if isinstance(total, int) and isinstance(every, int) and every > 0 and total % every:
        return f"its budget of {total} env steps is no multiple of its evaluations' {every}"
    return ""


def status_disagreement(status: Mapping[str, Any], last_step: int, last_mean: float) -> str:
    """Why a 'done' ``status`` and the last evaluation row (``last_step``, ``last_mean``) cannot be
    one run's ('' when they agree or the status names no numbers): the harness writes that row's
    env step and mean into it as the run ends, so other numbers mean files of two runs (a copied
    status, rows cut by hand)."""
    step, final = status.get("env_step"), status.get("final_mean")
    if step is not None and (not isinstance(step, int) or isinstance(step, bool)):
        return f"says done at env step {str(step)[:40]!r}, which is no whole number (the harness writes one)"
    if step is not None and step != last_step:
        return f"says done at env step {step}, where evals.jsonl ends at {last_step}: files of two runs?"
    number = isinstance(final, int | float) and not isinstance(final, bool)
    if final is not None and not number:
        return f"says done with final mean {str(final)[:40]!r}, which is no number (the harness writes one)"
    # NaN agrees with NaN only (a diverged agent's last evaluation), and with no number.
    both_nan = number and math.isnan(final) and math.isnan(last_mean)
    if number and not both_nan and not math.isclose(final, last_mean, rel_tol=1e-6, abs_tol=1e-6):
        return f"says done with final mean {final:.6g}, where evals.jsonl's last row has {last_mean:.6g}"
    return ""


class RunRecords:
    """The checks of ``RunDir`` on what its files record (``RunDir`` gives the paths and readers)."""

    def done_status_problem(self) -> str:
        """``status_disagreement`` of a run whose status says done and whose last row is readable
        ('' otherwise: an unfinished or unreadable run is for the other checks)."""
        try:
            status = self.read_status()
            numbered, _ = self.read_eval_lines()
        except (OSError, ValueError):
            return ""
        if not isinstance(status, dict) or status.get("state") != "done":
            return ""

        def readable(row: Mapping[str, Any]) -> bool:  # a whole env_step and a number for a mean
            step, mean = row.get("env_step"), row.get("mean")
            whole = isinstance(step, int) and not isinstance(step, bool)
            return whole and isinstance(mean, int | float) and not isinstance(mean, bool)

        rows = [row for _, row in numbered if readable(row)]
        if not rows:
            return ""
        last = max(rows, key=lambda row: row["env_step"])
        return status_disagreement(status, int(last["env_step"]), float(last["mean"]))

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
        return not probe_episodes or self.probe_readable(step)

    def probe_readable(self, env_step: int) -> bool:
        """Whether ``probe.json`` holds the final probe of a run ending at ``env_step``: a regular
        file that reads as a JSON object (``read_probe``) of that env step. A missing or corrupt
        one (a hand edit, a copy cut short), or one of an earlier checkpoint (``noisy-probe`` run
        on the folder of a run that was stopped and resumed), is no final probe, so ``finished``
        says no and a resume fits it again rather than reading the run back as done without one.
        A link or a FIFO is not read either (False): ``entry_problem`` refuses such a folder
        before a resume writes anything into it."""
        try:
            probe = self.read_probe()
        except (OSError, ValueError):
            return False
        return isinstance(probe, dict) and probe.get("env_step") == env_step

    def _resumable(self) -> dict[str, Any] | None:
        """The checkpoint ``--resume`` continues from; None when the run never wrote a pointer (it
        stopped before its first checkpoint, so restarting loses nothing that is not replayed).
        RunExistsError, before anything is changed, when resuming would delete or renumber rows it
        cannot replace: a pointer that is malformed, whose checkpoint is gone, or whose numbers
        disagree with its folder or with the rows on disk (``resume_disagreement``)."""
        way_out = "nothing was deleted; restore the checkpoint or pass --force to restart the run"
        if not self.pointer_path.exists() and not self.pointer_path.is_symlink():
            try:
                rows, problems = self.read_evals()
            except (OSError, ValueError) as error:  # a FIFO or link for evals.jsonl
                raise RunExistsError(f"{error}; {way_out}") from None
            # A line that cannot be read is a row a restart would delete (sweep 13): counted, and
            # refused as the pointer's path refuses it; only a kill's torn last line is not.
            corrupt = [p for p in problems if "truncated last line" not in p.message]
            if corrupt:
                raise RunExistsError(f"{corrupt[0]}; a restart would delete this line; {way_out}")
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
        problem = self.pointer_step_problem(pointer)
        if problem:
            return problem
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

    def pointer_step_problem(self, pointer: Mapping[str, Any]) -> str:
        """Whether the pointer's ``env_step`` is the step its checkpoint folder names (``step_N``):
        the harness names the folder after the step it saved, so another number is another run's
        pointer or a hand edit ('' when they agree)."""
        step = pointer["env_step"]
        named = re.fullmatch(r"step_(\d+)", Path(pointer["path"]).name)
        if named is None or int(named.group(1)) != step:
            return (
                f"{self.pointer_path}: env_step {step} but its checkpoint folder {pointer['path']} names another step"
            )
        return ""

    def resume_refusal(self, eval_steps: list[int], done: bool) -> str:
        """What of the files beside ``evals.jsonl`` a ``--resume`` refuses, for the tables to name
        (they table the evaluation rows at ``eval_steps`` alone; '' when nothing is wrong). A
        finished run is read back by a resume, which asks of its other files only that
        ``metrics.jsonl`` holds one intact row per evaluation (``finished``); an unfinished one is
        resumed from its pointer, which ``_resumable`` checks against the rows and the checkpoint
        (a live run between an evaluation row and its pointer passes, as a kill there does).
        Read only for a run ``noisy-eval`` wrote (its ``status.json`` is there) that trains (an
        ``--eval-only`` run writes no metrics), never for rows made by hand."""
        try:
            config = self.read_config() or {}
            if not self.status_path.exists() or config.get("eval_only") or not eval_steps:
                return ""
            if done:
                return self.metrics_problem(eval_steps, max(eval_steps), torn=False)
            self._resumable()
        except RunExistsError as error:
            return str(error)
        except (OSError, ValueError) as error:
            return str(error)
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
