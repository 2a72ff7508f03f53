"""The docs' tables of speed and size, pure functions of their benchmarks' result files.

- ``env_speed_table``: ``benchmarks/env_speed.py``: decisions per second of each env loop, its
  ratio to the naive loop, the noise axes' cost and the reset times;
- ``cold_start_table``: ``benchmarks/cold_start.py``: reset times on an empty clip cache;
- ``robodesk_speed_table``: ``benchmarks/robodesk_speed.py``: steps per second beside robosuite's Lift;
- ``eval_speed_table``: ``benchmarks/eval_speed.py``: one evaluation point serial and in parallel;
- ``agent_speed_table``, ``parameter_table``: ``benchmarks/agent_speed.py``: time per update and
  parameter counts of every agent at its paper preset.

``scripts/doc_tables.py`` reads the files (with its checks) and places the tables in the docs.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # run or loaded alone, as doc_tables.py is
from result_numbers import at_least, count, derived, flag, number, numbers, optional_count
from table_format import code, measured, text
from table_format import rows as table_rows


def env_speed_table(result: dict[str, Any]) -> str:
    """Decisions per second of each loop of ``benchmarks/env_speed.py`` and its ratio to the naive loop."""
    lines = [
        f"{code(result['task'], in_table=False)}, 64x64, {count(result, 'decisions')} decisions per measurement, "
        f"median of {count(result, 'repeats')} interleaved repeats.",
        "",
        "| loop | decisions/s | vs the naive loop |",
        "|---|---|---|",
    ]
    speeds, ratios = result["median_decisions_per_second"], result["ratio_to_baseline"]
    for label in speeds:
        speed, ratio = at_least(speeds, label, 0, strictly=True), at_least(ratios, label, 0, strictly=True)
        lines.append(f"| {text(label)} | {speed:.1f} | {ratio:.2f}x |")
    reset, costs = result["reset_ms"], result.get("axes_cost", {})
    lines += ["", "| every noise axis at hard (dynamic) / diverse alone | time per decision |", "|---|---|"]
    lines += [f"| {text(quality)} | {number(costs, quality):.3f}x |" for quality in costs]
    lines += [
        "",
        f"A reset takes {number(reset, 'noiseless'):.2f} ms noiseless and {number(reset, 'diverse'):.2f} ms diverse "
        f"(which switches video). {measured('env_speed', result)}",
    ]
    return "\n".join(lines)


def _largest(times: Any, name: str) -> float:
    """The largest of ``times[name]``, a non-empty list of times of at least 0 (named when not)."""
    values = numbers(times, name)
    if not values or min(values) < 0:
        raise ValueError(f"reset_ms.{name} is {str(values)[:40]}, not a list of times of at least 0")
    return max(values)


def cold_start_table(result: dict[str, Any]) -> str:
    """Mean and largest reset times of ``benchmarks/cold_start.py``."""
    labels = {
        "cold_drawn_as_shown": "cold, frames drawn as shown (`LazyClip`)",
        "cold_whole_clip": "cold, whole clip generated first",
        "warm": "warm, clip cached",
    }
    means, times = result["mean_reset_ms"], result["reset_ms"]
    rows = [
        [labels.get(name) or text(name), f"{at_least(means, name, 0):.1f}", f"{_largest(times, name):.1f}"]
        for name in times
    ]
    lines = [
        f"{code(result['env'], in_table=False)}, {count(result, 'resets')} resets each, on an empty clip cache.",
        "",
    ]
    lines += [*table_rows(["reset", "mean ms", "largest ms"], rows), "", measured("cold_start", result)]
    return "\n".join(lines)


def robodesk_speed_table(result: dict[str, Any]) -> str:
    """Steps per second of our RoboDesk tasks and robosuite's Lift, and their ratios."""
    lines = [
        f"Medians of {count(result, 'rounds')} interleaved blocks of {count(result, 'steps')} steps.",
        "",
        "| render quality | env | steps/s | steps per CPU-second |",
        "|---|---|---|---|",
    ]
    for row in result["medians"]:
        lines.append(
            f"| {text(row['quality'])} | {text(row['env'])} | {number(row, 'steps_per_second'):.1f} | "
            f"{number(row, 'steps_per_cpu_second'):.1f} |"
        )
    lines += ["", "| render quality | ratio | wall | CPU |", "|---|---|---|---|"]
    for row in result["ratios"]:
        ratio = f"{text(row['env'])} / {text(row['baseline'])}"
        lines.append(f"| {text(row['quality'])} | {ratio} | {number(row, 'wall'):.2f}x | {number(row, 'cpu'):.2f}x |")
    lines += ["", measured("robodesk_speed", result)]
    return "\n".join(lines)


