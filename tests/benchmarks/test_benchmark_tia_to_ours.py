"""benchmarks/tia_to_ours.py: the chain's runs, their report and the break it names."""

from __future__ import annotations

import importlib
import shutil
import sys
import types
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark
from support.set_runs import set_run_config, write_set_run

from leaderboard.rundir import CHECKPOINTS, RunDir


def _entry(*returns: float) -> dict:
    """A link whose seeds 0, 1, ... finished at ``returns``."""
    seeds = {str(seed): {"final_return": value} for seed, value in enumerate(returns)}
    return {"seeds": seeds, "change": f"change to {returns}"}


def test_the_break_is_the_largest_drop_between_neighbours_on_the_seeds_both_finished() -> None:
    script = load_benchmark("tia_to_ours")
    table = {"a": _entry(80.0), "b": _entry(75.0), "c": _entry(10.0), "d": _entry(12.0)}
    assert script.find_break(table) == {"link": "c", "after": "b", "drop": 65.0, "change": "change to (10.0,)",
                                        "seeds": ["0"]}  # fmt: skip
    assert script.find_break({"a": _entry(80.0), "b": _entry()}) is None
    # Three seeds of "a" (mean 30) against seed 0 of "b": seed 0 against seed 0, a rise, no break.
    assert script.find_break({"a": _entry(4.0, 1.0, 85.0), "b": _entry(8.0)}) is None
    assert script.find_break({"a": _entry(4.0, 90.0), "b": _entry(8.0, 20.0)})["drop"] == 33.0
    # A rise everywhere breaks nothing: no link is named, and the report says that none falls.
    rise = {"a": _entry(1.0), "b": _entry(5.0)}
    assert script.find_break(rise) is None
    assert "no link's mean final return falls" in script.verdict({"links": rise, "break": None})
    assert script.verdict({"links": {"a": _entry(1.0)}, "break": None}) == "break: none yet"
    assert "(seeds 0)" in script.verdict({"links": table, "break": script.find_break(table)})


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


CHAIN = ["--env", "NoisySynthetic/Dot-diverse-v0", "--links", "tia,tia-on-ours,ours", "--preset", "debug",
         "--seeds", "1", "--steps", "100", "--eval-every", "50", "--eval-episodes", "1",
         "--probe-episodes", "2"]  # fmt: skip


