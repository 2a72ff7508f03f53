"""Sweep 10: ``--seeds`` refuses an empty entry, ``--set`` and ``--env-kwarg`` refuse a key given
twice (before any run folder), and a probe.json that is no JSON object counts as missing, so a
resume of a finished run fits the probe again."""

from __future__ import annotations

import argparse
import json
import os
import shutil
from pathlib import Path

import pytest
from support.harness_runs import copy_run, finish_random_run, make_specs, random_spec, spec_error

from leaderboard import cli_checks
from leaderboard.harness import cli
from leaderboard.harness.arguments import check_keys_once, parse_seeds
from leaderboard.harness.protocol import get_protocol
from leaderboard.harness.workers import RunSpec, execute_run
from leaderboard.rundir import RunDir

DOT = "NoisySynthetic/Dot-diverse-v0"
BASE = ("--env", DOT, "--protocol", "smoke", "--eval-episodes", "1", "--agent", "random")
BASE += ("--probe-episodes", "0", "--no-progress", "--eval-workers", "1")
# The random agent has no world model: its probe is a cheap ``supported: false`` row, still a probe.json.
PROTOCOL = get_protocol("smoke", total_steps=400, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=2)


# finding 1: an empty --seeds entry ----------------------------------------------------------------


@pytest.mark.parametrize("text", ["0,,1", ",3", ",", "0, ,1", "0,1,,", " , "])
def test_an_empty_seed_entry_is_refused(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError) as caught:
        parse_seeds(text)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"--seeds {text}: an empty entry"), message
    assert "(0,4,7; 5, for seed 5 alone)" in message and "count (3)" in message  # the way out
    with pytest.raises(argparse.ArgumentTypeError):
        cli_checks.seeds(text)  # the benchmarks' rule is the same one


def test_the_cli_refuses_an_empty_seed_entry_before_any_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args([*BASE, "--seeds", "0,,1", "--out", str(tmp_path / "runs")])
    assert "--seeds 0,,1: an empty entry" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_seed_lists_without_an_empty_entry_still_parse() -> None:
    assert parse_seeds("0,4,7") == [0, 4, 7]
    assert parse_seeds("0, 1") == [0, 1]  # a space beside a comma is no empty entry
    assert parse_seeds("3") == [0, 1, 2]
    assert parse_seeds("5,") == [5]  # one trailing comma: how a list of one seed is written
    assert parse_seeds("0,1,") == [0, 1]


# finding 2: a key given twice -----------------------------------------------------------------------


def test_an_env_kwarg_given_twice_is_refused_naming_both_values(tmp_path: Path) -> None:
    message = spec_error(tmp_path, *BASE, "--seeds", "1", "--env-kwarg", "size=16", "--env-kwarg", "size=20")
    assert message.startswith("--env-kwarg size=20: size is already given as size=16"), message
    assert "give each key once" in message


def test_a_set_key_given_twice_is_refused_naming_both_values(tmp_path: Path) -> None:
    args = ("--seeds", "1", "--agent", "ours", "--set", "model_lr=1e-3", "--set", "model_lr=2e-3")
    message = spec_error(tmp_path, *BASE, *args)
    assert message.startswith("--set model_lr=2e-3: model_lr is already given as model_lr=1e-3"), message
    assert "give each key once" in message


def test_distinct_keys_and_one_key_in_each_flag_pass() -> None:
    check_keys_once("--set", [("model_lr", "1e-3"), ("actor_lr", "1e-4")])
    check_keys_once("--env-kwarg", [("size", "16")])
    with pytest.raises(ValueError, match=r"^--set a=1: a is already given as a=1 "):
        check_keys_once("--set", [("a", "1"), ("a", "1")])  # the same value twice is still one too many


def test_distinct_env_kwargs_still_makemake_specs(tmp_path: Path) -> None:
    (spec,) = make_specs(tmp_path, *BASE, "--seeds", "1", "--env-kwarg", "size=16", "--env-kwarg", "num_distractors=1")
    assert dict(spec.env_kwargs) == {"size": 16, "num_distractors": 1}


# finding 3: a corrupt probe.json ------------------------------------------------------------------


def _spec(run: RunDir, **extra: object) -> RunSpec:
    return random_spec(run, PROTOCOL, **extra)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> RunDir:
    run = finish_random_run(tmp_path_factory.mktemp("finished"), PROTOCOL)
    assert isinstance(run.read_probe(), dict)
    return run


