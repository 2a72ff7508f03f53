"""Sweep 7: noisy-eval takes one policy source and files a --policy under its own name; a
finished run's rows are in step order, numbered and beside intact metrics, or --resume refuses
naming the file; a random agent's save and a --policy are checked before any run folder."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from support.harness_runs import copy_run, finish_random_run, make_specs, random_spec, spec_error
from support.tinyenv import ENV_ID

from agents.adapters.random_agent import RandomAgent
from leaderboard.harness import cli, workers
from leaderboard.harness.factory import load_policy, make_env
from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, execute_run
from leaderboard.rundir import RunDir

DOT = "NoisySynthetic/Dot-diverse-v0"  # action_repeat 2
BASE = ("--env", DOT, "--protocol", "smoke", "--seeds", "1", "--eval-episodes", "1")
BASE += ("--probe-episodes", "0", "--no-progress", "--eval-workers", "1")
PROTOCOL = get_protocol("smoke", total_steps=400, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=0)


def _spec(run: RunDir, **extra: object) -> RunSpec:
    return random_spec(run, PROTOCOL, **extra)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> RunDir:
    run = finish_random_run(tmp_path_factory.mktemp("finished"), PROTOCOL)
    return run


@pytest.fixture
def run(finished_run: RunDir, tmp_path: Path) -> RunDir:
    """A fresh copy of the finished run (each test tampers with its own)."""
    return copy_run(finished_run, tmp_path)


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _write(path: Path, rows: list[dict]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def _refused(run: RunDir, *needles: str) -> str:
    before = {p.name: p.read_text() for p in run.root.iterdir() if p.is_file() and p.name not in ("log.txt",)}
    before.pop("writer.lock", None)
    result = execute_run(_spec(run, resume=True))
    assert result.state == "refused", result
    for needle in needles:
        assert needle in result.error, result.error
    after = {p.name: p.read_text() for p in run.root.iterdir() if p.is_file() and p.name not in ("log.txt",)}
    after.pop("writer.lock", None)
    assert after == before  # status.json included: nothing rewritten
    return result.error


@pytest.fixture
def policy_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder on sys.path for policy modules; the modules it imported are forgotten after."""
    folder = tmp_path / "policies"
    folder.mkdir()
    monkeypatch.syspath_prepend(str(folder))
    known = set(sys.modules)
    yield folder
    for name in set(sys.modules) - known:
        if name.startswith("sweep7_"):
            del sys.modules[name]


POLICY = (
    "import numpy as np\n"
    "class P:\n"
    "    def __init__(self, steps):\n"
    "        self.env_steps = steps\n"
    "    def predict(self, o, s=None, e=None, deterministic=True):\n"
    "        return np.zeros(2, np.float32), s\n"
)


# finding 1: one source per call, a --policy under its own name -------------------------------------


@pytest.mark.parametrize(
    "sources",
    [("--policy", "--sb3-zip"), ("--policy", "--checkpoint"), ("--sb3-zip", "--checkpoint")],
)
def test_more_than_one_eval_source_is_refused(tmp_path: Path, policy_dir: Path, run: RunDir, sources) -> None:
    (policy_dir / "sweep7_one.py").write_text(POLICY + "p = P(500)\n")
    (tmp_path / "fake.zip").write_text("notzip")
    values = {
        "--policy": ("--policy", "sweep7_one:p"),
        "--sb3-zip": ("--sb3-zip", str(tmp_path / "fake.zip"), "--trust-sb3-zip"),
        "--checkpoint": ("--agent", "random", "--checkpoint", str(run.root / "checkpoints/step_0000000400/agent")),
    }
    args = [a for flag in sources for a in values[flag]]
    message = spec_error(tmp_path, *BASE, "--eval-only", *args)
    assert message.startswith(f"{sources[0]} and {sources[1]} each give a policy to evaluate"), message
    assert "--policy, --sb3-zip, --checkpoint" in message


@pytest.mark.parametrize("agent", ["ours", "random", "sb3-ppo", "sb3-zip"])
def test_a_policy_is_not_filed_under_a_zoo_agents_column(tmp_path: Path, policy_dir: Path, agent: str) -> None:
    (policy_dir / "sweep7_zoo.py").write_text(POLICY + "p = P(500)\n")
    message = spec_error(tmp_path, *BASE, "--eval-only", "--agent", agent, "--policy", "sweep7_zoo:p")
    assert message.startswith(f"--agent {agent} with --policy: '{agent}' is the column of"), message
    assert "leave --agent out (filed as policy)" in message


