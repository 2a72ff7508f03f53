"""Result files are data and one process writes a run directory: crafted runs, locks, writers."""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from support.commands import TESTS, leaderboard, noisy_eval, script
from support.tinyenv import ENV_ID

from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.rundir import RunDir
from leaderboard.runlock import RunLock, RunLockedError
from noisy_control.fileio import append_jsonl, atomic_write_json, read_jsonl

SMOKE = get_protocol("smoke", total_steps=200, eval_every=100, eval_episodes=1, episode_steps=20)
EVIL = "import pathlib, os\npathlib.Path(os.environ['MARKER']).write_text('imported')\nclass Agent: pass\n"


def _crafted_run(root: Path, agent: str, env_id: str, pointer_path: str) -> RunDir:
    run = RunDir(root / "crafted" / "seed_0")
    atomic_write_json(
        run.config_path,
        {"env_id": env_id, "agent": agent, "seed": 0, "protocol": SMOKE.to_dict(), "env_kwargs": {}},
    )
    append_jsonl(run.evals_path, {"env_step": 200, "mean": 1.0, "returns": [1.0]})
    atomic_write_json(run.pointer_path, {"env_step": 200, "eval_index": 1, "path": pointer_path})
    return run


def _with_evil_module(tmp_path: Path) -> tuple[dict[str, str], Path]:
    (tmp_path / "evilmod.py").write_text(EVIL)
    marker = tmp_path / "marker"
    path = os.pathsep.join([str(tmp_path), str(TESTS), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path, "MARKER": str(marker)}, marker


def _command(name: str, module: str, *args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([*script(name, module), *args], capture_output=True, text=True, env=env, timeout=300)


def test_leaderboard_never_imports_modules_named_in_run_files(tmp_path: Path) -> None:
    env, marker = _with_evil_module(tmp_path)
    # The leaderboard tables a run whose env ID names a module (an agent name cannot: it is refused).
    tabled = _crafted_run(tmp_path / "runs", "ours", "evilmod:Env-v0", "../../../../etc")
    (tabled.root / "checkpoints").mkdir()
    board = _command(
        "noisy-leaderboard", "leaderboard.cli", str(tmp_path / "runs"), "--plots", str(tmp_path / "p"), env=env
    )
    assert board.returncode == 0, board.stderr[-2000:]
    run = _crafted_run(tmp_path / "probed", "evilmod:Agent", "evilmod:Env-v0", "../../../../etc")
    (run.root / "checkpoints").mkdir()
    probe = _command("noisy-probe", "leaderboard.probe_cli", str(run.root), env=env)
    assert probe.returncode == 2 and "unknown agent 'evilmod:Agent'" in probe.stderr
    assert len(probe.stderr.strip().splitlines()) == 1  # one line, no traceback
    assert not marker.exists(), "a module named in a run file was imported"


def test_probe_refuses_unregistered_env_ids_and_paths_outside_the_run(tmp_path: Path) -> None:
    env, marker = _with_evil_module(tmp_path)
    for env_id, pointer, message in (
        ("evilmod:Env-v0", "checkpoints/step_1", "unknown environment ID 'evilmod:Env-v0'"),
        ("NoisySynthetic/Dot-diverse-v0", "../../elsewhere", "leads outside"),
        ("NoisySynthetic/Dot-diverse-v0", "/etc", "leads outside"),
    ):
        run = _crafted_run(tmp_path / env_id.replace("/", "_") / pointer.replace("/", "_"), "ours", env_id, pointer)
        (run.root / "checkpoints" / "step_1").mkdir(parents=True)
        result = _command("noisy-probe", "leaderboard.probe_cli", str(run.root), env=env)
        assert result.returncode == 2 and message in result.stderr, result.stderr[-2000:]
    assert not marker.exists()


def test_checkpoint_pointer_is_checked(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    (tmp_path / "outside").mkdir()
    (run.root / "checkpoints").mkdir(parents=True)
    os.symlink(tmp_path / "outside", run.root / "checkpoints" / "link")
    for pointer in ({"env_step": 1, "eval_index": 0, "path": "checkpoints/link"}, {"path": 3}, [1, 2]):
        atomic_write_json(run.pointer_path, pointer)
        with pytest.raises(ValueError, match=r"outside|not a checkpoint pointer"):
            run.read_checkpoint()
    (run.root / "checkpoints" / "step_1").mkdir()
    for key in ("elapsed_seconds", "seconds_since_eval", "cpu_seconds"):  # read after the rollback
        atomic_write_json(run.pointer_path, {"env_step": 1, "eval_index": 0, "path": "checkpoints/step_1", key: "abc"})
        with pytest.raises(ValueError, match=f"{key} 'abc' is not a number of seconds"):
            run.read_checkpoint()


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"protocol": [1]}, "protocol is a list, not an object"),
        ({"protocol": None}, "protocol is a NoneType, not an object"),
        ({"env_kwargs": [1, 2]}, "env_kwargs is a list, not an object"),
        ({"env_id": 5}, "env_id '5' is not an env ID"),
    ],
)
def test_probe_names_the_config_and_key_of_a_damaged_run(tmp_path: Path, change: dict, words: str) -> None:
    env, _ = _with_evil_module(tmp_path)
    run = _crafted_run(tmp_path / "runs", "ours", "NoisySynthetic/Dot-diverse-v0", "checkpoints/step_1")
    (run.root / "checkpoints" / "step_1").mkdir(parents=True)
    run.config_path.write_text(json.dumps(run.read_config() | change))
    result = _command("noisy-probe", "leaderboard.probe_cli", str(run.root), env=env)
    assert result.returncode == 2 and words in result.stderr and str(run.config_path) in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


