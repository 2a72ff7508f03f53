"""Reading run directories written by ``noisy-eval`` into plain arrays.

Tolerant by design: a corrupt or truncated ``evals.jsonl`` line is reported with its path and
line number and skipped; every other run is still aggregated.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from noisy_control.harness.runs import read_jsonl


@dataclass
class Run:
    """One run directory's results."""

    path: Path
    env_id: str
    agent: str
    seed: int
    budget: str
    """Protocol label (total steps, eval episodes, ...): runs of different budgets never mix."""
    total_steps: int
    steps: np.ndarray
    """(n_evals,) env steps of each evaluation, increasing."""
    means: np.ndarray
    """(n_evals,) mean return of each evaluation."""
    eval_only: bool = False
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.eval_only or (len(self.steps) > 0 and int(self.steps[-1]) >= self.total_steps)

    @property
    def final(self) -> float:
        """Mean return at the final evaluation (what the paper's tables report)."""
        return float(self.means[-1])

    @property
    def checkpoint(self) -> Path | None:
        """What the agent's ``save`` wrote at the newest checkpoint (None if there is none)."""
        pointer = self.path / "checkpoint.json"
        if not pointer.exists():
            return None
        try:
            return self.path / json.loads(pointer.read_text(encoding="utf-8"))["path"] / "agent"
        except (ValueError, KeyError):
            return None

    @property
    def task(self) -> str:
        return task_name(self.env_id)

    @property
    def variant(self) -> str:
        return env_variant(self.env_id)


def task_name(env_id: str) -> str:
    """``NoisyDMC/BallInCupCatch-diverse-v0`` -> ``BallInCupCatch`` (the key of reported CSVs)."""
    name = env_id.split(":")[-1].split("/")[-1]
    return re.sub(r"-(noiseless|uniform|diverse)?-?v\d+$", "", name)


def env_variant(env_id: str) -> str:
    match = re.search(r"-(noiseless|uniform|diverse)-v\d+$", env_id)
    return match.group(1) if match else ""


def load_runs(root: str | Path) -> tuple[list[Run], list[str]]:
    """Every run under ``root`` (any depth) and the problems met while reading them."""
    root = Path(root)
    problems: list[str] = []
    if not root.exists():
        return [], [f"{root}: no such directory"]
    runs: list[Run] = []
    for config_path in sorted(root.rglob("config.json")):
        run_dir = config_path.parent
        if "checkpoints" in run_dir.relative_to(root).parts:  # an agent's own saved config
            continue
        try:
            config = json.loads(config_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            problems.append(f"{config_path}: unreadable config ({error}); run skipped")
            continue
        if not isinstance(config, dict) or "protocol" not in config:
            continue  # some other tool's config.json, not a noisy-eval run
        rows, row_problems = read_jsonl(run_dir / "evals.jsonl")
        problems += [str(p) for p in row_problems]
        by_step: dict[int, float] = {}
        for number, row in enumerate(rows, start=1):
            try:
                by_step[int(row["env_step"])] = float(row["mean"])
            except (KeyError, TypeError, ValueError):
                problems.append(f"{run_dir / 'evals.jsonl'}: row {number} lacks env_step/mean; skipped")
        if not by_step:
            problems.append(f"{run_dir}: no evaluation records yet; run skipped")
            continue
        steps = np.array(sorted(by_step), dtype=np.int64)
        protocol = config.get("protocol", {})
        runs.append(
            Run(
                path=run_dir,
                env_id=str(config.get("env_id", run_dir.parent.parent.name)),
                agent=str(config.get("agent", run_dir.parent.name)),
                seed=int(config.get("seed", 0)),
                budget=str(config.get("budget", "unknown budget"))
                + (" (eval only)" if config.get("eval_only") else ""),
                total_steps=int(protocol.get("total_steps", steps[-1])),
                steps=steps,
                means=np.array([by_step[s] for s in steps]),
                eval_only=bool(config.get("eval_only")),
                config=config,
            )
        )
    return runs, problems


def group_by_budget(runs: list[Run]) -> dict[str, list[Run]]:
    """Runs grouped by budget label, the paper's own budget first."""
    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(run.budget, []).append(run)
    return dict(sorted(groups.items(), key=lambda item: (not item[0].startswith("1M steps"), item[0])))
