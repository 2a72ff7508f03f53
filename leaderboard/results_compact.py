"""Result files that score no agent (speed, behaviour checks, the probe's episodes): a compact
table or two each, of what its benchmark prints, never every key of the file.

Every cell read from the file names where (``data-key``: its JSON path, a list of keys and list
indices), so a reader can check it against the file, and tests/leaderboard/test_results_page.py
does. A kind is told by a top-level key only it has; a file of no known kind gets its top-level
numbers and strings, and the names of what it nests.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from leaderboard.web import Cell, escape, text_table

PROVENANCE = ("command", "commit", "dirty", "date", "machine", "versions")
"""Keys every result file has (``benchmarks/results.py``), shown above its tables."""


@dataclass(frozen=True)
class Column:
    header: str
    path: tuple[str, ...]
    """Keys from the file's top; ``{0}``, ``{1}`` stand for the row's keys (a path of ``{0}`` alone
    is the row's key itself)."""
    fmt: str = ""
    """A format spec for numbers (``.2f``), ``count`` for a list's length, empty for text."""


@dataclass(frozen=True)
class Compact:
    title: str
    rows: tuple[str, ...] | None
    """A path with ``*`` for each level of rows (every key of a dict, every item of a list);
    None: a table of settings, one row per column."""
    columns: tuple[Column, ...]


def column(header: str, *path: str, fmt: str = "") -> Column:
    """A column reading ``path`` (``Column``)."""
    return Column(header, path, fmt)


def settings(*columns: Column) -> Compact:
    """A table of settings: a row per column, its header beside the value."""
    return Compact("settings", None, columns)


_c, _s = column, settings  # short names for the table below

# What each kind's benchmark prints (the docs' tables of scripts/doc_tables.py show the same), by marker key.
KINDS: dict[str, tuple[Compact, ...]] = {
    "baseline_commit": (  # benchmarks/behaviour.py compare
        _s(_c("baseline commit", "baseline_commit"), _c("overrides", "overrides"), _c("rtol", "rtol", fmt="g"),
           _c("checkpoints loaded", "checkpoints_loaded")),
        Compact("agents", ("agents", "*"), (_c("agent", "{0}"), _c("same", "agents", "{0}", "same"),
                                            _c("differences", "agents", "{0}", "differences", fmt="count"))),
    ),
    "replay_bytes_per_frame": (  # benchmarks/agent_speed.py
        _s(_c("device", "device"), _c("precision", "precision"), _c("torch threads", "threads"),
           _c("batch", "batch_size"), _c("sequence length", "sequence_length"), _c("baseline", "baseline")),
        Compact("agents", ("agents", "*"), (
            _c("agent", "{0}"), _c("s per update", "agents", "{0}", "seconds", fmt=".3f"),
            _c("vs baseline", "ratio_to_baseline", "{0}", fmt=".2f"), _c("parameters", "agents", "{0}", "params"),
            _c("policy parameters", "agents", "{0}", "policy_params"))),
    ),
    "median_decisions_per_second": (  # benchmarks/env_speed.py
        _s(_c("task", "task"), _c("decisions per measurement", "decisions"), _c("repeats", "repeats")),
        Compact("loops", ("median_decisions_per_second", "*"), (
            _c("loop", "{0}"), _c("decisions/s (median)", "median_decisions_per_second", "{0}", fmt=".1f"),
            _c("vs the naive loop", "ratio_to_baseline", "{0}", fmt=".2f"))),
        Compact("reset", ("reset_ms", "*"), (_c("variant", "{0}"), _c("ms per reset", "reset_ms", "{0}", fmt=".2f"))),
    ),
    "mean_reset_ms": (  # benchmarks/cold_start.py
        _s(_c("env", "env"), _c("resets", "resets")),
        Compact("resets", ("mean_reset_ms", "*"),
                (_c("reset", "{0}"), _c("mean ms", "mean_reset_ms", "{0}", fmt=".1f"))),
    ),
    "speedup": (  # benchmarks/eval_speed.py
        _s(_c("env", "env"), _c("agent", "agent"), _c("episodes", "episodes"), _c("workers", "eval_workers"),
           _c("serial s", "serial_seconds", fmt=".1f"), _c("parallel s", "parallel_seconds", fmt=".1f"),
           _c("speed-up", "speedup", fmt=".2f"), _c("per worker", "speedup_per_worker", fmt=".2f"),
           _c("returns agree", "returns_agree"),
           _c("largest relative difference", "largest_relative_difference", fmt=".1e")),
    ),
    "medians": (  # benchmarks/robodesk_speed.py
        Compact("speed", ("medians", "*"), (
            _c("render quality", "medians", "{0}", "quality"), _c("env", "medians", "{0}", "env"),
            _c("steps/s", "medians", "{0}", "steps_per_second", fmt=".1f"),
            _c("steps per CPU-second", "medians", "{0}", "steps_per_cpu_second", fmt=".1f"))),
        Compact("ratios", ("ratios", "*"), (
            _c("render quality", "ratios", "{0}", "quality"), _c("env", "ratios", "{0}", "env"),
            _c("baseline", "ratios", "{0}", "baseline"), _c("wall", "ratios", "{0}", "wall", fmt=".2f"),
            _c("CPU", "ratios", "{0}", "cpu", fmt=".2f"))),
    ),
    "setup": (  # benchmarks/run_profile.py
        _s(_c("env", "setup", "env"), _c("preset", "setup", "preset"), _c("env steps a run", "setup", "steps"),
           _c("repeats", "setup", "repeats"), _c("baseline commit", "setup", "baseline")),
        Compact("agents", ("agents", "*"), (
            _c("agent", "{0}"),
            _c("CPU s per env step", "agents", "{0}", "current", "cpu_seconds_per_env_step", fmt=".4f"),
            _c("at the baseline", "agents", "{0}", "baseline", "cpu_seconds_per_env_step", fmt=".4f"),
            _c("speed-up", "agents", "{0}", "speedup", fmt=".2f"),
            _c("updates' share", "agents", "{0}", "current", "update_share", fmt=".2f"))),
    ),
    "counts": (  # benchmarks/probe_episodes.py
        Compact("fits", ("envs", "*", "fits", "*"), (
            _c("task", "{0}"), _c("probe episodes", "{1}"),
            _c("fitted on", "envs", "{0}", "fits", "{1}", "fit_episodes", fmt=".0f"),
            *(_c(f"{what}{kind}", "envs", "{0}", "fits", "{1}", f"{key}_{what}_from_pixels", fmt=".2f")
              for what in ("noise", "state") for kind, key in (("", "mlp_r2"), (", linear", "r2"))))),
    ),
}  # fmt: skip


def compact_section(result: dict[str, Any]) -> str:
    """The tables of ``result``'s kind, or of its top-level values for a file of no known kind."""
    for marker, tables in KINDS.items():
        if marker in result:
            return "".join(compact_table(result, table) for table in tables)
    return fallback_section(result)


def fallback_section(result: dict[str, Any]) -> str:
    """The top-level numbers and strings of a result file, and the names of what it nests."""
    flat = [k for k, v in result.items() if k not in PROVENANCE and not isinstance(v, dict | list)]
    nested = [k for k, v in result.items() if k not in PROVENANCE and isinstance(v, dict | list)]
    html = compact_table(result, settings(*(column(key, key, fmt=_number_fmt(result[key])) for key in flat)))
    if nested:
        html += f'<p class="note">nested (in the raw values below): {escape(", ".join(nested))}</p>'
    return html


def _number_fmt(value: Any) -> str:
    return ".4g" if isinstance(value, float) else ""


def compact_table(result: dict[str, Any], table: Compact) -> str:
    """One ``Compact`` table of ``result`` as HTML, each read cell with its ``data-key``."""
    if table.rows is None:
        rows = [[col.header, _cell(result, col.path, col.fmt)] for col in table.columns]
        return text_table(["setting", "value"], rows, {"class": "compact", "data-table": table.title})
    rows = []
    for keys in _expand(result, table.rows):
        row: list[Cell] = []
        for col in table.columns:
            path = tuple(keys[int(part[1:-1])] if part.startswith("{") else part for part in col.path)
            row.append(str(path[0]) if len(col.path) == 1 and col.path[0].startswith("{") else
                       _cell(result, path, col.fmt))  # fmt: skip
        rows.append(row)
    headers = [col.header for col in table.columns]
    return text_table(headers, rows, {"class": "compact", "data-table": table.title})


def _expand(value: Any, pattern: tuple[str, ...], bound: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """The keys (str) or list indices (int) that each ``*`` of ``pattern`` takes in ``value``."""
    if not pattern:
        return [bound]
    head, rest = pattern[0], pattern[1:]
    if head != "*":
        return _expand(value[head], rest, bound)
    keys = list(value) if isinstance(value, dict) else list(range(len(value)))
    return [found for key in keys for found in _expand(value[key], rest, (*bound, key))]


def _cell(result: dict[str, Any], path: tuple[Any, ...], fmt: str) -> Cell:
    value: Any = result
    try:
        for key in path:
            value = value[key]
    except (KeyError, IndexError, TypeError):
        return "–"
    return text(value, fmt), {"data-key": json.dumps(list(path))}


def text(value: Any, fmt: str = "") -> str:
    """A file's value as a cell shows it: numbers by ``fmt``, yes/no, lists joined, – for null."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if fmt == "count" and isinstance(value, list):
        return str(len(value))
    if fmt and isinstance(value, int | float):
        return format(value, fmt)
    if isinstance(value, list):
        return ", ".join(map(str, value))
    return str(value)
