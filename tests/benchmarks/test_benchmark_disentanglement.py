"""benchmarks/disentanglement.py draws the table-5 figures of the runs it reports (``--figures``)."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark


def test_figures_are_drawn_from_the_runs_folder_into_the_given_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    drawn = []
    fake = types.ModuleType("table5_figures")
    fake.write_figures = lambda runs, out, **_: drawn.append((runs, out)) or []
    monkeypatch.setitem(sys.modules, "table5_figures", fake)
    script = load_benchmark("disentanglement")
    (tmp_path / "runs").mkdir()  # a set's folder, its runs not there
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "100"]
    argv += ["--out", str(tmp_path / "runs"), "--probe-missing", "--figures", str(tmp_path / "figures")]
    assert script.main(argv) == 1  # no finished run: reported as missing, and the figures still asked for
    assert "ours seed 0: missing: no finished run at this budget in --out" in capsys.readouterr().err
    assert drawn == [(tmp_path / "runs", tmp_path / "figures")]
    assert script.main(argv[:-2]) == 1 and len(drawn) == 1  # without the flag: no figures


def test_probe_missing_fits_again_a_probe_of_another_step_or_episode_count() -> None:
    stale = load_benchmark("set_probes").stale_probe
    probe = {"supported": True, "env_step": 100, "episodes": 30.0, "recon_mse_observation": 0.1}
    assert not stale(probe, 100, 30)
    assert stale(None, 100, 30) and stale(probe, 200, 30) and stale(probe, 100, 10)
    # Without the reconstruction numbers: they are added, the fits stand.
    assert not stale({k: v for k, v in probe.items() if k != "recon_mse_observation"}, 100, 30)
    assert not stale({"supported": False, "env_step": 50}, 100, 10)  # no world model: nothing to fit
    assert not stale({**probe, "episodes": 2.0}, 100, 1)  # the probe holds out episodes: 2 at least


def test_a_finished_set_kept_without_checkpoints_is_reported_and_not_trained_again(tmp_path: Path) -> None:
    """A set committed without its checkpoints: ``--probe-missing`` reports its runs, ``--resume``
    reads them back (both exit 0: nothing missing, nothing failed)."""
    import shutil

    from leaderboard.rundir import CHECKPOINTS, RunDir

    script = load_benchmark("disentanglement")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "60"]
    argv += ["--probe-episodes", "2", "--eval-episodes", "1", "--out", str(tmp_path / "runs"), "--workers", "1"]
    assert script.main(argv) == 0
    runs = list(RunDir.find(tmp_path / "runs"))
    assert len(runs) == 2  # ours and the random policy
    for run in runs:
        shutil.rmtree(run.root / CHECKPOINTS)
    before = {run.root: run.evals_path.read_text() for run in runs}
    figures = tmp_path / "figures"
    assert script.main([*argv, "--probe-missing", "--figures", str(figures)]) == 0
    # The learning curves need no checkpoint (the table-5 figures do: none drawn, the report stands).
    assert sorted(path.name for path in figures.iterdir()) == ["learning_Dot-diverse-v0.png"]
    assert script.main([*argv, "--resume"]) == 0
    assert {run.root: run.evals_path.read_text() for run in runs} == before


DOT = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "100", "--eval-every",
       "50", "--probe-episodes", "2", "--without-random", "--probe-missing", "--json"]  # fmt: skip


def _set(tmp_path: Path) -> tuple[types.ModuleType, list[str], object]:
    """The script, its argv on ``tmp_path/runs`` and the spec of its one run (ours, seed 0), with
    the pixel reference already measured (so no env is built)."""
    import json

    from agents.probe import probe_episode_count

    script = load_benchmark("disentanglement")
    argv = [*DOT, "--out", str(tmp_path / "runs")]
    args = script.parse_args(argv)
    (spec,) = script.build_specs(args, ["NoisySynthetic/Dot-diverse-v0"], ["ours"], args.out)
    reference = args.out / "NoisySynthetic__Dot-diverse-v0" / "pixel_reference.json"
    reference.parent.mkdir(parents=True)
    reference.write_text(json.dumps({"episodes": float(probe_episode_count(2))}))
    return script, argv, spec


def _report(script: types.ModuleType, argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict, str]:
    import json

    code = script.main(argv)
    out = capsys.readouterr()
    return code, json.loads(out.out), out.err


def test_a_run_of_other_env_keywords_or_budget_is_left_out_not_reported_under_the_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run trained with num_distractors=8 for 50k steps was reported as ``(num_distractors=2), 100
    env steps`` because the flags said so: now it is left out, naming the run and the difference."""
    from support.set_runs import set_run_config, write_set_run

    script, argv, spec = _set(tmp_path)
    other = set_run_config(spec, env_kwargs={"num_distractors": 8, "dot_speed": 0.5},
                           protocol={**spec.protocol.to_dict(), "total_steps": 50_000})  # fmt: skip
    row = {"env_step": 50_000, "mean": 180.0, "returns": [180.0], "elapsed_seconds": 9.0}
    run = write_set_run(spec, evals=[row], config=other, status={"state": "done", "env_step": 50_000})
    code, report, err = _report(script, argv, capsys)
    assert code == 1  # the run the flags ask for is not there
    assert [(r["state"], r["final_return"]) for r in report["runs"]] == [("left out", None)]
    assert report["summary"]["ours"] == {"linear": {}, "non-linear": {}} and report["returns"] == {}
    assert f"{run.config_path} records another run than the flags ask (env_kwargs.dot_speed: 0.5 != '<missing>'" in err
    assert "env_kwargs.num_distractors: 8 != 2; protocol.total_steps: 50000 != 100)" in err
    write_set_run(spec, config=set_run_config(spec, env_kwargs={"num_distractors": 2}))  # the flags' run
    code, report, err = _report(script, argv, capsys)
    assert code == 0 and [(r["state"], r["final_return"]) for r in report["runs"]] == [("done", 10.0)]