def eval_speed_table(result: dict[str, Any]) -> str:
    """One evaluation point serial and in parallel (``benchmarks/eval_speed.py``)."""
    # Checked, not shown as they are: NaN (read as null) showed as "None", a negative count as
    # itself, and any returns_agree but true as "no".
    episodes, workers = count(result, "episodes"), count(result, "eval_workers")
    episode_steps = optional_count(result, "episode_steps")  # null: the env's own episode length
    steps = "the env's" if episode_steps is None else str(episode_steps)
    agree = "yes" if flag(result, "returns_agree") else "no"
    # The ratios are made from the times: one that disagrees with them is a hand edit or another run's.
    serial, parallel = at_least(result, "serial_seconds", 0, True), at_least(result, "parallel_seconds", 0, True)
    speedup = derived(result, "speedup", serial / parallel, "serial_seconds / parallel_seconds")
    per_worker = derived(result, "speedup_per_worker", speedup / workers, "speedup / eval_workers")
    difference = at_least(result, "largest_relative_difference", 0)
    return "\n".join(
        [
            "| env | agent | episodes x env steps | workers | serial s | parallel s | speed-up | per worker "
            "| returns agree (largest relative difference) |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| {code(result['env'])} | {code(result['agent'])} | {episodes} x {steps} | "
            f"{workers} | "
            f"{serial:.1f} | {parallel:.1f} | {speedup:.2f}x | {per_worker:.2f} | {agree} ({difference:.1e}) |",
            "",
            measured("eval_speed", result),
        ]
    )


def agent_speed_table(result: dict[str, Any]) -> str:
    """Time per update of every agent and its ratio to Dreamer's (``benchmarks/agent_speed.py``)."""
    agents = result["agents"]
    if not agents:
        raise ValueError("agents is empty: no agent was timed")
    baseline = agents.get("dreamer")
    updates = {len(values["times"]) for values in agents.values()}
    if len(updates) != 1 or min(updates) < 1:
        raise ValueError(f"agents hold {sorted(updates)} timed updates each, where one count of at least 1 is needed")
    lines = [
        f"Paper presets, batch {count(result, 'batch_size')} x length {count(result, 'sequence_length')}, "
        f"{count(result, 'image_size')}x{count(result, 'image_size')}x3, {count(result, 'action_dims')} action dims, "
        f"{text(result['device'])} ({text(result['precision'])}, {count(result, 'threads')} torch threads); median "
        f"of {updates.pop()} interleaved updates.",
        "",
    ]
    rows = []
    for name, values in agents.items():
        seconds = derived(values, "seconds", float(np.median(numbers(values, "times"))), "the median of its times")
        at_least(values, "seconds", 0, strictly=True)
        ratio = number(result["ratio_to_baseline"], name)
        if baseline is not None:  # the ratio is made from the times
            ratio = derived(result["ratio_to_baseline"], name, seconds / number(baseline, "seconds"),
                            "its seconds over dreamer's")  # fmt: skip
        rows.append([code(name), f"{seconds:.3f}", f"{ratio:.2f}x"])
    lines += [*table_rows(["agent", "s per update", "vs `dreamer`"], rows), "", measured("agent_speed", result)]
    return "\n".join(lines)


def parameter_table(result: dict[str, Any]) -> str:
    """Parameter counts of every agent at its paper preset, from ``benchmarks/agent_speed.py``'s file."""
    lines = ["| agent | world model | actor + value |", "|---|---|---|"]
    for name, values in result["agents"].items():
        world, policy = count(values, "params") / 1e6, count(values, "policy_params") / 1e6
        lines.append(f"| {code(name)} | {world:.2f}M | {policy:.2f}M |")
    lines += ["", measured("agent_speed", result)]
    return "\n".join(lines)
