"""Learning curves as PNG (the paper's figure 2: mean return over seeds +- std vs env steps)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from leaderboard.records import Run
from leaderboard.tables import _order


def mean_curve(runs: list[Run]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, std) over seeds on the evaluation steps every seed has reached.

    Seeds evaluated at different steps are linearly interpolated onto the first seed's grid, cut
    at the shortest run so that a killed seed does not drag the end of the curve.
    """
    grid = runs[0].steps[runs[0].steps <= min(int(r.steps[-1]) for r in runs)]
    values = np.stack([np.interp(grid, r.steps, r.means) for r in runs])
    return grid, values.mean(axis=0), values.std(axis=0)


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


def learning_curves(runs: list[Run], title: str, out_png: str | Path) -> Path:
    """One subplot per task, one line per agent; writes ``out_png`` and returns its path."""
    import matplotlib

    matplotlib.use("Agg")  # headless; must precede pyplot
    import matplotlib.pyplot as plt

    env_ids = sorted({r.env_id for r in runs})
    cols = min(3, len(env_ids))
    rows = math.ceil(len(env_ids) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, env_id in zip(axes.flat, env_ids, strict=False):
        for agent in _order({r.agent for r in runs if r.env_id == env_id}):
            chosen = [r for r in runs if r.env_id == env_id and r.agent == agent]
            steps, mean, std = mean_curve(chosen)
            (line,) = ax.plot(steps, mean, label=f"{agent} (n={len(chosen)})")
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        ax.set_title(env_id, fontsize=9)
        ax.set_xlabel("env steps")
        ax.set_ylabel("test return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(env_ids) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return out_png
