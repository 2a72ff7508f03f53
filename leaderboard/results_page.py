"""``noisy-leaderboard --results DIR --format html --out OUT``: the benchmark result files of DIR
as one static page, a section per file (its name the heading), opened offline from ``file://``.

Each section says where its file came from (command, commit, date, machine), then shows what it
measured as its kind calls for, told by the file's shape, not its name:

- the DMC evidence set: a leaderboard per task, aggregates, claims, targets (``results_evidence``);
- the paper-objective trials (``results_evidence.tuning_section``);
- DMC learning curves beside DreamerV3's published ones (``results_learning``);
- any other kind (speed, behaviour checks, the probe's episodes): a compact table (``results_compact``);

and ends with the file's raw values in a ``<details>``, one click away. A file whose values do not
have its kind's shape gets the compact table of its top-level values and a note saying so. Every
string from a file is escaped (``web.text_table``); figures are PNGs under ``OUT/assets/``, named
here by the file's place in the folder, never by its strings.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from leaderboard import results_compact, results_evidence, results_learning
from leaderboard.cli_checks import read_result_file
from leaderboard.evidence_checks import evidence_problem
from leaderboard.web import _fresh_assets, _write, escape, page

SHAPE_ERRORS = (KeyError, IndexError, TypeError, ValueError, AttributeError, ZeroDivisionError)
"""What a file of a known kind with values of another shape raises while its section is built."""


def provenance(result: dict[str, Any]) -> str:
    """The line that says where a file's numbers came from."""
    machine = result.get("machine") if isinstance(result.get("machine"), dict) else {}
    commit = str(result.get("commit") or "?")[:7] + (" with uncommitted changes" if result.get("dirty") else "")
    where = f"{machine.get('cpu', '?')} ({machine.get('cores', '?')} cores)"
    return (
        f'<p class="provenance">Measured by <code>{escape(result.get("command", "?"))}</code> on {escape(commit)}, '
        f"{escape(str(result.get('date') or '?')[:10])}, {escape(where)}.</p>"
    )


def raw_values(name: str, result: dict[str, Any]) -> str:
    text = json.dumps(result, indent=1, ensure_ascii=False)
    return f'<details class="raw"><summary>raw values of {escape(name)}</summary><pre>{escape(text)}</pre></details>'


def joins(results: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """How the evidence files meet: ``X_*.json`` holds further seeds of ``X.json`` (the set's
    ``--results NAME_further``), its runs joining ``X``'s claims."""
    evidence = [stem for stem, result in results.items() if results_evidence.is_evidence(result)]
    found: dict[str, dict[str, Any]] = {stem: {} for stem in evidence}
    for stem in evidence:
        base = max((other for other in evidence if stem.startswith(f"{other}_")), key=len, default=None)
        if base is not None:
            found[stem]["base"] = f"{base}.json"
            found[base].setdefault("further", {})[f"{stem}.json"] = results[stem]
    return found


def body(stem: str, result: dict[str, Any], index: int, assets: Path, reps: int, meets: dict[str, Any]) -> str:
    """What a file measured, as its kind shows it."""
    try:
        if results_evidence.is_evidence(result):
            return results_evidence.evidence_section(result, index, assets, reps, meets.get(stem, {}))
        if results_learning.is_learning(result):
            return results_learning.learning_section(result, index, assets, reps)
        if results_evidence.is_tuning(result):
            return results_evidence.tuning_section(result)
        return results_compact.compact_section(result)
    except SHAPE_ERRORS as error:
        note = f"not of the shape of its kind ({type(error).__name__}: {error}); its top-level values"
        return f'<p class="note">{escape(note)}</p>' + results_compact.fallback_section(result)


def _rank(result: dict[str, Any] | None) -> tuple[int, float]:
    """Leaderboards first (the learning curves, the evidence), then the trials, then the rest;
    within a kind, the set of the most env steps first (the longest runs say the most)."""
    if result is None:
        return 3, 0.0
    kinds = (results_learning.is_learning, results_evidence.is_evidence, results_evidence.is_tuning)
    kind = next((rank for rank, kind in enumerate(kinds) if kind(result)), len(kinds))
    found = result.get("settings", {}).get("steps") if isinstance(result.get("settings"), dict) else None
    steps = float(found) if isinstance(found, int | float) and not isinstance(found, bool) else 0.0
    return kind, -steps if steps == steps else 0.0  # NaN sorts nowhere: as no steps


def write(out: Path, folder: Path, reps: int = 2000) -> tuple[Path, list[str]]:
    """``out/index.html`` from the ``*.json`` of ``folder`` (regular files only, each read by
    ``cli_checks.read_result_file``); ``reps``: bootstrap replications of the aggregates. Returns
    the page and the problems of the files it could not read (each also named on the page)."""
    assets = _fresh_assets(out)
    results: dict[str, dict[str, Any]] = {}
    unreadable: dict[str, str] = {}
    for path in sorted(folder.glob("*.json")):
        try:
            results[path.stem] = read_result_file(path)
        except ValueError as error:
            unreadable[path.stem] = str(error)
            continue
        if results_evidence.is_evidence(results[path.stem]) and (problem := evidence_problem(results[path.stem])):
            unreadable[path.stem] = problem  # its numbers would be shown as they stand
            del results[path.stem]
    meets = joins(results)
    sections = []
    for index, stem in enumerate(sorted({*results, *unreadable}, key=lambda stem: (*_rank(results.get(stem)), stem))):
        if stem in unreadable:
            sections.append((f"r{index}", stem, f'<p class="note">unreadable: {escape(unreadable[stem])}</p>'))
            continue
        result = results[stem]
        content = (
            provenance(result) + body(stem, result, index, assets, reps, meets) + raw_values(f"{stem}.json", result)
        )
        sections.append((f"r{index}", stem, content))
    intro = (
        f"<p>Every number below is read from a result file of {escape(folder.name)}/ or computed from one; "
        "each section ends with its file's raw values.</p>"
    )
    problems = [f"{folder / stem}.json: {why}" for stem, why in sorted(unreadable.items())]
    return _write(out, page("noisy-control measured results", sections, intro)), problems
