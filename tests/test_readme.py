"""The README's ID table and quick start stay in step with the code."""

from __future__ import annotations

from pathlib import Path

from noisy_control import registry

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_names_every_task_of_the_table() -> None:
    missing = [entry.name for entry in registry.TABLE if entry.name not in README]
    assert not missing, f"README's ID table lacks {missing}"


def test_quick_start_commands_exist() -> None:
    assert "noisy-eval --protocol smoke && noisy-leaderboard runs/" in README
    assert "bash scripts/test.sh" in README
    assert "scripts/test.sh" in (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
