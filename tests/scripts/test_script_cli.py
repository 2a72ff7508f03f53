"""Every script and benchmark answers as the command lines do: through ``run_cli`` (one line,
exit status 2), with path flags and ``--results`` names that cannot land elsewhere than asked,
and a result file's command that reruns as given."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
from support.benchmarks import BENCHMARKS, load_benchmark, load_script
from support.script_checks import exit_code, one_line_error

ROOT = BENCHMARKS.parent


def test_every_command_line_script_answers_through_run_cli() -> None:
    """A script's own ``main`` let every error out as a traceback (sweep 15: learning_curve.py and
    ten more); each one goes through ``run_cli``, one line and exit status 2, ``--debug`` for the
    traceback."""
    plain = []
    for path in sorted([*BENCHMARKS.glob("*.py"), *(ROOT / "scripts").glob("*.py")]):
        text = path.read_text()
        if re.search(r"^def main\(", text, re.M) and not re.search(r"return run_cli\(", text):
            plain.append(path.name)
    assert plain == []


@pytest.mark.parametrize(
    ("loader", "name", "argv", "needle"),
    [
        (load_benchmark, "env_speed", ["--task", "nosuch/task", "--steps", "1"], "doesn't exist"),
        (load_benchmark, "probe_episodes", ["--counts", "x"], "invalid literal"),
        (load_script, "published_curves", ["--scores", "/nonexistent"], "/nonexistent"),
    ],
)
def test_a_scripts_failure_is_one_line(
    loader, name: str, argv: list[str], needle: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert exit_code(loader(name).main, argv) == 2
    one_line_error(capsys, needle)


@pytest.mark.parametrize(
    ("loader", "name", "argv"),
    [
        (load_benchmark, "dmc_learning", ["--report-only", "--out", ""]),
        (load_benchmark, "dmc_learning", ["--report-only", "--figures", " "]),
        (load_script, "trial_figures", ["--out", ""]),
        (load_benchmark, "learning_curve", ["--png", ""]),
        (load_benchmark, "tia_to_ours", ["--out", ""]),
    ],
)
def test_an_empty_path_flag_is_refused_not_read_as_the_working_directory(
    loader, name: str, argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 16: ``--figures ""`` wrote CheetahRun.png into the source tree, ``--out ""`` read it as a set."""
    assert exit_code(loader(name).main, argv) == 2
    assert "takes a path, got an empty one" in capsys.readouterr().err


