"""Whether an evidence result file (``benchmarks/disentanglement.py --results``) agrees with itself.

The docs' tables (``scripts/evidence_tables.py``) and the results page (``leaderboard.results_page``)
show its numbers as they stand, so both ask ``evidence_problem`` first: a run counted twice (the
same agent and seed twice on one task), a final return that is not the mean of the returns it was
made from, a negative time, a probe number outside what it can be (an IoU, a mean weight or a share
above 1; a squared error below 0; an R2 above 1) or a probe of another budget is a hand edit or
another run's numbers, and the whole file is refused, naming the key.
"""

from __future__ import annotations

import math
from typing import Any

from leaderboard.row_checks import real_number

SHARES = ("recon_mask_iou", "recon_mask_mean", "recon_foreground_share", "recon_foreground_share_at_reset",
          "recon_actions_at_one_bound")  # fmt: skip
"""Probe numbers that are fractions of a whole: in [0, 1]."""


def _finite(value: Any) -> float | None:
    number = real_number(value)
    return number if number is not None and math.isfinite(number) else None


def probe_problem(probe: dict[str, Any], where: str, budget: int | None = None) -> str:
    """What in one probe's numbers cannot be ('' when nothing): see the module's docstring."""
    for key, value in probe.items():
        number = _finite(value)
        if number is None or isinstance(value, bool):
            continue
        if key in SHARES and not 0 <= number <= 1:
            return f"{where}.probe.{key} is {value}, a share outside [0, 1]"
        if key.startswith("recon_mse") and number < 0:
            return f"{where}.probe.{key} is {value}, a squared error below 0"
        if "r2_" in key and number > 1:
            return f"{where}.probe.{key} is {value}, an R2 above 1"
    step = probe.get("env_step")
    if budget is not None and step is not None and step != budget:
        return f"{where}.probe.env_step is {step}, not the set's budget of {budget} env steps"
    episodes = probe.get("episodes")
    if episodes is not None and (_finite(episodes) is None or episodes < 1):
        return f"{where}.probe.episodes is {episodes}, no count of episodes"
    fitted = _finite(probe.get("fit_episodes"))
    if episodes is not None and fitted is not None and fitted > episodes:
        return f"{where}.probe.fit_episodes is {probe['fit_episodes']}, more than its {episodes} episodes"
    return ""


def _run_problem(run: dict[str, Any], where: str, budget: int | None) -> str:
    seed = run.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        return f"{where}.seed is {seed!r}, no seed"
    returns, final = run.get("returns"), _finite(run.get("final_return"))
    if run.get("state") == "done" and isinstance(returns, list) and returns and final is not None:
        values = [_finite(value) for value in returns]
        if None not in values and not math.isclose(final, sum(values) / len(values), rel_tol=1e-6, abs_tol=1e-9):
            return f"{where}.final_return is {run['final_return']}, not the mean of its returns"
    for key in ("train_and_eval_seconds", "cpu_seconds"):
        seconds = _finite(run.get(key))
        if seconds is not None and seconds < 0:
            return f"{where}.{key} is {run[key]}, a negative time"
    probe = run.get("probe")
    return probe_problem(probe, where, budget) if isinstance(probe, dict) else ""


def evidence_problem(result: dict[str, Any]) -> str:
    """What in an evidence result file contradicts itself ('' when nothing does)."""
    settings = result.get("settings") if isinstance(result.get("settings"), dict) else {}
    seeds = settings.get("seeds")
    if isinstance(seeds, list) and len(set(map(str, seeds))) < len(seeds):
        return f"settings.seeds is {seeds}, a seed named twice"
    named = set(map(str, seeds)) if isinstance(seeds, list) else None
    steps = settings.get("steps")
    budget = steps if isinstance(steps, int) and not isinstance(steps, bool) else None
    for env_id, env in result["envs"].items():
        seen: set[tuple[str, str]] = set()
        for index, run in enumerate(env["runs"]):
            where = f"envs.{env_id}.runs[{index}]"
            if (key := (str(run.get("agent")), str(run.get("seed")))) in seen:
                return f"{where}: {key[0]} seed {key[1]} a second time on {env_id}, one run counted twice"
            seen.add(key)
            if named is not None and key[1] not in named:
                return f"{where}.seed is {run.get('seed')}, not one of settings.seeds {seeds}"
            if problem := _run_problem(run, where, budget):
                return problem
    return ""