def test_probe_values_that_are_no_numbers_are_left_out_naming_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A probe's "0.9" was read as 0.90, true as 1.00 and [0.1, 0.2] as 0.15 ± 0.05 over two "seeds"."""
    from support.set_runs import write_set_run

    script, argv, spec = _set(tmp_path)
    probe = {"supported": True, "episodes": 2.0, "env_step": 100, "r2_state_from_s": "0.9", "r2_state_from_z": True,
             "r2_noise_from_s": [0.1, 0.2], "r2_noise_from_z": 0.25, "mlp_r2_state_from_s": float("nan")}  # fmt: skip
    run = write_set_run(spec, probe=probe)
    code, report, err = _report(script, argv, capsys)
    assert code == 0
    assert report["summary"]["ours"] == {"linear": {"noise_from_z": [0.25, 0.0, 1]}, "non-linear": {}}
    for key in ("r2_state_from_s", "r2_state_from_z", "r2_noise_from_s", "mlp_r2_state_from_s"):
        assert f"{run.probe_path}: {key} " in err, key


def test_damaged_rows_of_a_finished_run_are_named_not_fatal(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An earlier mean "abc" and a last row without elapsed_seconds stopped the report with
    ``could not convert string to float: 'abc'`` and ``'elapsed_seconds'``, naming no file."""
    from support.set_runs import write_set_run

    script, argv, spec = _set(tmp_path)
    rows = [{"env_step": 50, "mean": "abc"}, {"env_step": 100, "mean": 7.0, "cpu_seconds": "x", "returns": [7, "a"]}]
    run = write_set_run(spec, evals=rows)
    code, report, err = _report(script, argv, capsys)
    assert code == 0
    (entry,) = report["runs"]
    assert entry["curve"] == [[100, 7.0]] and entry["final_return"] == 7.0
    assert entry["train_and_eval_seconds"] is None and entry["cpu_seconds"] is None and entry["returns"] is None
    assert f"{run.evals_path}:1: mean 'abc' is not a number" in err
    assert f"{run.evals_path}:2: cpu_seconds 'x' is not a finite number" in err


def test_the_ratio_to_random_is_taken_on_the_seeds_both_finished_and_each_row_says_its_n(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ours finished seeds 0-2 (returns 10, 20, 30), random seed 0 only (10): the report read
    "2.00x" (the mean over three seeds against one seed's) and said over how many seeds of neither."""
    import json

    from support.set_runs import write_set_run

    script, _, _ = _set(tmp_path)
    argv = [*DOT, "--out", str(tmp_path / "runs")]
    argv[argv.index("--seeds") + 1] = "3"
    argv.remove("--without-random")
    args = script.parse_args(argv)
    specs = {(s.agent, s.seed): s for s in script.build_specs(args, [args.env], ["ours"], args.out)}
    probe = {"supported": True, "episodes": 2.0, "env_step": 100, "mlp_r2_state_from_s": 0.5}
    for (agent, seed), final in {("ours", 0): 10.0, ("ours", 1): 20.0, ("ours", 2): 30.0, ("random", 0): 10.0}.items():
        rows = [{"env_step": 50, "mean": 1.0}, {"env_step": 100, "mean": final, "returns": [final]}]
        write_set_run(specs[(agent, seed)], evals=rows, probe=probe if agent == "ours" else None)
    assert script.main([arg for arg in argv if arg != "--json"]) == 1  # random's seeds 1 and 2 are missing
    text = capsys.readouterr().out
    assert "| ours | 3 (0, 1, 2) | 20.0 ± 10.0 | 1.00x (on seed 0, the ones both finished) |" in text, text
    assert "| random | 1 (0) | 10.0 ± 0.0 | – |" in text
    assert "| ours | 0.50 ± 0.00 (n=3) | – | – | – |" in text
    assert script.main(argv) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["returns"] == {"ours": [10.0, 20.0, 30.0], "random": [10.0]}  # the schema the docs read
    assert report["return_seeds"] == {"ours": [0, 1, 2], "random": [0]}
    assert report["probe_seeds"] == {"ours": [0, 1, 2]}


def test_a_ratio_or_probe_row_over_other_seeds_is_marked() -> None:
    load_benchmark("disentanglement")  # puts benchmarks/ on the path
    script = load_benchmark("set_tables")
    assert script.ratio_to_random({0: 4.0, 1: 6.0}, {0: 2.0, 1: 3.0}) == "2.00x"
    assert script.ratio_to_random({1: 6.0}, {0: 2.0}) == "– (no seed in common with random)"
    assert script.ratio_to_random({1: 6.0}, {}) == "–"
    summary = {
        "a": {"linear": {"state_from_s": [0.5, 0.1, 3]}, "non-linear": {}},
        "b": {"linear": {}, "non-linear": {}},
    }
    text = script.render(summary, "t", {"a": [0, 1, 2], "b": [0]})
    assert "| a | 0.50 ± 0.10 (n=3) | – | – | – |" in text
    assert "seeds differ between agents (a 0, 1, 2; b 0): rows are means over different seeds" in text
    assert "seeds differ" not in script.render(summary, "t", {"a": [0, 1], "b": [1, 0]})


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--agents", "ours,dreamer", "--set", "kl_noise_weight=0.5"], "--agents dreamer with --preset debug"),
        (["--agents", "dreamer", "--env-kwarg", "num_distractors=abc"], "num_distractors must be an integer"),
        (["--agents", "ours", "--set", "tia:hidden_size=32"], "--set tia:KEY=VALUE names no agent of --agents"),
        (["--agents", "ours", "--set", "ours:seed=7"], "--set seed=...: a run's seed is its --seeds entry"),
        (["--agents", "ours,random", "--set", "random:x=1"], "--set random:KEY=VALUE: the random policy takes no"),
        (["--agents", "ours,dreamer", "--set", "dreamer:kl_noise_weight=0.5"], "--agents dreamer with --preset"),
    ],
)
def test_a_set_or_env_keyword_no_run_could_take_is_refused_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    """Checked in each run, these failed every run after the random baseline had trained."""
    from support.script_checks import exit_code, one_line_error

    script = load_benchmark("disentanglement")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--seeds", "1", "--steps", "200", *extra]
    assert exit_code(script.main, [*argv, "--out", str(tmp_path / "runs")]) == 2
    one_line_error(capsys, needle)
    assert not (tmp_path / "runs").exists()