def test_the_trials_figure_is_named_by_its_env_never_by_a_result_files_task(tmp_path: Path) -> None:
    """Sweep 16: a ``task`` of ``../escaped`` in the trials baseline wrote the PNG outside --out."""
    import shutil

    results = tmp_path / "results"
    results.mkdir()
    for path in (ROOT / "benchmarks" / "results").glob("dmc_learning_cpu*.json"):
        shutil.copy(path, results)
    baseline = results / "dmc_learning_cpu_trial_debug_sizes.json"
    data = json.loads(baseline.read_text())
    data["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["task"] = "../escaped"
    baseline.write_text(json.dumps(data))
    out = tmp_path / "figures"
    assert load_script("trial_figures").main(["--results", str(results), "--out", str(out)]) == 0
    assert not (tmp_path / "escaped_dreamerv3.png").exists()
    assert (out / "CheetahRun_dreamerv3.png").is_file()


def test_a_results_name_with_spaces_around_it_is_refused(tmp_path: Path) -> None:
    """Sweep 16: ``--results " "`` wrote ``benchmarks/results/ .json``."""
    from leaderboard.cli_checks import result_path

    for name in (" ", " x", "x "):
        with pytest.raises(ValueError, match="without spaces around it"):
            result_path(tmp_path, name)
    assert result_path(tmp_path, "x") == tmp_path / "x.json"


def test_a_result_files_command_is_shell_quoted(monkeypatch: pytest.MonkeyPatch) -> None:
    """Sweep 16: the command was the arguments joined by spaces, so one holding a space could not be rerun."""
    import shlex

    results = load_benchmark("results")
    monkeypatch.setattr(sys, "argv", ["benchmarks/x.py", "--set", "name=a b"])
    assert shlex.split(results.provenance()["command"]) == ["python", "benchmarks/x.py", "--set", "name=a b"]


@pytest.mark.parametrize(("name", "damage", "said"), [
    ("dmc_learning_cpu_trial_entropy", "returns", "dmc_learning_cpu_trial_entropy.json: KeyError: 'returns'"),
    ("dmc_learning_cpu_trial_debug_sizes", "steps", "dmc_learning_cpu_trial_debug_sizes.json: KeyError: 'steps'"),
])  # fmt: skip
def test_a_trials_file_lacking_a_field_is_named_and_no_figure_is_drawn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, damage: str, said: str
) -> None:
    """Sweep 16's left-over: a result file without ``returns`` stopped the script with ``'returns'``."""
    import shutil

    results = tmp_path / "results"
    results.mkdir()
    for path in (ROOT / "benchmarks" / "results").glob("dmc_learning_cpu*.json"):
        shutil.copy(path, results)
    data = json.loads((results / f"{name}.json").read_text())
    if damage == "steps":
        del data["settings"]["steps"]
    else:
        del data["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["dreamerv3"]["runs"]["0"]["returns"]
    (results / f"{name}.json").write_text(json.dumps(data))
    out = tmp_path / "figures"
    assert load_script("trial_figures").main(["--results", str(results), "--out", str(out)]) == 2
    assert said in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs a /proc that takes no folder")
def test_a_figures_folder_under_proc_is_refused_naming_the_flag_before_any_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 16's left-over: as root, ``--figures /proc/x`` passed the check (root may write
    everywhere by ``os.access``) and the report failed after writing its result file."""
    from leaderboard.cli_checks import check_output_folder

    with pytest.raises(ValueError, match=r"^--figures /proc/x: /proc takes no new folder"):
        check_output_folder(Path("/proc/x"), "--figures")
    assert check_output_folder(tmp_path / "new" / "folder", "--figures") == tmp_path / "new" / "folder"
    assert list(tmp_path.iterdir()) == []  # the probe leaves nothing behind


def test_a_path_flag_expands_the_home_folder_and_refuses_an_unknown_user(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 17: ``--out '~/lb.md'`` was checked with ``~`` expanded and written to a literal ``./~``."""
    import argparse

    from leaderboard import cli as leaderboard_cli
    from leaderboard.harness import cli as eval_cli
    from noisy_control.clierrors import home_text, path_value

    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(tmp_path)
    assert home_text("~/site/") == f"{tmp_path}/home/site/"  # a trailing slash (a folder) is kept
    assert path_value("~") == tmp_path / "home"
    with pytest.raises(argparse.ArgumentTypeError, match="no home folder of user 'nosuchuser' is known"):
        home_text("~nosuchuser/x")
    (tmp_path / "home").mkdir()
    runs = str(ROOT / "benchmarks" / "run_sets" / "tia-to-ours-debug-10k")
    assert leaderboard_cli.main([runs, "--out", "~/lb.md"]) == 0
    assert (tmp_path / "home" / "lb.md").is_file() and not (tmp_path / "~").exists()
    from leaderboard import probe_cli

    for main, argv in ((leaderboard_cli.main, [runs, "--plots", "~nosuchuser/p"]),
                       (eval_cli.main, ["--protocol", "smoke", "--out", "~nosuchuser/x"]),
                       (eval_cli.main, ["--eval-only", "--agent", "ours", "--checkpoint", "~nosuchuser/c"]),
                       (probe_cli.main, ["~nosuchuser/run"]),
                       (probe_cli.main, [runs, "--grid", "~nosuchuser/g.png"])):  # fmt: skip
        assert exit_code(main, argv) == 2
        assert "~nosuchuser/" in capsys.readouterr().err
    assert not (tmp_path / "~nosuchuser").exists()


