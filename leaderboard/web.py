"""The leaderboard as one static folder: ``index.html`` and ``assets/``, opened offline from ``file://``.

    noisy-leaderboard runs/ --format html --out site/            # from run directories
    noisy-leaderboard --results benchmarks/results --format html --out site/   # from result files

The page holds what the text formats hold and no other numbers: per variant and budget the
paper's table layout (mean ± std over seeds, best in bold, † and ‡ flags, the paper's columns
labelled ``[paper]``; with ``--published`` DreamerV3's published noiseless mean), the learning curves
(SVG) with the seed spread and, on NoisyDMC tasks, DreamerV3's published noiseless curve (dashed,
its seeds' min-max shaded; ``leaderboard/published.py``), the rliable aggregates as
interval plots (SVG) beside their numbers, each run's probe and reconstruction numbers with its
reconstruction grid, and each run's resolved config (noise setup included) in a ``<details>``.
The page of result files (``--results``) is ``leaderboard/results_page.py``'s, built of the same pieces.

Safe with folders someone else made: every string from a result file goes through
``html.escape`` (attributes too); the page has no script, no external stylesheet, font or
image; file names under ``assets/`` are made here (never from a run's strings); a run's grid is
decoded and written again only when it is a regular file inside its run directory (not a link);
nothing else of a run directory is read but its JSON.
"""

from __future__ import annotations

