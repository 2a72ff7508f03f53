"""benchmarks/dmc_learning.py's curve over seeds, and the tables of scripts/learning_tables.py, on
inputs small enough to check by hand."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark, load_script
from support.script_checks import exit_code


def test_the_curve_is_over_the_seeds_that_reached_each_step() -> None:
    """A seed still running (at 20k) leaves a finished seed's later steps in the curve, each step
    counting its seeds (the steps every seed reached hid seed 0's 100k behind seed 1's 20k)."""
    script = load_benchmark("dmc_learning")
    runs = {
        0: {"env_steps": [10_000, 20_000, 30_000], "returns": [10.0, 30.0, 50.0]},
        1: {"env_steps": [10_000, 20_000], "returns": [20.0, 50.0]},
    }
    curve = script.agent_curve(runs)
    assert curve["env_steps"] == [10_000, 20_000, 30_000]
    assert curve["mean"] == [15.0, 40.0, 50.0]
    # The sample std over the seeds at the step, as every table prints it; 0 for one seed.
    assert curve["std"] == pytest.approx([50**0.5, 200**0.5, 0.0])
    assert (curve["min"], curve["max"], curve["seeds"]) == ([10.0, 30.0, 50.0], [20.0, 50.0, 50.0], [0, 1])
    assert curve["seeds_at_step"] == [2, 2, 1]


def _learning_result() -> dict:
    curve = {
        "env_steps": [10_000, 20_000], "mean": [15.0, 40.0], "std": [5.0, 10.0], "min": [10.0, 30.0],
        "max": [20.0, 50.0], "seeds": [0, 1], "published_mean": [16.3, 128.6],
        "fraction_of_published": [15.0 / 16.3, 40.0 / 128.6],
    }  # fmt: skip
    runs = {
        "0": {"env_steps": [10_000, 20_000], "returns": [10.0, 30.0], "cpu_seconds": 1800.0},
        "1": {"env_steps": [10_000, 20_000], "returns": [20.0, 50.0], "cpu_seconds": 3600.0},
    }
    return {
        "command": "python benchmarks/dmc_learning.py", "commit": "0123456789", "date": "2026-12-22",
        "machine": {"cpu": "test cpu", "cores": 2},
        "settings": {"preset": "cpu", "eval_episodes": 10, "eval_every": 10_000, "steps": 100_000, "seeds": [0, 1, 2],
                     "target_fraction": 0.5},
        "envs": {"NoisyDMC/CheetahRun-noiseless-v0": {"task": "CheetahRun",
                                                      "agents": {"ours": {"runs": runs, "curve": curve}}}},
    }  # fmt: skip


def test_a_figure_is_drawn_per_task_with_runs_and_none_for_a_task_without(tmp_path) -> None:
    script = load_benchmark("dmc_learning")
    envs = copy.deepcopy(_learning_result()["envs"])
    envs["NoisyDMC/CartpoleSwingup-noiseless-v0"] = {"task": "CartpoleSwingup", "agents": {}}
    written = script.draw(envs, tmp_path)
    assert [path.name for path in written] == ["CheetahRun.png"]
    assert sorted(path.name for path in tmp_path.iterdir()) == ["CheetahRun.png"]


def test_the_learning_table_says_the_fraction_of_published_and_the_target() -> None:
    tables = load_script("learning_tables")
    table = tables.dmc_learning_table("dmc_learning_cpu", _learning_result())
    lines = table.splitlines()
    first = next(line for line in lines if "| 10k |" in line)
    second = next(line for line in lines if "| 20k |" in line)
    assert "15.0 ± 5.0 (2)" in first and "16.3" in first and "0.92x" in first and "| met |" in first
    assert "40.0 ± 10.0 (2)" in second and "0.31x" in second and "not met" in second
    assert "1.00 at 20k" in second  # the largest run's CPU-hours, on the last row only
    assert "at 20k" not in first
    assert lines[0].startswith("`cpu` preset, fast visuals")
    trial = _learning_result()
    trial["settings"]["overrides"] = ["actor_lr=1e-4"]
    assert tables.dmc_learning_table("t", trial).startswith("`cpu` preset with `--set actor_lr=1e-4`, fast visuals")


def test_the_profile_table_gives_the_speedup_against_the_baseline() -> None:
    tables = load_script("learning_tables")
    phases = {"env": 0.1, "decoders forward": 0.3, "world-model backward and step": 0.5, "other": 0.1}
    entry = {"cpu_seconds_per_env_step": 0.05, "phase_shares": phases, "update_share": 0.8}
    result = {
        "command": "python benchmarks/run_profile.py", "commit": "0123456789", "date": "2026-12-22",
        "machine": {"cpu": "test cpu", "cores": 2},
        "setup": {"env": "NoisyDMC/CheetahRun-diverse-v0", "preset": "debug", "steps": 1500, "eval_every": 1500,
                  "eval_episodes": 2, "repeats": 1, "baseline": "abcdef0123"},
        "agents": {"ours": {"current": entry, "baseline": dict(entry, cpu_seconds_per_env_step=0.1), "speedup": 2.0}},
    }  # fmt: skip
    row = next(line for line in tables.run_profile_table("run_profile", result).splitlines() if "`ours`" in line)
    assert row.split(" | ")[1:5] == ["50.0", "100.0", "2.00x", "80%"]
    assert "world-model backward and step 50%, decoders forward 30%" in row
    changed = copy.deepcopy(result)
    changed["agents"]["ours"]["speedup"] = 1.5
    assert tables.run_profile_table("run_profile", changed) != tables.run_profile_table("run_profile", result)


@pytest.mark.parametrize("bad", [["--steps", "0"], ["--eval-every", "-1"], ["--workers", "0"]])
def test_counts_below_one_are_refused(bad: list[str]) -> None:
    with pytest.raises(SystemExit):
        load_benchmark("dmc_learning").parse_args(bad)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--out", "/dev/null"], "--out /dev/null is a file"),
        (["--results", "../escaped"], "--results takes a plain file name"),
        (["--env", "planted_module:Env-v0"], "--allow-env-imports"),
        (["--probe-episodes", "-3"], "--probe-episodes takes 0 (no probe) or 2 at least"),  # sweep 13
        (["--probe-episodes", "1"], "--probe-episodes takes 0 (no probe) or 2 at least"),
        (["--agents", "dreamerv3", "--set", "no_such_field=1"], "--agents dreamerv3 with --preset cpu and --set"),
        (["--agents", "ours", "--set", "actor_lr=1e-4", "--set", "actor_lr=3e-4"], "actor_lr is already given"),
    ],
)
def test_outputs_and_env_ids_are_checked_before_any_report(
    extra: list[str], needle: str, tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_benchmark("dmc_learning")
    assert exit_code(script.main, ["--report-only", "--out", str(tmp_path / "runs"), *extra]) == 2
    err = capsys.readouterr()
    errors = [line for line in err.err.splitlines() if not line.startswith(("usage:", " "))]  # argparse's usage
    assert len(errors) == 1 and needle in errors[0] and not err.out, err.err  # one line, no table printed


@pytest.mark.parametrize(
    ("spec", "needle"), [("notjson", "got no JSON object"), ('{"agent": "ours"}', "missing env, preset, steps")]
)
def test_the_profile_childs_spec_is_checked(spec: str, needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    """``--child`` is the script's own flag; given by hand it is a one-line error, not a traceback."""
    with pytest.raises(SystemExit) as stop:
        load_benchmark("run_profile").main(["--child", spec])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert needle in err and "run it without --child" in err and "Traceback" not in err


