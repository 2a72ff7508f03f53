"""The paper's reported numbers (tables 1-4), shipped as CSV in ``leaderboard/reported/``."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

REPORTED_DIR = Path(__file__).with_name("reported")
# Which table reports which env variant (table 2, the decoder ablation, is shown on request).
TABLE_OF_VARIANT: dict[str, str] = {"diverse": "table1", "noiseless": "table3", "uniform": "table4"}
TABLES: tuple[str, ...] = ("table1", "table2", "table3", "table4")
# Our agent names -> the paper's column names (the tables put each beside its agent). The
# paper's Dreamer is DreamerV3 (``dreamerv3``); ``dreamer`` (Dreamer v1 style) has no paper column.
PAPER_METHOD: dict[str, str] = {
    "ours": "Ours", "dreamerv3": "Dreamer", "denoised-mdp": "DenoisedMDP", "tia": "TIA", "ifactor": "IFactor",
}  # fmt: skip


@dataclass(frozen=True)
class ReportedCell:
    """One cell of a paper table: mean +- std over the paper's 3 seeds at 1M env steps."""

    table: str
    variant: str
    task: str
    task_label: str
    method: str
    mean: float
    std: float
    paper_bold: bool
    note: str


def load_reported(table: str) -> list[ReportedCell]:
    """All cells of ``table`` (table1..table4), in the paper's row and column order."""
    if table not in TABLES:
        raise ValueError(f"unknown reported table {table!r}; choose from {', '.join(TABLES)}")
    with open(REPORTED_DIR / f"{table}.csv", newline="", encoding="utf-8") as handle:
        return [
            ReportedCell(
                table=row["table"],
                variant=row["variant"],
                task=row["task"],
                task_label=row["task_label"],
                method=row["method"],
                mean=float(row["mean"]),
                std=float(row["std"]),
                paper_bold=row["paper_bold"] == "1",
                note=row["note"],
            )
            for row in csv.DictReader(handle)
        ]


def methods(cells: list[ReportedCell]) -> list[str]:
    return list(dict.fromkeys(c.method for c in cells))


def task_labels() -> dict[str, str]:
    """Env task name -> the paper's spelling (``BallInCupCatch`` -> ``Ball in cup Catch``)."""
    return {c.task: c.task_label for c in load_reported("table1")}
