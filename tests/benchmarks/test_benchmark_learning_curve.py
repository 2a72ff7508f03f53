"""benchmarks/learning_curve.py gives its default env's fast visuals to that env only, and checks
its flags as noisy-eval does, before any run folder exists."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.benchmarks import load_benchmark
from support.script_checks import exit_code, one_line_error


def test_env_kwargs_default_to_the_default_envs_only() -> None:
    script = load_benchmark("learning_curve")
    assert script.parse_args([]).env_kwarg == [("render_quality", "fast")]
    assert script.parse_args(["--env", "NoisySynthetic/Dot-diverse-v0"]).env_kwarg == []
    given = ["--env", "NoisySynthetic/Dot-diverse-v0", "--env-kwarg", "size=32"]
    assert script.parse_args(given).env_kwarg == [("size", "32")]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--steps", "-1"], "--steps must be >= 1"),
        (["--set", "model_lr=1e-4", "--set", "model_lr=1e-3"], "model_lr is already given"),
        (["--set", "bogus=1"], "--agent dreamer with --preset debug and --set: DreamerConfig has no field 'bogus'"),
        (["--env-kwarg", "num_distractors=abc"], "--env-kwarg: NoisySynthetic/Dot-diverse-v0: num_distractors"),
        (["--agent", "Ours"], "--agent 'Ours' is not an agent name"),
        (["--agent", "random"], "--agent random: the random agent is the curve"),
        (["--env", "some_module:Env-v0"], "imports the module 'some_module'"),
        (["--env-kwarg", "split=test"], "--env-kwarg split=...: split is what the protocol fixes"),
        (["--png", "/proc/version/curve.png"], "--png"),
    ],
)
def test_bad_flags_are_one_line_errors_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    script = load_benchmark("learning_curve")
    argv = ["--agent", "dreamer", "--env", "NoisySynthetic/Dot-diverse-v0", "--steps", "200", "--eval-every", "100"]
    out = tmp_path / "runs"
    assert exit_code(script.main, [*argv, *extra, "--out", str(out)]) == 2
    one_line_error(capsys, needle)
    assert not out.exists()


def test_a_png_that_is_a_folder_or_a_link_is_refused_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_benchmark("learning_curve")
    argv = ["--agent", "dreamer", "--env", "NoisySynthetic/Dot-diverse-v0", "--out", str(tmp_path / "runs")]
    assert exit_code(script.main, [*argv, "--png", str(tmp_path)]) == 2
    one_line_error(capsys, "is a folder")
    link = tmp_path / "curve.png"
    link.symlink_to(tmp_path / "elsewhere.png")
    assert exit_code(script.main, [*argv, "--png", str(link)]) == 2
    one_line_error(capsys, "--png")
    assert not (tmp_path / "runs").exists() and not (tmp_path / "elsewhere.png").exists()


def test_a_module_form_id_is_taken_with_allow_env_imports() -> None:
    """The refusal names --allow-env-imports: the flag is there, as in the other benchmarks."""
    script = load_benchmark("learning_curve")
    argv = ["--env", "some_module_sweep15:Env-v0"]
    with pytest.raises(ValueError, match="add --allow-env-imports"):
        script.check_arguments(script.parse_args(argv))
    script.check_arguments(script.parse_args([*argv, "--allow-env-imports"]))  # the run itself imports it
