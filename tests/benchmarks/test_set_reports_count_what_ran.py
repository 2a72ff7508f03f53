"""The benchmark sets (issue 37) count only the runs (and probes) their flags ask for, name the file
of a damaged run, and refuse to draw a figure through a link.

- ``dmc_learning.py --report-only`` reported any run at ``OUT/<env>/<agent>/seed_N`` (a random
  agent's Dot run as dreamerv3 on CheetahRun) and stopped on a damaged row with
  ``could not convert string to float: 'x'``, naming no file;
- ``disentanglement.py`` and ``tia_to_ours.py`` counted a probe fitted on 6 episodes under
  ``--probe-episodes 30``;
- ``--figures DIR`` with a link at ``DIR/<name>.png``.
"""

from __future__ import annotations

import dataclasses
import json
import types
from pathlib import Path

import pytest
from support.benchmarks import load_benchmark
from support.script_checks import one_line_error
from support.set_runs import set_run_config, write_set_run

CHEETAH = "NoisyDMC/CheetahRun-noiseless-v0"
DMC = ["--report-only", "--env", CHEETAH, "--agents", "dreamerv3", "--seeds", "1"]


def _dmc(tmp_path: Path) -> tuple[types.ModuleType, list[str], object]:
    """dmc_learning.py, its argv on ``tmp_path/set`` and the spec of its one run (dreamerv3, seed 0)."""
    script = load_benchmark("dmc_learning")
    argv = [*DMC, "--out", str(tmp_path / "set")]
    args = script.parse_args(argv)
    args.agent_list, args.envs = ["dreamerv3"], [CHEETAH]
    (spec,) = script.build_specs(args)
    return script, argv, spec


