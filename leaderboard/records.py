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

from leaderboard.harness.protocol import PROTOCOLS, Protocol
from leaderboard.rundir import RunDir
from noisy_control.registry import lookup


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
    """The run's ``probe.json`` (None when the harness wrote none)."""

    @property
    def path(self) -> Path:
        return self.run_dir.root

    @property
    def total_steps(self) -> int:
        return self.protocol.total_steps

    @property
    def budget(self) -> tuple[Any, ...]:
        """The protocol's budget, marked apart for evaluations of a saved policy."""
        return (*self.protocol.budget, self.eval_only)

    @property
    def budget_label(self) -> str:
        return f"{self.protocol.label}" + (" (eval only)" if self.eval_only else "")

    @property
    def at_paper_budget(self) -> bool:
        return not self.eval_only and self.protocol.same_numbers_as(PROTOCOLS["paper"])

    @property
    def complete(self) -> bool:
        return self.eval_only or (len(self.steps) > 0 and int(self.steps[-1]) >= self.total_steps)

    @property
    def final(self) -> float:
        """Mean return at the final evaluation (what the paper's tables report)."""
        return float(self.means[-1])

    @property
    def task(self) -> str:
        return task_name(self.env_id)

    @property
    def variant(self) -> str:
        return env_variant(self.env_id)


def task_name(env_id: str) -> str:
    """``NoisyDMC/BallInCupCatch-diverse-v0`` -> ``BallInCupCatch`` (the key of reported CSVs);
    an ID outside this package's registry is its own task name."""
    try:
        return lookup(env_id)[0].name
    except ValueError:
        return env_id


def env_variant(env_id: str) -> str:
    """The registered variant of this package's IDs (``noiseless``, ``uniform``, ``diverse``,
    ``distracting-{level}``), '' for any other."""
    try:
        return lookup(env_id)[1]
    except ValueError:
        return ""


def read_run(run_dir: RunDir) -> tuple[Run | None, list[str]]:
    """One run and the problems met reading it (None when it has nothing to tabulate)."""
    problems: list[str] = []
    try:
        config = run_dir.read_config()
        protocol = Protocol.from_dict((config or {})["protocol"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        return None, [f"{run_dir.config_path}: unreadable config ({error}); run skipped"]
    rows, row_problems = run_dir.read_eval_lines()
    problems += [str(p) for p in row_problems]
    by_step: dict[int, float] = {}
    for number, row in rows:
        try:
            by_step[int(row["env_step"])] = float(row["mean"])
        except (KeyError, TypeError, ValueError):
            problems.append(f"{run_dir.evals_path}:{number}: row lacks env_step/mean; skipped")
    if not by_step:
        return None, [*problems, f"{run_dir.root}: no evaluation records yet; run skipped"]
    try:
        probe = run_dir.read_probe()
    except (OSError, ValueError) as error:
        probe = None
        problems.append(f"{run_dir.probe_path}: unreadable probe ({error}); ignored")
    steps = np.array(sorted(by_step), dtype=np.int64)
    run = Run(
        run_dir=run_dir,
        env_id=str(config.get("env_id", run_dir.root.parent.parent.name)),
        agent=str(config.get("agent", run_dir.root.parent.name)),
        seed=int(config.get("seed", 0)),
        protocol=protocol,
        steps=steps,
        means=np.array([by_step[s] for s in steps]),
        eval_only=bool(config.get("eval_only")),
        config=config,
        probe=probe,
    )
    return run, problems


def load_runs(root: str | Path) -> tuple[list[Run], list[str]]:
    """Every run under ``root`` (any depth) and the problems met while reading them."""
    root = Path(root)
    if not root.exists():
        return [], [f"{root}: no such directory"]
    runs: list[Run] = []
    problems: list[str] = []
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


def group_by_budget(runs: list[Run]) -> dict[tuple[Any, ...], list[Run]]:
    """Runs grouped by budget (protocol name and numbers), the paper's own budget first."""
    groups: dict[tuple[Any, ...], list[Run]] = {}
    for run in runs:
        groups.setdefault(run.budget, []).append(run)
    return dict(sorted(groups.items(), key=lambda item: (not item[1][0].at_paper_budget, str(item[0]))))
