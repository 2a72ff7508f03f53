"""The docs' tables that repeat the code or a committed result, generated.

    python scripts/doc_tables.py          # rewrite every generated table in place
    python scripts/doc_tables.py --check  # exit 1 when a table is not the generated one

Each table sits between ``<!-- generated: NAME ... -->`` and ``<!-- end: NAME -->`` in its file:
the README's task table from the registry (``noisy_control.registry.TABLE``), the harness's
protocol presets, and each benchmark's table from its file in ``benchmarks/results/`` (behaviour
checks; env, RoboDesk, evaluation and agent speed, cold starts and parameter counts of
``scripts/speed_tables.py``; the DMC evidence and tuning tables of ``scripts/evidence_tables.py``;
the learning and profile tables of ``scripts/learning_tables.py``), each with the commit, date and
machine it was measured on.
``tests/test_doc_tables.py`` fails when a table differs from what this script writes.

A doc or a result file that is a link or not a regular file (a FIFO, a folder), and a result
file's value where a table shows a number that is not one (a bool, a string, an infinity; NaN is
the tables' missing value, as null), stop the script with one line naming the file (and the key)
and exit status 2 before any doc is written; a link or a FIFO is never opened. So does a result
file's string that a table would show holding ``<!--``, how every marker begins (a command's
``<!-- end: NAME -->`` written into a doc would be found as the real marker on the next run).
"""

from __future__ import annotations

import argparse
import collections
import sys
from collections.abc import Callable
from pathlib import Path

from noisy_control import registry

sys.path.insert(0, str(Path(__file__).resolve().parent))
import evidence_tables
import learning_tables
import speed_tables
from table_format import seeds_label as _seeds_label  # noqa: F401  (tests/test_doc_tables.py reads it here)

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
EVIDENCE_50K = "dmc_evidence_50k_debug_sizes"
"""The 50k evidence set's result file: the cpu preset with debug's sizes, as the preset had them then."""

# Apart from the block above (others add tables there): the result-file reader and one-line errors
# the command lines share, the escaping of every string a result file gives, the check of every
# number it gives, and the file checks of every writer.
from urllib.parse import quote  # noqa: E402

from result_numbers import NotANumberError, key_of, located, number  # noqa: E402
from table_format import text  # noqa: E402

from leaderboard.cli_checks import DEBUG_HELP, ResultFileError, read_result_file, run_cli  # noqa: E402
from noisy_control.fileio import atomic_write_text, check_regular_file  # noqa: E402

_read_files: list[Path] = []  # the result files the table being generated has read, for its errors
_read_data: list[tuple[Path, dict]] = []  # and what each held, to name the key of a string a table cannot show
MARKER_START = "<!--"
"""How every doc marker (``markers``) begins: a generated table holding it would be read as one."""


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
        result = _read_path(path)
        agents = result["agents"]
        same = sum(1 for outcome in agents.values() if outcome["same"] is True)
        tolerance = "bit for bit" if number(result, "rtol") == 0 else f"rtol {result['rtol']:g}"
        lines.append(
            f"| [{text(path.stem)}](../benchmarks/results/{quote(path.name)}) | "
            f"{', '.join(map(text, agents))} | {' '.join(map(text, result['overrides']))} | {tolerance} | "
            f"{same} of {len(agents)} | {text((result.get('baseline_commit') or '?')[:7])} | "
            f"{text(result['commit'][:7])}, {text(result['date'][:10])} |"
        )
    return "\n".join(lines)


def _read_path(path: Path) -> dict:
    """A result file (``leaderboard.cli_checks.read_result_file``: a regular file, size-capped, an
    object) as ``result_numbers.located`` gives it (its values know their keys, for the errors),
    remembered for the errors of the table being generated."""
    _read_files.append(path)
    data = read_result_file(path, _remedy(path))
    try:
        found = located(data, _shown(path))
    except NotANumberError as error:
        raise ResultFileError(f"{path}: {error}; {_remedy(path)}") from None
    _read_data.append((path, found))
    return found


def _keys_holding_marker(data: dict) -> list[tuple[str, str]]:
    """(key, string) of every string of ``data`` (a key or a value) that holds ``MARKER_START``."""
    found, stack = [], [data]
    while stack:
        node = stack.pop()
        for key, value in node.items() if isinstance(node, dict) else enumerate(node):
            for string in (key, value):
                if isinstance(string, str) and MARKER_START in string:
                    found.append((key_of(node, key), string))
            if isinstance(value, dict | list):
                stack.append(value)
    return found


