"""benchmarks/learning_curve.py gives its default env's fast visuals to that env only."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "learning_curve.py"


def _script():
    spec = importlib.util.spec_from_file_location("learning_curve_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_env_kwargs_default_to_the_default_envs_only() -> None:
    script = _script()
    assert script.parse_args([]).env_kwarg == ["render_quality=fast"]
    assert script.parse_args(["--env", "NoisySynthetic/Dot-diverse-v0"]).env_kwarg == []
    given = ["--env", "NoisySynthetic/Dot-diverse-v0", "--env-kwarg", "size=32"]
    assert script.parse_args(given).env_kwarg == ["size=32"]
