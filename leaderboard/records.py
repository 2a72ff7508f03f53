"""Reading run directories written by ``noisy-eval`` into plain arrays, through ``RunDir`` only.

Tolerant by design: a corrupt or truncated ``evals.jsonl`` line is reported with its path and
line number and skipped; every other run is still aggregated. Nothing here builds an agent or an
env: probe numbers come from the ``probe.json`` the harness wrote.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from leaderboard.harness.protocol import MAX_COUNT, PROTOCOLS, Protocol
from leaderboard.row_checks import (
    MAX_ABS_MEAN,
    beyond_an_episode,
    beyond_any_return,
    beyond_own_episodes,
    checked_probe,
    off_cadence,
    policy_source,
    returns_disagree,
    row_numbers,
    row_returns,
    skip,
)
from leaderboard.run_records import status_disagreement
from leaderboard.run_setup import (
    ENV_ID_RE,
    check_test_env,
    env_variant,
    id_part,
    mistyped_keyword,
    recorded_action_repeat,
    recorded_episode_length,
    setup_label,
    task_name,
)
from leaderboard.rundir import RunDir, check_agent_name, config_difference
from noisy_control.registry import contradicted_keyword, max_episode_return


@dataclass
class Run:
    """One run directory's results."""

    run_dir: RunDir
    env_id: str
    agent: str
    seed: int
    protocol: Protocol
    """The resolved protocol: runs of different budgets (``protocol.budget``) never mix."""
    steps: np.ndarray
    """(n_evals,) env steps of each evaluation, increasing."""
    means: np.ndarray
    """(n_evals,) mean return of each evaluation."""
    eval_only: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    probe: dict[str, Any] | None = None
    """The run's ``probe.json`` (None when the harness wrote none, or it could not be read)."""
    setup: str = ""
    """Its env keywords that differ from what its ID registers (``setup_label``): '' for none."""
    state: str = "unknown"
    """``status.json``'s state: 'done', 'running' (training, probing, or killed), 'failed', or
    'unknown' where the run has no status file (older runs, hand-made ones)."""

    @property
    def path(self) -> Path:
        return self.run_dir.root

    @property
    def no_probe_reason(self) -> str:
        """Why ``probe`` is None, as the outputs say it."""
        path = self.run_dir.probe_path
        if path.exists() or path.is_symlink():
            return "probe.json unreadable (the warnings say why)"
        return "no probe.json in the run directory"

    @property
    def total_steps(self) -> int:
        return self.protocol.total_steps

    @property
    def policy_steps(self) -> int:
        """The env steps of the policy its last row evaluates (an --eval-only run's one policy)."""
        return int(self.steps[-1]) if len(self.steps) else 0

    @property
    def budget(self) -> tuple[Any, ...]:
        """The protocol's budget; for an evaluation of a saved policy, that policy's env steps and
        the evaluation's numbers instead (policies of other steps never share a cell)."""
        if self.eval_only:
            return self.protocol.eval_only_budget(self.policy_steps)
        return (*self.protocol.budget, False)

    @property
    def budget_label(self) -> str:
        return self.protocol.eval_only_label(self.policy_steps) if self.eval_only else self.protocol.label

    @property
    def at_paper_budget(self) -> bool:
        return not self.eval_only and self.protocol.same_numbers_as(PROTOCOLS["paper"])

    @property
    def complete(self) -> bool:
        """Its evaluations reach the budget and its status does not say it is still running or failed
        (a run killed or failed in its probe has every row and no probe)."""
        if self.state not in ("done", "unknown"):
            return False
        return self.eval_only or (len(self.steps) > 0 and int(self.steps[-1]) >= self.total_steps)

    @property
    def shortfall(self) -> str:
        """Why an incomplete run is incomplete, as the outputs say it ('' when complete)."""
        if self.complete:
            return ""
        if self.state not in ("done", "unknown"):
            return f"status {self.state}"
        return f"at {int(self.steps[-1])} of {self.total_steps} env steps"

    @property
    def final(self) -> float:
        """Mean return at the final evaluation (what the paper's tables report)."""
        return float(self.means[-1])

    @property
    def task(self) -> str:
        """The table row: the ID's task, and the keywords that differ from the ID's, if any."""
        return task_name(self.env_id) + self.setup_suffix

    def row_label(self, labels: dict[str, str]) -> str:
        """The row's label: the task as ``labels`` spells it, then what differs from the ID's keywords."""
        name = task_name(self.env_id)
        return labels.get(name, name) + self.setup_suffix

    @property
    def setup_suffix(self) -> str:
        """`` [key=value, ...]`` of its setup ('' for the ID's own): what every label of the run adds."""
        return f" [{self.setup}]" if self.setup else ""

    @property
    def variant(self) -> str:
        return env_variant(self.env_id)