def _check_no_marker(name: str, table: str) -> None:
    """ValueError when the table ``name`` holds ``MARKER_START``: written into its doc, a marker in
    it (a command's ``<!-- end: NAME -->``) would be found as the real one on the next run. Escaped
    text cannot hold it; a code span (a command, an env ID) shows its string as it is: the result
    file and the key of that string are named (the one the table shows as it is, where one is)."""
    if MARKER_START not in table:
        return
    found = [(path, key, string) for path, data in _read_data for key, string in _keys_holding_marker(data)]
    if not found:
        raise ValueError(f"table {name!r} holds {MARKER_START!r}, which would open a doc marker; not written")
    path, key, _ = next((item for item in found if " ".join(item[2].split()) in table), found[0])
    raise ResultFileError(
        f"{path}: {key} holds {MARKER_START!r}, which would open a doc marker in the table {name!r}; "
        f"remove it from that string or {_remedy(path)}"
    )


def _remedy(path: Path) -> str:
    """The way out of a result file a table cannot show."""
    return f"restore it (git checkout -- {_shown(path)}) or run its benchmark again"


def _shown(path: Path) -> str:
    """A path as the repository names it (absolute outside it)."""
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def _read(name: str) -> dict:
    return _read_path(RESULTS / f"{name}.json")


def env_speed_table() -> str:
    return speed_tables.env_speed_table(_read("env_speed"))


def cold_start_table() -> str:
    return speed_tables.cold_start_table(_read("cold_start"))


def robodesk_speed_table() -> str:
    return speed_tables.robodesk_speed_table(_read("robodesk_speed"))


def eval_speed_table() -> str:
    return speed_tables.eval_speed_table(_read("eval_speed"))


def agent_speed_table() -> str:
    return speed_tables.agent_speed_table(_read("agent_speed"))


def parameter_table() -> str:
    return speed_tables.parameter_table(_read("agent_speed"))


# The DMC evidence and tuning tables (``evidence_tables``), from the files they are measured in.
FURTHER = "dmc_evidence_10k_further"  # the claims' further seeds (3 and 4), a run of its own


def dmc_evidence_table() -> str:
    return evidence_tables.dmc_evidence_table(_read("dmc_evidence_10k"))


def dmc_visibility_table() -> str:
    return evidence_tables.dmc_visibility_table(_read("dmc_evidence_10k"))


def probe_episodes_table() -> str:
    return evidence_tables.probe_episodes_table(_read("probe_episodes"))


def dmc_claims_table() -> str:
    path = RESULTS / f"{FURTHER}.json"
    # A link that leads nowhere is there, and refused, not a file that is not there.
    further = _read(FURTHER) if path.exists() or path.is_symlink() else None
    return evidence_tables.dmc_claims_table(_read("dmc_evidence_10k"), further, _read(EVIDENCE_50K), EVIDENCE_50K)


def dmc_targets_table() -> str:
    return evidence_tables.dmc_targets_table(_read("dmc_evidence_10k"))


def dmc_targets_50k_table() -> str:
    return evidence_tables.dmc_targets_table(_read(EVIDENCE_50K), EVIDENCE_50K)


def paper_objective_table() -> str:
    return evidence_tables.paper_objective_table(_read("paper_objective_tuning"))


def dmc_learning_table() -> str:
    """The cpu preset's validation runs on DMC (``benchmarks/dmc_learning.py``)."""
    return learning_tables.dmc_learning_table("dmc_learning_cpu", _read("dmc_learning_cpu"))


def run_profile_table() -> str:
    """Where a training run's CPU time goes, beside the baseline commit (``benchmarks/run_profile.py``)."""
    return learning_tables.run_profile_table("run_profile_debug", _read("run_profile_debug"))


def run_profile_cpu_table() -> str:
    """What a run of the cpu preset costs per env step, phase by phase (``benchmarks/run_profile.py``)."""
    return learning_tables.run_profile_table("run_profile_cpu", _read("run_profile_cpu"))


