"""Metrics on matrices small enough to check by hand, and the reported numbers vs the paper."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest

from leaderboard import metrics
from leaderboard.reported import REPORTED_DIR, TABLES, load_reported

# The paper's text is not shipped: point NOISY_CONTROL_PAPER_TEXT at a plain-text copy (the
# default is the project's shared reference folder beside a checkout) to check the transcription.
PAPER = Path(
    os.environ.get(
        "NOISY_CONTROL_PAPER_TEXT", Path(__file__).resolve().parents[3] / "shared" / "reference" / "paper.txt"
    )
)


def test_mean_std_over_seeds() -> None:
    assert metrics.mean_std(np.array([500.0, 520.0, 540.0])) == (520.0, 20.0)  # sample std
    assert metrics.mean_std(np.array([7.0])) == (7.0, 0.0)


def test_seed_std_is_the_sample_std_along_the_seed_axis() -> None:
    # seeds x steps: the steps' columns (1, 3) and (5, 7) deviate by 1 each from their means, so
    # sqrt(2 / (2 - 1)) with ddof=1, where the population std would be 1
    table = np.array([[1.0, 5.0], [3.0, 7.0]])
    assert metrics.seed_std(table).tolist() == pytest.approx([2**0.5, 2**0.5])
    assert metrics.seed_std(np.array([[4.0, 9.0]])).tolist() == [0.0, 0.0]  # one seed: no spread
    assert float(metrics.seed_std(np.array([500.0, 520.0, 540.0]))) == 20.0


def test_best_mask_ties_and_nan() -> None:
    assert metrics.best_mask(np.array([1.0, 3.0, 3.0, np.nan])).tolist() == [False, True, True, False]
    assert metrics.best_mask(np.array([np.nan, np.nan])).tolist() == [False, False]


def test_iqm_by_hand() -> None:
    # 8 values: the middle half is 3, 4, 5, 6.
    assert metrics.iqm(np.arange(1.0, 9.0).reshape(4, 2)) == pytest.approx(4.5)
    # 6 values .40 .44 .48 .50 .52 .54: trim one each side -> mean(.44, .48, .50, .52).
    ours = np.array([[0.50, 0.40], [0.52, 0.44], [0.54, 0.48]])
    assert metrics.iqm(ours) == pytest.approx(0.485)


def test_mean_and_optimality_gap_by_hand() -> None:
    # 2 runs x 2 tasks: mean of the task means; the gap is the mean shortfall below 1 (1.2 counts as 1)
    scores = np.array([[0.2, 1.2], [0.4, 0.6]])
    assert metrics.mean_score(scores) == pytest.approx((0.3 + 0.9) / 2)
    assert metrics.optimality_gap(scores) == pytest.approx((0.8 + 0.0 + 0.6 + 0.4) / 4)
    low, high = metrics.aggregate({"x": scores}, metrics.optimality_gap, reps=200)["x"][1:]
    assert low <= metrics.optimality_gap(scores) <= high


def test_probability_of_improvement_by_hand() -> None:
    x = np.array([[0.50, 0.40], [0.52, 0.44], [0.54, 0.48]])
    y = np.array([[0.10, 0.50], [0.15, 0.50], [0.20, 0.50]])
    assert metrics.probability_of_improvement(x, y) == pytest.approx(0.5)  # task 1: 1, task 2: 0
    # 1 vs 2 loses, 3 vs 2 wins: 2 of 4 pairs; a tie counts 1/2.
    assert metrics.probability_of_improvement(np.array([[1.0], [3.0]]), np.array([[2.0], [2.0]])) == 0.5
    assert metrics.probability_of_improvement(np.array([[2.0]]), np.array([[2.0]])) == 0.5


def test_stratified_resample_stays_within_tasks() -> None:
    scores = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]])
    sample = metrics.stratified_resample(scores, np.random.default_rng(0))
    assert sample.shape == (3, 2)
    assert set(sample[:, 0]) <= {1.0, 2.0, 3.0} and set(sample[:, 1]) <= {10.0, 20.0, 30.0}


def test_intervals_bracket_the_point_and_collapse_on_constants() -> None:
    point, low, high = metrics.aggregate_iqm({"a": np.full((3, 2), 0.25)}, reps=200)["a"]
    assert point == low == high == 0.25
    x = np.array([[0.50, 0.40], [0.52, 0.44], [0.54, 0.48]])
    point, low, high = metrics.aggregate_iqm({"x": x}, reps=500)["x"]
    assert 0.40 <= low <= point <= high <= 0.54
    poi = metrics.improvement_over({"ours": x, "b": x - 1.0}, reps=200)
    assert poi == {"b": (1.0, 1.0, 1.0)}


def test_score_matrices_need_every_task() -> None:
    finals = {("a", "t1"): [1.0, 2.0, 3.0], ("a", "t2"): [4.0, 5.0], ("b", "t1"): [1.0]}
    matrices, notes = metrics.score_matrices(finals, ["a", "b"], ["t1", "t2"])
    assert matrices["a"].tolist() == [[1.0, 4.0], [2.0, 5.0]] and "b" not in matrices
    assert any("unequal seeds" in n for n in notes) and any("b: not run" in n for n in notes)
    assert metrics.score_scale("NoisyDMC/CheetahRun-diverse-v0") == 1000.0
    assert metrics.score_scale("NoisySynthetic/Dot-diverse-v0") == 200.0  # its registered episode length


def test_reported_tables_shape() -> None:
    sizes = {name: len(load_reported(name)) for name in TABLES}
    assert sizes == {"table1": 30, "table2": 12, "table3": 30, "table4": 24}
    cheetah = {c.method: (c.mean, c.std) for c in load_reported("table1") if c.task == "CheetahRun"}
    assert cheetah["Ours"] == (520.57, 130.84) and cheetah["Dreamer"] == (144.03, 59.20)


@pytest.mark.skipif(not PAPER.exists(), reason="no plain-text copy of the paper (set NOISY_CONTROL_PAPER_TEXT)")
def test_every_reported_number_is_printed_in_the_paper() -> None:
    text = PAPER.read_text(encoding="utf-8")
    for name in TABLES:
        with open(REPORTED_DIR / f"{name}.csv", newline="") as handle:
            for row in csv.DictReader(handle):
                assert row["mean"] in text and row["std"] in text, (name, row)
                assert row["task_label"] in text
