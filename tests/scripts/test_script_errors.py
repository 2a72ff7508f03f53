"""The scripts and benchmarks refuse bad input as the command lines do (issue 37): one line naming
the flag or the file and the way out, before anything is written, instead of a traceback, a
silent exit or a file written where it was not asked for; and a result file's strings reach the
docs escaped, never as Markdown or HTML."""

from __future__ import annotations

import json
import re
import sys
import types
from pathlib import Path

import pytest
from support.benchmarks import BENCHMARKS, load_benchmark, load_script
from support.script_checks import exit_code, one_line_error, results_copy

ROOT = BENCHMARKS.parent
RESULTS = ROOT / "benchmarks" / "results"


# -- scripts/doc_tables.py ------------------------------------------------------------------------


HOSTILE = "python x.py\n| forged | row | here |\n<script>alert(1)</script> `tick` <img src=x onerror=alert(1)>"


def test_a_result_files_strings_reach_the_docs_escaped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    doc_tables = load_script("doc_tables")
    folder = results_copy(tmp_path)
    monkeypatch.setattr(doc_tables, "RESULTS", folder)
    result = json.loads((folder / "env_speed.json").read_text())
    result["command"] = HOSTILE
    result["machine"]["cpu"] = "<b>cpu</b>\n| x |"
    labels = list(result["median_decisions_per_second"])
    speeds = result["median_decisions_per_second"]
    result["median_decisions_per_second"] = {f"{labels[0]}\n| forged | 1 | 2x |": speeds[labels[0]]}
    result["ratio_to_baseline"] = {f"{labels[0]}\n| forged | 1 | 2x |": 1.0}
    (folder / "env_speed.json").write_text(json.dumps(result))
    table = doc_tables.env_speed_table()
    assert not any(line.startswith("| forged") for line in table.splitlines())
    # Outside code spans (where CommonMark shows everything as typed) no HTML is left.
    outside = re.sub(r"(`+)(.+?)(?<!`)\1(?!`)", "", table)
    assert "<" not in outside and ">" not in outside, outside
    assert "&lt;b&gt;cpu" in table  # shown, not dropped
    assert "``python x.py | forged | row | here | <script>alert(1)</script> `tick`" in table  # as typed, in code
    # The loop label stays in its one row of three cells.
    row = next(line for line in table.splitlines() if "forged" in line)
    assert row.replace("\\|", "").count("|") == 4


def test_a_lone_surrogate_in_a_result_file_is_written_not_fatal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    doc_tables = load_script("doc_tables")
    folder = results_copy(tmp_path)
    monkeypatch.setattr(doc_tables, "RESULTS", folder)
    text = (folder / "cold_start.json").read_text()
    result = json.loads(text)
    result["env"] = "NoisyDMC/X\ud800-v0"
    (folder / "cold_start.json").write_text(json.dumps(result))  # ASCII JSON: "\ud800" as an escape
    table = doc_tables.cold_start_table()
    table.encode("utf-8")  # writable
    assert "\ufffd" in table


def _malformed(folder: Path, kind: str) -> Path:
    path = folder / "env_speed.json"
    if kind == "malformed":
        path.write_text('{"task": ')
    elif kind == "empty":
        path.write_text("")
    elif kind == "missing":
        path.unlink()
    elif kind == "list":
        path.write_text("[1, 2]")
    elif kind == "linked":
        target = folder.parent / "elsewhere.json"
        target.write_bytes(path.read_bytes())
        path.unlink()
        path.symlink_to(target)
    elif kind == "deep":
        path.write_text('{"task": ' + "[" * 300 + "]" * 300 + "}")
    elif kind == "very deep":
        path.write_text('{"task": ' + "[" * 100_000 + "]" * 100_000 + "}")
    elif kind == "wrong shape":
        result = json.loads(path.read_text())
        del result["median_decisions_per_second"]
        path.write_text(json.dumps(result))
    elif kind == "string for a number":
        result = json.loads(path.read_text())
        result["reset_ms"]["noiseless"] = "fast"
        path.write_text(json.dumps(result))
    elif kind == "too large":
        with path.open("ab") as handle:
            handle.truncate(65 * 2**20)  # sparse: no disk written
    return path