def dmc_learning_100k_table() -> str:
    """The cpu preset's validation set at 100k env steps, kept in git (``benchmarks/run_sets/``)."""
    return learning_tables.dmc_learning_table("dmc_learning_cpu_100k", _read("dmc_learning_cpu_100k"))


def dmc_evidence_50k_table() -> str:
    return evidence_tables.dmc_evidence_table(_read(EVIDENCE_50K), EVIDENCE_50K)


def dmc_learning_trial_table() -> str:
    """The first trial of the cpu preset on DMC (``benchmarks/dmc_learning.py``)."""
    return learning_tables.dmc_learning_table("dmc_learning_cpu_trial1", _read("dmc_learning_cpu_trial1"))


def trials_table(agent: str) -> str:
    """The trials of ``agent``'s cpu preset side by side (``benchmarks/dmc_learning.py --set``)."""
    trials = {name: _read(f"dmc_learning_cpu_trial_{name}") for name in learning_tables.TRIALS[agent]}
    baseline = learning_tables.TRIALS_BASELINE
    return learning_tables.trials_table(baseline, _read(baseline), trials, TRIALS_ENV, agent, "0")


def dreamerv3_trials_table() -> str:
    return trials_table("dreamerv3")


def ours_trials_table() -> str:
    return trials_table("ours")


def debug_sizes_table() -> str:
    """The cpu preset with ``debug``'s sizes at 100k env steps: the runs the trials change."""
    name = learning_tables.TRIALS_BASELINE
    return learning_tables.dmc_learning_table(name, _read(name))


def sizes_trial_table() -> str:
    """``dreamerv3``'s larger sizes on more seeds than the first trial's."""
    return learning_tables.dmc_learning_table("dmc_learning_cpu_trial_sizes", _read("dmc_learning_cpu_trial_sizes"))


TRIALS_ENV = "NoisyDMC/CheetahRun-noiseless-v0"


def tia_to_ours_table() -> str:
    """The chain from TIA to ``ours`` at 10k env steps, the links trained so far (``benchmarks/tia_to_ours.py``)."""
    return evidence_tables.tia_to_ours_table("tia_to_ours_debug_10k", _read("tia_to_ours_debug_10k"))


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
    ("docs/harness.md", "evaluation speed"): eval_speed_table,
    ("docs/noisydmc.md", "env speed"): env_speed_table,
    ("docs/noisydmc.md", "cold start"): cold_start_table,
    ("docs/robodesk.md", "robodesk speed"): robodesk_speed_table,
    ("docs/agents.md", "parameter counts"): parameter_table,
    ("docs/agents.md", "agent speed"): agent_speed_table,
    ("docs/agents.md", "dmc evidence"): dmc_evidence_table,
    ("docs/agents.md", "dmc visibility"): dmc_visibility_table,
    ("docs/agents.md", "probe episodes"): probe_episodes_table,
    ("docs/agents.md", "dmc claims"): dmc_claims_table,
    ("docs/agents.md", "dmc targets"): dmc_targets_table,
    ("docs/agents.md", "dmc targets 50k"): dmc_targets_50k_table,
    ("docs/agents.md", "paper objective"): paper_objective_table,
    ("docs/agents.md", "dmc learning"): dmc_learning_table,
    ("docs/agents.md", "dmc learning 100k"): dmc_learning_100k_table,
    ("docs/agents.md", "dmc evidence 50k"): dmc_evidence_50k_table,
    ("docs/agents.md", "dmc learning trial 1"): dmc_learning_trial_table,
    ("docs/agents.md", "dmc learning debug sizes"): debug_sizes_table,
    ("docs/agents.md", "dreamerv3 trials"): dreamerv3_trials_table,
    ("docs/agents.md", "dreamerv3 sizes trial"): sizes_trial_table,
    ("docs/agents.md", "ours trials"): ours_trials_table,
    ("docs/agents.md", "run profile"): run_profile_table,
    ("docs/agents.md", "run profile cpu"): run_profile_cpu_table,
    ("docs/agents.md", "tia to ours"): tia_to_ours_table,
}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- generated: {name} (scripts/doc_tables.py) -->", f"<!-- end: {name} -->"


