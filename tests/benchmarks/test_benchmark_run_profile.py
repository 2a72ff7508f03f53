"""benchmarks/run_profile.py: its flags are checked before any run, and a failed run is no measurement.

No test here trains: ``run_child`` (the profiled ``noisy-eval`` in a child process) and the
baseline's worktree are replaced by ones that fail the test if reached, or by a child's outcome.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import types

import pytest
from support.benchmarks import BENCHMARKS, load_benchmark
from support.script_checks import exit_code

SPEC = {"agent": "ours", "env": "NoisyDMC/CheetahRun-diverse-v0", "preset": "debug", "steps": 10, "eval_every": 5,
        "eval_episodes": 1, "probe_episodes": 0}  # fmt: skip


@pytest.fixture
def profile(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """The script with no run possible (a run, or a baseline worktree, fails the test) and
    ``written`` the result files it would have written."""
    script = load_benchmark("run_profile")

    def no_run(*_: object) -> None:
        raise AssertionError("a profile run started")

    monkeypatch.setattr(script, "run_child", no_run)
    monkeypatch.setattr(script, "baseline_tree", no_run)
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # where the script finds results.py
    results = importlib.import_module("results")
    script.written = []
    monkeypatch.setattr(results, "write_result", lambda name, values: script.written.append(name))
    return script


def _one_line(capsys: pytest.CaptureFixture[str], *needles: str) -> None:
    """One error line holding every needle (after argparse's usage lines, for a malformed flag)."""
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if not line.startswith(("usage:", " "))]
    assert len(errors) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in errors[0], err


def test_an_empty_child_spec_is_a_spec_to_check_not_no_child(
    profile: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--child ''`` started the whole default profile (8 trainings) as if no --child were given."""
    with pytest.raises(SystemExit) as stop:
        profile.main(["--child", ""])
    assert stop.value.code == 2
    assert "--child takes the JSON run spec" in capsys.readouterr().err


def test_a_child_whose_noisy_eval_fails_exits_non_zero_with_no_measurement(
    profile: types.ModuleType, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    failed = {"exit_code": 2, "cpu_seconds": 1.0, "wall_seconds": 1.0, "phases": {}}
    monkeypatch.setattr(profile, "child", lambda spec: dict(failed))
    assert profile.main(["--child", json.dumps(SPEC)]) != 0
    out = capsys.readouterr()
    assert not out.out and "noisy-eval exited with status 2" in out.err


def test_a_child_whose_noisy_eval_succeeds_prints_its_measurement(
    profile: types.ModuleType, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    measured = {"exit_code": 0, "cpu_seconds": 1.0, "wall_seconds": 1.0, "phases": {}}
    monkeypatch.setattr(profile, "child", lambda spec: dict(measured))
    assert profile.main(["--child", json.dumps(SPEC)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["cpu_seconds"] == 1.0 and printed["agents_file"].endswith("__init__.py")


def test_a_failed_run_stops_the_profile_with_one_line_naming_its_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_benchmark("run_profile")
    stderr = "some log\nnoisy-eval: error: unknown environment ID 'Nope/Nope-v0'\nrun_profile.py: error: noisy-eval\n"

    def child_process(command: list[str], **_: object) -> subprocess.CompletedProcess:
        return subprocess.CompletedProcess(command, 1, stdout="", stderr=stderr)

    monkeypatch.setattr(script.subprocess, "run", child_process)
    assert script.main(["--agents", "ours", "--env", SPEC["env"], "--steps", "10", "--eval-every", "5"]) == 2
    _one_line(capsys, "a ours run failed (this checkout, exit status 1): noisy-eval: error: unknown environment ID")


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["--agents", ""], ["--agents names no agent", "ours"]),
        (["--agents", ",", "--results", "run_profile_debug"], ["--agents names no agent"]),
        (["--agents", "", "--results", "../x"], ["--results takes a plain file name"]),  # the name first
        (["--agents", "ours", "--results", "../x"], ["--results takes a plain file name"]),
        (["--agents", "ours", "--baseline", "nosuchcommit"], ["--baseline 'nosuchcommit'", "cannot resolve"]),
        (["--agents", "ours", "--env", "Nope/Nope-v0", "--results", "x"], ["Nope/Nope-v0"]),
        (["--agents", "ours", "--env", "planted_profile_module:X-v0"], ["--allow-env-imports"]),
        (["--agents", "ours", "--probe-episodes", "1"], ["--probe-episodes"]),
        (["--agents", "ours", "--env", "NoisySynthetic/Dot-diverse-v0"], ["render_quality=fast"]),
    ],
)
def test_flags_are_checked_before_any_run_in_one_line(
    argv: list[str], needles: list[str], profile: types.ModuleType, capsys: pytest.CaptureFixture[str]
) -> None:
    assert exit_code(profile.main, argv) == 2
    _one_line(capsys, *needles)
    assert profile.written == []
