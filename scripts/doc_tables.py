"""The docs' tables that repeat the code or a committed result, generated.

    python scripts/doc_tables.py          # rewrite every generated table in place
    python scripts/doc_tables.py --check  # exit 1 when a table is not the generated one

Each table sits between ``<!-- generated: NAME ... -->`` and ``<!-- end: NAME -->`` in its file:
the README's task table from the registry (``noisy_control.registry.TABLE``), the harness's
protocol presets, the behaviour check's table from ``benchmarks/results/behaviour_*.json``.
``tests/test_doc_tables.py`` fails when a table differs from what this script writes.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from collections.abc import Callable
from pathlib import Path

from noisy_control import registry

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _camera(entries: list[registry.TaskEntry]) -> str:
    """The domain's default camera, and the tasks that use another one."""
    cameras = {entry.kwargs["task"]: entry.kwargs["camera_id"] for entry in entries}
    common = collections.Counter(cameras.values()).most_common(1)[0][0]
    others = [f"{task}: {camera}" for task, camera in cameras.items() if camera != common]
    return f"{common} ({', '.join(others)})" if others else str(common)


def task_table() -> str:
    """The Markdown table of every registered task: DMC by domain, then the other suites."""
    by_domain: dict[str, list[registry.TaskEntry]] = {}
    for entry in registry.entries("dmc"):
        by_domain.setdefault(entry.kwargs["domain"], []).append(entry)
    variants = ", ".join(f"`{v}`" for v in registry.VARIANTS)
    lines = [
        f"IDs are `{{namespace}}/{{Task}}-{{variant}}-v{registry.VERSION}`, variants {variants}; "
        "**bold**: the paper's six tasks (tag `paper`), also registered as "
        f"{', '.join(f'`{v}`' for v in registry.DISTRACTING_VARIANTS)} (every noise axis at the level, "
        "[docs/noisydmc.md](docs/noisydmc.md#noise-beyond-the-background-camera-colour-jitter-sensor)); "
        "each task links a picture (noiseless, diverse, the background rule's classes).",
        "",
        "| namespace | domain | camera | tasks |",
        "|---|---|---|---|",
    ]
    for domain, entries in by_domain.items():
        tasks = []
        for entry in entries:
            link = f"[{entry.name}](assets/tasks/{entry.name}.png)"
            tasks.append(f"**{link}**" if "paper" in entry.tags else link)
        lines.append(f"| NoisyDMC | `{domain}` | {_camera(entries)} | {', '.join(tasks)} |")
    for entry in registry.TABLE:
        if "dmc" not in entry.tags:
            size = entry.kwargs["size"]
            lines.append(f"| {entry.namespace} | | | `{entry.name}` ({size}x{size}x3): {entry.description} |")
    return "\n".join(lines)


def behaviour_table() -> str:
    """One row per behaviour check in ``benchmarks/results/behaviour_*.json``."""
    lines = [
        "| check | agents | overrides | tolerance | same | baseline commit | measured on |",
        "|---|---|---|---|---|---|---|",
    ]
    for path in sorted(RESULTS.glob("behaviour_*.json")):
        result = json.loads(path.read_text(encoding="utf-8"))
        agents = result["agents"]
        same = sum(1 for outcome in agents.values() if outcome["same"])
        tolerance = "bit for bit" if result["rtol"] == 0 else f"rtol {result['rtol']:g}"
        lines.append(
            f"| [{path.stem}](../benchmarks/results/{path.name}) | {', '.join(agents)} | "
            f"{' '.join(result['overrides'])} | {tolerance} | {same} of {len(agents)} | "
            f"{(result.get('baseline_commit') or '?')[:7]} | {result['commit'][:7]}, {result['date'][:10]} |"
        )
    return "\n".join(lines)


def protocol_table() -> str:
    """The harness's protocol presets (``leaderboard.harness.protocol.PROTOCOLS``)."""
    from leaderboard.harness.protocol import PROTOCOLS

    def short(n: int) -> str:
        return f"{n // 1_000_000}M" if n >= 1_000_000 else f"{n // 1_000}k" if n >= 1_000 else str(n)

    lines = [
        "| preset | env steps | eval every | episodes x env steps | seeds | agent preset | probe episodes "
        "| default envs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in PROTOCOLS.items():
        envs = ", ".join(f"`{e}`" for e in p.default_envs) or "suite `paper-diverse`"
        label = f"`{name}`" + (" (default)" if name == "paper" else "")
        lines.append(
            f"| {label} | {short(p.total_steps)} | {short(p.eval_every)} | {p.eval_episodes} x {p.episode_steps} | "
            f"{p.seeds} | {p.agent_preset} | {p.probe_episodes} | {envs} |"
        )
    return "\n".join(lines)


# (file, table name) -> the generator of its table
TABLES: dict[tuple[str, str], Callable[[], str]] = {
    ("README.md", "task table"): task_table,
    ("docs/development.md", "behaviour checks"): behaviour_table,
    ("docs/harness.md", "protocol presets"): protocol_table,
}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- generated: {name} (scripts/doc_tables.py) -->", f"<!-- end: {name} -->"


def current_table(text: str, name: str) -> str | None:
    """The table ``name`` as it stands in a file's text (None without its markers)."""
    begin, end = markers(name)
    if begin not in text or end not in text:
        return None
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check (exit 1 when a table is stale)")
    args = parser.parse_args(argv)
    stale = []
    for (file, name), generate in TABLES.items():
        path = ROOT / file
        text = path.read_text(encoding="utf-8")
        current, table = current_table(text, name), generate()
        begin, end = markers(name)
        if current is None:
            print(f"{file} has no markers for {name!r} ({begin} ... {end})", file=sys.stderr)
            return 1
        if current == table:
            continue
        stale.append(f"{file}: {name}")
        if not args.check:
            before, rest = text.split(begin, 1)
            path.write_text(f"{before}{begin}\n{table}\n{end}{rest.split(end, 1)[1]}", encoding="utf-8")
    if stale and args.check:
        print(f"stale tables ({', '.join(stale)}): run python scripts/doc_tables.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
