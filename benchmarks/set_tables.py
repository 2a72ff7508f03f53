"""The tables of a benchmark's set (``disentanglement.py``, ``tia_to_ours.py``): the probe's R2
per agent and column over the seeds that have it, and each agent's final return beside the random
policy's, the ratio taken on the seeds both finished.

Inputs are the set's finished runs (``set_runs.FinishedRun`` by run folder) and its
(spec, result) pairs; outputs are Markdown lines. Nothing here reads a file.
"""

from __future__ import annotations

import numpy as np
from set_runs import FinishedRun

from leaderboard.metrics import seed_std

COLUMNS = ("state_from_s", "state_from_z", "noise_from_s", "noise_from_z")
"""The probe's columns: R2 of the true state and of the noise, each from s and from z."""
PROBES = {"linear": "r2_", "non-linear": "mlp_r2_"}
"""Each probe kind and the prefix of its numbers in probe.json."""


def summarise(probes: dict[str, list[dict]]) -> dict[str, dict[str, dict[str, list[float]]]]:
    """agent -> probe kind -> column -> [mean, std, n] over the seeds that have the column."""
    out: dict[str, dict[str, dict[str, list[float]]]] = {}
    for agent, rows in probes.items():
        out[agent] = {}
        for kind, prefix in PROBES.items():
            out[agent][kind] = {}
            for column in COLUMNS:
                values = np.array([row[prefix + column] for row in rows if prefix + column in row], dtype=float)
                if values.size:
                    out[agent][kind][column] = [float(values.mean()), float(seed_std(values)), int(values.size)]
    return out


def final_returns(pairs: list, finished: dict[str, FinishedRun]) -> dict[str, list[float]]:
    """agent -> the final evaluation's mean return of each finished seed (in ``return_seeds``' order)."""
    return {agent: list(by_seed.values()) for agent, by_seed in returns_by_seed(pairs, finished).items()}


def returns_by_seed(pairs: list, finished: dict[str, FinishedRun]) -> dict[str, dict[int, float]]:
    """agent -> seed -> the final evaluation's mean return of each finished seed."""
    out: dict[str, dict[int, float]] = {}
    for spec, _ in pairs:
        if spec.run_dir in finished:
            out.setdefault(spec.agent, {})[spec.seed] = finished[spec.run_dir].final
    return out


def _seed_list(seeds: list[int]) -> str:
    return ", ".join(map(str, seeds))


def ratio_to_random(values: dict[int, float], random: dict[int, float]) -> str:
    """An agent's mean final return over random's on the seeds both finished, naming those seeds
    when either side has others (a mean over seeds 0-2 against one over seed 0 is no ratio)."""
    shared = sorted(set(values) & set(random))
    if not random:
        return "–"
    if not shared:
        return "– (no seed in common with random)"
    chance = float(np.mean([random[s] for s in shared]))
    if chance == 0:
        return "– (random's mean is 0)"
    ratio = f"{float(np.mean([values[s] for s in shared])) / chance:.2f}x"
    if set(shared) == set(values) == set(random):
        return ratio
    return f"{ratio} (on seed{'s' if len(shared) > 1 else ''} {_seed_list(shared)}, the ones both finished)"


def render_returns(returns: dict[str, list[float]], seeds: dict[str, list[int]]) -> list[str]:
    """The learning check: each agent's final return (over its n finished seeds) beside the random
    policy's, the ratio taken on the seeds both finished. ``seeds``: agent -> the seed of each value."""
    by_seed = {agent: dict(zip(seeds[agent], values, strict=True)) for agent, values in returns.items()}
    random = by_seed.get("random", {})
    lines = ["final return (test-split episodes, mean ± std over the n seeds finished; vs random: on the seeds both "
             "finished)", "", "| agent | n (seeds) | return | vs random |", "|---|---|---|---|"]  # fmt: skip
    for agent, values in by_seed.items():
        array = np.array(list(values.values()), dtype=float)
        ratio = ratio_to_random(values, random) if agent != "random" else "–"
        shown = f"{len(values)} ({_seed_list(sorted(values))})"
        lines.append(f"| {agent} | {shown} | {array.mean():.1f} ± {seed_std(array):.1f} | {ratio} |")
    return [*lines, ""]


def render(summary: dict, title: str, seeds: dict[str, list[int]] | None = None) -> str:
    """The probe tables, each cell with its n (the seeds that have it); ``seeds``: agent -> the seeds
    of its probes, named under the tables when the agents' differ (rows over other seeds)."""
    lines = [title, ""]
    for kind in PROBES:
        lines += [f"{kind} probe (held-out R2, mean ± std over n seeds)", ""]
        lines.append("| agent | " + " | ".join(c.replace("_", " ") for c in COLUMNS) + " |")
        lines.append("|---" * (len(COLUMNS) + 1) + "|")
        for agent, kinds in summary.items():
            cells = []
            for c in COLUMNS:
                if c in kinds[kind]:
                    mean, std, n = kinds[kind][c]
                    cells.append(f"{mean:.2f} ± {std:.2f} (n={int(n)})")
                else:
                    cells.append("–")
            lines.append(f"| {agent} | " + " | ".join(cells) + " |")
        lines.append("")
    shown = {agent: sorted(agent_seeds) for agent, agent_seeds in (seeds or {}).items() if agent_seeds}
    if len({tuple(agent_seeds) for agent_seeds in shown.values()}) > 1:
        each = "; ".join(f"{agent} {_seed_list(agent_seeds)}" for agent, agent_seeds in shown.items())
        lines += [f"seeds differ between agents ({each}): rows are means over different seeds", ""]
    return "\n".join(lines)