class _Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "unpickled"))


def test_probe_never_unpickles_a_checkpoint(tmp_path: Path) -> None:
    """A checkpoint whose weights file is a pickle that would run code: refused, nothing runs;
    an SB3 run is refused before its zip (a pickle container) is opened."""
    pytest.importorskip("torch")
    import gymnasium as gym

    from agents.ours import OursAgent

    config = dataclasses.replace(OursAgent.config_preset("debug"), device="cpu")
    agent = OursAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0"), config)
    run = _crafted_run(tmp_path / "runs", "ours", "NoisySynthetic/Dot-diverse-v0", "checkpoints/step_1")
    agent.save(run.root / "checkpoints" / "step_1" / "agent")
    marker = tmp_path / "marker"
    (run.root / "checkpoints" / "step_1" / "agent" / "agent.pt").write_bytes(pickle.dumps(_Payload(marker)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    result = _command("noisy-probe", "leaderboard.probe_cli", str(run.root), env=env)
    assert result.returncode == 2 and "noisy-probe: error:" in result.stderr, result.stderr[-2000:]
    assert not marker.exists(), "the checkpoint was unpickled"

    sb3 = _crafted_run(tmp_path / "sb3", "sb3-ppo", "NoisySynthetic/Dot-diverse-v0", "checkpoints/step_1")
    (sb3.root / "checkpoints" / "step_1").mkdir(parents=True)
    code = (
        "import sys\nfrom leaderboard import probe_cli\n"
        f"code = probe_cli.main([{str(sb3.root)!r}])\n"
        "sys.exit(3 if 'stable_baselines3' in sys.modules else code)\n"
    )
    refused = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "has no world model to probe" in refused.stderr


@pytest.mark.parametrize("name", ["agent.pt", "replay.npz"])
def test_a_fifo_in_a_checkpoint_is_refused_not_waited_on(tmp_path: Path, name: str) -> None:
    """Opening a FIFO blocks until someone writes to it: the probe (and every load) names the file."""
    import gymnasium as gym

    from agents.ours import OursAgent

    config = dataclasses.replace(OursAgent.config_preset("debug"), device="cpu")
    agent = OursAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0"), config)
    run = _crafted_run(tmp_path / "runs", "ours", "NoisySynthetic/Dot-diverse-v0", "checkpoints/step_1")
    saved = run.root / "checkpoints" / "step_1" / "agent"
    agent.save(saved)
    (saved / name).unlink()
    os.mkfifo(saved / name)
    with pytest.raises(ValueError, match=f"{name}: not a regular file"):
        OursAgent.load(saved)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    result = subprocess.run(
        [*script("noisy-probe", "leaderboard.probe_cli"), str(run.root)], capture_output=True, text=True, env=env,
        timeout=120,
    )  # fmt: skip
    assert result.returncode == 2 and f"{name}: not a regular file" in result.stderr, result.stderr[-2000:]


def test_truncated_weights_or_another_envs_weights_name_the_checkpoint(tmp_path: Path) -> None:
    import gymnasium as gym

    from agents.ours import OursAgent

    config = dataclasses.replace(OursAgent.config_preset("debug"), device="cpu")
    OursAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0"), config).save(tmp_path / "dot")
    with pytest.raises(ValueError, match="do not fit this env and config"):
        OursAgent.load(tmp_path / "dot", env=gym.make("NoisySynthetic/Dot-diverse-v0", size=64))
    weights = tmp_path / "dot" / "agent.pt"
    weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])
    with pytest.raises(ValueError, match=r"agent\.pt: not readable as saved weights"):
        OursAgent.load(tmp_path / "dot")


