"""scripts/table5_figures.py's grid: a header of the columns, then one labelled row per agent,
each cell a strip of time steps scaled 2x (the layout of the paper's table 5)."""

from __future__ import annotations

import numpy as np
from support.benchmarks import load_script


def _script():
    return load_script("table5_figures")


def test_the_grid_has_a_header_and_a_row_per_agent_in_the_columns_order() -> None:
    table5 = _script()
    strip = np.zeros((10, 24, 3), np.uint8)  # 2 time steps of 10x10 with a 1-px border each
    cells = [strip + 40 * i for i in range(len(table5.COLUMNS))]
    grid = table5.figure([("ours", cells), ("tia", cells)])
    scale, label = table5.SCALE, table5.LABEL_WIDTH
    assert grid.shape == (20 + 2 * 10 * scale, label + len(cells) * 24 * scale, 3)
    # each agent row shows its cells left to right in COLUMNS order
    row = grid[20 : 20 + 10 * scale, label:]
    firsts = [row[0, i * 24 * scale, 0] for i in range(len(cells))]
    assert firsts == [40 * i for i in range(len(cells))]
