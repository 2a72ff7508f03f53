"""scripts/doc_tables.py refuses what a hostile working tree puts in place of its docs and result
files: a doc or a result file that is a link or not a regular file is refused before anything is
opened (a link would be written through, to a file outside the repository; a FIFO would block for
ever), and a value where a table shows a number must be one: a bool, a string, an infinity or an
int beyond a float's range is refused with one line naming the file and the key, and NaN reads as
the tables' missing value (null, shown as –)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
import threading
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest
from support.benchmarks import BENCHMARKS, load_script
from support.script_checks import one_line_error, results_copy

ROOT = BENCHMARKS.parent
RESULTS = ROOT / "benchmarks" / "results"
PATIENCE_S = 30  # far beyond a --check (a few seconds); what a FIFO opened for reading waits: for ever


def _docs_copy(doc_tables: types.ModuleType, root: Path) -> None:
    """Every doc with a generated table, copied under ``root`` as the repository has it."""
    for file in dict.fromkeys(file for file, _ in doc_tables.TABLES):
        (root / file).parent.mkdir(parents=True, exist_ok=True)
        (root / file).write_bytes((ROOT / file).read_bytes())


def _stale(path: Path) -> None:
    """Make the first generated table of the doc at ``path`` stale, so that a run would rewrite it."""
    before, generated = path.read_text(encoding="utf-8").split("<!-- generated:", 1)
    row = next(line for line in generated.splitlines() if line.startswith("| "))
    path.write_text(before + "<!-- generated:" + generated.replace(row, "| stale |", 1), encoding="utf-8")


@pytest.fixture
def doc_tables(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """doc_tables.py with its docs in ``tmp_path/root`` and its result files in ``tmp_path/results``
    (copies of the repository's), recording the result files it reads in ``reads``."""
    module = load_script("doc_tables")
    root = tmp_path / "root"
    _docs_copy(module, root)
    monkeypatch.setattr(module, "ROOT", root)
    monkeypatch.setattr(module, "RESULTS", results_copy(tmp_path))
    module.reads = []
    read = module.read_result_file

    def recorded(path: Path, *args: Any) -> dict:
        module.reads.append(path)
        return read(path, *args)

    monkeypatch.setattr(module, "read_result_file", recorded)
    return module


def _main_in_time(doc_tables: types.ModuleType, args: list[str], fifo: Path) -> int:
    """``doc_tables.main(args)``, failing the test (not hanging it) if it waits on ``fifo``."""
    outcome: list[int | BaseException] = []

    def run() -> None:
        try:
            outcome.append(doc_tables.main(args))
        except BaseException as error:  # reported in the test's thread
            outcome.append(error)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(PATIENCE_S)
    if thread.is_alive():
        # Let the reader see an empty FIFO's end, so that the thread finishes with the test.
        with contextlib.suppress(OSError):  # ENXIO: no reader has it open, so none to let go
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        thread.join(PATIENCE_S)
        pytest.fail(f"doc_tables.main({args}) opened the FIFO {fifo} and waited on it")
    if isinstance(outcome[0], BaseException):
        raise outcome[0]
    return outcome[0]


# -- the docs and the result files as files ---------------------------------------------------


@pytest.mark.parametrize("args", [[], ["--check"]])
def test_a_linked_doc_is_refused_before_anything_is_read_and_where_it_leads_is_left_alone(
    args: list[str], doc_tables: types.ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = doc_tables.ROOT / "docs" / "agents.md"
    outside = tmp_path / "outside.md"
    outside.write_bytes(doc.read_bytes())
    _stale(outside)
    before = outside.read_bytes()
    doc.unlink()
    doc.symlink_to(outside)
    assert doc_tables.main(args) == 2
    one_line_error(capsys, "docs/agents.md", "not a regular file", "git checkout -- docs/agents.md")
    assert outside.read_bytes() == before
    assert doc.is_symlink()
    assert doc_tables.reads == []


def test_a_doc_in_a_linked_folder_is_refused_and_the_folder_it_leads_to_left_alone(
    doc_tables: types.ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    docs = doc_tables.ROOT / "docs"
    outside = tmp_path / "outside_docs"
    docs.rename(outside)
    docs.symlink_to(outside, target_is_directory=True)
    _stale(outside / "agents.md")
    before = {path.name: path.read_bytes() for path in outside.iterdir()}
    assert doc_tables.main([]) == 2
    one_line_error(capsys, "docs/development.md", "reached through the link", "git checkout -- docs")
    assert {path.name: path.read_bytes() for path in outside.iterdir()} == before
    assert doc_tables.reads == []


@pytest.mark.parametrize("args", [[], ["--check"]])
def test_a_fifo_in_place_of_a_doc_is_refused_unopened(
    args: list[str], doc_tables: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = doc_tables.ROOT / "docs" / "harness.md"
    doc.unlink()
    os.mkfifo(doc)
    assert _main_in_time(doc_tables, args, doc) == 2
    one_line_error(capsys, "docs/harness.md", "not a regular file", "git checkout -- docs/harness.md")
    assert stat.S_ISFIFO(doc.lstat().st_mode)
    assert doc_tables.reads == []


@pytest.mark.parametrize(
    ("name", "kind"),
    [("env_speed", "fifo"), ("dmc_evidence_10k_further", "fifo"), ("dmc_evidence_10k_further", "dangling link"),
     ("env_speed", "dangling link")],
)  # fmt: skip
def test_a_fifo_or_a_dangling_link_in_place_of_a_result_file_is_refused_unopened(
    name: str, kind: str, doc_tables: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    # The further seeds' file is optional: a link that leads nowhere is still not its absence.
    path = doc_tables.RESULTS / f"{name}.json"
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(path.parent / "nowhere.json")
    assert _main_in_time(doc_tables, ["--check"], path) == 2
    one_line_error(capsys, f"{name}.json", "not a regular file", f"git checkout -- {path}")
    assert doc_tables.reads == []


def test_a_stale_doc_is_replaced_by_a_regular_file_with_its_mode(doc_tables: types.ModuleType) -> None:
    doc = doc_tables.ROOT / "README.md"
    _stale(doc)
    doc.chmod(0o640)
    assert doc_tables.main([]) == 0
    assert doc.read_bytes() == (ROOT / "README.md").read_bytes()
    assert not doc.is_symlink() and stat.S_IMODE(doc.stat().st_mode) == 0o640


# -- the numbers of a result file ---------------------------------------------------------------


def _first(container: dict | list) -> str | int:
    return next(iter(container)) if isinstance(container, dict) else 0


def _done_and_probed(runs: list[dict]) -> int:
    return next(i for i, run in enumerate(runs) if run["state"] == "done" and run["probe"].get("supported"))


Step = str | int | Callable[[Any], str | int]  # a key, an index, or what picks one in the container


def _resolve(result: dict, steps: Sequence[Step]) -> list[str | int]:
    """The keys and indices ``steps`` lead through in ``result``."""
    keys, node = [], result
    for step in steps:
        key = step(node) if callable(step) else step
        keys.append(key)
        node = node[key]
    return keys


def _key_path(keys: list[str | int]) -> str:
    """The key as the errors name it: ``envs.X.runs[0].probe.mlp_r2_state_from_s``."""
    shown = ""
    for key in keys:
        shown += f"[{key}]" if isinstance(key, int) else f".{key}" if shown else key
    return shown


def _set(folder: Path, name: str, steps: Sequence[Step], value: Any) -> str:
    """Set the value ``steps`` lead to in the result file ``name`` (JSON as Python writes it:
    NaN and Infinity included); its key as the errors name it."""
    path = folder / f"{name}.json"
    result = json.loads(path.read_text(encoding="utf-8"))
    keys = _resolve(result, steps)
    node = result
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] = value
    path.write_text(json.dumps(result), encoding="utf-8")
    return _key_path(keys)


PROBE = ("envs", _first, "runs", _done_and_probed, "probe", "mlp_r2_state_from_s")

NOT_NUMBERS = [
    # (result file, where, value): each a value where a table shows a number
    ("env_speed", ("reset_ms", "noiseless"), True),  # shown as 1.00 ms
    ("env_speed", ("reset_ms", "noiseless"), "fast"),
    ("env_speed", ("reset_ms", "noiseless"), math.nan),  # shown as nan ms
    ("env_speed", ("reset_ms", "diverse"), 10**400),  # "int too large to convert to float", naming nothing
    ("env_speed", ("median_decisions_per_second", _first), True),
    ("env_speed", ("ratio_to_baseline", _first), math.inf),
    ("cold_start", ("reset_ms", _first, 0), True),
    ("agent_speed", ("agents", _first, "params"), True),
    ("eval_speed", ("speedup",), False),
    ("robodesk_speed", ("medians", 0, "steps_per_second"), True),
    ("behaviour_zoo", ("rtol",), True),
    ("probe_episodes", ("envs", _first, "fits", _first, "r2_noise_from_pixels"), True),
    ("paper_objective_tuning", ("trials", _first, "margin"), True),
    ("paper_objective_tuning", ("trials", _first, "probe", "recon_mask_iou"), True),
    ("dmc_evidence_10k", PROBE, True),  # counted as an R2 of 1
    ("dmc_evidence_10k", PROBE, "0.5"),  # silently left out of the mean
    ("dmc_evidence_10k", PROBE, -math.inf),
    ("dmc_evidence_10k", ("envs", _first, "runs", _done_and_probed, "cpu_seconds"), "600"),
    ("run_profile_debug", ("agents", _first, "current", "update_share"), True),  # shown as 100%
    ("run_profile_debug", ("agents", _first, "speedup"), "2"),
    ("dmc_learning_cpu", ("envs", _first, "agents", _first, "curve", "mean", 0), True),
    ("dmc_learning_cpu", ("envs", _first, "agents", _first, "curve", "published_mean", 0), "16"),
]


@pytest.mark.parametrize(
    ("name", "steps", "value"),
    NOT_NUMBERS,
    ids=[f"{n}-{json.dumps(v)[:8]}-{i}" for i, (n, _, v) in enumerate(NOT_NUMBERS)],
)
def test_a_value_where_a_table_shows_a_number_is_refused_naming_the_file_and_the_key(
    name: str,
    steps: Sequence[Step],
    value: Any,
    doc_tables: types.ModuleType,
    capsys: pytest.CaptureFixture[str],
) -> None:
    key = _set(doc_tables.RESULTS, name, steps, value)
    assert doc_tables.main(["--check"]) == 2
    one_line_error(capsys, f"{name}.json", key, "run its benchmark again")


def test_an_error_of_a_result_file_names_the_key_on_one_line_whatever_the_key(
    doc_tables: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    path = doc_tables.RESULTS / "env_speed.json"
    result = json.loads(path.read_text(encoding="utf-8"))
    result["axes_cost"] = {"hard\n| forged | 1 |": True}
    path.write_text(json.dumps(result), encoding="utf-8")
    assert doc_tables.main(["--check"]) == 2
    one_line_error(capsys, "env_speed.json", "axes_cost.hard | forged | 1 | is true, not a number")


@pytest.mark.parametrize(
    ("name", "steps", "table"),
    [("dmc_evidence_10k", PROBE, "dmc_evidence_table"), ("dmc_evidence_10k", PROBE, "dmc_claims_table"),
     ("paper_objective_tuning", ("trials", _first, "probe", "recon_mask_iou"), "paper_objective_table")],
)  # fmt: skip
def test_nan_where_a_table_has_a_missing_value_reads_as_null(
    name: str, steps: Sequence[Step], table: str, doc_tables: types.ModuleType
) -> None:
    # A probe writes NaN for an R2 it could not compute: what a missing value (null, shown as –) is.
    _set(doc_tables.RESULTS, name, steps, None)
    missing = getattr(doc_tables, table)()
    _set(doc_tables.RESULTS, name, steps, math.nan)
    assert getattr(doc_tables, table)() == missing
    assert "nan" not in missing.lower()


@pytest.mark.parametrize("args", [[], ["--check"]])
def test_a_marker_in_a_result_files_command_is_refused_naming_the_file_and_the_key(
    args: list[str], doc_tables: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    """A command holding ``<!-- end: env speed -->`` was written into docs/noisydmc.md as it is (a
    code span): the next run found the marker twice and refused the doc it had itself written."""
    doc = doc_tables.ROOT / "docs" / "noisydmc.md"
    before = doc.read_bytes()
    _, end = doc_tables.markers("env speed")
    key = _set(doc_tables.RESULTS, "env_speed", ("command",), f"python benchmarks/env_speed.py {end} x")
    assert doc_tables.main(args) == 2
    one_line_error(capsys, "env_speed.json", f"{key} holds '<!--'", "doc marker", "env speed")
    assert doc.read_bytes() == before  # nothing written


def test_a_marker_a_table_escapes_is_shown_not_refused(doc_tables: types.ModuleType) -> None:
    """``text`` writes ``<`` as ``&lt;``: a task name holding a marker is shown, and the doc stays readable."""
    _set(doc_tables.RESULTS, "env_speed", ("reset_ms",), {"noiseless": 1.0, "diverse": 2.0})
    _set(doc_tables.RESULTS, "env_speed", ("median_decisions_per_second",), {"<!-- end: env speed -->": 1.0})
    _set(doc_tables.RESULTS, "env_speed", ("ratio_to_baseline",), {"<!-- end: env speed -->": 1.0})
    assert doc_tables.main([]) == 0
    assert doc_tables.main(["--check"]) == 0
    assert "&lt;!-- end: env speed --&gt;" in (doc_tables.ROOT / "docs" / "noisydmc.md").read_text(encoding="utf-8")
