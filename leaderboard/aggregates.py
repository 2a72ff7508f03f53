"""The rliable aggregates of one leaderboard table, as numbers every output format renders.

From the table's runs: final returns divided by the episode's maximum return
(``metrics.max_return``), one (n_runs, n_tasks) matrix per agent (``metrics.score_matrices``), then
IQM, mean and optimality gap with 95 % stratified-bootstrap CIs, and P(ours > X). Runs whose final
return is NaN or infinite are left out and named in the notes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from leaderboard import metrics
from leaderboard.records import Run
from leaderboard.run_setup import recorded_episode_length


@dataclass
class Aggregates:
    """Per aggregate name (``metrics.AGGREGATES``): agent -> (value, CI low, CI high)."""

    tasks: list[str]
    unit: str
    """What a score is: ``return / 1000``, ``return / maximum return`` or ``raw return``."""
    values: dict[str, dict[str, tuple[float, float, float]]] = field(default_factory=dict)
    improvement: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    """Baseline -> P(ours > baseline) with its CI (empty without ``ours``)."""
    notes: list[str] = field(default_factory=list)


def episode_length(run: Run) -> int | None:
    """The length in env steps of the run's test episodes (``run_setup.recorded_episode_length``)."""
    return recorded_episode_length(run.config if isinstance(run.config, dict) else {}, run.protocol)


def compute(runs: list[Run], reps: int) -> Aggregates | None:
    """The aggregates over the tasks of ``runs`` (finite returns only), each final return divided
    by its episode's maximum return (``metrics.max_return``; raw where the env has none known);
    None when no agent has every task."""
    flagged = [r for r in runs if not np.isfinite(r.final)]
    runs = [r for r in runs if np.isfinite(r.final)]
    finals: dict[tuple[str, str], list[float]] = {}
    tops = set()
    for r in sorted(runs, key=lambda r: r.seed):
        top = metrics.max_return(r.env_id, episode_length(r))
        tops.add(top)
        finals.setdefault((r.agent, r.task), []).append(r.final / (top or 1.0))
    unit = "return / 1000" if tops == {1000.0} else "raw return" if tops == {None} else "return / maximum return"
    notes = [f"left out (NaN or infinite final return): {r.run_dir.evals_path}" for r in flagged]
    return from_scores(finals, unit, reps, notes, bounded=None not in tops)


def from_scores(
    scores: dict[tuple[str, str], list[float]], unit: str, reps: int, notes: list[str], bounded: bool = True
) -> Aggregates | None:
    """The aggregates of scores keyed by (agent, task), each a list over seeds (in seed order);
    ``bounded``: the scores are fractions of a maximum return, so the optimality gap means
    something. None when no agent has every task."""
    tasks = sorted({task for _, task in scores})
    matrices, cut = metrics.score_matrices(scores, sorted({agent for agent, _ in scores}), tasks)
    if not matrices:
        return None
    result = Aggregates(tasks, unit, notes=[*cut, *notes])
    for name, func in metrics.AGGREGATES.items():
        if name == "optimality gap" and not bounded:
            # The gap is the shortfall below a score of 1: on raw returns every policy's is 0.
            result.notes.append("optimality gap left out: raw returns (no maximum return known for these envs)")
            continue
        result.values[name] = metrics.aggregate(matrices, func, reps=reps)
    result.improvement = metrics.improvement_over(matrices, "ours", reps=reps)
    return result