def test_a_policy_is_filed_as_policy_or_a_name_of_its_own(tmp_path: Path, policy_dir: Path) -> None:
    (policy_dir / "sweep7_own.py").write_text(POLICY + "p = P(500)\n")
    (spec,) = make_specs(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_own:p")
    assert spec.agent == "policy" and spec.run_dir.endswith("policy-eval-only/seed_0")
    (spec,) = make_specs(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_own:p", "--agent", "mine")
    assert spec.agent == "mine"


# finding 3: rows out of line order ------------------------------------------------------------------


def test_rows_in_reverse_order_are_not_finished_and_resume_refuses_naming_the_line(run: RunDir) -> None:
    assert run.finished(run.read_config(), 400, 0)
    _write(run.evals_path, _rows(run.evals_path)[::-1])
    assert not run.finished(run.read_config(), 400, 0)
    error = _refused(run, f"{run.evals_path}:2: env_step 300 follows env_step 400 of line 1", "nothing was deleted")
    assert "--force" in error


def test_a_read_back_takes_the_row_of_the_largest_env_step(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    rows = _rows(run.evals_path)
    _write(run.evals_path, rows[::-1])
    monkeypatch.setattr(workers.RunDir, "finished", lambda *a, **k: True)
    result = execute_run(_spec(run, resume=True))
    assert (result.state, result.env_steps) == ("done", 400)
    assert result.final_mean == pytest.approx(rows[-1]["mean"])


# finding 4: rows without eval_index -----------------------------------------------------------------


def test_rows_without_eval_index_are_not_finished_and_resume_names_the_line(run: RunDir) -> None:
    rows = _rows(run.evals_path)
    assert all("eval_index" in r for r in rows)  # the harness writes it on every row
    for r in rows:
        r.pop("eval_index")
    _write(run.evals_path, rows)
    assert not run.finished(run.read_config(), 400, 0)
    _refused(run, f"{run.evals_path}:1: no eval_index")
    numbered = list(enumerate(rows, 1))
    assert run.numbering_problem(numbered) == ""  # the leaderboard still reads hand-made rows


def test_one_row_without_eval_index_is_named(run: RunDir) -> None:
    rows = _rows(run.evals_path)
    rows[2].pop("eval_index")
    _write(run.evals_path, rows)
    assert not run.finished(run.read_config(), 400, 0)
    _refused(run, f"{run.evals_path}:3: no eval_index")


# finding 6: a random agent's save -------------------------------------------------------------------


def _saved(run: RunDir) -> Path:
    return run.root / "checkpoints/step_0000000400/agent"


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.update(env_steps=True), "env_steps True is not a whole number >= 0"),
        (lambda d: d.update(env_steps=-4), "env_steps -4 is not a whole number >= 0"),
        (lambda d: d.update(env_steps=1.5), "env_steps 1.5 is not a whole number >= 0"),
        (lambda d: d.pop("rng"), "no 'rng'"),
        (lambda d: d.pop("low"), "no 'low'"),
    ],
)
def test_a_random_agents_save_is_checked_naming_the_file(run: RunDir, tmp_path: Path, edit, needle: str) -> None:
    state = json.loads(_saved(run).read_text())
    edit(state)
    path = tmp_path / "agent_edited"
    path.write_text(json.dumps(state))
    with pytest.raises(ValueError) as caught:
        RandomAgent.load(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and needle in message and "\n" not in message, message


def test_a_random_agents_action_box_must_be_the_envs(run: RunDir, tmp_path: Path) -> None:
    env = make_env(ENV_ID, "test", 20, {})
    try:
        assert RandomAgent.load(_saved(run), env=env).env_steps == 400
        for low, high, needle in (
            ([-1, -1], [5, 5], "is not the env's action space"),
            ([-1, -1, -1], [1, 1, 1], "has shape (3,) where the env's action space has (2,)"),
        ):
            state = json.loads(_saved(run).read_text())
            state.update(low=low, high=high)
            path = tmp_path / "agent_box"
            path.write_text(json.dumps(state))
            with pytest.raises(ValueError) as caught:
                RandomAgent.load(path, env=env)
            assert str(caught.value).startswith(f"{path}: its action box") and needle in str(caught.value)
    finally:
        env.close()


@pytest.mark.parametrize("steps", [True, -4, 10**13, 2.5])
def test_an_eval_only_checkpoints_env_steps_are_checked_before_any_folder(run: RunDir, tmp_path: Path, steps) -> None:
    state = json.loads(_saved(run).read_text())
    state["env_steps"] = steps
    path = tmp_path / "agent_steps"
    path.write_text(json.dumps(state))
    message = spec_error(tmp_path, *BASE, "--eval-only", "--agent", "random", "--checkpoint", str(path))
    assert message.startswith(f"--checkpoint {path} (agent_steps): env_steps {steps!r}"), message


def test_a_world_model_saves_state_env_steps_are_checked_before_any_folder(tmp_path: Path) -> None:
    saved = tmp_path / "agent"
    saved.mkdir()
    (saved / "agent_config.json").write_text(json.dumps({"agent_name": "ours", "config": {}}))
    (saved / "state.json").write_text(json.dumps({"env_steps": -2}))
    message = spec_error(tmp_path, *BASE, "--eval-only", "--agent", "ours", "--checkpoint", str(saved))
    assert message.startswith(f"--checkpoint {saved} (state.json): env_steps -2"), message


# finding 7: --policy import errors ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "attr", "expected"),
    [
        ("import os\nos.nonexistent_thing\np = 1\n", "p", "importing {m} raised AttributeError: module 'os' has no"),
        ("raise RuntimeError('module body failed')\n", "p", "importing {m} raised RuntimeError: module body failed"),
        ("import sweep7_no_such_dependency\n", "p", "importing {m} raised ModuleNotFoundError: No module named"),
        ("from os import no_such_name\n", "p", "importing {m} raised ImportError: cannot import name"),
        ("p = 1\n", "q", "module '{m}' has no 'q'"),
        ("p = 1\n", "p", "is neither a policy (has predict) nor a factory of one"),
    ],
)
def test_policy_import_errors_name_the_flag_and_what_failed(
    tmp_path: Path, policy_dir: Path, body: str, attr: str, expected: str
) -> None:
    module = f"sweep7_m{abs(hash((body, attr))) % 10**8}"
    (policy_dir / f"{module}.py").write_text(body)
    message = spec_error(tmp_path, *BASE, "--eval-only", "--policy", f"{module}:{attr}")
    assert message.startswith(f"--policy {module}:{attr}"), message
    assert expected.format(m=module) in message, message


