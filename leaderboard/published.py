"""DreamerV3's published learning curves on DMC from pixels (noiseless), shipped as data.

``leaderboard/published/dmc_vision.csv`` (columns ``method,task,env_step,seeds,mean,std,min_seed,
max_seed``) is derived by ``scripts/published_curves.py`` from the dreamerv3 repository's
``scores/`` data; ``dmc_vision.json`` beside it names the source, its commit and the binning rule.
It holds DreamerV3, DrQ-v2 and CURL on the noiseless DMC tasks: a reference for where a run on a
noisy env stands against the noiseless setting, never a number measured here.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from importlib import resources
from typing import Any, NamedTuple

import numpy as np

from noisy_control.registry import lookup

DATA = "published/dmc_vision.csv"
SIDECAR = "published/dmc_vision.json"
LABEL = "DreamerV3 (published, noiseless)"
"""The curves' legend entry of the reference."""
COLUMN = "DreamerV3 published (noiseless)"
"""The table column ``noisy-leaderboard --published`` adds."""
EPISODE_STEPS = 1000
"""Env steps of an episode of the published runs (DMC's 1000 control steps): the return they
report is over so many steps, so a run of other episode lengths has no published match."""


class Curve(NamedTuple):
    """One (method, task) curve: arrays over the table's env steps, increasing."""

    env_step: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    """Population std over seeds (ddof = 0)."""
    min: np.ndarray
    max: np.ndarray
    seeds: np.ndarray


def _read(name: str) -> str:
    # importlib.resources finds the file in a wheel or a zip as well as in the source tree.
    return resources.files("leaderboard").joinpath(name).read_text(encoding="utf-8")


def _column(rows: list[dict[str, str]], name: str, kind: type = float) -> np.ndarray:
    return np.array([kind(row[name]) for row in rows])


@functools.lru_cache(maxsize=1)
def _curves() -> dict[tuple[str, str], Curve]:
    rows: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in csv.DictReader(io.StringIO(_read(DATA))):
        rows.setdefault((row["method"], row["task"]), []).append(row)
    curves = {}
    for key, chosen in rows.items():
        chosen.sort(key=lambda row: int(row["env_step"]))
        names = ("env_step", "mean", "std", "min_seed", "max_seed", "seeds")
        curves[key] = Curve(*(_column(chosen, n, int if n in ("env_step", "seeds") else float) for n in names))
    return curves


@functools.lru_cache(maxsize=1)
def source() -> dict[str, Any]:
    """The sidecar: where the numbers come from (repository data, commit, setting, rule)."""
    return json.loads(_read(SIDECAR))


def task_key(task: str) -> str | None:
    """``CheetahRun`` as is; an env ID of this package's NoisyDMC (``NoisyDMC/CheetahRun-diverse-v0``)
    -> its task name; any other env ID (another suite, an unregistered ID) -> None."""
    if "/" not in task:
        return task
    if not task.startswith("NoisyDMC/"):
        return None  # the published curves are DMC's: a synthetic or RoboDesk task has none
    try:
        return lookup(task)[0].name
    except ValueError:
        return None


def published_curve(task: str, method: str = "dreamerv3") -> Curve | None:
    """The published curve of ``method`` on ``task`` (a task name or a NoisyDMC env ID), or None."""
    key = task_key(task)
    return None if key is None else _curves().get((method, key))


def published_mean_at(task: str, env_step: float, method: str = "dreamerv3") -> float | None:
    """The published mean at ``env_step``: the table's value at one of its steps, linearly
    interpolated between two of them, None outside the table's range or without data."""
    curve = published_curve(task, method)
    if curve is None or not curve.env_step[0] <= env_step <= curve.env_step[-1]:
        return None
    return float(np.interp(env_step, curve.env_step, curve.mean))
