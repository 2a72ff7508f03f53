"""benchmarks/tia_to_ours.py: the chain's runs, their report and the break it names."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark

from leaderboard.rundir import CHECKPOINTS, RunDir


def _entry(mean: float | None) -> dict:
    return {"return_mean": mean, "change": f"change to {mean}"}


def test_the_break_is_the_largest_drop_between_neighbours_with_results() -> None:
    find_break = load_benchmark("tia_to_ours").find_break
    table = {"a": _entry(80.0), "b": _entry(75.0), "c": _entry(10.0), "d": _entry(12.0)}
    assert find_break(table) == {"link": "c", "after": "b", "drop": 65.0, "change": "change to 10.0"}
    assert find_break({"a": _entry(80.0), "b": _entry(None)}) is None
    # A rise everywhere: the smallest fall (a negative drop) is still named, with its sign.
    assert find_break({"a": _entry(1.0), "b": _entry(5.0)})["drop"] == -4.0


def test_unknown_links_are_refused_naming_the_choices() -> None:
    script = load_benchmark("tia_to_ours")
    with pytest.raises(ValueError, match="one-encoder"):
        script.select_links("tia,nope", "debug")
    assert [link.name for link in script.select_links("ours,tia,ours", "debug")] == ["ours", "tia"]


def test_the_chain_runs_and_is_reported_again_without_its_checkpoints(tmp_path: Path) -> None:
    script = load_benchmark("tia_to_ours")
    out = tmp_path / "runs"
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--links", "tia,tia-on-ours,ours", "--preset", "debug"]
    argv += ["--seeds", "1", "--steps", "60", "--eval-every", "30", "--eval-episodes", "1", "--probe-episodes", "2"]
    argv += ["--out", str(out), "--workers", "1"]
    assert script.main(argv) == 0
    runs = {run.root.parent.name: run for run in RunDir.find(out)}
    assert set(runs) == {"tia", "tia-on-ours", "ours"}
    assert runs["tia"].read_config()["agent"] == "tia"
    first = runs["tia-on-ours"].read_config()["agent_config"]
    assert (first["encoder_per_part"], first["posterior"]) == (True, "independent")
    assert runs["ours"].read_config()["agent_config"]["posterior"] == "structured"
    for run in runs.values():
        shutil.rmtree(run.root / CHECKPOINTS)
    args = script.parse_args([*argv, "--report-only"])
    result = script.report(args, script.select_links(args.links, args.preset))
    assert list(result["links"]) == ["tia", "tia-on-ours", "ours"]
    for entry in result["links"].values():
        assert list(entry["seeds"]) == ["0"] and [step for step, _ in entry["seeds"]["0"]["curve"]] == [30, 60]
        assert {"linear state_from_s", "non-linear noise_from_z"} <= set(entry["means"])
    assert result["break"] is not None
    assert script.main([*argv, "--resume"]) == 0  # finished runs: read back, nothing trained