def current_table(text: str, name: str) -> str | None:
    """The table ``name`` as it stands in a file's text (None without its markers)."""
    begin, end = markers(name)
    if begin not in text or end not in text:
        return None
    if text.count(begin) > 1 or text.count(end) > 1:
        raise ValueError(f"the markers of {name!r} appear more than once ({begin} ... {end}); keep one pair")
    after = text.split(begin, 1)[1]
    if end not in after:
        raise ValueError(f"the end marker of {name!r} ({end}) comes before its begin marker; put it after")
    return after.split(end, 1)[0].strip("\n")


def generate(name: str, generate_table: Callable[[], str]) -> str:
    """One table; ValueError naming the result files it read when one lacks what the table shows
    (a key, or a number where a number belongs)."""
    _read_files.clear()
    _read_data.clear()
    try:
        table = generate_table()
    except ResultFileError:
        raise  # the reader's own error names the file and the way out
    except NotANumberError as error:
        files = error.file or " ".join(_shown(path) for path in _read_files)
        raise ValueError(
            f"table {name!r}: {files}: {error}; restore it (git checkout -- {files}) or run its benchmark again "
            "(the command in the file)"
        ) from None
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as error:
        if not _read_files:  # a table of the code (the registry, the protocols): a bug, not a file
            raise
        files = ", ".join(_shown(path) for path in _read_files)
        raise ValueError(
            f"table {name!r}: {files} does not hold what the table shows ({type(error).__name__}: {error}); "
            "restore it (git checkout) or run its benchmark again (the command in the file)"
        ) from None
    _check_no_marker(name, table)
    return table


def main(argv: list[str] | None = None) -> int:
    return run_cli("doc_tables.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check (exit 1 when a table is stale)")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    _check_inputs()
    # Every table first: a result file that cannot be read stops the script before any doc is written.
    texts: dict[str, str] = {}
    updates: list[tuple[str, str, str]] = []
    for (file, name), generate_table in TABLES.items():
        path = ROOT / file
        if file not in texts:
            texts[file] = path.read_text(encoding="utf-8")
        try:
            current = current_table(texts[file], name)
        except ValueError as error:
            raise ValueError(f"{file}: {error}") from None
        table = generate(name, generate_table)
        begin, end = markers(name)
        if current is None:
            raise ValueError(f"{file} has no markers for {name!r} ({begin} ... {end}); add them where the table goes")
        if current != table:
            updates.append((file, name, table))
    if updates and args.check:
        stale = ", ".join(f"{file}: {name}" for file, name, _ in updates)
        print(f"stale tables ({stale}): run python scripts/doc_tables.py", file=sys.stderr)
        return 1
    for file, name, table in updates:
        begin, end = markers(name)
        before, rest = texts[file].split(begin, 1)
        texts[file] = f"{before}{begin}\n{table}\n{end}{rest.split(end, 1)[1]}"
    for file in dict.fromkeys(file for file, _, _ in updates):
        # Replaced, not written into: a reader sees the old doc or the new one, and a link put there
        # since the check is refused, not followed.
        atomic_write_text(ROOT / file, texts[file])
    return 0


def _check_inputs() -> None:
    """ValueError for a doc or a result file that is a link or not a regular file, before any is
    opened: writing through a link rewrites whatever it leads to (outside the repository too), and
    opening a FIFO waits for ever for a writer. Looks at the paths only."""
    for file in dict.fromkeys(file for file, _ in TABLES):
        _check_doc(file)
    for path in sorted(RESULTS.glob("*.json")):
        try:
            check_regular_file(path, None)
        except ValueError as error:
            raise ResultFileError(f"{error}; {_remedy(path)}") from None


def _check_doc(file: str) -> None:
    """ValueError unless the doc ``file`` is a regular file inside the repository, reached through
    no link (a linked folder on its way leads out of the repository as a linked file does)."""
    path = ROOT / file
    try:
        check_regular_file(path, None)
    except ValueError as error:
        raise ValueError(f"{error}; make it the repository's file again (git checkout -- {file})") from None
    if not path.resolve().is_relative_to(ROOT.resolve()):
        linked = next((folder for folder in path.parents if folder.is_symlink()), path.parent)
        shown = _shown(linked)
        raise ValueError(
            f"{path}: reached through the link {linked}, to {path.resolve()}; not read or written; replace the link "
            f"by the repository's folder (rm {shown} && git checkout -- {shown})"
        )


if __name__ == "__main__":
    sys.exit(main())
