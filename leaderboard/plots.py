"""Learning curves (the paper's figure 2: mean return over seeds +- std vs env steps) and the
rliable aggregates' interval estimates, as PNG or SVG (by the file's suffix). On a NoisyDMC task
the curves also draw DreamerV3's published noiseless curve (``leaderboard/published.py``) as a
reference over the plotted env steps."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from leaderboard import published
from leaderboard.aggregates import Aggregates
from leaderboard.metrics import seed_std
from leaderboard.records import Run
from leaderboard.tables import _order
from noisy_control.fileio import atomic_save_figure

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn, not with the leaderboard
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def mean_curve(runs: list[Run]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, std) over seeds on the evaluation steps every seed has reached.

    Seeds evaluated at different steps are linearly interpolated onto the first seed's grid, cut
    at the shortest run so that a killed seed does not drag the end of the curve.
    """
    grid = runs[0].steps[runs[0].steps <= min(int(r.steps[-1]) for r in runs)]
    values = np.stack([np.interp(grid, r.steps, r.means) for r in runs])
    return grid, values.mean(axis=0), seed_std(values)


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


def draw_published(ax: Axes, env_id: str, low: float, high: float) -> bool:
    """DreamerV3's published mean on ``env_id``'s task (dashed) with its seeds' min-max band,
    cut to the env steps ``low..high`` (interpolated at the ends); False where nothing is there."""
    curve = published.published_curve(env_id)
    if curve is None:
        return False
    inside = curve.env_step[(curve.env_step >= low) & (curve.env_step <= high)]
    ends = [s for s in (low, high) if curve.env_step[0] <= s <= curve.env_step[-1]]
    grid = np.unique(np.concatenate([inside, ends]).astype(np.float64))
    if len(grid) < 2:  # one point draws no line
        return False

    def at(values: np.ndarray) -> np.ndarray:
        return np.interp(grid, curve.env_step, values)

    ax.plot(grid, at(curve.mean), linestyle="--", color="0.35", linewidth=1.2, label=published.LABEL)
    ax.fill_between(grid, at(curve.min), at(curve.max), color="0.5", alpha=0.15, linewidth=0)
    return True


def curves_figure(runs: list[Run], title: str) -> Figure:
    """One subplot per task, one line per agent (and the published reference where there is one)."""
    import matplotlib

    matplotlib.use("Agg")  # headless; must precede pyplot
    import matplotlib.pyplot as plt

    env_ids = sorted({r.env_id for r in runs})
    cols = min(3, len(env_ids))
    rows = math.ceil(len(env_ids) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, env_id in zip(axes.flat, env_ids, strict=False):
        plotted = []
        for agent in _order({r.agent for r in runs if r.env_id == env_id}):
            chosen = [r for r in runs if r.env_id == env_id and r.agent == agent]
            steps, mean, std = mean_curve(chosen)
            (line,) = ax.plot(steps, mean, label=f"{agent} (n={len(chosen)})")
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2)
            plotted.append(steps)
        steps = np.concatenate(plotted)
        draw_published(ax, env_id, float(steps.min()), float(steps.max()))
        ax.set_title(env_id, fontsize=9)
        ax.set_xlabel("env steps")
        ax.set_ylabel("test return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(env_ids) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def learning_curves(runs: list[Run], title: str, out_png: str | Path) -> Path:
    """``curves_figure`` written to ``out_png`` (PNG or SVG by its suffix); returns its path."""
    import matplotlib.pyplot as plt

    fig = curves_figure(runs, title)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    atomic_save_figure(fig, out_png, dpi=100)
    plt.close(fig)
    return out_png


def interval_plot(result: Aggregates, out_path: str | Path) -> Path:
    """rliable's interval estimates: one panel per aggregate (and P(ours > X)), a bar per agent
    from the CI's low to its high end with the point estimate marked; writes ``out_path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(name, values) for name, values in result.values.items()]
    if result.improvement:
        panels.append(("P(ours > X)", result.improvement))
    rows = max(len(values) for _, values in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels), 0.45 * rows + 1.2), squeeze=False)
    for ax, (name, values) in zip(axes.flat, panels, strict=True):
        labels = list(values)
        for row, label in enumerate(labels):
            point, low, high = values[label]
            ax.barh(row, high - low, left=low, height=0.6, color="C0", alpha=0.35)
            ax.plot([point, point], [row - 0.3, row + 0.3], color="k", linewidth=1.5)
        ax.set_yticks(range(len(labels)), labels, fontsize=8)
        ax.invert_yaxis()
        ax.set_title(name, fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    for ax in list(axes.flat)[1:]:
        ax.tick_params(labelleft=True)
    fig.suptitle(f"scores = {result.unit}; 95 % stratified-bootstrap CIs", fontsize=8)
    fig.tight_layout()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_save_figure(fig, out_path)
    plt.close(fig)
    return out_path


def seed_curves(panels: dict[str, dict[str, dict[str, Any]]], out: Path) -> Path | None:
    """One panel per env ID with a measured curve, saved to ``out``: each agent's mean return
    (band: its seeds' min to max) over DreamerV3's published curve where there is one.
    ``panels``: env ID -> agent -> {"env_steps", "mean", "min", "max", "seeds"}. None when no
    panel has a curve (nothing measured to draw)."""
    import matplotlib

    matplotlib.use("Agg")  # headless; must precede pyplot
    import matplotlib.pyplot as plt

    drawn = {env_id: curves for env_id, curves in panels.items() if any(c["env_steps"] for c in curves.values())}
    if not drawn:
        return None
    fig, axes = plt.subplots(1, len(drawn), figsize=(4.6 * len(drawn), 3.4), squeeze=False)
    for ax, (env_id, curves) in zip(axes.flat, drawn.items(), strict=True):
        top = 0.0
        for agent, curve in curves.items():
            if not curve["env_steps"]:
                continue
            (line,) = ax.plot(curve["env_steps"], curve["mean"], marker="o", label=f"{agent} (n={len(curve['seeds'])})")
            ax.fill_between(curve["env_steps"], curve["min"], curve["max"], color=line.get_color(), alpha=0.2)
            top = max(top, float(max(curve["env_steps"])))
        draw_published(ax, env_id, 0.0, top)
        ax.set_title(env_id, fontsize=9)
        ax.set_xlabel("env steps")
        ax.set_ylabel("test return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    atomic_save_figure(fig, out, dpi=100)
    plt.close(fig)
    return out