def _committed_run_copy(tmp_path: Path) -> tuple[Path, list[str]]:
    """Seed 0 of ours and random on CheetahRun from the committed 50k set (no checkpoints in git)."""
    import shutil

    from support.script_checks import RUN_SETS, run_set_copy

    env = "NoisyDMC__CheetahRun-diverse-v0"
    for agent in ("ours", "random"):
        run_set_copy(f"dmc-evidence-50k-debug-sizes/{env}/{agent}/seed_0", tmp_path / env / agent / "seed_0")
    shutil.copy(RUN_SETS / "dmc-evidence-50k-debug-sizes" / env / "pixel_reference.json", tmp_path / env)
    # The set's runs are of the cpu preset with debug's sizes, which the preset had then.
    argv = ["--env", "NoisyDMC/CheetahRun-diverse-v0", "--agents", "ours", "--preset", "cpu", "--seeds", "1",
            "--set", "deterministic_size=32", "--set", "hidden_size=64",
            "--steps", "50000", "--eval-every", "5000", "--eval-episodes", "10", "--probe-episodes", "30",
            "--out", str(tmp_path)]  # fmt: skip
    return tmp_path / env / "ours" / "seed_0", argv


def test_a_reprobe_of_a_run_kept_without_checkpoints_says_it_probed_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 16: --reprobe printed the old probe as the current one and said nothing."""
    run, argv = _committed_run_copy(tmp_path)
    before = (run / "probe.json").read_bytes()
    assert load_benchmark("disentanglement").main([*argv, "--reprobe"]) == 0
    assert f"{run}: no checkpoint to probe" in capsys.readouterr().err
    assert (run / "probe.json").read_bytes() == before


def test_one_unreadable_probe_leaves_that_probe_out_not_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 16: a probe.json holding [1, 2] ended the whole report with an error and no table."""
    run, argv = _committed_run_copy(tmp_path)
    (run / "probe.json").write_text("[1, 2]")
    assert load_benchmark("disentanglement").main([*argv, "--probe-missing"]) == 0
    out, err = capsys.readouterr()
    assert "probe.json: unreadable" in err and "final return" in out


