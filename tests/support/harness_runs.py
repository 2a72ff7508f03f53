"""noisy-eval's specs from flags, the one-line error of flags it refuses, a finished run of the
random agent and fresh copies of it, for the harness's tests."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from leaderboard.harness import cli
from leaderboard.harness.protocol import Protocol
from leaderboard.harness.workers import RunSpec, execute_run
from leaderboard.rundir import RunDir
from support.tinyenv import ENV_ID


def make_specs(tmp_path: Path, *args: str) -> list[RunSpec]:
    """The runs ``noisy-eval ARGS --out tmp_path/runs`` would make (no folder is made)."""
    return cli.make_specs(cli.build_parser().parse_args([*args, "--out", str(tmp_path / "runs")]))


def spec_error(tmp_path: Path, *args: str) -> str:
    """The ValueError of flags ``make_specs`` refuses: one line, and no run folder made."""
    with pytest.raises(ValueError) as caught:
        make_specs(tmp_path, *args)
    message = str(caught.value)
    assert "\n" not in message, message
    assert not (tmp_path / "runs").exists()
    return message


def random_spec(run: RunDir, protocol: Protocol, **extra: object) -> RunSpec:
    """The random agent's run of the tiny env (``support.tinyenv``) into ``run`` under ``protocol``."""
    return RunSpec(ENV_ID, "random", 0, protocol, str(run.root), progress=False, **extra)  # type: ignore[arg-type]


def finish_random_run(folder: Path, protocol: Protocol) -> RunDir:
    """``random_spec``'s run trained to its end in ``folder/run`` (a module's finished run to copy)."""
    run = RunDir(folder / "run")
    assert execute_run(random_spec(run, protocol)).state == "done"
    return run


def copy_run(finished: RunDir, tmp_path: Path) -> RunDir:
    """A fresh copy of ``finished`` (each test tampers with its own), without its writer's lock."""
    copy = RunDir(tmp_path / "copy")
    shutil.copytree(finished.root, copy.root)
    (copy.root / "writer.lock").unlink(missing_ok=True)
    return copy
