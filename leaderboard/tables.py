"""The paper's table layout: tasks as rows, agents as columns, mean +- std over seeds at the final
evaluation, best in bold; the paper's reported numbers beside ours, labelled as reported; with
``--published`` DreamerV3's published noiseless mean (``leaderboard.published``) in a last column."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field

import numpy as np

from leaderboard import published
from leaderboard.metrics import best_mask, mean_std
from leaderboard.records import Run
from leaderboard.reported import PAPER_METHOD, ReportedCell, methods, task_labels
from leaderboard.row_checks import real_number

# First columns, in the paper's order of its compared agents; the rest alphabetically.
AGENT_ORDER: tuple[str, ...] = ("ours", "ours-separated", "dreamerv3", "tia", "denoised-mdp", "ifactor", "dreamer")


@dataclass
class Cell:
    """One table entry: mean +- std of ``n`` values."""

    mean: float
    std: float
    n: int
    bold: bool = False
    incomplete: bool = False
    """Some run of this cell stopped before its budget: its last evaluation stands in."""
    nonfinite: int = 0
    """Runs of this cell whose final return is NaN or infinite (left out of mean, std and bold)."""
    published: bool = False
    """A published reference (``--published``): its mean only is shown, never bold."""


@dataclass
class Table:
    """One leaderboard table (one budget and variant)."""

    title: str
    rows: list[str]
    """Task keys (``CheetahRun``) in display order."""
    row_labels: dict[str, str]
    columns: list[str]
    """Measured agents, then reported methods (labelled ``X [paper]``)."""
    measured: set[str]
    cells: dict[tuple[str, str], Cell] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    published: set[str] = field(default_factory=set)
    """Columns of published references (neither measured nor the paper's)."""


def _order(agents: set[str]) -> list[str]:
    return [a for a in AGENT_ORDER if a in agents] + sorted(a for a in agents if a not in AGENT_ORDER)


def reported_column(method: str) -> str:
    return f"{method} [paper]"


def build_table(
    title: str, runs: list[Run], reported: list[ReportedCell] | None = None, all_reported_rows: bool = False
) -> Table:
    """Aggregate ``runs`` (one budget) into a table; ``reported`` adds the paper's columns (on the
    rows we ran, or on all of the paper's rows with ``all_reported_rows``)."""
    labels = task_labels()
    tasks = list(dict.fromkeys(r.task for r in sorted(runs, key=lambda r: r.env_id)))
    if reported:  # the paper's row order where it has one
        paper_rows = list(dict.fromkeys(c.task for c in reported))
        if all_reported_rows:
            tasks += [t for t in paper_rows if t not in tasks]
        tasks = [t for t in paper_rows if t in tasks] + [t for t in tasks if t not in paper_rows]
    agents = _order({r.agent for r in runs})
    # A row of runs whose env keywords differ from their ID's is the task's label and what differs.
    run_labels = {r.task: r.row_label(labels) for r in runs}
    row_labels = {t: run_labels.get(t, labels.get(t, t)) for t in tasks}
    table = Table(title, tasks, row_labels, list(agents), set(agents))
    for task in tasks:
        for agent in agents:
            chosen = [r for r in runs if r.task == task and r.agent == agent]
            if chosen:
                finals = np.array([r.final for r in chosen], dtype=np.float64)
                finite = np.isfinite(finals)
                mean, std = mean_std(finals[finite])
                table.cells[(task, agent)] = Cell(
                    mean,
                    std,
                    int(finite.sum()),
                    incomplete=not all(r.complete for r in chosen),
                    nonfinite=int((~finite).sum()),
                )
    if reported:
        paper_methods = methods(reported)
        # Each measured agent's paper column right beside it; the paper's other methods after.
        columns: list[str] = []
        for agent in agents:
            columns.append(agent)
            if PAPER_METHOD.get(agent) in paper_methods:
                columns.append(reported_column(PAPER_METHOD[agent]))
        table.columns = columns + [reported_column(m) for m in paper_methods if reported_column(m) not in columns]
        for cell in reported:
            if cell.task in tasks:
                table.cells[(cell.task, reported_column(cell.method))] = Cell(cell.mean, cell.std, 3)
        table.notes.append(
            f"[paper]: numbers reported in the paper's {reported[0].table} (1M env steps, 3 seeds), not measured here."
        )
    # Bold: best among our measured columns, and separately best among the reported ones.
    for task in tasks:
        for group in (agents, [c for c in table.columns if c not in table.measured]):
            present = [c for c in group if (task, c) in table.cells and not table.cells[(task, c)].nonfinite]
            if len(present) < 2:
                continue
            mask = best_mask(np.array([table.cells[(task, c)].mean for c in present]))
            for column, is_best in zip(present, mask, strict=True):
                table.cells[(task, column)].bold = bool(is_best)
    seeds = sorted({c.n for (_, col), c in table.cells.items() if col in table.measured})
    if seeds:
        table.notes.append(
            f"mean ± std over seeds of the final evaluation; seeds per cell: {', '.join(map(str, seeds))}"
        )
    if any(c.incomplete for c in table.cells.values()):
        table.notes.append("† a run stopped before its budget: its last evaluation is used")
    flagged = sum(c.nonfinite for c in table.cells.values())
    if flagged:
        table.notes.append(
            f"‡ {flagged} run(s) ended with a NaN or infinite return: flagged, and left out of the cell's "
            "mean ± std and of the aggregates"
        )
    return table


def add_published(table: Table, runs: list[Run]) -> None:
    """A last column of DreamerV3's published mean (DMC from pixels, noiseless) at each row's final
    env step, the largest among the row's runs (the budget, or an eval-only run's step); "–" where
    the task or the step has no published data."""
    table.columns.append(published.COLUMN)
    table.published.add(published.COLUMN)
    for task in table.rows:
        chosen = [r for r in runs if r.task == task]
        if not chosen:
            continue
        if any(_episode_length(r) != published.EPISODE_STEPS for r in chosen):
            continue  # a return over other episode lengths is no match for the published one
        step = max(int(r.steps[-1]) for r in chosen)
        curve = published.published_curve(chosen[0].env_id)
        mean = published.published_mean_at(chosen[0].env_id, step)
        if curve is not None and mean is not None:
            seeds = int(curve.seeds[np.searchsorted(curve.env_step, step, side="right") - 1])
            table.cells[(task, published.COLUMN)] = Cell(mean, float("nan"), seeds, published=True)
    source = published.source()
    table.notes.append(
        f"{published.COLUMN}: DreamerV3's mean over its seeds on DMC from pixels, noiseless ({source['source']}, "
        f"commit {source['commit'][:12]}), at the row's final env step (interpolated linearly between its tabled "
        f"steps); not measured here; – where it has none, or where a run's episodes are not its "
        f"{published.EPISODE_STEPS} env steps"
    )


def _episode_length(run: Run) -> object:
    """The env steps of the run's evaluation episodes: its env keyword, else its protocol's, else
    NoisyDMC's default."""
    kwargs = run.config.get("env_kwargs") or {}
    given = kwargs.get("episode_length") if isinstance(kwargs, dict) else None
    return given if given is not None else run.protocol.episode_steps or published.EPISODE_STEPS


def _fmt(cell: Cell | None, bold: tuple[str, str], pm: str) -> str:
    if cell is None:
        return "–"
    if cell.published:
        return f"{cell.mean:.2f}"
    text = f"{cell.mean:.2f} {pm} {cell.std:.2f}" if cell.n else "NaN/inf"
    text = f"{bold[0]}{text}{bold[1]}" if cell.bold else text
    return text + ("†" if cell.incomplete else "") + (f"‡{cell.nonfinite}" if cell.nonfinite else "")


def md(text: object) -> str:
    """A string from a result file as one line of Markdown text: ``|`` cannot open a cell, a
    newline cannot start a row, HTML tags show as text and ``](`` cannot make a link."""
    text = " ".join(str(text).splitlines())
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return text.replace("|", "\\|").replace("](", "]\\(")


def cell_text(cell: Cell | None) -> str:
    """A cell as plain text (the Markdown table's text without its bold marks)."""
    return _fmt(cell, ("", ""), "±")


def probe_numbers(probe: dict) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """A probe's R2s (3 decimals) and reconstruction numbers (4 decimals), as every output shows
    them: (key, text) pairs, R2s linear first, then state before noise."""

    def numbers(prefixes: tuple[str, ...]) -> list[str]:
        return [k for k in probe if str(k).startswith(prefixes) and real_number(probe[k]) is not None]

    r2 = sorted(numbers(("r2_", "mlp_r2_")), key=lambda k: (k.startswith("mlp"), "noise" in k, k))
    recon = sorted(numbers(("recon_",)))
    return [(k, f"{real_number(probe[k]):.3f}") for k in r2], [(k, f"{real_number(probe[k]):.4f}") for k in recon]


def render_markdown(table: Table) -> str:
    head = ["Task", *map(md, table.columns)]
    lines = [f"### {md(table.title)}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for task in table.rows:
        cells = [_fmt(table.cells.get((task, c)), ("**", "**"), "±") for c in table.columns]
        lines.append("| " + " | ".join([md(table.row_labels[task]), *cells]) + " |")
    lines += [""] + [f"- {md(note)}" for note in table.notes]
    return "\n".join(lines)


_TEX = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
    "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
}  # fmt: skip


def tex(text: object) -> str:
    """A string as LaTeX text: the ten special characters escaped (so TeX's ``^^`` notation cannot
    spell a command), newlines as spaces."""
    return "".join(_TEX.get(char, char) for char in " ".join(str(text).splitlines()))


def render_latex(table: Table) -> str:
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        r"\begin{tabular}{l" + "c" * len(table.columns) + "}",
        r"\toprule",
        " & ".join(["Task", *map(tex, table.columns)]) + r" \\",
        r"\midrule",
    ]
    for task in table.rows:
        cells = [_fmt(table.cells.get((task, c)), (r"\textbf{", "}"), r"$\pm$") for c in table.columns]
        lines.append(
            " & ".join([tex(table.row_labels[task]), *(c.replace("†", r"$^\dagger$") for c in cells)]) + r" \\"
        )
    caption = tex(table.title + ". " + " ".join(table.notes))
    lines += [r"\bottomrule", r"\end{tabular}", rf"\caption{{{caption}}}", r"\end{table}"]
    return "\n".join(lines)


def csv_text(text: object) -> str:
    """A string as a CSV cell a spreadsheet shows as text: a leading ``= + - @`` (or tab, CR)
    that would start a formula gets a ``'`` before it."""
    text = str(text)
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def render_csv(tables: list[Table]) -> str:
    """Long form: one row per cell of every table."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["table", "task", "column", "source", "mean", "std", "n", "bold", "incomplete", "nonfinite"])
    for table in tables:
        for task in table.rows:
            for column in table.columns:
                cell = table.cells.get((task, column))
                if cell is None:
                    continue
                source = "measured" if column in table.measured else "reported"
                source = "published" if column in table.published else source
                writer.writerow(
                    [
                        csv_text(table.title),
                        csv_text(task),
                        csv_text(column),
                        source,
                        f"{cell.mean:.4f}",
                        "" if cell.published else f"{cell.std:.4f}",
                        cell.n,
                        int(cell.bold),
                        int(cell.incomplete),
                        cell.nonfinite,
                    ]
                )
    return out.getvalue()
