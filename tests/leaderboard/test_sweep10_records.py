"""Sweep 10: a run's records of the envs it made (their specs and noise setups, test and train)
must say the setup its label says, or the run is skipped naming both; and ``module:ID`` is the
ID's own run, one row and one seed with the plain spelling's."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from leaderboard.harness.protocol import get_protocol
from leaderboard.records import distinct_runs, load_runs, read_run
from leaderboard.rundir import RunDir
from noisy_control.fileio import append_jsonl, atomic_write_json

DOT = "NoisySynthetic/Dot-diverse-v0"  # 4 distractors, a fixed target, 32 px


def _run(tmp_path: Path, env_id: str = DOT, agent: str = "ours", **config: Any) -> RunDir:
    """A finished smoke run of ``env_id`` (rows at 500 and 1000, 2 episodes each) with ``config``."""
    run = RunDir.for_run(tmp_path, env_id.rsplit(":", 1)[-1], agent, 0)
    protocol = get_protocol("smoke").to_dict()
    atomic_write_json(run.config_path, {"env_id": env_id, "agent": agent, "seed": 0, "protocol": protocol} | config)
    for step in (500, 1000):
        append_jsonl(run.evals_path, {"env_step": step, "mean": 20.0, "returns": [20.0, 20.0]})
    return run


def _spec(split: str = "test", env_id: str = DOT, **kwargs: Any) -> dict[str, Any]:
    return {"id": env_id, "kwargs": {"episode_length": 100, "split": split, "num_distractors": None, **kwargs}}


@pytest.mark.parametrize(
    ("config", "needle"),
    [
        ({"test_env_spec": _spec(num_distractors=0)}, "test_env_spec records num_distractors=0"),
        ({"test_noise_setup": {"num_distractors": 0}}, "test_noise_setup records num_distractors=0"),
        ({"test_env_spec": _spec(variant="uniform")}, 'test_env_spec records variant="uniform"'),
        ({"test_env_spec": _spec(size=16)}, "test_env_spec records size=16"),
        ({"test_noise_setup": {"random_target": True}}, "test_noise_setup records random_target=true"),
        ({"train_env_spec": _spec("test")}, "train_env_spec records split 'test', but the run's protocol train_split"),
        ({"train_env_spec": _spec("train", "NoisySynthetic/Dot-uniform-v0")}, "train_env_spec records id"),
        ({"env_kwargs": {"num_distractors": 0}, "test_noise_setup": {"num_distractors": 4}},
         "test_noise_setup records num_distractors=4"),
    ],
)  # fmt: skip
def test_an_env_record_of_another_setup_than_the_label_skips_the_run(tmp_path: Path, config: dict, needle: str) -> None:
    read, problems = read_run(_run(tmp_path, **config))
    assert read is None and len(problems) == 1 and needle in problems[0], problems


def test_the_records_the_harness_writes_still_read(tmp_path: Path) -> None:
    """None in a spec is the variant's setting (the setup records it resolved); size 32 is [32, 32]."""
    config = {"test_env_spec": _spec(), "train_env_spec": _spec("train"), "env_kwargs": {"num_distractors": 2},
              "test_noise_setup": {"num_distractors": 2, "size": [32, 32], "split": "test"}}  # fmt: skip
    read, problems = read_run(_run(tmp_path, **config))
    assert read is not None and read.setup == "num_distractors=2", problems


def test_the_module_form_of_an_id_is_that_ids_run(tmp_path: Path) -> None:
    """``noisy_control:NoisySynthetic/Dot-diverse-v0`` was tabled apart, under "other envs", as raw
    returns, with the same seed counted again in the plain ID's table."""
    _run(tmp_path / "a", "noisy_control:" + DOT, "random")
    _run(tmp_path / "b", DOT, "random")
    runs, problems = load_runs(tmp_path)
    assert {run.env_id for run in runs} == {DOT} and problems == []
    kept, warnings = distinct_runs(runs)
    assert len(kept) == 1 and len(warnings) == 1, (kept, warnings)


def test_a_keyword_the_env_does_not_take_skips_the_run(tmp_path: Path) -> None:
    """Sweep 11: gymnasium.make refuses it, so no such run ran; it was tabled as "Dot [k=v]"."""
    read, problems = read_run(_run(tmp_path, env_kwargs={"no_such_keyword": 1}))
    assert read is None and "'no_such_keyword' is no keyword of NoisySynthetic/Dot-diverse-v0" in problems[0]
    assert read_run(_run(tmp_path / "b", env_kwargs={"render_mode": "rgb_array"}))[0] is not None


def test_a_module_form_id_in_the_spec_is_named_as_what_it_stands_for(tmp_path: Path) -> None:
    """Sweep 15: env_id and the spec both 'mod:ID' read "records id 'mod:ID', but env_id is 'mod:ID'"."""
    env_id = "some_module:" + DOT
    read, problems = read_run(_run(tmp_path, env_id, test_env_spec=_spec(env_id=env_id)))
    assert read is None and f"(the ID {DOT!r} after its module part)" in problems[0], problems


def test_a_return_just_past_the_episodes_bound_is_not_printed_as_the_bound(tmp_path: Path) -> None:
    """Sweep 15: 100.00001 over a 100-step episode read "return 100 is outside ... (0 to 100 ...)"."""
    run = _run(tmp_path)
    run.evals_path.write_text(json.dumps({"env_step": 500, "mean": 100.00001, "returns": [100.00001] * 2}) + "\n")
    read, problems = read_run(run)
    assert read is None and "return 100.00001 is outside what an episode can pay" in problems[0], problems
