"""DMC learning-curve result files (``benchmarks/dmc_learning.py --results``) as a leaderboard:
per task a table of each agent's curve (mean ± std over seeds at each evaluation, the seeds'
range, DreamerV3's published noiseless mean at the same env step and the fraction of it), one
figure of the curves over DreamerV3's published one (``leaderboard.published``, through
``plots.draw_published``), and the rliable aggregates of the runs' final returns.

A file's shape: ``envs -> env id -> {task, published, agents -> agent -> {runs: seed ->
{env_steps, returns, ...}, curve: {env_steps, mean, std, min, max, seeds, published_mean,
fraction_of_published}}}``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from leaderboard import aggregates, metrics, plots
from leaderboard.results_compact import column, compact_table, settings
from leaderboard.results_evidence import MIN_SEEDS
from leaderboard.web import aggregates_html, escape, text_table

LEARNING_SETTINGS = settings(
    column("preset", "settings", "preset"), column("env steps", "settings", "steps"),
    column("an evaluation every (env steps)", "settings", "eval_every"),
    column("test episodes per evaluation", "settings", "eval_episodes"), column("seeds", "settings", "seeds"),
    column("render quality", "settings", "render_quality"),
    column("target: fraction of the published mean", "settings", "target_fraction", fmt=".2f"),
)  # fmt: skip


def is_learning(result: dict[str, Any]) -> bool:
    """Whether ``result`` has the learning set's shape: env id -> agents -> a curve each."""
    envs = result.get("envs")
    return isinstance(envs, dict) and bool(envs) and all(
        isinstance(env, dict) and isinstance(env.get("agents"), dict)
        and all(isinstance(agent, dict) and isinstance(agent.get("curve"), dict) for agent in env["agents"].values())
        for env in envs.values()
    )  # fmt: skip


def _maybe(value: Any, fmt: str) -> str:
    return format(value, fmt) if isinstance(value, int | float) else "–"


def curve_table(env_id: str, env: dict[str, Any]) -> str:
    """A row per agent and evaluation step of its curve."""
    rows = []
    for agent, data in env["agents"].items():
        curve = data["curve"]
        for i, step in enumerate(curve["env_steps"]):
            published = (curve.get("published_mean") or [None] * (i + 1))[i]
            fraction = (curve.get("fraction_of_published") or [None] * (i + 1))[i]
            rows.append([
                (agent, {"data-agent": agent}), str(step),
                str((curve.get("seeds_at_step") or [len(curve["seeds"])] * (i + 1))[i]),  # older files: all
                f"{curve['mean'][i]:.1f} ± {curve['std'][i]:.1f}", f"{curve['min'][i]:.1f} to {curve['max'][i]:.1f}",
                _maybe(published, ".1f"), _maybe(fraction, ".2f"),
            ])  # fmt: skip
    headers = ["agent", "env step", "seeds", "return (mean ± std)", "seeds' range", "DreamerV3 published (noiseless)",
               "fraction of published"]  # fmt: skip
    return text_table(headers, rows, {"class": "curve", "data-env": env_id})


def _measured(env: dict[str, Any]) -> bool:
    """Whether some agent of ``env`` has a curve (a task of the set may have no run yet)."""
    return any(data["curve"]["env_steps"] for data in env["agents"].values())


def curves_figure(envs: dict[str, Any], out: Path) -> Path | None:
    """One panel per task with a measured curve: each agent's mean (band: the seeds' range) over
    DreamerV3's published curve (``plots.seed_curves``). None when no task has one."""
    panels = {env_id: {agent: data["curve"] for agent, data in env["agents"].items()} for env_id, env in envs.items()}
    return plots.seed_curves(panels, out)


def final_scores(envs: dict[str, Any]) -> tuple[dict[tuple[str, str], list[float]], set[float | None]]:
    """(agent, task) -> the return at its curve's last env step of each seed that reached it, over
    the maximum return."""
    scores: dict[tuple[str, str], list[float]] = {}
    tops = set()
    for env_id, env in envs.items():
        top = metrics.max_return(env_id)
        tops.add(top)
        task = str(env.get("task") or env_id)
        for agent, data in env["agents"].items():
            steps = data["curve"]["env_steps"]
            if not steps:
                continue
            runs = data.get("runs") or {}
            # The seeds that reached the curve's last step (a seed still running has not).
            reached = [s for s in sorted(runs, key=int) if steps[-1] in runs[s]["env_steps"]]
            finals = [runs[s]["returns"][runs[s]["env_steps"].index(steps[-1])] for s in reached]
            scores[(agent, task)] = [value / (top or 1.0) for value in finals]
    return scores, tops


def learning_section(result: dict[str, Any], index: int, assets: Path, reps: int) -> str:
    envs = result["envs"]
    parts = [compact_table(result, LEARNING_SETTINGS)] if isinstance(result.get("settings"), dict) else []
    figure = curves_figure(envs, assets / f"r{index}_curves.png")
    if figure is not None:
        parts.append(f'<figure><img src="assets/{figure.name}" alt="learning curves"></figure>')
    for env_id, env in envs.items():
        parts.append(f"<h3>{escape(env_id)}</h3>")
        if _measured(env):
            parts.append(curve_table(env_id, env))
        else:
            parts.append('<p class="note">No run of this task has an evaluation yet.</p>')
    scores, tops = final_scores(envs)
    kept = {key: values for key, values in scores.items() if len(values) >= MIN_SEEDS}
    unit = "return / 1000" if tops == {1000.0} else "return / maximum return"
    notes = [
        f"{a} on {t}: fewer than {MIN_SEEDS} seeds; left out" for (a, t), v in scores.items() if len(v) < MIN_SEEDS
    ]
    result_ = aggregates.from_scores(kept, unit, reps, notes, bounded=None not in tops) if kept else None
    parts.append("<h3>Aggregates over the tasks (final returns)</h3>")
    if result_ is None:
        parts.append(f'<p class="note">No aggregates: no agent has {MIN_SEEDS} seeds on every task.</p>')
    else:
        path = plots.interval_plot(result_, assets / f"r{index}_aggregates.png")
        parts.append(aggregates_html(result_, f"assets/{path.name}"))
    return "".join(parts)