def test_an_agents_own_set_reaches_that_agent_only_and_wins_over_the_shared_one(tmp_path: Path) -> None:
    """Sets of several agents whose presets differ (``tia``'s hidden layers are its belief's size)
    are reproduced by ``AGENT:KEY=VALUE`` pairs after the shared ones."""
    from leaderboard.harness.against_random import overrides_for, specs_against_random
    from leaderboard.harness.protocol import get_protocol

    pairs = (("hidden_size", "64"), ("tia:hidden_size", "32"), ("ours:free_nats", "0.5"))
    assert overrides_for("tia", pairs) == (("hidden_size", "64"), ("hidden_size", "32"))
    assert overrides_for("ours", pairs) == (("hidden_size", "64"), ("free_nats", "0.5"))
    assert overrides_for("dreamerv3", pairs) == (("hidden_size", "64"),)
    specs = specs_against_random("NoisySynthetic/Dot-diverse-v0", ["tia", "ours"], [0], get_protocol("smoke"),
                                 tmp_path, pairs)  # fmt: skip
    from leaderboard.harness.factory import resolve_agent

    sizes = {spec.agent: resolve_agent(spec.agent, "debug", spec.overrides, 0)[1] for spec in specs[:2]}
    assert (sizes["tia"].hidden_size, sizes["ours"].hidden_size, sizes["ours"].free_nats) == (32, 64, 0.5)
