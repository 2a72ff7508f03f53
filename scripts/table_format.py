"""Markdown pieces the generated docs tables share (``scripts/doc_tables.py``,
``scripts/evidence_tables.py``): rows, the line that says where a result came from, mean ± std."""

from __future__ import annotations

import numpy as np


def rows(headers: list[str], body: list[list[str]]) -> list[str]:
    """A Markdown table's lines."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    return lines + ["| " + " | ".join(row) + " |" for row in body]


def measured(name: str, result: dict) -> str:
    """The line under a table: the result file, its command, commit, date and machine."""
    machine = result["machine"]
    return (
        f"From [`{name}.json`](../benchmarks/results/{name}.json): `{result['command']}` on "
        f"{result['commit'][:7]}{' with uncommitted changes' if result.get('dirty') else ''}, "
        f"{result['date'][:10]}, {machine['cpu']} ({machine['cores']} cores)."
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