@pytest.mark.parametrize(
    "kind",
    ["malformed", "empty", "missing", "list", "linked", "deep", "very deep", "wrong shape", "string for a number",
     "too large"],
)  # fmt: skip
def test_doc_tables_check_on_a_bad_result_file_is_one_line_naming_the_file(
    kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    doc_tables = load_script("doc_tables")
    folder = results_copy(tmp_path)
    monkeypatch.setattr(doc_tables, "RESULTS", folder)
    _malformed(folder, kind)
    assert doc_tables.main(["--check"]) == 2
    one_line_error(capsys, "env_speed.json")


def test_doc_tables_writes_no_doc_when_a_result_file_is_bad(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    doc_tables = load_script("doc_tables")
    folder = results_copy(tmp_path)
    docs = tmp_path / "root"
    for file, _ in doc_tables.TABLES:
        (docs / file).parent.mkdir(parents=True, exist_ok=True)
        (docs / file).write_bytes((ROOT / file).read_bytes())
    before = {file: (docs / file).read_bytes() for file, _ in doc_tables.TABLES}
    # A stale first table and a bad last file: nothing may be written.
    (docs / "README.md").write_text((docs / "README.md").read_text().replace("| NoisyDMC |", "| Stale |", 1))
    before["README.md"] = (docs / "README.md").read_bytes()
    monkeypatch.setattr(doc_tables, "ROOT", docs)
    monkeypatch.setattr(doc_tables, "RESULTS", folder)
    _malformed(folder, "wrong shape")
    assert doc_tables.main([]) == 2
    assert {file: (docs / file).read_bytes() for file, _ in doc_tables.TABLES} == before


def test_markdown_escaping_keeps_ordinary_values_as_they_are() -> None:
    table_format = load_script("table_format")
    assert table_format.text("AMD EPYC 7B13 (R) 2.20GHz, kl_noise_weight=0.5") == (
        "AMD EPYC 7B13 (R) 2.20GHz, kl_noise_weight=0.5"
    )
    assert table_format.text("_a_ *b* [c](d) <e> |") == "\\_a\\_ \\*b\\* \\[c\\](d) &lt;e&gt; \\|"
    assert table_format.code("python a.py --x 1") == "`python a.py --x 1`"
    assert table_format.code("a`b|c") == "``a`b\\|c``"
    assert table_format.code("a|b", in_table=False) == "`a|b`"


# -- benchmarks/disentanglement.py --------------------------------------------------------------

DOT = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "100"]


@pytest.fixture
def no_training(monkeypatch: pytest.MonkeyPatch):
    """The benchmark with ``run_all`` replaced: the specs it would run are recorded, none runs."""
    from leaderboard.harness.workers import RunResult

    script = load_benchmark("disentanglement")
    scheduled: list = []

    def run_all(specs, workers=1, **_):
        scheduled.extend(specs)
        return [RunResult(s.env_id, s.agent, s.seed, s.run_dir, "failed", error="not run") for s in specs]

    monkeypatch.setattr(script, "run_all", run_all)
    script.scheduled = scheduled
    return script


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--steps", "0"], "--steps"),
        (["--steps", "-5"], "--steps"),
        (["--probe-episodes", "1"], "--probe-episodes"),
        (["--eval-every", "-100"], "--eval-every"),
        (["--eval-episodes", "0"], "--eval-episodes"),
        (["--workers", "0"], "--workers"),
        (["--seeds", str(2**66)], "--seeds"),
    ],
)
def test_disentanglement_refuses_a_bad_count_before_training(
    argv: list[str], needle: str, no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        no_training.main([*DOT, *argv])
    assert exit_info.value.code == 2 and not no_training.scheduled
    one_line_error(capsys, needle)


def test_disentanglement_refuses_a_preset_an_agent_lacks_before_training(
    no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    assert no_training.main([*DOT, "--preset", "nope"]) == 2 and not no_training.scheduled
    one_line_error(capsys, "--preset 'nope'", "cpu")


def test_disentanglement_trains_every_agent_with_the_preset_given(no_training, tmp_path: Path) -> None:
    no_training.main([*DOT, "--preset", "cpu", "--out", str(tmp_path / "runs")])
    assert {(s.agent, s.protocol.agent_preset) for s in no_training.scheduled} == {("ours", "cpu"), ("random", "cpu")}


def test_disentanglement_refuses_a_module_env_id_before_importing_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "imported"
    (tmp_path / "planted_env_module.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    argv = [*DOT, "--out", str(tmp_path / "runs")]
    argv[1] = "planted_env_module:Anything-v0"
    assert no_training.main(argv) == 2
    one_line_error(capsys, "planted_env_module", "--allow-env-imports")
    assert not marker.exists() and "planted_env_module" not in sys.modules
    assert not no_training.scheduled and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("name", ["../escaped", "../../x", "/tmp/escaped", "sub/name", ".hidden", ".."])
def test_disentanglement_results_stay_in_the_results_folder(
    name: str, tmp_path: Path, no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    assert exit_code(no_training.main, [*DOT, "--out", str(tmp_path / "runs"), "--results", name]) == 2
    one_line_error(capsys, "--results")
    assert not no_training.scheduled


def _results_module() -> types.ModuleType:
    """benchmarks/results.py, loaded as its scripts load it (their folder on the path)."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        return load_benchmark("results")
    finally:
        sys.path.remove(str(BENCHMARKS))


def test_write_result_refuses_a_name_that_leaves_its_folder(tmp_path: Path) -> None:
    results = _results_module()
    inside = tmp_path / "results"
    for name in ("../outside", str(tmp_path / "outside"), "a/b"):
        with pytest.raises(ValueError, match="plain file name"):
            results.write_result(name, {}, inside)
    assert not list(tmp_path.rglob("outside*"))
    (inside / "linked.json").parent.mkdir(parents=True, exist_ok=True)
    (inside / "linked.json").symlink_to(tmp_path / "target.json")
    with pytest.raises(ValueError, match="not replaced"):
        results.write_result("linked", {}, inside)
    assert not (tmp_path / "target.json").exists()


def test_write_result_refuses_another_scripts_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Sweep 12, finding 4: ``dmc_learning.py --results eval_speed`` replaced the eval-speed
    table's file with a learning curve's (doc_tables then failed on it)."""
    results = _results_module()
    inside = tmp_path / "results"
    inside.mkdir()
    kept = json.dumps({"command": "python benchmarks/eval_speed.py --results eval_speed"})
    (inside / "eval_speed.json").write_text(kept)
    monkeypatch.setattr(sys, "argv", ["benchmarks/dmc_learning.py", "--results", "eval_speed"])
    with pytest.raises(ValueError, match=re.escape("holds the results of eval_speed.py, not dmc_learning.py")):
        results.write_result("eval_speed", {}, inside)
    assert (inside / "eval_speed.json").read_text() == kept
    monkeypatch.setattr(sys, "argv", ["benchmarks/eval_speed.py", "--results", "eval_speed"])
    results.write_result("eval_speed", {"speedup": 1.0}, inside)  # its own script replaces it
    assert json.loads((inside / "eval_speed.json").read_text())["speedup"] == 1.0


WITH_RESULTS = sorted(path.stem for path in BENCHMARKS.glob("*.py")
                      if "--results" in path.read_text() or "add_results_flag(" in path.read_text())  # fmt: skip


def test_every_benchmark_with_results_shares_the_flag() -> None:
    """One check of ``--results`` for every benchmark: a script that adds its own flag again would
    take ``''`` as no ``--results`` (sweep 12) or a path as a name."""
    for name in WITH_RESULTS:
        text = (BENCHMARKS / f"{name}.py").read_text()
        assert name == "results" or ('add_argument("--results"' not in text and "add_results_flag(" in text), name
    assert len(WITH_RESULTS) >= 13, WITH_RESULTS


@pytest.mark.parametrize("name", [n for n in WITH_RESULTS if n != "results"])
@pytest.mark.parametrize("given", ["", "../escape", "eval_speed"])
def test_a_benchmark_refuses_a_bad_results_name_before_it_starts(
    name: str, given: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Sweep 12: ``--results ''`` wrote nothing and said nothing; a path left the results folder;
    another script's result file was replaced. Each is a usage error before any measurement."""
    monkeypatch.setattr(sys, "argv", [f"benchmarks/{name}.py"])
    if name == "eval_speed" and given == "eval_speed":
        given = "dmc_learning_cpu_100k"  # its own file it may replace; another script's it may not
    assert exit_code(load_benchmark(name).main, ["--results", given]) == 2
    one_line_error(capsys, "--results", "holds the results of" if given.isidentifier() else "plain file name")


def test_disentanglement_schedules_the_random_policy_once(tmp_path: Path, no_training) -> None:
    argv = [*DOT, "--out", str(tmp_path / "runs")]
    argv[3] = "random"
    assert no_training.main(argv) == 1  # nothing ran (failed), but nothing was refused
    assert [spec.agent for spec in no_training.scheduled] == ["random"]
    no_training.scheduled.clear()
    argv[3] = "ours,random"
    assert no_training.main(argv) == 1
    assert sorted(spec.agent for spec in no_training.scheduled) == ["ours", "random"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--agents", "ours,ours"], "--agents"),
        (["--agents", "nosuchagent"], "--agents"),
        (["--agents", "random", "--without-random"], "--without-random"),
        (["--resume"], "--resume needs --out"),
        (["--set", "kl_noise_weight=0.5", "--set", "kl_noise_weight=0.6"], "kl_noise_weight is already given"),
        (["--env-kwarg", "num_distractors=4", "--env-kwarg", "num_distractors=3"], "num_distractors is already given"),
        (["--probe-missing", "--out", "/nonexistent-set"], "--probe-missing --out /nonexistent-set: no such folder"),
        (["--reprobe", "--out", "/nonexistent-set"], "--reprobe --out /nonexistent-set: no such folder"),
    ],
)
def test_disentanglement_refuses_agents_it_cannot_run_as_asked(
    argv: list[str], needle: str, no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    assert no_training.main([*DOT, *argv]) == 2
    one_line_error(capsys, needle)
    assert not no_training.scheduled


@pytest.mark.parametrize(
    "modes", [["--reprobe", "--probe-missing"], ["--resume", "--probe-missing"], ["--resume", "--reprobe"]]
)
def test_disentanglement_takes_one_mode_of_the_runs_under_out(
    tmp_path: Path, modes: list[str], no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 11's suspicion: two modes were accepted and one silently won (--probe-missing over
    --resume trained nothing; --reprobe over --probe-missing probed every run)."""
    with pytest.raises(SystemExit) as exit_:
        no_training.main([*DOT, *modes, "--out", str(tmp_path)])
    assert exit_.value.code == 2
    one_line_error(capsys, f"argument {modes[1]}: not allowed with argument {modes[0]}")
    assert not no_training.scheduled


def test_disentanglement_refuses_an_out_that_is_a_file(
    tmp_path: Path, no_training, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "file").write_text("kept")
    assert no_training.main([*DOT, "--out", str(tmp_path / "file")]) == 2
    one_line_error(capsys, "--out")
    assert (tmp_path / "file").read_text() == "kept"


# -- scripts/table5_figures.py ------------------------------------------------------------------

TASK = "NoisySynthetic/Dot-diverse-v0"


def _runs(tmp_path: Path, states: dict[int, str]) -> Path:
    """A folder of ``ours`` runs, one per seed, each in the given state."""
    from support.rundirs import make_run

    runs = tmp_path / "runs"
    for seed, state in states.items():
        make_run(runs, TASK, "ours", seed, 1.0).write_status(state)
    return runs


@pytest.mark.parametrize(
    ("make", "argv", "needle"),
    [
        (None, [], "no such folder"),
        ({0: "done"}, ["--seed", "1"], "no finished run of seed 1"),
        ({0: "running"}, [], "not finished"),
        ({0: "done"}, ["--steps", "0"], "--steps"),
        ({0: "done"}, ["--steps", "1000"], "--steps"),
        ({0: "done"}, ["--steps", "30"], "--steps 30: the episode"),  # 26 frames
        ({0: "done"}, ["--seed", str(2**66)], "--seed"),
        ({0: "done"}, ["--out", "FILE"], "--out"),
    ],
)
def test_table5_figures_says_in_one_line_why_it_draws_nothing(
    make: dict | None,
    argv: list[str],
    needle: str,
    tmp_path: Path,
    fake_episode: None,
    capsys: pytest.CaptureFixture[str],
) -> None:
    table5 = load_script("table5_figures")
    runs = _runs(tmp_path, make) if make is not None else tmp_path / "absent"
    (tmp_path / "FILE").write_text("kept")
    argv = [a.replace("FILE", str(tmp_path / "FILE")) for a in argv]
    out = ["--out", str(tmp_path / "figures")] if "--out" not in argv else []
    try:
        code = table5.main([str(runs), *out, *argv])
    except SystemExit as exit_info:  # argparse's own one-line error
        code = exit_info.code
    assert code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and needle in err, err
    assert not (tmp_path / "figures").exists() and (tmp_path / "FILE").read_text() == "kept"


def test_table5_figures_draws_a_finished_run(tmp_path: Path, fake_episode: None) -> None:
    table5 = load_script("table5_figures")
    runs = _runs(tmp_path, {0: "done", 1: "running"})
    assert table5.main([str(runs), "--out", str(tmp_path / "figures"), "--steps", "3"]) == 0
    assert [p.name for p in (tmp_path / "figures").iterdir()] == ["table5_Dot.png"]


# -- noisy-probe ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["--episodes", "0"], "--episodes"), (["--episodes", "1"], "--episodes"), (["--seed", str(2**66)], "--seed"),
     (["--seed", "-1"], "--seed")],
)  # fmt: skip
def test_noisy_probe_refuses_a_bad_count_before_reading_the_run(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from leaderboard import probe_cli

    with pytest.raises(SystemExit) as exit_info:
        probe_cli.main([str(tmp_path / "no-such-run"), *argv])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and needle in err.splitlines()[-1] and "no-such-run" not in err, err


def test_a_result_name_the_file_system_refuses_or_a_deep_file_there_is_no_traceback(tmp_path: Path) -> None:
    """Sweep 13, finding 3: a 252-character name (``OSError`` ENAMETOOLONG) and a result file
    nested 200,000 deep at NAME.json (``RecursionError``) ended in tracebacks; and a file written
    by ``python -m benchmarks.eval_speed`` was said to hold the results of ``-m``."""
    results = _results_module()
    with pytest.raises(ValueError, match="File name too long; give a shorter plain file name"):
        results.check_result_name("a" * 252, tmp_path)
    (tmp_path / "deep.json").write_text('{"a":' + "[" * 200_000 + "]" * 200_000 + "}")
    assert results.check_result_name("deep", tmp_path) == tmp_path / "deep.json"  # unreadable: replaceable
    assert results.writer_of("python -m benchmarks.eval_speed --results x") == "eval_speed.py"
    assert results.writer_of("python benchmarks/eval_speed.py --results x") == "eval_speed.py"
