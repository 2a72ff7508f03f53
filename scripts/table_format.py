"""Markdown pieces the generated docs tables share (``scripts/doc_tables.py``,
``scripts/evidence_tables.py``): rows, the line that says where a result came from, mean ± std,
and the escaping of every string a result file gives (``text``, ``code``).

A result file is data, not Markdown: its strings go into the docs through ``text`` or ``code``,
so that a newline cannot end a table row (and forge the next), a ``|`` cannot add a cell, and HTML
is shown, not passed through.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # run or loaded alone, as doc_tables.py is
from result_numbers import count, flag

# Lone surrogates (JSON's "\ud800") cannot be written as UTF-8; C0/C1 controls other than
# whitespace draw nothing and may confuse a terminal or an editor.
_UNWRITABLE = re.compile("[\ud800-\udfff\x00-\x08\x0e-\x1f\x7f-\x84\x86-\x9f]")
# Markdown's inline syntax; ``_`` only where it can open or close emphasis (not inside a word).
_MARKDOWN = re.compile(r"([\\`*\[\]|~])|(?<![0-9A-Za-z])_|_(?![0-9A-Za-z])")


def _one_line(value: Any) -> str:
    """``value`` as one line of writable text: every run of whitespace (newlines, tabs, U+2028)
    one space, characters UTF-8 cannot hold or that draw nothing as U+FFFD."""
    return " ".join(_UNWRITABLE.sub("\ufffd", str(value)).split())


def text(value: Any) -> str:
    """A result file's value as plain Markdown text: one line, Markdown's inline syntax
    backslash-escaped, ``<``, ``>`` and ``&`` as entities (HTML is shown, not passed through)."""
    line = _one_line(value).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MARKDOWN.sub(lambda match: "\\" + match.group(0), line)


def code(value: Any, in_table: bool = True) -> str:
    """A result file's value as a Markdown code span: one line, fenced by more backticks than it
    holds (CommonMark's rule, so it cannot close the span early), ``|`` escaped in a table cell."""
    line = _one_line(value)
    fence = "`" * (max((len(run) for run in re.findall("`+", line)), default=0) + 1)
    pad = " " if line.startswith("`") or line.endswith("`") else ""
    span = f"{fence}{pad}{line}{pad}{fence}"
    return span.replace("|", "\\|") if in_table else span


def rows(headers: list[str], body: list[list[str]]) -> list[str]:
    """A Markdown table's lines."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    return lines + ["| " + " | ".join(row) + " |" for row in body]


def _is_date(text: str) -> bool:
    import datetime

    try:
        datetime.date.fromisoformat(text)
    except ValueError:
        return False
    return True


def measured(name: str, result: dict) -> str:
    """The line under a table: the result file, its command, commit, date and machine. A commit
    that is no git hash, a date that is no ISO date, a ``dirty`` that is no flag or cores that are
    no count is a ValueError naming the key (the line would vouch for what the file does not say)."""
    machine = result["machine"]
    commit, date = result["commit"], result["date"]
    if not isinstance(commit, str) or not re.fullmatch("[0-9a-f]{7,40}", commit):
        raise ValueError(f"commit is {str(commit)[:40]!r}, not a git commit hash")
    if not isinstance(date, str) or not re.match(r"\d{4}-\d{2}-\d{2}(T|$)", date) or not _is_date(date[:10]):
        raise ValueError(f"date is {str(date)[:40]!r}, not an ISO date")
    dirty = "dirty" in result and flag(result, "dirty")
    return (
        f"From [`{name}.json`](../benchmarks/results/{name}.json): {code(result['command'], in_table=False)} on "
        f"{commit[:7]}{' with uncommitted changes' if dirty else ''}, {date[:10]}, {text(machine['cpu'])} "
        f"({count(machine, 'cores')} cores)."
    )


def mean_std_cell(values: list[float], digits: int) -> str:
    """Mean ± sample std over seeds (``leaderboard.metrics.mean_std``); one seed: the value alone."""
    from leaderboard.metrics import mean_std

    if not values:
        return "–"
    mean, std = mean_std(np.asarray(values))
    return f"{mean:.{digits}f} ± {std:.{digits}f}" if len(values) > 1 else f"{mean:.{digits}f}"


def seeds_label(seeds: int | list[int]) -> str:
    """A result's ``settings.seeds``, a count (seeds 0 to count - 1) or the list itself."""
    seeds = list(range(seeds)) if isinstance(seeds, int) else seeds
    consecutive = len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1))
    return f"{seeds[0]}-{seeds[-1]}" if consecutive else ", ".join(map(str, seeds))