import html
import json
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from leaderboard import grids, plots
from leaderboard.aggregates import Aggregates
from leaderboard.outputs import PAGE_MARKER
from leaderboard.records import Run
from leaderboard.tables import Table, cell_text, probe_numbers

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 2rem auto; max-width: 1100px; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: .5rem 0 1rem; }
th, td { border: 1px solid #ccc; padding: .25rem .5rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f3f3f3; }
td.paper, td.published { color: #666; font-style: italic; }
img { max-width: 100%; height: auto; }
pre { background: #f7f7f7; padding: .5rem; overflow-x: auto; font-size: 12px; }
.note { color: #555; }
.wide { overflow-x: auto; }
.wide td, table.aggregates td { white-space: nowrap; }
td.text { text-align: left; }
.wide td.text { white-space: normal; }
code { font-size: 90%; }
"""


def escape(value: Any) -> str:
    """Any value as HTML text (quotes escaped too, so it is safe in attributes)."""
    return html.escape(str(value), quote=True)


def table_html(table: Table, index: int) -> str:
    head = "".join(f"<th>{escape(c)}</th>" for c in ["Task", *table.columns])
    rows = []
    for task in table.rows:
        cells = [f"<td>{escape(table.row_labels[task])}</td>"]
        for column in table.columns:
            cell = table.cells.get((task, column))
            text = escape(cell_text(cell))
            text = f"<b>{text}</b>" if cell is not None and cell.bold else text
            kind = "measured" if column in table.measured else "published" if column in table.published else "paper"
            cells.append(f'<td class="{kind}" data-task="{escape(task)}" data-column="{escape(column)}">{text}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    notes = "".join(f"<li>{escape(note)}</li>" for note in table.notes)
    return (
        f'<table class="leaderboard" id="table-{index}" data-title="{escape(table.title)}">'
        f"<thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
        f'<ul class="note">{notes}</ul>'
    )


def aggregates_html(result: Aggregates, figure: str | None) -> str:
    """The aggregates' figure, then one table: a row per agent, a column per aggregate (value and
    95 % CI) and P(ours > the row's agent)."""
    parts = [
        f"<p>Aggregates over {len(result.tasks)} task(s) (rliable; scores = {escape(result.unit)}, "
        "95 % stratified-bootstrap CIs).</p>"
    ]
    if figure:
        parts.append(f'<figure><img src="{figure}" alt="aggregate interval estimates"></figure>')
    agents = list(dict.fromkeys(a for values in result.values.values() for a in values))
    names = list(result.values)
    head = "".join(f"<th>{escape(name)} [95 % CI]</th>" for name in names)
    head += "<th>P(ours &gt; X) [95 % CI]</th>" if result.improvement else ""
    rows = []
    for agent in agents:
        cells = [_estimate(result.values[name].get(agent), 3) for name in names]
        if result.improvement:
            cells.append(_estimate(result.improvement.get(agent), 2))
        rows.append(f"<tr><td>{escape(agent)}</td>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    parts.append(f'<table class="aggregates"><tr><th>Agent</th>{head}</tr>{"".join(rows)}</table>')
    parts += [f'<p class="note">{escape(note)}</p>' for note in result.notes]
    return "".join(parts)


def _estimate(value: tuple[float, float, float] | None, digits: int) -> str:
    if value is None:
        return "–"
    point, low, high = value
    return f"{point:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def copy_grid(run: Run, assets: Path, name: str) -> tuple[str | None, str]:
    """The run's reconstruction grid as ``assets/name`` (``grids.copy_grid``): (its page-relative
    path, ''); else (None, why not; '' where the run has none)."""
    if not grids.has_grid(run.run_dir):
        return None, ""
    why_not = grids.copy_grid(run.run_dir, assets / name)
    return (None, why_not) if why_not else (f"assets/{name}", "")


def run_html(run: Run, index: int, assets: Path) -> str:
    # The setup and budget too: two runs of one seed (other env keywords or budgets) are two sections.
    title = f"{run.env_id}{run.setup_suffix} · {run.agent} · seed {run.seed} · {run.budget_label}"
    parts = [f'<section class="run" id="run-{index}"><h3>{escape(title)}</h3>']
    probe = run.probe
    if probe is None:
        parts.append(f'<p class="note">{escape(run.no_probe_reason)}</p>')
    elif not probe.get("supported", True):
        parts.append(f'<p class="note">probe not available: {escape(probe.get("reason", "not supported"))}</p>')
    else:
        r2, recon = probe_numbers(probe)
        rows = "".join(f"<tr><td>{escape(k)}</td><td>{v}</td></tr>" for k, v in [*r2, *recon])
        where = f"env step {escape(probe.get('env_step'))}, split {escape(probe.get('split'))}"
        parts.append(f'<table class="probe"><tr><th>probe ({where})</th><th>value</th></tr>{rows}</table>')
    grid, why_not = copy_grid(run, assets, f"grid_{index}.png")
    if grid:
        parts.append(f'<figure><img src="{grid}" alt="reconstruction grid of {escape(title)}"></figure>')
    elif why_not:  # a grid there but not shown: said, as the Markdown report says it
        parts.append(f'<p class="note">reconstruction grid not shown: {escape(why_not)}</p>')
    config = json.dumps(run.config, indent=1, sort_keys=True, default=str)
    parts.append(f"<details><summary>config and noise setup</summary><pre>{escape(config)}</pre></details>")
    return "".join(parts) + "</section>"


def page(title: str, sections: Iterable[tuple[str, str, str]], intro: str = "") -> str:
    """The whole document from (anchor, heading, body HTML) sections, ``intro`` (HTML) above them."""
    sections = list(sections)
    nav = " · ".join(f'<a href="#{anchor}">{escape(heading)}</a>' for anchor, heading, _ in sections)
    body = "".join(
        f'<section id="{anchor}"><h2>{escape(heading)}</h2>{content}</section>' for anchor, heading, content in sections
    )
    return (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8">{PAGE_MARKER}'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{escape(title)}</title><style>{STYLE}</style></head>"
        f"<body><h1>{escape(title)}</h1>{intro}<nav>{nav}</nav>{body}</body></html>\n"
    )


LEFT_OUT = "runs short of their budget or unfinished (--include-incomplete adds them, marked †)"
"""What the outputs say of the runs they leave out of the tables."""


def write_runs_page(
    out: Path,
    tables: list[Table],
    groups: list[list[Run]],
    results: list[Aggregates | None],
    runs: list[Run],
    skipped: Iterable[str] = (),
    left_out: Iterable[str] = (),
) -> Path:
    """``out/index.html`` for a set of runs: one section per table (with its curves and
    aggregates), then the runs' probes, grids and configs, the runs left out as unfinished
    (``left_out``) and the run directories that could not be read (``skipped``): the lines the
    Markdown output lists."""
    assets = _fresh_assets(out)
    sections = []
    for index, (table, chosen, result) in enumerate(zip(tables, groups, results, strict=True)):
        curves = plots.learning_curves(chosen, table.title, assets / f"curves_{index}.svg")
        body = table_html(table, index) + f'<figure><img src="assets/{curves.name}" alt="learning curves"></figure>'
        if result is not None:
            figure = plots.interval_plot(result, assets / f"aggregates_{index}.svg")
            body += aggregates_html(result, f"assets/{figure.name}")
        sections.append((f"t{index}", table.title, body))
    probes = "".join(run_html(run, index, assets) for index, run in enumerate(runs))
    sections.append(("runs", "Runs: probes, reconstruction grids, configs", probes))
    left_out = "".join(f"<li>{escape(line)}</li>" for line in left_out)
    if left_out:
        heading = f"Left out: {LEFT_OUT}"
        sections.append(("left-out", heading, f'<ul class="note">{left_out}</ul>'))
    skipped = "".join(f"<li>{escape(line)}</li>" for line in skipped)
    if skipped:
        sections.append(("skipped", "Skipped run directories (unreadable)", f'<ul class="note">{skipped}</ul>'))
    return _write(out, page("noisy-control leaderboard", sections))


NUMBER = re.compile(r"–$|[-–+]?[\d.]")  # a number, or – for none
Cell = str | tuple[str, dict[str, str]]
"""A table cell: its text, or its text and the attributes of its ``<td>``."""


def inline(text: str) -> str:
    """Text as HTML, its Markdown code spans (a name between backticks, as the claims write agent
    names) as <code>."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", escape(text))


def text_table(headers: list[str], rows: list[list[Cell]], attrs: dict[str, str] | None = None) -> str:
    """A table of text cells (escaped here), the first column a row label, ``attrs`` on the table."""
    head = "".join(f"<th>{escape(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for cell in row:
            text, extra = cell if isinstance(cell, tuple) else (cell, {})
            if not NUMBER.match(text):  # words read from the left; numbers line up on the right
                extra = {"class": "text", **extra}
            cells.append(f"<td{_attributes(extra)}>{inline(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    table = f"<table{_attributes(attrs or {})}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
    return f'<div class="wide">{table}</div>'


def _attributes(attrs: dict[str, str]) -> str:
    return "".join(f' {name}="{escape(value)}"' for name, value in attrs.items())


def write_results_page(out: Path, folder: Path, reps: int = 2000) -> tuple[Path, list[str]]:
    """``out/index.html`` from the benchmark result files in ``folder`` (``leaderboard.results_page``)
    and the problems of the files it could not read."""
    from leaderboard import results_page  # it builds on this module's pieces

    return results_page.write(out, folder, reps)


def _fresh_assets(out: Path) -> Path:
    assets = out / "assets"
    if assets.is_symlink():
        raise ValueError(f"{assets} is a link; give an --out folder of your own")
    assets.mkdir(parents=True, exist_ok=True)
    return assets


def _write(out: Path, text: str) -> Path:
    from noisy_control.fileio import atomic_write_text

    path = out / "index.html"
    atomic_write_text(path, text)
    path.chmod(0o644)  # a page to share: readable like the assets beside it
    return path
