"""The layers point one way: noisy_control <- agents <- leaderboard, and no torch in noisy_control.

Inside ``agents``: the kit (``agents.kit``) imports no agent; each method (a module or package
beside the kit) and the adapters import the kit and ``agents.base``, never each other; only the
zoo and the probe, which serve every agent, look agents up (by name, through the zoo)."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"noisy_control": 0, "agents": 1, "leaderboard": 2}


def _imported_modules(path: Path, package: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a file, relative ones resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    here = parts[:-1]  # the package a relative import starts from, for modules and __init__ alike
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                found.append((node.lineno, ".".join([*base, *([node.module] if node.module else [])])))
            elif node.module:
                found.append((node.lineno, node.module))
    return found


def upward_imports() -> list[str]:
    problems = []
    for package, level in LAYERS.items():
        for path in sorted((ROOT / package).rglob("*.py")):
            for line, module in _imported_modules(path, package):
                head = module.split(".")[0]
                where = f"{path.relative_to(ROOT)}:{line} imports {module}"
                if head in LAYERS and LAYERS[head] > level:
                    problems.append(where)
                if package == "noisy_control" and head == "torch":
                    problems.append(where)
    return problems


# Top-level modules of agents/ that every agent may import, and those that may import any agent.
SHARED = {"base", "kit"}
SERVING = {"zoo", "probe", "pixel_probe", "tia_to_ours", "__init__"}  # tia_to_ours: configs of ours from tia's


def _agents_unit(path: Path) -> str:
    """The unit a file of agents/ belongs to: its top-level module or package ('kit', 'ours', ...)."""
    return path.relative_to(ROOT / "agents").with_suffix("").parts[0]


def cross_agent_imports() -> list[str]:
    problems = []
    for path in sorted((ROOT / "agents").rglob("*.py")):
        unit = _agents_unit(path)
        if unit in SERVING:
            continue
        for line, module in _imported_modules(path, "agents"):
            parts = module.split(".")
            if parts[0] != "agents" or len(parts) < 2:
                continue
            target = parts[1]
            allowed = {"base"} if unit in SHARED else {*SHARED, unit}
            if target != unit and target not in allowed:
                problems.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    return problems


def test_agents_import_the_kit_never_each_other_and_the_kit_imports_no_agent() -> None:
    assert cross_agent_imports() == []


def test_the_check_sees_an_agent_importing_another(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    agents = tmp_path / "agents"
    (agents / "kit").mkdir(parents=True)
    (agents / "ours.py").write_text("from agents.kit.rssm import RSSM\nfrom agents.tia import TIAWorldModel\n")
    (agents / "kit" / "losses.py").write_text("from agents.base import Agent\nfrom agents.ours import OursConfig\n")
    (agents / "zoo.py").write_text("import agents.ours\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert [p.split(" imports ")[1] for p in cross_agent_imports()] == ["agents.ours", "agents.tia"]


def test_no_module_imports_a_higher_layer_or_torch_below_agents() -> None:
    assert upward_imports() == []


def test_the_check_sees_an_upward_import(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The walker must flag the kinds of import it exists for (plain, from, nested, relative)."""
    fake = tmp_path / "noisy_control"
    fake.mkdir()
    (fake / "__init__.py").write_text("")
    (fake / "bad.py").write_text(
        "import agents.zoo\nfrom leaderboard import cli\ndef f():\n    import torch\nfrom . import fine\n"
    )
    for other in ("agents", "leaderboard"):
        (tmp_path / other).mkdir()
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = upward_imports()
    assert [p.split(" imports ")[1] for p in found] == ["agents.zoo", "leaderboard", "torch"], found


def test_making_and_stepping_an_env_imports_no_torch_and_no_agents() -> None:
    code = (
        "import sys, gymnasium, numpy as np, noisy_control\n"
        "env = gymnasium.make('NoisyDMC/CheetahRun-diverse-v0', render_quality='fast', procedural_videos=2)\n"
        "env.reset(seed=0); env.step(np.zeros(6, np.float32))\n"
        "bad = [m for m in ('torch', 'agents', 'leaderboard') if m in sys.modules]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr[-2000:]


def test_no_test_module_imports_another() -> None:
    """Shared test helpers live in tests/support (or conftest.py), never in another test module."""
    found = [
        f"{path.relative_to(ROOT)}:{line} imports {module}"
        for path in sorted((ROOT / "tests").rglob("*.py"))
        for line, module in _imported_modules(path, "tests")
        if module.split(".")[-1].startswith("test_") or module.startswith("test_")
    ]
    # Code a test hands to a subprocess as a string is imported there: the same rule holds.
    found += [
        f"{path.relative_to(ROOT)} hands a subprocess an import of a test module"
        for path in sorted((ROOT / "tests").rglob("*.py"))
        if path.name != "test_layering.py" and re.search(r"(from|import) test_\w+", path.read_text(encoding="utf-8"))
    ]
    assert found == []


def test_tests_mirror_the_package_layout() -> None:
    """tests/<package>/ holds each package's tests; only project-wide checks sit in tests/ itself."""
    folders = {path.name for path in (ROOT / "tests").iterdir() if path.is_dir() and path.name != "__pycache__"}
    assert folders <= {*LAYERS, "benchmarks", "scripts", "support"}, folders
    top = {path.stem for path in (ROOT / "tests").glob("test_*.py")}
    assert top <= {"test_layering", "test_readme", "test_doc_tables"}, top
