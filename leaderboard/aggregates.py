"""The rliable aggregates of one leaderboard table, as numbers every output format renders.

From the table's runs: final returns scaled per task (``metrics.score_scale``), one
(n_runs, n_tasks) matrix per agent (``metrics.score_matrices``), then IQM, mean and optimality gap
with 95 % stratified-bootstrap CIs, and P(ours > X). Runs whose final return is NaN or infinite
are left out and named in the notes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from leaderboard import metrics
from leaderboard.records import Run


@dataclass
class Aggregates:
    """Per aggregate name (``metrics.AGGREGATES``): agent -> (value, CI low, CI high)."""

    tasks: list[str]
    unit: str
    """What a score is: ``return / 1000``, ``raw return`` or ``return / scale``."""
    values: dict[str, dict[str, tuple[float, float, float]]] = field(default_factory=dict)
    improvement: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    """Baseline -> P(ours > baseline) with its CI (empty without ``ours``)."""
    notes: list[str] = field(default_factory=list)


def compute(runs: list[Run], reps: int) -> Aggregates | None:
    """The aggregates over the tasks of ``runs`` (finite returns only); None when no agent has
    every task."""
    flagged = [r for r in runs if not np.isfinite(r.final)]
    runs = [r for r in runs if np.isfinite(r.final)]
    scale = {r.task: metrics.score_scale(r.env_id) for r in runs}
    finals: dict[tuple[str, str], list[float]] = {}
    for r in sorted(runs, key=lambda r: r.seed):
        finals.setdefault((r.agent, r.task), []).append(r.final / scale[r.task])
    tasks = sorted(scale)
    matrices, notes = metrics.score_matrices(finals, sorted({r.agent for r in runs}), tasks)
    notes += [f"left out (NaN or infinite final return): {r.run_dir.evals_path}" for r in flagged]
    if not matrices:
        return None
    scales = set(scale.values())
    unit = "return / 1000" if scales == {1000.0} else "raw return" if scales == {1.0} else "return / scale"
    result = Aggregates(tasks, unit, notes=notes)
    for name, func in metrics.AGGREGATES.items():
        result.values[name] = metrics.aggregate(matrices, func, reps=reps)
    result.improvement = metrics.improvement_over(matrices, "ours", reps=reps)
    return result