@pytest.fixture
def chain(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> types.SimpleNamespace:
    """The script on a hand-made set under ``tmp_path/runs``: ``spec(link)`` is the spec of its seed 0,
    ``written`` the --results files it would have written (none is)."""
    script = load_benchmark("tia_to_ours")
    results = importlib.import_module("results")  # load_benchmark put benchmarks/ on the path
    written: list = []
    monkeypatch.setattr(results, "write_result", lambda name, values: written.append((name, values)) or name)
    argv = [*CHAIN, "--out", str(tmp_path / "runs")]
    args = script.parse_args(argv)
    specs = {
        Path(spec.run_dir).parent.name: spec
        for spec in script.build_specs(args, script.select_links(args.links, args.preset))
    }
    return types.SimpleNamespace(script=script, argv=argv, written=written, spec=specs.__getitem__)


def _report(chain: types.SimpleNamespace) -> dict:
    args = chain.script.parse_args([*chain.argv, "--report-only"])
    return chain.script.report(args, chain.script.select_links(args.links, args.preset))


def test_report_only_counts_runs_finished_at_the_budget_with_the_final_at_that_step(
    chain: types.SimpleNamespace, capsys: pytest.CaptureFixture[str]
) -> None:
    """Rows written out of order give the final at the budget's step, not the last line's; a run
    done at half its budget is left out; a run of another budget is left out naming the difference."""
    write_set_run(chain.spec("tia"), evals=[{"env_step": 100, "mean": 40.0}, {"env_step": 50, "mean": 150.0}])
    half = chain.spec("tia-on-ours")
    write_set_run(half, evals=[{"env_step": 50, "mean": 10.0}], status={"state": "done", "env_step": 50})
    ours = chain.spec("ours")  # trained to 50 env steps: a run of another budget
    shorter = set_run_config(ours, protocol={**ours.protocol.to_dict(), "total_steps": 50})
    config = write_set_run(ours, evals=[{"env_step": 50, "mean": 2.0}], config=shorter).config_path
    result = _report(chain)
    err = capsys.readouterr().err
    tia = result["links"]["tia"]
    assert tia["seeds"]["0"]["final_return"] == 40.0 and tia["seeds"]["0"]["curve"] == [[50, 150.0], [100, 40.0]]
    assert result["links"]["tia-on-ours"]["seeds"] == {} and result["links"]["ours"]["seeds"] == {}
    assert f"{RunDir(half.run_dir).status_path}: done at env step 50" in err
    assert f"{config} records another run than the flags ask (protocol.total_steps: 50 != 100)" in err


def test_report_only_strings_bools_and_non_finite_returns_are_no_returns(
    chain: types.SimpleNamespace, capsys: pytest.CaptureFixture[str]
) -> None:
    """A mean "250.5" or true is no return (the run has none at the budget: left out, named), and
    a return that rose is named as no break."""
    write_set_run(chain.spec("tia"), evals=[{"env_step": 50, "mean": 1.0}, {"env_step": 100, "mean": "250.5"}])
    write_set_run(chain.spec("tia-on-ours"), evals=[{"env_step": 100, "mean": True}])
    write_set_run(chain.spec("ours"), evals=[{"env_step": 100, "mean": float("nan")}])
    result = _report(chain)
    err = capsys.readouterr().err
    assert all(entry["seeds"] == {} for entry in result["links"].values()), result
    assert "evals.jsonl:2: mean '250.5' is not a number" in err and "mean 'True' is not a number" in err
    assert "the mean at env step 100 is nan; run left out" in err
    write_set_run(chain.spec("tia"), evals=[{"env_step": 100, "mean": 10.0}])
    write_set_run(chain.spec("tia-on-ours"), evals=[{"env_step": 100, "mean": 150.0}])
    result = _report(chain)
    text = chain.script.render(result)
    assert result["break"] is None and "no link's mean final return falls" in text
    assert "nan" not in text  # a link not run shows - for its reconstruction, as for its probe
    assert "| s0 10.0 |" in text and "| s0 150.0 |" in text  # each return names its seed


def test_report_only_probe_values_that_are_no_finite_numbers_are_left_out_named(
    chain: types.SimpleNamespace, capsys: pytest.CaptureFixture[str]
) -> None:
    probe = {"supported": True, "episodes": 2.0, "r2_state_from_s": [0.5, 0.6], "r2_state_from_z": "0.9",
             "r2_noise_from_s": True, "r2_noise_from_z": 10**401, "mlp_r2_state_from_s": float("nan"),
             "mlp_r2_state_from_z": 0.25, "recon_mse_observation": float("inf")}  # fmt: skip
    run = write_set_run(chain.spec("tia"), probe=probe)
    means = _report(chain)["links"]["tia"]["means"]
    err = capsys.readouterr().err
    assert means == {"non-linear state_from_z": 0.25}
    for key in ("r2_state_from_s", "r2_state_from_z", "r2_noise_from_s", "r2_noise_from_z", "mlp_r2_state_from_s",
                "recon_mse_observation"):  # fmt: skip
        assert f"{run.probe_path}: {key} " in err, key


@pytest.mark.parametrize(
    ("damage", "file", "needle"),
    [
        ("status", "status.json", "a list, not a JSON object"),
        ("no mean", "evals.jsonl", "row lacks env_step/mean"),
        ("cpu", "evals.jsonl", "cpu_seconds 'abc' is not a finite number"),
        ("config", "config.json", "unreadable config"),
    ],
)
def test_report_only_names_the_file_of_a_damaged_run(
    damage: str, file: str, needle: str, chain: types.SimpleNamespace, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = chain.spec("tia")
    run = write_set_run(spec)
    if damage == "status":
        run.status_path.write_text('["done"]')
    elif damage == "no mean":
        run.evals_path.write_text('{"env_step": 100}\n')
    elif damage == "cpu":
        write_set_run(spec, evals=[{"env_step": 100, "mean": 3.0, "cpu_seconds": "abc"}])
    else:
        run.config_path.write_text("[1, 2")
    assert chain.script.main([*chain.argv, "--report-only"]) == 0
    err = capsys.readouterr().err
    assert f"{run.root / file}" in err and needle in err, err


def test_report_only_on_a_folder_without_runs_of_the_chain_is_an_error_writing_nothing(
    chain: types.SimpleNamespace, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [*CHAIN, "--report-only", "--results", "never_written"]
    for out in (tmp_path / "nowhere", tmp_path):
        assert chain.script.main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "holds no runs of the chain" in err and err.count("\n") == 1, err
    write_set_run(chain.spec("tia"), status={"state": "running", "env_step": 50})  # a run, none finished
    assert chain.script.main([*chain.argv, "--report-only", "--results", "never_written"]) == 2
    assert "no link has a run finished at 100 env steps" in capsys.readouterr().err
    assert chain.written == []


def test_a_module_env_id_is_refused_without_allow_env_imports(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "imported"
    (tmp_path / "planted_chain_module.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    script = load_benchmark("tia_to_ours")
    argv = ["--report-only", "--env", "planted_chain_module:Anything-v0", "--out", str(tmp_path / "runs")]
    assert script.main(argv) == 2
    err = capsys.readouterr().err
    assert "--allow-env-imports" in err and err.count("\n") == 1
    assert not marker.exists() and "planted_chain_module" not in sys.modules


def test_a_copied_seed_or_another_links_run_is_left_out_naming_what_differs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A copy of seed 0 in seed 1's folder counted twice, and tia-on-ours's run in the folder of
    ``ours`` (which overrides nothing) was counted as ``ours``."""
    script = load_benchmark("tia_to_ours")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--links", "tia-on-ours,ours", "--preset", "debug",
            "--seeds", "2", "--steps", "60", "--eval-every", "30", "--out", str(tmp_path / "runs")]  # fmt: skip
    argv.append("--report-only")
    args = script.parse_args(argv)
    links = script.select_links(args.links, args.preset)
    specs = script.specs_by_run(args, links)
    write_set_run(specs["tia-on-ours", 0])
    write_set_run(specs["tia-on-ours", 1], config=set_run_config(specs["tia-on-ours", 0]))  # seed 0's copy
    write_set_run(specs["ours", 0], config=set_run_config(specs["tia-on-ours", 0]))  # another link's run
    result = script.report(args, links)
    assert list(result["links"]["tia-on-ours"]["seeds"]) == ["0"]
    assert result["links"]["ours"]["seeds"] == {}
    err = capsys.readouterr().err
    assert "seed: 0 != 1" in err and "agent_config.encoder_per_part: True != False" in err


def test_a_seed_still_running_is_named_not_dropped_silently(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Sweep 16: a seed whose status said running vanished from the link's seeds without a word."""
    import json

    from support.script_checks import run_set_copy

    run_set_copy("tia-to-ours-debug-10k", tmp_path / "set")
    status = next((tmp_path / "set").glob("*/tia/seed_1/status.json"))
    status.write_text(json.dumps(json.loads(status.read_text()) | {"state": "running"}))
    assert load_benchmark("tia_to_ours").main(["--out", str(tmp_path / "set"), "--report-only", "--links", "tia"]) == 0
    assert f"{status.parent}: not finished (status.json: running); left out" in capsys.readouterr().err