def test_a_trial_of_the_preset_reaches_every_run(tmp_path) -> None:
    """``--set`` (a trial): each run's spec carries it, so its config records it (and a run of the
    bare preset in the same folder is another run to ``set_runs.read_recorded``)."""
    script = load_benchmark("dmc_learning")
    args = script.parse_args(["--agents", "ours", "--seeds", "1", "--set", "actor_lr=1e-4", "--out", str(tmp_path)])
    args.agent_list, args.envs = ["ours"], list(script.ENVS)
    assert {spec.overrides for spec in script.build_specs(args)} == {(("actor_lr", "1e-4"),)}


def _trial(returns: list[float], steps: int, overrides: list[str], cpu_seconds: float = 1800.0) -> dict:
    result = copy.deepcopy(_learning_result())
    result["settings"] |= {"steps": steps, "overrides": overrides}
    env_steps = [10_000 * (i + 1) for i in range(len(returns))]
    run = {"env_steps": env_steps, "returns": returns, "cpu_seconds": cpu_seconds}
    agents = result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]
    agents["dreamerv3"] = {"runs": {"0": run}, "curve": agents.pop("ours")["curve"]}
    return result


def test_the_trials_table_puts_each_trial_beside_the_presets_run_up_to_the_trials_budget() -> None:
    tables = load_script("learning_tables")
    baseline = _trial([1.0, 2.0, 3.0], 30_000, [])  # a longer run: cut at the trials' 20k
    trials = {"a": _trial([10.0, 20.0], 20_000, ["actor_lr=1e-4"], cpu_seconds=7200.0)}
    table = tables.trials_table("base", baseline, trials, "NoisyDMC/CheetahRun-noiseless-v0", "dreamerv3", "0")
    lines = table.splitlines()
    assert "| run | 10k | 20k | CPU-hours at 20k |" in lines
    assert "| published (DreamerV3) | 16.3 | 128.6 |  |" in lines
    assert "| `cpu preset` | 1.0 | 2.0 |  |" in lines
    assert "| `--set actor_lr=1e-4` | 10.0 | 20.0 | 2.00 |" in lines
    short = {"a": _trial([10.0], 20_000, ["x=1"])}  # a trial that lost an evaluation
    with pytest.raises(
        ValueError, match=r"dmc_learning_cpu_trial_a\.json: evaluations at \[10000\] where the preset's run"
    ):
        tables.trials_table("base", baseline, short, "NoisyDMC/CheetahRun-noiseless-v0", "dreamerv3", "0")
    with pytest.raises(ValueError, match=r"base\.json: no run of dreamerv3 seed 1 .*its seeds: 0"):
        tables.trials_table("base", baseline, trials, "NoisyDMC/CheetahRun-noiseless-v0", "dreamerv3", "1")


