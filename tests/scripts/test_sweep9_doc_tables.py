"""scripts/doc_tables.py refuses an eval_speed result its table would misstate: a count of
episodes or workers that is not a whole number of at least 1 (NaN read as null showed as
"None x the env's", -4 as itself) and a returns_agree that is not true or false (any but true
showed as "no"). Each is one line naming the file and the key; the results are copies."""

from __future__ import annotations

import json
import math
import types
from pathlib import Path
from typing import Any

import pytest
from support.benchmarks import load_script
from support.script_checks import one_line_error, results_copy


@pytest.fixture
def doc_tables(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """doc_tables.py reading copies of the committed result files (``--check`` writes no doc)."""
    module = load_script("doc_tables")
    monkeypatch.setattr(module, "RESULTS", results_copy(tmp_path))
    return module


def _set(folder: Path, key: str, value: Any) -> None:
    path = folder / "eval_speed.json"
    result = json.loads(path.read_text(encoding="utf-8"))
    result[key] = value
    path.write_text(json.dumps(result), encoding="utf-8")  # NaN as NaN, as json.dump writes it


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("episodes", -4),
        ("episodes", 0),
        ("episodes", math.nan),
        ("episodes", None),
        ("episodes", 4.5),
        ("episodes", True),
        ("episodes", "4"),
        ("eval_workers", -1),
        ("episode_steps", -4),
        ("episode_steps", "1000"),
        ("returns_agree", "no"),
        ("returns_agree", "yes"),
        ("returns_agree", 1),
        ("returns_agree", None),
        # Sweep 12: ratios the times contradict, and times no measurement gives.
        ("speedup", 5.0),
        ("speedup_per_worker", 9.0),
        ("parallel_seconds", -3.0),
        ("serial_seconds", 0.0),
        ("largest_relative_difference", -1.0),
    ],
)
def test_a_value_the_eval_speed_table_would_misstate_is_refused(
    key: str, value: Any, doc_tables: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    _set(doc_tables.RESULTS, key, value)
    assert doc_tables.main(["--check"]) == 2
    one_line_error(capsys, "eval_speed.json", f"{key} is ", "run its benchmark again")


@pytest.mark.parametrize(
    ("key", "value", "shown"), [("episode_steps", None, "x the env's"), ("episode_steps", 250, "x 250")]
)
def test_the_values_the_table_shows_still_read(key: str, value: Any, shown: str, doc_tables: types.ModuleType) -> None:
    _set(doc_tables.RESULTS, key, value)
    _set(doc_tables.RESULTS, "returns_agree", False)
    table = doc_tables.eval_speed_table()
    assert shown in table and "| no (" in table, table