def read_run(run_dir: RunDir) -> tuple[Run | None, list[str]]:
    """One run and the problems met reading it (None when it has nothing to tabulate)."""
    problems: list[str] = []
    try:
        config = run_dir.read_config()
        protocol = Protocol.from_dict((config or {})["protocol"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        return None, [f"{run_dir.config_path}: unreadable config ({error}); run skipped"]
    eval_only = config.get("eval_only")
    if eval_only is not None and not isinstance(eval_only, bool) and not policy_source(eval_only):
        # "false" would read as true, {} as a training run; noisy-eval records one source, a path or name
        return skip(run_dir.config_path, f"eval_only {str(eval_only)[:60]!r} is neither true/false nor a policy source")
    missing = [key for key in ("env_id", "agent", "seed") if key not in config]
    if missing:  # noisy-eval writes all three: a guess from the folder's name could be another run's
        return skip(run_dir.config_path, f"no {', '.join(missing)} in the config")
    env_id, agent, seed = config["env_id"], config["agent"], config["seed"]
    if not isinstance(env_id, str) or not ENV_ID_RE.fullmatch(env_id):  # no space, newline or markup
        return skip(run_dir.config_path, f"env_id {str(env_id)[:60]!r} is not a Gymnasium env ID")
    env_id = id_part(env_id)  # "module:NS/Name-v0" ran NS/Name-v0: one env, one row, one seed
    try:
        check_agent_name(agent, "agent")
        setup = setup_label(env_id, config.get("env_kwargs") or {}, protocol)
    except ValueError as error:
        return skip(run_dir.config_path, str(error))
    if contradiction := contradicted_keyword(env_id, config.get("env_kwargs") or {}):  # gymnasium.make refuses it
        return skip(run_dir.config_path, f"env_kwargs: {contradiction.split(': results would', 1)[0]}")
    if not isinstance(seed, int) or isinstance(seed, bool):  # int(1.9) would be seed 1's twin
        return skip(run_dir.config_path, f"seed {str(seed)[:40]!r} is not a whole number")
    status: dict[str, Any] = {}
    try:
        status = run_dir.read_status()
        state = status.get("state", "unknown")
    except (OSError, ValueError, AttributeError) as error:
        state = "unreadable"
        problems.append(f"{run_dir.status_path}: unreadable status ({error}); the run counts as unfinished")
    rows, row_problems = run_dir.read_eval_lines()
    rows_by_line = dict(rows)
    problems += [str(p) for p in row_problems]
    try:  # the most an episode can pay, as the tables' scores divide by it; the env steps of a decision
        bound = max_episode_return(env_id, recorded_episode_length(config, protocol))
        repeat = recorded_action_repeat(config)
        check_test_env(config, protocol)  # the env the label names is the one the rows were played on
    except ValueError as error:
        return skip(run_dir.config_path, str(error))
    if mistyped := mistyped_keyword(env_id, config.get("env_kwargs") or {}):  # gymnasium.make refuses it too
        return skip(run_dir.config_path, mistyped)
    by_step: dict[int, float] = {}
    line_of: dict[int, int] = {}
    without_returns: list[int] = []  # lines of rows with no returns at all, named once
    for number, row in rows:
        where = f"{run_dir.evals_path}:{number}"
        try:
            step, mean = row_numbers(row)
        except ValueError as error:
            problems.append(f"{where}: {error}; row skipped")
            continue
        # Rows and config disagree: neither is ours to pick. An evaluation of a saved policy is
        # filed at the steps that policy trained for, which its protocol does not bound.
        if step < 0 or (step > protocol.total_steps and not eval_only):
            return skip(where, f"env_step {step} is outside the run's budget (0 to {protocol.total_steps} env steps)")
        if step % repeat:  # no policy stops between the env steps of one decision
            return skip(where, f"env_step {step} is no whole number of decisions (action repeat {repeat})")
        if not eval_only and (off := off_cadence(step, protocol)):
            return skip(where, off)
        if step in by_step:  # which of the two is the evaluation is not ours to guess
            return skip(where, f"env_step {step} repeats line {line_of[step]}")
        if beyond_any_return(mean):
            shown = f"{len(str(abs(mean)))} digits" if isinstance(mean, int) else f"{mean:.4g}"
            return skip(where, f"mean {shown} is beyond any return (|mean| > {MAX_ABS_MEAN:.0e})")
        returns = row_returns(row)
        if returns is not None and len(returns) != protocol.eval_episodes:
            # evaluate() plays the protocol's episodes, one return each: another count is another protocol's
            return skip(
                where, f"{len(returns)} returns, where the protocol's eval_episodes is {protocol.eval_episodes}"
            )
        if returns is not None and (disagreement := returns_disagree(returns, mean)):
            return skip(where, disagreement)
        if bound is not None and (beyond := beyond_an_episode(returns or [mean], bound)):
            return skip(where, beyond)
        if bound is not None and returns is not None and (beyond := beyond_own_episodes(returns, row)):
            return skip(where, beyond)
        if returns is None and row.get("returns") is not None:
            problems.append(
                f"{where}: returns {str(row['returns'])[:40]!r} are not a list of numbers; its mean is read unchecked"
            )
        elif returns is None:
            without_returns.append(number)
        by_step[step], line_of[step] = float(mean), number
    numbered = sorted((step, line_of[step]) for step in by_step)
    if by_step and (lost := run_dir.numbering_problem([(line, rows_by_line[line]) for _, line in numbered])):
        problems.append(f"{lost}: an evaluation row was lost (the curve lacks it)")
    elif moved := run_dir.order_problem([(line, rows_by_line[line]) for line in sorted(line_of.values())]):
        # Each row stands on its own; a resume refuses such a file, so the table says why.
        problems.append(f"{moved}; a row was moved by hand, tabled in env-step order")
    if without_returns:  # noisy-eval writes every row's returns: its mean is all there is to read
        others = f" and {len(without_returns) - 1} more rows" if len(without_returns) > 1 else ""
        problems.append(
            f"{run_dir.evals_path}:{without_returns[0]}: no returns{others}; their means are read unchecked"
        )
    if eval_only and len(by_step) > 1:  # noisy-eval writes one row: a second is no evaluation of its policy
        return skip(run_dir.evals_path, f"an --eval-only run holds one evaluation, not {len(by_step)}")
    if eval_only and by_step and max(by_step) > MAX_COUNT:
        return skip(run_dir.evals_path, f"env_step {max(by_step)} is beyond any policy's ({MAX_COUNT:.0e})")
    if not by_step:
        corrupt = any(not problem.message.startswith("truncated") for problem in row_problems)
        if rows or corrupt:  # lines there, none of them an evaluation: a damaged run, not a fresh one
            return None, [*problems, f"{run_dir.evals_path}: unreadable (none of its rows can be read); run skipped"]
        return None, [*problems, f"{run_dir.root}: no evaluation records yet; run skipped"]
    last = max(by_step)
    if state == "done" and (disagreement := status_disagreement(status, last, by_step[last])):
        # The rows' own warnings too: a row skipped for its step may be why the two disagree.
        return None, [
            *problems,
            *skip(run_dir.status_path, f"{disagreement}; restore the run's files, or rerun it")[1],
        ]
    try:
        probe = run_dir.read_probe()
    except (OSError, ValueError) as error:
        probe = None
        problems.append(f"{run_dir.probe_path}: unreadable probe ({error}); ignored")
    probe_step = probe.get("env_step", "<missing>") if isinstance(probe, dict) else last
    if probe_step != last and run_dir.status_path.exists():
        # noisy-probe on an earlier checkpoint of a run noisy-eval wrote (which records every
        # probe's step): not the tabled policy's state; a resume fits the final probe again
        problems.append(
            f"{run_dir.probe_path}: env_step {str(repr(probe_step))[:40]}, where {run_dir.evals_path.name} ends at "
            f"{last}: no probe of the last evaluation's policy; ignored (a --resume fits it again)"
        )
        probe = None
    if probe is not None:
        probe, probe_problems = checked_probe(run_dir.probe_path, probe)
        problems += probe_problems
    if refusal := run_dir.resume_refusal(sorted(by_step), done=state == "done"):
        problems.append(f"{refusal}; tabled from {run_dir.evals_path.name} alone, but a --resume refuses this run")
    steps = np.array(sorted(by_step), dtype=np.int64)
    run = Run(
        run_dir=run_dir,
        env_id=env_id,
        agent=agent,
        seed=seed,
        protocol=protocol,
        steps=steps,
        means=np.array([by_step[s] for s in steps]),
        eval_only=bool(eval_only),
        config=config,
        probe=probe,
        setup=setup,
        state=state if isinstance(state, str) else "unreadable",
    )
    return run, problems


def load_runs(root: str | Path) -> tuple[list[Run], list[str]]:
    """Every run under ``root`` (any depth) and the problems met while reading them."""
    root = Path(root)
    if not root.exists():
        return [], [f"{root}: no such directory"]
    if not root.is_dir():
        return [], [f"{root}: not a folder (give the folder that holds the runs, or a run's own folder)"]
    runs: list[Run] = []
    problems: list[str] = [
        f"{path}: a link to a folder, not followed (its runs are not read: give its target instead)"
        for path in sorted(root.rglob("*"))
        if path.is_symlink() and path.is_dir()
    ]
    for run_dir in RunDir.find(root):
        if not run_dir.is_run():
            continue  # some other tool's config.json, not a noisy-eval run
        try:
            run, trouble = read_run(run_dir)
        except (OSError, ValueError, TypeError, KeyError, AttributeError, RecursionError, OverflowError) as error:
            # One bad run directory (a mistyped or absurdly nested value, a FIFO for a file) is
            # listed and skipped; every other run is still read.
            problems.append(f"{run_dir.root}: unreadable ({type(error).__name__}: {error}); run skipped")
            continue
        problems += trouble
        if run is not None:
            runs.append(run)
    return runs, problems


def distinct_runs(runs: list[Run]) -> tuple[list[Run], list[str]]:
    """``runs`` with each run counted once, and a warning for every one left out: a directory
    given twice (the same folder reached from two arguments), or a second run of the same seed of
    the same cell (env, agent, setup and budget; for saved policies, their env steps): a copy, a
    rerun or another evaluation of it, that would
    otherwise count as another seed. The first in argument order stays, unless it is unfinished
    and a later one finished."""
    kept: list[Run] = []
    by_path: dict[Path, Run] = {}
    by_cell: dict[tuple[Any, ...], Run] = {}
    by_rows: dict[tuple[Any, ...], list[Run]] = {}
    warnings = []
    for run in runs:
        where = run.path.resolve()
        if where in by_path:
            warnings.append(f"{run.path}: given twice (also as {by_path[where].path}); counted once")
            continue
        by_path[where] = run
        # Two evaluations of one seed (two checkpoints of it, at one step) would count it twice.
        key = (run.env_id, run.agent, run.seed, run.setup, run.budget)
        first = by_cell.get(key)
        if first is not None and run.complete and not first.complete:
            # A killed run and its finished rerun: the finished one is the seed (the other would
            # shadow it, then be left out as unfinished, and the seed would vanish).
            warnings.append(
                f"{first.path}: unfinished ({first.shortfall}), and {run.path} is a finished run of the same seed "
                f"({run.env_id} {run.agent} seed {run.seed}); counted once, as {run.path}"
            )
            kept[next(i for i, kept_run in enumerate(kept) if kept_run is first)] = by_cell[key] = run
            continue
        others = [other for other in by_rows.get(_rows_key(run), []) if other.seed != run.seed]
        twin = next((other for other in others if _same_moments(other, run)), None)
        if twin is not None:  # another seed's folder holding this one's rows: a copy whose config was edited
            warnings.append(
                f"{run.path}: a copy of {twin.path} under seed {run.seed} (its evaluations are {twin.path}'s, the "
                f"same returns written at the same moments); counted once, as {twin.path}"
            )
            continue
        if first is not None:
            same = _same_results(first, run)
            kind = "a copy of" if same else "another run of the same seed as"
            warnings.append(
                f"{run.path}: {kind} {first.path} ({run.env_id} {run.agent} seed {run.seed}); counted once, "
                f"as {first.path}" + ("" if same else ": give each experiment its own agent name or folder")
            )
            continue
        by_cell[key] = run
        by_rows.setdefault(_rows_key(run), []).append(run)
        kept.append(run)
    return kept, warnings


def _rows_key(run: Run) -> tuple[Any, ...]:
    """The cell less the seed, and the evaluation means: runs of two seeds share it only by chance."""
    return (run.env_id, run.agent, run.setup, run.budget, run.steps.tobytes(), np.nan_to_num(run.means).tobytes())


def evaluation_moments(run: Run) -> str | None:
    """The run's evaluation rows as (wall time, returns) pairs, as text: two runs never evaluate at
    the same moments, a copy of one does. None when a row has no wall time (or none can be read)."""
    try:
        rows = run.run_dir.read_evals()[0]
    except (OSError, ValueError):
        return None
    moments = [(row.get("wall_time"), row.get("returns")) for row in rows]
    return repr(moments) if moments and all(t is not None for t, _ in moments) else None


def _same_moments(a: Run, b: Run) -> bool:
    """Whether two runs' evaluation rows have the same returns written at the same wall times."""
    moments = evaluation_moments(a)
    return moments is not None and moments == evaluation_moments(b)


def _same_results(a: Run, b: Run) -> bool:
    """Same config (where and when it ran aside) and the same evaluation means at the same steps."""
    same_steps = np.array_equal(a.steps, b.steps) and np.array_equal(a.means, b.means, equal_nan=True)
    return same_steps and not config_difference(a.config, b.config)


def group_by_budget(runs: list[Run]) -> dict[tuple[Any, ...], list[Run]]:
    """Runs grouped by budget (protocol name and numbers), the paper's own budget first."""
    groups: dict[tuple[Any, ...], list[Run]] = {}
    for run in runs:
        groups.setdefault(run.budget, []).append(run)
    return dict(sorted(groups.items(), key=lambda item: (not item[1][0].at_paper_budget, str(item[0]))))