def test_a_missing_policy_module_says_it_cannot_be_imported(tmp_path: Path, policy_dir: Path) -> None:
    message = spec_error(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_absent:p")
    assert message.startswith("--policy sweep7_absent:p: cannot import 'sweep7_absent'"), message


def test_an_env_steps_property_that_raises_names_the_policy(tmp_path: Path, policy_dir: Path) -> None:
    body = "class P:\n    env_steps = property(lambda self: 1 / 0)\n    def predict(self, o):\n        pass\np = P()\n"
    (policy_dir / "sweep7_prop.py").write_text(body)
    message = spec_error(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_prop:p")
    assert message.startswith("--policy sweep7_prop:p: reading its env_steps raised ZeroDivisionError"), message


def test_a_factory_is_still_accepted(tmp_path: Path, policy_dir: Path) -> None:
    (policy_dir / "sweep7_factory.py").write_text(POLICY + "def make():\n    return P(500)\n")
    (spec,) = make_specs(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_factory:make")
    assert spec.policy == "sweep7_factory:make"


def test_a_factory_whose_error_spreads_over_lines_fails_its_run_on_one_line(
    tmp_path: Path, policy_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 8, finding 7: the run's error, as the summary prints it, is one line; the traceback
    stays in the run's log."""
    (policy_dir / "sweep8_lines.py").write_text("def make():\n    raise RuntimeError('first\\nsecond')\n")
    assert cli.main([*BASE, "--eval-only", "--policy", "sweep8_lines:make", "--out", str(tmp_path / "runs")]) == 1
    captured = capsys.readouterr()
    lines = (captured.out + captured.err).splitlines()
    assert any(line.endswith("failed: RuntimeError: first second") for line in lines), lines
    assert not any(line.strip() == "second" for line in lines), lines
    (log,) = (tmp_path / "runs").rglob("log.txt")
    assert "RuntimeError: first\nsecond" in log.read_text()


# finding 10 (part): a policy's env_steps in whole decisions ----------------------------------------


def test_policy_env_steps_off_the_action_repeat_are_refused_before_any_folder(tmp_path: Path, policy_dir: Path):
    (policy_dir / "sweep7_odd.py").write_text(POLICY + "p = P(1001)\nq = P(1000)\n")
    message = spec_error(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_odd:p")
    assert message.startswith(f"--policy sweep7_odd:p: env_steps 1001 is not a multiple of {DOT}'s action_repeat 2")
    assert "1000 or 1002" in message
    (spec,) = make_specs(tmp_path, *BASE, "--eval-only", "--policy", "sweep7_odd:q")
    assert spec.policy == "sweep7_odd:q"


@pytest.mark.parametrize(("steps", "needle"), [(1001, "not a multiple of"), (10**13, "is not a whole number")])
def test_load_policy_refuses_steps_off_the_action_repeat_or_too_many(steps: int, needle: str, monkeypatch) -> None:
    module = types.ModuleType("sweep7_load")
    module.p = types.SimpleNamespace(env_steps=steps, predict=lambda *a, **k: (np.zeros(2, np.float32), None))
    monkeypatch.setitem(sys.modules, "sweep7_load", module)
    env = make_env(ENV_ID, "test", 20, {})  # action_repeat 2
    try:
        spec = types.SimpleNamespace(policy="sweep7_load:p", sb3_zip=None, checkpoint=None)
        with pytest.raises(ValueError) as caught:
            load_policy(spec, env)
        assert str(caught.value).startswith("--policy sweep7_load:p: env_steps") and needle in str(caught.value)
    finally:
        env.close()


# finding 13: metrics.jsonl of a finished run --------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda lines: lines[1:], "metrics.jsonl: no row at env step 100"),
        (lambda lines: lines + lines, "metrics.jsonl:5: env_step 100 repeats line 1"),
        (lambda lines: lines[:2] + lines[3:], "metrics.jsonl: no row at env step 300"),
        (lambda lines: None, "metrics.jsonl is missing while"),
    ],
)
def test_a_finished_runs_metrics_must_be_intact(run: RunDir, edit, needle: str) -> None:
    lines = run.metrics_path.read_text().splitlines(keepends=True)
    assert [json.loads(line)["env_step"] for line in lines] == [100, 200, 300, 400]  # the random agent writes them
    changed = edit(lines)
    if changed is None:
        run.metrics_path.unlink()
    else:
        run.metrics_path.write_text("".join(changed))
    assert not run.finished(run.read_config(), 400, 0)
    _refused(run, needle)


def test_an_intact_finished_run_is_still_read_back(run: RunDir) -> None:
    assert run.finished(run.read_config(), 400, 0)
    result = execute_run(_spec(run, resume=True))
    assert (result.state, result.env_steps) == ("done", 400), result


# sweep 9, finding 1: --force through a link ----------------------------------------------------------


@pytest.mark.parametrize("where", ["top", "checkpoints"])
def test_force_removes_a_link_in_the_run_without_following_it(run: RunDir, tmp_path: Path, where: str) -> None:
    """A link in the run folder (or in its checkpoints) made --force stop part-way through the
    wipe, leaving config, rows and a done status beside no checkpoint; now the link goes, its
    target stays, and the run restarts."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "precious.txt").write_text("precious")
    parent = run.root if where == "top" else run.root / "checkpoints"
    (parent / "aaa_link").symlink_to(outside, target_is_directory=True)
    result = execute_run(_spec(run, force=True))
    assert result.state == "done", result.error
    assert (outside / "precious.txt").read_text() == "precious"
    assert not (parent / "aaa_link").is_symlink()


def test_a_wipe_stopped_part_way_leaves_no_finished_run(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    """The status and config go first: whatever a failed wipe leaves is no run the tables read."""
    import shutil

    def refuse(path: object, *args: object, **kwargs: object) -> None:
        raise PermissionError(f"cannot delete {path}")

    monkeypatch.setattr(shutil, "rmtree", refuse)
    result = execute_run(_spec(run, force=True))
    assert result.state == "failed" and "PermissionError" in (result.error or "")
    assert not run.config_path.exists() and not run.status_path.exists()
