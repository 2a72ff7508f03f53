"""The README is what a newcomer runs: its commands parse and exist, and everything it links is
there (its task table is checked with the other generated tables, tests/test_doc_tables.py)."""

from __future__ import annotations

import re
import shlex

import pytest
from support.benchmarks import BENCHMARKS

from leaderboard import cli as leaderboard_cli
from leaderboard.harness import cli as eval_cli

ROOT = BENCHMARKS.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
PARSERS = {"noisy-eval": eval_cli.build_parser, "noisy-leaderboard": leaderboard_cli.build_parser}


def _bash_blocks(section: str) -> list[str]:
    """The commands of the bash blocks of a README section, one per ``&&``-separated part."""
    body = README.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", body, re.S):
        for line in block.splitlines():
            code = line.split("#", 1)[0].strip()
            commands += [part.strip() for part in code.split("&&") if part.strip()]
    return commands


def test_the_quick_start_is_the_two_commands_ci_runs() -> None:
    commands = _bash_blocks("Quick start")
    setup, *main_job = commands[:3]
    assert setup == "pip install torch==2.13.0 -e ."
    assert main_job == ["noisy-eval --protocol smoke", "noisy-leaderboard runs/"]
    assert commands[3:] == ["bash scripts/test.sh"]
    assert "torch==2.13.0" in (ROOT / "scripts" / "test.sh").read_text()
    assert "bash scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


@pytest.mark.parametrize("section", ["Quick start", "Evaluation"])
def test_every_console_command_of_the_readme_parses(section: str) -> None:
    pyproject = (ROOT / "pyproject.toml").read_text()
    for command in _bash_blocks(section):
        name, *args = shlex.split(command)
        if name in PARSERS:
            assert f'{name} = "' in pyproject, f"{name} is no console script"
            PARSERS[name]().parse_args(args)  # argparse exits on a flag that does not exist


def test_every_file_the_readme_links_exists() -> None:
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README)
    missing = [link for link in links if "://" not in link and not (ROOT / link).exists()]
    assert links and missing == []


@pytest.mark.parametrize("doc", sorted(path.name for path in (ROOT / "docs").glob("*.md")))
def test_every_file_a_doc_links_exists(doc: str) -> None:
    text = (ROOT / "docs" / doc).read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    missing = [link for link in links if "://" not in link and not (ROOT / "docs" / link).exists()]
    assert missing == [], f"docs/{doc} links files that do not exist: {missing}"


@pytest.mark.parametrize("doc", ["README.md", *sorted(f"docs/{path.name}" for path in (ROOT / "docs").glob("*.md"))])
def test_every_code_block_of_a_doc_closes(doc: str) -> None:
    """A closing fence with text after it does not close (CommonMark): the prose below would
    render as code, down to the next fence."""
    fences = [line for line in (ROOT / doc).read_text(encoding="utf-8").splitlines() if line.lstrip().startswith("```")]
    closing = fences[1::2]
    assert len(fences) % 2 == 0 and all(line.strip() == "```" for line in closing), f"{doc}: {fences}"