def _rows(spec: object) -> list[dict]:
    total = spec.protocol.total_steps
    return [{"env_step": step, "mean": mean, "returns": [mean], "cpu_seconds": 5.0, "elapsed_seconds": 6.0}
            for step, mean in ((total // 2, 40.0), (total, 80.0))]  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "needles"),
    [
        # the sweep's run: a random agent's Dot run of the debug preset and the smoke budget
        ({"env_id": "NoisySynthetic/Dot-diverse-v0", "agent": "random", "agent_preset": "debug"},
         ["agent: 'random' != 'dreamerv3'", "agent_preset: 'debug' != 'cpu'",
          "env_id: 'NoisySynthetic/Dot-diverse-v0' != 'NoisyDMC/CheetahRun-noiseless-v0'"]),
        ({"env_kwargs": {}}, ["env_kwargs.render_quality: '<missing>' != 'fast'"]),
        ({"protocol": "SMOKE"}, ["protocol.total_steps: 1000 != 100000"]),
    ],
)  # fmt: skip
def test_dmc_learning_counts_only_the_run_its_flags_ask_for(
    changes: dict, needles: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from leaderboard.harness.protocol import get_protocol

    script, argv, spec = _dmc(tmp_path)
    if changes.get("protocol") == "SMOKE":
        changes = {"protocol": {**spec.protocol.to_dict(), "total_steps": get_protocol("smoke").total_steps}}
    rows = [{"env_step": 500, "mean": 3.0, "returns": [3.0]}, {"env_step": 1000, "mean": 6.0, "returns": [6.0]}]
    run = write_set_run(spec, evals=rows, config=set_run_config(spec, **changes), status={"state": "done"})
    assert script.main(argv) == 2  # no run the flags ask for: nothing to report
    captured = capsys.readouterr()
    assert "holds no run these flags ask for that can be read" in captured.err
    assert "| dreamerv3 |" not in captured.out, captured.out  # nothing reported under the flags' label
    assert f"warning: {run.config_path} records another run than the flags ask (" in captured.err
    for needle in needles:
        assert needle in captured.err, captured.err
    write_set_run(spec, evals=_rows(spec))  # the flags' own run: counted
    assert script.main(argv) == 0
    captured = capsys.readouterr()
    assert "| dreamerv3 | 100000 | 80.0 ± 0.0 (1) |" in captured.out and "warning" not in captured.err


def test_dmc_learning_result_records_only_counted_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """What ``--results`` would write: the flags' run with its cost, the other run not at all."""
    script, argv, _ = _dmc(tmp_path)
    args = script.parse_args(argv)
    args.agent_list, args.envs, args.seeds = ["dreamerv3"], [CHEETAH], [0, 1]
    specs = {s.seed: s for s in script.build_specs(args)}
    write_set_run(specs[0], evals=_rows(specs[0]))
    write_set_run(specs[1], evals=_rows(specs[1]), config=set_run_config(specs[1], agent_preset="debug"))
    envs = script.report(args)
    entry = envs[CHEETAH]["agents"]["dreamerv3"]
    assert list(entry["runs"]) == ["0"] and entry["curve"]["seeds"] == [0]
    assert entry["runs"]["0"]["cpu_seconds"] == 5.0 and entry["runs"]["0"]["env_steps"] == [50_000, 100_000]
    assert f"{Path(specs[1].run_dir) / 'config.json'} records another run" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("first", "needle"),
    [
        ({"env_step": 50_000, "mean": "x"}, "evals.jsonl:1: mean 'x' is not a number; row skipped"),
        ({"mean": 1.0}, "evals.jsonl:1: row lacks env_step/mean; row skipped"),
        (
            {"env_step": 50_000, "mean": 1.0, "returns": [5.0]},
            "evals.jsonl:1: unreadable (mean 1 is not the mean of its returns (5)); run skipped",
        ),
    ],
)
def test_dmc_learning_names_the_file_and_line_of_a_damaged_row(
    first: dict, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The sweep's ``error: could not convert string to float: 'x'`` and ``error: 'env_step'``."""
    script, argv, spec = _dmc(tmp_path)
    run = write_set_run(spec, evals=[first, _rows(spec)[1]])
    code = script.main(argv)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err, captured.err
    assert f"warning: {run.root}/{needle}" in captured.err, captured.err
    if "not the mean" in needle:  # rows that contradict themselves: the run is skipped, named, none left
        assert (
            code == 2
            and "| dreamerv3 |" not in captured.out
            and "no run these flags ask for that can be read" in captured.err
        )
    else:  # the row is skipped, the others still count
        assert code == 0 and "| dreamerv3 | 100000 | 80.0 ± 0.0 (1) |" in captured.out


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        ("config", "config.json: unreadable config"),
        ("cpu", "evals.jsonl:2: cpu_seconds 'abc' is not a finite number; recorded as none"),
        ("nan", "evals.jsonl: 1 mean(s) not finite; left out of the curve"),
    ],
)
def test_dmc_learning_names_the_file_of_a_damaged_run(
    damage: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script, argv, spec = _dmc(tmp_path)
    rows = _rows(spec)
    if damage == "cpu":
        rows[1]["cpu_seconds"] = "abc"
    if damage == "nan":
        rows[0].update(mean=float("nan"), returns=[float("nan")])
    run = write_set_run(spec, evals=rows)
    if damage == "config":
        run.config_path.write_text("[1, 2]")
    assert script.main(argv) == (2 if damage == "config" else 0)  # the one run unreadable: nothing to report
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and f"warning: {run.root}/{needle}" in captured.err, captured.err
    if damage != "config":
        assert "| dreamerv3 | 100000 | 80.0 ± 0.0 (1) |" in captured.out
        assert ("| dreamerv3 | 50000 |" in captured.out) == (damage != "nan")


# -- the probe's episodes (disentanglement.py, tia_to_ours.py) ----------------------------------------

DOT = ["--env", "NoisySynthetic/Dot-diverse-v0", "--agents", "ours", "--seeds", "1", "--steps", "100", "--eval-every",
       "50", "--eval-episodes", "1", "--probe-episodes", "30", "--without-random", "--json"]  # fmt: skip
PROBE = {"supported": True, "env_step": 100, "r2_state_from_s": 0.9, "r2_state_from_z": 0.1,
         "mlp_r2_state_from_s": 0.8}  # fmt: skip


@pytest.mark.parametrize("mode", ["--resume", "--probe-missing"])
def test_disentanglement_counts_no_probe_fitted_on_other_episodes_than_asked(
    mode: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A set of ``--probe-episodes 30`` counted a probe.json fitted on 6 episodes."""
    from leaderboard.harness.workers import RunResult

    script = load_benchmark("disentanglement")
    argv = [*DOT, "--out", str(tmp_path / "runs"), mode]
    args = script.parse_args(argv)
    (spec,) = script.build_specs(args, [args.env], ["ours"], args.out)
    reference = args.out / "NoisySynthetic__Dot-diverse-v0" / "pixel_reference.json"
    reference.parent.mkdir(parents=True)
    reference.write_text(json.dumps({"episodes": 30.0}))  # measured: no env is built
    # --resume: the harness reads a finished run back (it trains nothing); not run here
    monkeypatch.setattr(script, "run_all", lambda specs, workers: [
        RunResult(s.env_id, s.agent, s.seed, s.run_dir, "done") for s in specs])  # fmt: skip
    run = write_set_run(spec, probe={**PROBE, "episodes": 6.0})
    assert script.main(argv) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["summary"]["ours"] == {"linear": {}, "non-linear": {}} and report["per_seed"]["ours"] == []
    assert [(r["state"], r["final_return"], r["probe"]) for r in report["runs"]] == [("done", 10.0, {})]
    line = next(line for line in captured.err.splitlines() if str(run.probe_path) in line)
    assert "fitted on 6 episodes, not the 30 that --probe-episodes 30 asks; probe not counted" in line
    assert "--probe-missing fit it again" in line
    write_set_run(spec, probe={**PROBE, "episodes": 30.0})  # fitted as asked: counted
    assert script.main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["summary"]["ours"]["linear"]["state_from_s"] == [0.9, 0.0, 1]
    assert "probe not counted" not in captured.err


@pytest.mark.parametrize("episodes", [6.0, None, "30"])
def test_tia_to_ours_counts_no_probe_fitted_on_other_episodes_than_asked(
    episodes: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_benchmark("tia_to_ours")
    argv = ["--env", "NoisySynthetic/Dot-diverse-v0", "--links", "tia", "--seeds", "1", "--steps", "100",
            "--eval-every", "50", "--eval-episodes", "1", "--probe-episodes", "30", "--out", str(tmp_path / "runs"),
            "--report-only"]  # fmt: skip
    args = script.parse_args(argv)
    links = script.select_links(args.links, args.preset)
    (spec,) = script.build_specs(args, links)
    probe = dict(PROBE) if episodes is None else {**PROBE, "episodes": episodes}
    run = write_set_run(spec, probe=probe)
    result = script.report(args, links)
    err = capsys.readouterr().err
    entry = result["links"]["tia"]
    assert entry["seeds"]["0"]["final_return"] == 10.0 and entry["seeds"]["0"]["probe"] == {}
    assert entry["means"] == {}
    shown = {6.0: "6", None: "'<missing>'", "30": "'30'"}[episodes]
    assert f"{run.probe_path}: fitted on {shown} episodes, not the 30 that --probe-episodes 30 asks" in err, err
    assert f"noisy-probe {run.root} --episodes 30 fits it again" in err
    write_set_run(spec, probe={**PROBE, "episodes": 30.0})
    assert script.report(args, links)["links"]["tia"]["means"]["linear state_from_s"] == 0.9


@pytest.mark.parametrize("linked", ["run", "env"])
def test_dmc_learning_follows_no_linked_run_or_env_folder(
    linked: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run folder (or the env folder above it) that is a link is not the set's own: the report
    leaves it out, naming the link, as ``noisy-leaderboard`` does."""
    script, argv, spec = _dmc(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    inside = Path(spec.run_dir).relative_to(tmp_path / "set")
    spec_elsewhere = dataclasses.replace(spec, run_dir=str(elsewhere / inside))
    write_set_run(spec_elsewhere, evals=_rows(spec))
    here = Path(spec.run_dir) if linked == "run" else Path(spec.run_dir).parent.parent
    there = Path(spec_elsewhere.run_dir) if linked == "run" else Path(spec_elsewhere.run_dir).parent.parent
    here.parent.mkdir(parents=True, exist_ok=True)
    here.symlink_to(there, target_is_directory=True)
    assert script.main(argv) == 2
    captured = capsys.readouterr()
    assert "| dreamerv3 |" not in captured.out, captured.out
    assert f"{here} is a link, not followed (give its target instead); run left out" in captured.err


def test_a_probe_without_a_world_model_or_not_asked_for_is_kept() -> None:
    """``supported: false`` (a random run) has no episodes to check; no --probe-episodes asks nothing."""
    import importlib

    from leaderboard.rundir import RunDir

    load_benchmark("tia_to_ours")  # puts benchmarks/ on the path
    set_runs = importlib.import_module("set_runs")

    problems: list[str] = []
    kept = {"supported": False, "env_step": 100}
    assert set_runs._probe_as_asked(RunDir("r"), kept, 30, "", problems) == kept
    assert set_runs._probe_as_asked(RunDir("r"), {"supported": True, "episodes": 6.0}, 0, "", problems) is not None
    assert set_runs._probe_as_asked(RunDir("r"), {"supported": True, "episodes": 2.0}, 1, "", problems) is not None
    assert problems == []


# -- --figures through a link ------------------------------------------------------------------------


def _precious(tmp_path: Path, name: str) -> tuple[Path, Path]:
    """``tmp_path/figs/<name>``, a link to ``tmp_path/precious.txt``."""
    precious = tmp_path / "precious.txt"
    precious.write_text("precious")
    figures = tmp_path / "figs"
    figures.mkdir()
    (figures / name).symlink_to(precious)
    return figures, precious


def test_dmc_learning_figures_refuse_a_link_in_one_line_before_reporting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script, argv, spec = _dmc(tmp_path)
    write_set_run(spec, evals=_rows(spec))
    figures, precious = _precious(tmp_path, "CheetahRun.png")
    assert script.main([*argv, "--figures", str(figures)]) == 2
    assert not capsys.readouterr().out  # refused before the table: nothing computed is lost
    assert script.main([*argv, "--figures", str(figures)]) == 2
    one_line_error(capsys, f"--figures {figures}", f"{figures / 'CheetahRun.png'}: not a regular file (a link)")
    assert precious.read_text() == "precious" and (figures / "CheetahRun.png").is_symlink()


def test_dmc_learning_draw_refuses_a_link_put_there_after_the_check(tmp_path: Path) -> None:
    script = load_benchmark("dmc_learning")
    figures, precious = _precious(tmp_path, "CheetahRun.png")
    curve = {"env_steps": [10], "mean": [1.0], "min": [1.0], "max": [1.0], "seeds": [0]}
    envs = {CHEETAH: {"task": "CheetahRun", "agents": {"ours": {"curve": curve}}}}
    with pytest.raises(ValueError, match=f"--figures {figures}: .*CheetahRun.png: not a regular file"):
        script.draw(envs, figures)
    assert precious.read_text() == "precious"


@pytest.mark.parametrize("name", ["learning_Dot-diverse-v0.png", "table5_Dot.png"])
def test_disentanglement_figures_refuse_a_link_in_one_line(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_benchmark("disentanglement")
    argv = [*DOT, "--out", str(tmp_path / "runs"), "--probe-missing"]
    argv[argv.index("--probe-episodes") + 1] = "2"
    args = script.parse_args(argv)
    (spec,) = script.build_specs(args, [args.env], ["ours"], args.out)
    reference = args.out / "NoisySynthetic__Dot-diverse-v0" / "pixel_reference.json"
    reference.parent.mkdir(parents=True)
    reference.write_text(json.dumps({"episodes": 2.0}))
    write_set_run(spec, probe={**PROBE, "episodes": 2.0})
    figures, precious = _precious(tmp_path, name)
    assert script.main([*argv, "--figures", str(figures)]) == 2
    one_line_error(capsys, f"--figures {figures}", f"{figures / name}: not a regular file (a link)")
    assert precious.read_text() == "precious" and (figures / name).is_symlink()


def test_dmc_learning_report_of_a_folder_without_its_runs_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A mistyped --out printed empty tables, exit 0, and --results replaced a file of results."""
    script, _, _ = _dmc(tmp_path)
    figures = tmp_path / "figures"
    assert script.main([*DMC, "--out", str(tmp_path / "nowhere"), "--figures", str(figures)]) == 2
    err = capsys.readouterr().err
    assert "holds no run these flags ask for that can be read" in err and "nothing written" in err
    assert not list(figures.glob("*.png"))


@pytest.mark.parametrize("below", ["", "sub"])
def test_dmc_learning_refuses_a_figures_folder_under_a_dangling_link_before_writing(
    below: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 8, finding 9: a --figures link to nothing failed after the report (and the result
    file) with ``[Errno 17] File exists``; now it is refused first, naming the link."""
    script, argv, spec = _dmc(tmp_path)
    write_set_run(spec, evals=_rows(spec))
    link = tmp_path / "figs"
    link.symlink_to(tmp_path / "nowhere")
    figures = link / below if below else link
    assert script.main([*argv, "--figures", str(figures)]) == 2
    captured = capsys.readouterr()
    assert "| dreamerv3 |" not in captured.out  # refused before the report
    (line,) = captured.err.strip().splitlines()
    if below:
        assert line.endswith(f"--figures {figures}: {link} is a link to nothing; remove it or give another folder")
    else:
        assert line.endswith(f"--figures {figures} is a link to nothing; give a folder of your own"), line