@pytest.fixture
def run(finished_run: RunDir, tmp_path: Path) -> RunDir:
    """A fresh copy of the finished run (each test tampers with its own)."""
    return copy_run(finished_run, tmp_path)


@pytest.mark.parametrize("content", ['{"broken', "[1, 2]", "", "null"])
def test_a_probe_that_is_no_json_object_is_fitted_again_on_resume(run: RunDir, content: str) -> None:
    good = run.read_probe()
    assert run.finished(run.read_config(), 400, 2)
    run.probe_path.write_text(content)
    assert not run.probe_readable(400)
    assert not run.finished(run.read_config(), 400, 2)  # not read back as done without its probe
    assert run.finished(run.read_config(), 400, 0)  # a protocol without a probe does not need one
    result = execute_run(_spec(run, resume=True))
    assert (result.state, result.env_steps) == ("done", 400), result
    assert run.read_probe() == good  # refitted at the same step
    assert run.finished(run.read_config(), 400, 2)


def test_a_missing_probe_is_still_fitted_again(run: RunDir) -> None:
    run.probe_path.unlink()
    assert not run.probe_readable(400) and not run.finished(run.read_config(), 400, 2)
    assert execute_run(_spec(run, resume=True)).state == "done"
    assert run.probe_readable(400)


def test_a_readable_probe_is_kept(run: RunDir) -> None:
    assert run.probe_readable(400)
    before = run.probe_path.read_text()
    assert execute_run(_spec(run, resume=True)).state == "done"
    assert run.probe_path.read_text() == before


def test_a_linked_probe_is_still_refused(run: RunDir, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere.json"
    shutil.move(run.probe_path, elsewhere)
    run.probe_path.symlink_to(elsewhere)
    before = elsewhere.read_text()
    assert not run.probe_readable(400)  # read_probe does not follow it
    result = execute_run(_spec(run, resume=True))
    assert result.state == "refused" and f"{run.probe_path} is a link" in result.error, result
    assert elsewhere.read_text() == before and run.probe_path.is_symlink()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_probe_is_still_refused(run: RunDir) -> None:
    run.probe_path.unlink()
    os.mkfifo(run.probe_path)
    assert not run.probe_readable(400)  # not opened: a reader would block
    result = execute_run(_spec(run, resume=True))
    assert result.state == "refused" and f"{run.probe_path} is not a regular file" in result.error, result


# sweep 11, finding 1: a probe of an earlier step ----------------------------------------------------


def test_a_probe_of_an_earlier_step_is_fitted_again_on_resume(run: RunDir) -> None:
    """A probe noisy-probe fitted on a stopped run's checkpoint at step 200 was kept by the resume
    that finished the run at 400: the set read a mid-run probe as the final agent's."""
    good = run.read_probe()
    run.probe_path.write_text(json.dumps({**good, "env_step": 200}))
    assert not run.probe_readable(400) and run.probe_readable(200)
    assert not run.finished(run.read_config(), 400, 2)
    assert execute_run(_spec(run, resume=True)).state == "done"
    assert run.read_probe() == good


def test_noisy_probe_refuses_a_run_a_live_writer_holds(run: RunDir) -> None:
    """noisy-probe wrote probe.json into a run noisy-eval was still training."""
    from leaderboard.probe_cli import add_reconstruction_numbers, probe_run_dir
    from leaderboard.runlock import RunLock, RunLockedError

    before = run.probe_path.read_text()
    with RunLock(run.lock_path):  # this process stands for the live writer
        for probe in (lambda: probe_run_dir(run, episodes=2), lambda: add_reconstruction_numbers(run)):
            with pytest.raises(RunLockedError, match="is being written by pid"):
                probe()
    assert run.probe_path.read_text() == before


# sweep 11, a suspicion confirmed: an --sb3-zip that is no zip --------------------------------------


@pytest.mark.parametrize(("kind", "needle"), [("text", "is not a zip file"), ("folder", "is not a regular file")])
def test_an_sb3_zip_that_is_no_zip_is_refused_before_any_folder(tmp_path: Path, kind: str, needle: str) -> None:
    """A text file failed at the run's start with the advice to pass another --sb3-algo; a folder
    read as "no such file"."""
    given = tmp_path / "model.zip"
    given.mkdir() if kind == "folder" else given.write_text("not a zip")
    message = spec_error(tmp_path, *BASE, "--eval-only", "--trust-sb3-zip", "--sb3-zip", str(given))
    assert message.startswith(f"--sb3-zip {given} {needle}"), message
