"""benchmarks/learning_curve.py gives its default env's fast visuals to that env only."""

from __future__ import annotations

from support.benchmarks import load_benchmark


def test_env_kwargs_default_to_the_default_envs_only() -> None:
    script = load_benchmark("learning_curve")
    assert script.parse_args([]).env_kwarg == ["render_quality=fast"]
    assert script.parse_args(["--env", "NoisySynthetic/Dot-diverse-v0"]).env_kwarg == []
    given = ["--env", "NoisySynthetic/Dot-diverse-v0", "--env-kwarg", "size=32"]
    assert script.parse_args(given).env_kwarg == ["size=32"]