def _spec(run: RunDir, **extra) -> RunSpec:
    return RunSpec(ENV_ID, "random", 0, SMOKE, str(run.root), progress=False, **extra)


def test_second_writer_is_refused(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    holder = RunLock(run.lock_path)
    assert holder.acquire() is None
    try:
        for force in (False, True):  # --force wipes results, never a live lock
            [result] = run_all([_spec(run, force=force)])
            assert result.state == "refused", result
            assert f"pid {os.getpid()}" in result.error
            # Only a taker given --force hears that it breaks no live lock (sweep 12: noisy-probe,
            # which has no --force, was told of one).
            assert ("--force does not break a live lock" in result.error) == force, result.error
        assert sorted(p.name for p in run.root.iterdir()) == ["writer.lock"]  # nothing of the second writer
        with pytest.raises(RunLockedError, match=str(os.getpid())):
            RunLock(run.lock_path).acquire()
    finally:
        holder.release()
    assert not run.lock_path.exists()


def test_noisy_probe_refused_by_a_live_lock_names_no_flag_it_lacks(tmp_path: Path) -> None:
    from leaderboard.probe_cli import add_reconstruction_numbers, probe_run_dir

    run = RunDir(tmp_path / "run")
    holder = RunLock(run.lock_path)
    assert holder.acquire() is None
    try:
        for call in (lambda: probe_run_dir(run, 2), lambda: add_reconstruction_numbers(run)):
            with pytest.raises(RunLockedError, match="wait for it to finish") as refused:
                call()
            assert "--force" not in str(refused.value)
    finally:
        holder.release()


@pytest.mark.parametrize("content", ["[" * 100_000 + "]" * 100_000, '{"pid": 1, "pad": "' + "x" * 70_000 + '"}'])
def test_a_lock_too_deep_or_large_to_be_ours_reads_as_unreadable(tmp_path: Path, content: str) -> None:
    """Sweep 13: a lock file nested 100,000 deep raised RecursionError out of ``holder`` (noisy-probe
    has no catch for it); one no writer of ours made is read as unreadable, never parsed in full."""
    run = RunDir(tmp_path / "run")
    run.root.mkdir()
    run.lock_path.write_text(content)
    assert RunLock(run.lock_path).holder() is None
    with pytest.raises(RunLockedError, match="being created by another writer"):  # fresh: not taken over yet
        RunLock(run.lock_path).acquire()


def test_dead_writers_lock_is_taken_over_with_a_warning(tmp_path: Path) -> None:
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    run = RunDir(tmp_path / "run")
    run.root.mkdir()
    started = "2026-01-01T00:00:00+0000"
    run.lock_path.write_text(json.dumps({"pid": gone.pid, "host": socket.gethostname(), "started": started}))
    [result] = run_all([_spec(run)])
    assert result.state == "done", result
    assert any(f"took over the lock of pid {gone.pid}" in p for p in result.problems)
    assert not run.lock_path.exists()  # released at the end


def test_lock_of_another_host_is_never_broken(tmp_path: Path) -> None:
    run = RunDir(tmp_path / "run")
    run.root.mkdir()
    run.lock_path.write_text(json.dumps({"pid": 1, "host": "elsewhere.example", "started": "then"}))
    [result] = run_all([_spec(run)])
    assert result.state == "refused" and "on host elsewhere.example" in result.error and "delete" in result.error


ARGS = (
    "--agent",
    "random",
    "--env",
    ENV_ID,
    "--allow-env-imports",
    "--protocol",
    "smoke",
    "--total-steps",
    "1200",
    "--eval-every",
    "200",
)


def test_two_noisy_eval_processes_never_interleave(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    slow = ("--env-kwarg", "step_delay=0.005", "--eval-episodes", "1", "--episode-steps", "40", "--no-progress")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    first = subprocess.Popen(
        [*script("noisy-eval", "leaderboard.harness.cli"), *ARGS, *slow, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    run = out / "support.tinyenv--HarnessTiny-v0" / "random" / "seed_0"
    deadline = time.time() + 120
    while not (run / "evals.jsonl").exists() and first.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    # The first run is held mid-way (stopped, still alive) while the second tries: on a loaded
    # machine it could otherwise finish before the second process has even started.
    os.killpg(first.pid, signal.SIGSTOP)
    try:
        second = noisy_eval(*ARGS, *slow, "--out", str(out), "--resume")
    finally:
        os.killpg(first.pid, signal.SIGCONT)
    _, err = first.communicate(timeout=240)
    assert first.returncode == 0, err[-2000:]
    assert second.returncode == 1 and "is being written by pid" in second.stderr, second.stderr[-2000:]
    steps = [r["env_step"] for r in read_jsonl(run / "evals.jsonl")[0]]
    assert steps == list(range(200, 1201, 200))  # every point once


def test_nan_return_is_flagged_and_left_out_of_aggregates(tmp_path: Path) -> None:
    for seed, final in enumerate([1.0, float("nan"), 3.0]):
        run = RunDir.for_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", seed)
        atomic_write_json(run.config_path, {"env_id": "NoisySynthetic/Dot-diverse-v0", "agent": "ours",
                                            "seed": seed, "protocol": SMOKE.to_dict()})  # fmt: skip
        append_jsonl(run.evals_path, {"env_step": 200, "mean": final, "returns": [final]})
    board = leaderboard(str(tmp_path), "--bootstrap-reps", "50")
    assert board.returncode == 0, board.stderr[-2000:]
    assert "| Dot | 2.00 ± 1.41‡1 |" in board.stdout
    assert "1 run(s) ended with a NaN or infinite return" in board.stdout
    assert "left out (NaN or infinite final return):" in board.stdout and "seed_1" in board.stdout
    assert "| ours | 0.100 |" in board.stdout  # the IQM of the two finite seeds over the max return (20)


def test_warnings_name_the_file_and_line(tmp_path: Path) -> None:
    run = RunDir.for_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0)
    atomic_write_json(run.config_path, {"env_id": "NoisySynthetic/Dot-diverse-v0", "agent": "ours",
                                        "seed": 0, "protocol": SMOKE.to_dict()})  # fmt: skip
    run.evals_path.write_text(
        '\n{"env_step": 100, "mean": 1}\n{"env_step": 200}\nnot json\n{"env_step": 200, "mean": 2}\n'
    )
    board = leaderboard(str(tmp_path), "--no-aggregates")
    assert f"{run.evals_path}:3: row lacks env_step/mean" in board.stderr
    assert f"{run.evals_path}:4: corrupt line skipped" in board.stderr
    assert np.isclose(float(board.stdout.split("| Dot | ")[1].split(" ")[0]), 2.0)


def _half_run(tmp_path: Path) -> RunDir:
    """A run killed after its last evaluation's checkpoint, before it said done: its rows, the
    checkpoint, the pointer to it and status "running" (a finished run is only read back)."""
    run = RunDir(tmp_path / "run")
    [result] = run_all([_spec(run)], workers=1)
    assert result.state == "done", result
    rows, _ = read_jsonl(run.evals_path)
    assert len(rows) == 2
    atomic_write_json(run.status_path, {"state": "running", "env_step": rows[-1]["env_step"]})
    return run


@pytest.mark.parametrize("damage", ["bad pointer value", "checkpoints deleted"])
def test_resume_never_deletes_rows_it_cannot_replace(tmp_path: Path, damage: str) -> None:
    import shutil

    run = _half_run(tmp_path)
    before = run.evals_path.read_text(), run.metrics_path.read_text() if run.metrics_path.exists() else ""
    if damage == "bad pointer value":
        pointer = json.loads(run.pointer_path.read_text())
        atomic_write_json(run.pointer_path, {**pointer, "env_step": "many"})
    else:
        shutil.rmtree(run.root / "checkpoints")
    [result] = run_all([_spec(run, resume=True)], workers=1)
    assert result.state == "refused", result
    assert "--force" in result.error and str(run.pointer_path) in result.error
    after = run.evals_path.read_text(), run.metrics_path.read_text() if run.metrics_path.exists() else ""
    assert after == before  # nothing deleted


def test_resume_goes_on_with_config_json_or_refuses(tmp_path: Path) -> None:
    run = _half_run(tmp_path)
    (first, pointer) = (run.evals_path.read_text(), json.loads(run.pointer_path.read_text()))
    saved = run.agent_path(pointer)
    state = json.loads(saved.read_text())
    state["config"]["seed"] = 99  # the checkpoint now says another config than config.json
    saved.write_text(json.dumps(state))
    [result] = run_all([_spec(run, resume=True)], workers=1)
    assert result.state == "refused" and "another agent config than config.json" in result.error, result
    assert "seed" in result.error and run.evals_path.read_text() == first


def test_a_run_whose_loss_turns_non_finite_fails_with_the_step_and_the_term(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from agents.adapters.random_agent import RandomAgent

    monkeypatch.setattr(RandomAgent, "metrics", lambda self: {"model_loss": float("nan"), "kl": 1.0})
    run = RunDir(tmp_path / "run")
    [result] = run_all([_spec(run)], workers=1)
    assert result.state == "failed", result
    assert "non-finite training loss at env step 100: model_loss=nan" in result.error
    assert json.loads(run.status_path.read_text())["state"] == "failed"


@pytest.mark.parametrize("damage", ["mistyped seed", "nested too deep", "fifo for evals"])
def test_one_bad_run_directory_is_listed_and_the_others_tabled(
    tmp_path: Path, damage: str, capsys: pytest.CaptureFixture
) -> None:
    from support.rundirs import make_run

    from leaderboard import cli

    runs = tmp_path / "runs"
    for seed in range(2):
        make_run(runs, "NoisyDMC/CheetahRun-diverse-v0", "ours", seed, 100.0 + seed)
    bad = make_run(runs, "NoisyDMC/WalkerRun-diverse-v0", "ours", 0, 50.0)
    if damage == "mistyped seed":
        bad.config_path.write_text(json.dumps(bad.read_config() | {"seed": "zero"}))
    elif damage == "nested too deep":
        bad.config_path.write_text(json.dumps(bad.read_config())[:-1] + ', "x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    else:
        bad.evals_path.unlink()
        os.mkfifo(bad.evals_path)  # reading it would block forever
    capsys.readouterr()
    code = cli.main([str(runs), "--bootstrap-reps", "50"])
    out = capsys.readouterr().out
    assert code == cli.SKIPPED_EXIT
    assert "| Cheetah Run |" in out and "Skipped run directories (unreadable):" in out
    assert str(bad.root) in out.split("Skipped run directories")[1]