@pytest.mark.parametrize(("damage", "said"), [
    ("returns cut", "dmc_learning_cpu_trial_entropy.json: 2 returns for 5 evaluations of seed 0"),
    ("steps a flag", "dmc_learning_cpu_trial_entropy.json: steps is true, not a whole number"),
    ("curve short", "dmc_learning_cpu_trial_debug_sizes.json: its curve of dreamerv3 has no env step 10000"),
])  # fmt: skip
def test_a_trials_file_that_contradicts_itself_is_named_with_what_is_wrong(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str, said: str
) -> None:
    """Sweep 17: returns cut short were named as equal step lists, a budget of true drew empty
    axes, and a curve missing a step said only ``10000 is not in list``."""
    import shutil

    results = tmp_path / "results"
    results.mkdir()
    for path in (ROOT / "benchmarks" / "results").glob("dmc_learning_cpu*.json"):
        shutil.copy(path, results)
    name = "dmc_learning_cpu_trial_debug_sizes" if damage == "curve short" else "dmc_learning_cpu_trial_entropy"
    data = json.loads((results / f"{name}.json").read_text())
    agent = data["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["dreamerv3"]
    if damage == "returns cut":
        agent["runs"]["0"]["returns"] = agent["runs"]["0"]["returns"][:2]
    elif damage == "steps a flag":
        data["settings"]["steps"] = True
    else:
        agent["curve"]["env_steps"] = agent["curve"]["env_steps"][1:]
    (results / f"{name}.json").write_text(json.dumps(data))
    out = tmp_path / "figures"
    assert load_script("trial_figures").main(["--results", str(results), "--out", str(out)]) == 2
    assert said in capsys.readouterr().err
    assert not out.exists()


def test_a_trials_override_is_drawn_as_text_never_as_mathtext(tmp_path: Path) -> None:
    """Sweep 17: an override ``x=$\\frac{1}$`` stopped the figure with matplotlib's parse error."""
    import shutil

    results = tmp_path / "results"
    results.mkdir()
    for path in (ROOT / "benchmarks" / "results").glob("dmc_learning_cpu*.json"):
        shutil.copy(path, results)
    data = json.loads((results / "dmc_learning_cpu_trial_entropy.json").read_text())
    data["settings"]["overrides"] = [*data["settings"]["overrides"], "x=$\\frac{1}$"]
    (results / "dmc_learning_cpu_trial_entropy.json").write_text(json.dumps(data))
    assert load_script("trial_figures").main(["--results", str(results), "--out", str(tmp_path / "f")]) == 0
    assert (tmp_path / "f" / "CheetahRun_dreamerv3.png").is_file()


@pytest.mark.parametrize(("key", "value", "said"), [
    ("dirty", "false", 'dirty is "false", not true or false'),
    ("date", "yesterday | <b>", "date is 'yesterday | <b>', not an ISO date"),
    ("commit", "deadbeef|<i>", "commit is 'deadbeef|<i>', not a git commit hash"),
])  # fmt: skip
def test_the_provenance_line_vouches_only_for_what_the_file_says(key: str, value: str, said: str) -> None:
    """Sweep 18: ``dirty: "false"`` read as uncommitted changes, a date or commit of any text was cut
    to look like one."""
    table_format = load_script("table_format")
    result = {"command": "python x.py", "commit": "0123456789abcdef", "dirty": False, "date": "2026-12-25T10:00:00",
              "machine": {"cpu": "AMD EPYC", "cores": 2}}  # fmt: skip
    assert table_format.measured("x", result).endswith(
        "on 0123456 , 2026-12-25, AMD EPYC (2 cores).".replace(" ,", ",")
    )
    with pytest.raises(ValueError, match=re.escape(said)):
        table_format.measured("x", result | {key: value})


def test_a_trials_negative_cpu_time_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Sweep 18: a cpu_seconds of -5 printed as -0.00 CPU-hours."""
    import shutil

    results = tmp_path / "results"
    results.mkdir()
    for path in (ROOT / "benchmarks" / "results").glob("dmc_learning_cpu*.json"):
        shutil.copy(path, results)
    data = json.loads((results / "dmc_learning_cpu_trial_entropy.json").read_text())
    data["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["dreamerv3"]["runs"]["0"]["cpu_seconds"] = -5.0
    (results / "dmc_learning_cpu_trial_entropy.json").write_text(json.dumps(data))
    assert load_script("trial_figures").main(["--results", str(results), "--out", str(tmp_path / "f")]) == 2
    assert "dmc_learning_cpu_trial_entropy.json: cpu_seconds is -5.0, not at least 0" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["probe_episodes", "cold_start", "eval_speed", "tune_paper_objective"])
def test_a_module_env_id_is_refused_before_its_module_runs(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 19: ``--env this:X-v0`` printed the Zen of Python: the module was imported, so run."""
    argv = ["--env", "this:X-v0", *(["--out", str(tmp_path / "t")] if name == "tune_paper_objective" else [])]
    sys.modules.pop("this", None)
    assert exit_code(load_benchmark(name).main, argv) == 2
    captured = capsys.readouterr()
    assert "imports" in captured.err and "The Zen of Python" not in captured.out + captured.err
    assert "this" not in sys.modules


def test_an_empty_runs_argument_and_an_unknown_users_reference_dir_are_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Sweep 19: ``noisy-leaderboard ''`` tabled the working folder (the source tree's run sets), and
    ``agent_speed.py --reference-dir '~nosuchuser/x'`` said only "Could not determine home directory"."""
    from leaderboard import cli as leaderboard_cli

    assert leaderboard_cli.main([""]) == 2
    assert "RUNS takes paths, got an empty one" in capsys.readouterr().err
    assert exit_code(load_benchmark("agent_speed").main, ["--reference-dir", "~nosuchuser/x"]) == 2
    assert "--reference-dir: ~nosuchuser/x: no home folder of user 'nosuchuser'" in capsys.readouterr().err