def test_the_trials_figure_is_drawn_from_the_files_and_never_through_a_link(tmp_path) -> None:
    import json

    script = load_script("trial_figures")
    results = tmp_path / "results"
    results.mkdir()
    baseline = _trial([1.0, 2.0], 20_000, [])
    agents = baseline["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]
    agents["ours"] = copy.deepcopy(agents["dreamerv3"])
    (results / "dmc_learning_cpu_trial_debug_sizes.json").write_text(json.dumps(baseline))
    for agent, names in load_script("learning_tables").TRIALS.items():
        for name in names:
            trial = _trial([3.0, 4.0], 20_000, [f"{name}=1"])
            runs = trial["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]
            runs[agent] = runs.pop("dreamerv3")
            (results / f"dmc_learning_cpu_trial_{name}.json").write_text(json.dumps(trial))
    out = tmp_path / "figures"
    assert script.main(["--results", str(results), "--out", str(out)]) == 0
    agents = list(load_script("learning_tables").TRIALS)
    assert sorted(p.name for p in out.iterdir()) == sorted(f"CheetahRun_{agent}.png" for agent in agents)
    (out / f"CheetahRun_{agents[-1]}.png").unlink()
    (out / f"CheetahRun_{agents[-1]}.png").symlink_to(tmp_path / "elsewhere.png")
    assert script.main(["--results", str(results), "--out", str(out)]) == 2
    assert not (tmp_path / "elsewhere.png").exists()


def test_a_failed_run_and_a_negative_cpu_time_are_named_in_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 16: a run whose status says failed was tabled like a clean one, and cpu_seconds -5
    went into the result file."""
    import json

    from support.script_checks import run_set_copy

    relative = "NoisyDMC__CheetahRun-noiseless-v0/ours/seed_0"
    run = run_set_copy(f"dmc-learning-cpu-trials/debug-sizes/{relative}", tmp_path / relative)
    status = json.loads((run / "status.json").read_text())
    (run / "status.json").write_text(json.dumps(status | {"state": "failed", "error": "x"}))
    rows = [json.loads(line) for line in (run / "evals.jsonl").read_text().splitlines()]
    rows[-1]["cpu_seconds"] = -5.0
    (run / "evals.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    argv = ["--report-only", "--out", str(tmp_path), "--agents", "ours", "--env", "NoisyDMC/CheetahRun-noiseless-v0",
            "--seeds", "0,", "--set", "deterministic_size=32", "--set", "hidden_size=64"]  # fmt: skip
    load_benchmark("dmc_learning").main(argv)
    err = capsys.readouterr().err
    assert "status.json: the run failed" in err
    assert "cpu_seconds -5 is negative, which no time is; recorded as none" in err


def test_the_schedule_line_names_the_sizes_a_run_recorded_and_only_those() -> None:
    tables = load_script("learning_tables")
    schedule = dict(train_steps=15, batch_size=16, sequence_length=16, train_every=100, prefill=500, discount=0.99,
                    imagination_horizon=15)  # fmt: skip
    result = _trial([1.0], 10_000, [])
    run = result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["dreamerv3"]["runs"]["0"]
    run["config"] = schedule | {"deterministic_size": 128, "hidden_size": 64}
    line = "- `dreamerv3`: 15 updates of 16 x 16 every 100 env steps after 500 random steps, gamma 0.99, horizon 15"
    assert tables.schedules(result) == [f"{line}, a belief of 128 and hidden layers of 64.", ""]
    run["config"] = schedule  # a file written before the sizes were recorded
    assert tables.schedules(result) == [f"{line}.", ""]


@pytest.mark.parametrize(("damage", "message"), [
    ("negative cost", "cpu_seconds is -1000000000.0, not at least 0"),
    ("budget a string", 'steps is "100k", not a whole number'),
    ("overrides a string", "settings.overrides is 'actor_lr=1e-4', not a list of KEY=VALUE strings"),
])  # fmt: skip
def test_the_learning_table_refuses_numbers_no_run_measured(damage: str, message: str) -> None:
    """Sweep 17: a cost of -1e9 s went into the docs as -277777.78 CPU-hours, a budget of "100k"
    as it stood, and overrides given as a string were spelled out letter by letter."""
    tables = load_script("learning_tables")
    result = _learning_result()
    if damage == "negative cost":
        result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["ours"]["runs"]["0"]["cpu_seconds"] = -1e9
    elif damage == "budget a string":
        result["settings"]["steps"] = "100k"
    else:
        result["settings"]["overrides"] = "actor_lr=1e-4"
    with pytest.raises(ValueError, match=re.escape(message)):
        tables.dmc_learning_table("x", result)


def test_a_result_files_strings_cannot_add_a_row_or_a_cell_to_the_learning_table() -> None:
    """Sweep 17: a task of ``Cheetah|Run`` and a newline went into the docs raw, forging a row."""
    tables = load_script("learning_tables")
    result = _learning_result()
    result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["task"] = "Cheetah|Run\n| x"
    agents = result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]
    agents["a|`b"] = agents.pop("ours")
    table = tables.dmc_learning_table("x", result)
    rows = [line for line in table.splitlines() if line.startswith("|")]
    assert len(rows) == 2 + 2  # the header, its rule and the two evaluation steps
    assert all(row.count(" | ") == 7 for row in rows[2:]), rows
    assert "`Cheetah\\|Run \\| x`" in rows[2] and "``a\\|`b``" in rows[2]


def test_an_unfinished_run_is_named_in_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Sweep 17: a run short of the asked budget was tabled with no word (noisy-leaderboard names it)."""
    import json

    from support.script_checks import run_set_copy

    relative = "NoisyDMC__CheetahRun-noiseless-v0/ours/seed_0"
    run = run_set_copy(f"dmc-learning-cpu-trials/debug-sizes/{relative}", tmp_path / relative)
    status = json.loads((run / "status.json").read_text())
    (run / "status.json").write_text(json.dumps(status | {"state": "running"}))
    rows = (run / "evals.jsonl").read_text().splitlines(keepends=True)
    (run / "evals.jsonl").write_text("".join(rows[:-3]))
    argv = ["--report-only", "--out", str(tmp_path), "--agents", "ours", "--env", "NoisyDMC/CheetahRun-noiseless-v0",
            "--seeds", "0,", "--set", "deterministic_size=32", "--set", "hidden_size=64"]  # fmt: skip
    load_benchmark("dmc_learning").main(argv)
    assert "status.json: the run is running at 70000 of 100000 env steps; its curve is its rows so far" in (
        capsys.readouterr().err
    )


def test_a_finished_run_is_reported_without_a_warning(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Sweep 18: the check for unfinished runs took the rows' numpy array as a truth value and
    stopped the report of every finished run."""
    from support.script_checks import run_set_copy

    relative = "NoisyDMC__CheetahRun-noiseless-v0/ours/seed_0"
    run_set_copy(f"dmc-learning-cpu-trials/debug-sizes/{relative}", tmp_path / relative)
    argv = ["--report-only", "--out", str(tmp_path), "--agents", "ours", "--env", "NoisyDMC/CheetahRun-noiseless-v0",
            "--seeds", "0,", "--set", "deterministic_size=32", "--set", "hidden_size=64"]  # fmt: skip
    assert load_benchmark("dmc_learning").main(argv) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err and "| ours | 100000 | 217.2 ± 0.0 (1) |" in captured.out, captured


def test_the_pages_final_scores_take_the_seeds_that_reached_the_last_step() -> None:
    """With curves over the seeds that reached each step, a seed still running has no return at
    the curve's last step: the page's aggregates leave it out instead of failing."""
    from leaderboard.results_learning import final_scores

    script = load_benchmark("dmc_learning")
    runs = {"0": {"env_steps": [10_000, 20_000], "returns": [100.0, 500.0]},
            "1": {"env_steps": [10_000], "returns": [200.0]}}  # fmt: skip
    envs = {"NoisyDMC/CheetahRun-noiseless-v0": {"task": "CheetahRun", "agents": {
        "ours": {"runs": runs, "curve": script.agent_curve(runs)}}}}  # fmt: skip
    scores, tops = final_scores(envs)
    assert scores == {("ours", "CheetahRun"): [0.5]} and tops == {1000.0}


def test_a_curves_legend_says_how_many_seeds_reach_its_end() -> None:
    script = load_benchmark("dmc_learning")
    runs = {0: {"env_steps": [10_000, 20_000], "returns": [1.0, 2.0]}, 1: {"env_steps": [10_000], "returns": [3.0]}}
    assert script.curve_label("ours", script.agent_curve(runs)) == "ours (2 seeds, 1 at 20k)"
    assert script.curve_label("ours", script.agent_curve({0: runs[0]})) == "ours (1 seed)"


def test_a_copy_under_another_seed_counts_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Sweep 19: a copy of seed 0 whose config names seed 1 made the 100k row "(2)" seeds."""
    import json
    import shutil

    from support.script_checks import run_set_copy

    relative = "NoisyDMC__CheetahRun-noiseless-v0/ours/seed_0"
    run = run_set_copy(f"dmc-learning-cpu-100k/{relative}", tmp_path / relative)
    copy = run.parent / "seed_1"
    shutil.copytree(run, copy)
    config = json.loads((copy / "config.json").read_text())
    config["seed"] = config["agent_config"]["seed"] = 1
    (copy / "config.json").write_text(json.dumps(config))
    argv = ["--report-only", "--out", str(tmp_path), "--agents", "ours", "--env", "NoisyDMC/CheetahRun-noiseless-v0",
            "--seeds", "0,1"]  # fmt: skip
    assert load_benchmark("dmc_learning").main(argv) == 0
    captured = capsys.readouterr()
    assert f"{copy}: a copy of seed 0's run" in captured.err
    assert "| ours | 100000 | 170.9 ± 0.0 (1) |" in captured.out
