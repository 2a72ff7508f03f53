"""``noisy-leaderboard RUNS``: tables (Markdown, LaTeX, CSV), curves and aggregates from run dirs.

noisy-leaderboard runs/                      # Markdown tables + rliable aggregates
noisy-leaderboard runs/ --format latex
noisy-leaderboard runs/ --format csv > results.csv
noisy-leaderboard runs/ --plots figures/     # learning curves, reconstruction grids
noisy-leaderboard runs/ --published          # + DreamerV3's published mean (DMC from pixels, noiseless)
noisy-leaderboard runs/ --format html --out site/   # one static page (site/index.html), offline
noisy-leaderboard --results benchmarks/results --format html --out site/   # the committed results

It only reads run directories (through leaderboard.rundir.RunDir): probe numbers and grids are
what noisy-eval wrote there; nothing is trained, built or played here.
noisy-leaderboard --paper                    # only the paper's reported tables 1-4
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from leaderboard import aggregates, grids, outputs, web
from leaderboard.cli_checks import check_output_folder, home_text, integer
from leaderboard.plots import learning_curves, slug
from leaderboard.records import Run, distinct_runs, group_by_budget, load_runs
from leaderboard.reported import TABLE_OF_VARIANT, TABLES, load_reported
from leaderboard.tables import (
    Table,
    add_published,
    build_table,
    md,
    probe_numbers,
    render_csv,
    render_latex,
    render_markdown,
    tex,
)
from noisy_control.clierrors import DEBUG_HELP, run_cli
from noisy_control.fileio import NotReplaceableError, atomic_write_text

SKIPPED_EXIT = 3  # the tables were written, but some run directory could not be read
MAX_BOOTSTRAP_REPS = 100_000  # 10^5 resamplings of a few hundred runs take seconds; many more take memory


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="noisy-leaderboard", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("runs", nargs="*", type=home_text, help="directories holding run dirs (searched recursively)")
    p.add_argument("--format", choices=("markdown", "latex", "csv", "html"), default="markdown")
    p.add_argument(
        "--plots", metavar="DIR", type=home_text, help="write learning curves (and reconstruction grids) here"
    )
    p.add_argument(
        "--reported",
        default="auto",
        choices=("auto", "all", "none", *TABLES),
        help="paper columns: auto = beside runs at the paper's budget only; all = always",
    )
    p.add_argument("--paper", action="store_true", help="print the paper's reported tables and exit")
    p.add_argument(
        "--published",
        action="store_true",
        help="beside NoisyDMC tasks, a column of DreamerV3's published mean at the row's final env step "
        "(DMC from pixels, noiseless; the dreamerv3 repository's scores/)",
    )
    p.add_argument(
        "--bootstrap-reps", type=integer("--bootstrap-reps", 1, MAX_BOOTSTRAP_REPS, "each resamples every run"),
        default=2000, help="stratified bootstrap replications",
    )  # fmt: skip
    p.add_argument(
        "--include-incomplete",
        action="store_true",
        help="put runs that stopped before their budget into the tables (marked †)",
    )
    p.add_argument("--no-aggregates", action="store_true", help="skip the rliable aggregates")
    p.add_argument("--no-probes", action="store_true", help="leave out the runs' probe numbers and grids")
    p.add_argument(
        "--out",
        type=home_text,
        help="write the report to this file instead of stdout (html: the page's folder, new, empty or one this "
        "tool wrote); only a regular file is replaced, and its mode is kept",
    )
    p.add_argument(
        "--results",
        metavar="DIR",
        type=home_text,
        help="with --format html: a page of the benchmark result files in DIR (*.json) alone; "
        "give RUNS or --results, not both (refused)",
    )
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    return p


def _reported_for(choice: str, paper_budget: bool, variant: str, dmc: bool) -> list[Any] | None:
    """The paper's cells to show beside a (budget, variant) table; only DMC tasks have any."""
    if choice == "none" or not dmc:
        return None
    if choice in TABLES:
        # Only the named table's cells of this variant: table 1's diverse numbers beside noiseless
        # runs would read as the paper's noiseless ones.
        return [cell for cell in load_reported(choice) if cell.variant == variant] or None
    table = TABLE_OF_VARIANT.get(variant) if dmc else None
    if table is None or (choice == "auto" and not paper_budget):
        return None
    return load_reported(table)


def _paper_tables(fmt: str) -> str:
    tables = []
    for name in TABLES:
        cells = load_reported(name)
        title = f"Reported in the paper: {name} ({cells[0].variant} DMC)"
        tables.append(build_table(title, [], cells, all_reported_rows=True))
    return _render(tables, fmt)


def _render(tables: list[Table], fmt: str) -> str:
    if fmt == "csv":
        return render_csv(tables)
    render = render_markdown if fmt == "markdown" else render_latex
    return "\n\n".join(render(t) for t in tables)


def _aggregates(runs: list[Run], reps: int, fmt: str) -> str:
    """IQM, mean and optimality gap with 95 % CIs, and P(ours > X), over the tasks of one table."""
    result = aggregates.compute(runs, reps)
    if result is None:
        return ""
    if fmt == "latex":
        lines = [f"% aggregates ({result.unit}) with 95% stratified-bootstrap CIs over {len(result.tasks)} task(s)"]
        for name, values in result.values.items():
            lines += [f"% {name} {tex(a)}: {v:.3f} [{lo:.3f}, {hi:.3f}]" for a, (v, lo, hi) in values.items()]
        improvement = result.improvement.items()
        lines += [f"% P(ours > {tex(a)}): {v:.2f} [{lo:.2f}, {hi:.2f}]" for a, (v, lo, hi) in improvement]
        return "\n".join(lines + [f"% {tex(n)}" for n in result.notes])
    lines = [
        f"Aggregates over {len(result.tasks)} task(s) (rliable; scores = {result.unit}, 95 % "
        "stratified-bootstrap CIs):",
    ]
    for name, values in result.values.items():
        lines += ["", f"| Agent | {name} | 95 % CI |", "|---|---|---|"]
        lines += [f"| {md(a)} | {v:.3f} | [{lo:.3f}, {hi:.3f}] |" for a, (v, lo, hi) in values.items()]
    if result.improvement:
        lines += ["", "| P(ours > X) | value | 95 % CI |", "|---|---|---|"]
        lines += [f"| {md(a)} | {v:.2f} | [{lo:.2f}, {hi:.2f}] |" for a, (v, lo, hi) in result.improvement.items()]
    return "\n".join(lines + [f"- {md(n)}" for n in result.notes])


def _probes(runs: list[Run], plots: Path | None) -> list[str]:
    """Probe numbers and reconstruction grids the harness left in each run directory."""
    lines, missing = [], {}
    written: set[Path] = set()
    for run in runs:
        name = md(f"{run.env_id}{run.setup_suffix} {run.agent} seed {run.seed}, budget {run.budget_label}")
        probe = run.probe
        if probe is None:
            missing.setdefault(run.agent, run.no_probe_reason)
        elif not probe.get("supported", True):
            missing.setdefault(run.agent, md(probe.get("reason", "not supported")))
        else:
            r2, recon = probe_numbers(probe)
            shown = ", ".join(f"{md(k)}={v}" for k, v in r2)
            where = md(f"env step {probe.get('env_step')}, split {probe.get('split')}")
            lines.append(f"- probe {name}: {shown} ({where})")
            if recon:
                lines.append("  reconstruction: " + ", ".join(f"{md(k)}={v}" for k, v in recon))
        grid = run.run_dir.grid_path
        if plots is not None and grids.has_grid(run.run_dir):  # with or without a probe, as the page shows it
            # The file name is made of slugs: a run's strings cannot walk out of the plots folder.
            # The setup and budget too: two runs of one seed (other env keywords or budgets) have two grids.
            parts = [run.env_id, run.setup, run.agent, f"s{int(run.seed)}", run.budget_label]
            stem = "_".join(slug(part) for part in parts if part)
            png, number = _plot_file(plots / f"reconstruction_{stem}.png"), 0
            while png in written:  # the same names after slugging (ours-x, ours_x): number the later ones
                number += 1
                png = _plot_file(plots / f"reconstruction_{stem}_{number}.png")
            png.parent.mkdir(parents=True, exist_ok=True)
            if why_not := grids.copy_grid(run.run_dir, png):  # only pixels leave the run folder, as on the page
                lines.append(f"  reconstruction grid of {name} skipped: {md(grid)}: {md(why_not)}")
            else:
                written.add(png)
                lines.append(f"  reconstruction grid of {name}: {md(png)}")
    lines += [f"- probes not available for agent {md(a)}: {msg}" for a, msg in missing.items()]
    return lines


def _plot_file(path: Path) -> Path:
    """``path`` in the --plots folder, unless a link or a node other than a regular file is there
    (writing would go through the link, or into the FIFO or device): ValueError naming it."""
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise ValueError(
            f"--plots: {path} is a link or not a regular file; not replaced (remove it or use another folder)"
        )
    return path


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("noisy-leaderboard", _main, argv)


def _main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if args.paper:
        print(_paper_tables(args.format))
        return 0
    if args.format == "html" and not args.out:
        print("noisy-leaderboard: error: --format html writes a folder: give it with --out DIR", file=sys.stderr)
        return 2
    # Where the output goes is checked before anything is read or written (leaderboard.outputs).
    if any(not run.strip() for run in args.runs):  # '' would be the working folder: the source tree's runs
        print("noisy-leaderboard: error: RUNS takes paths, got an empty one", file=sys.stderr)
        return 2
    for flag, given in (("--out", args.out), ("--plots", args.plots)):
        if given is not None and not given.strip():  # '' would read as not given: stdout, no plots
            print(f"noisy-leaderboard: error: {flag} takes a path, got an empty one", file=sys.stderr)
            return 2
    if args.results:
        if args.format != "html":
            print("noisy-leaderboard: error: --results builds a page: add --format html --out DIR", file=sys.stderr)
            return 2
        outputs.check_results_folder(args.results, args.runs)
    if args.out:
        # First: a link (to nothing too) would otherwise be judged by where it leads.
        outputs.check_not_link(args.out, "--out", "folder" if args.format == "html" else "file")
        outputs.check_outside_runs(args.out, "--out")
        (outputs.check_page_folder if args.format == "html" else outputs.check_report_file)(args.out)
    if args.plots:
        if args.format == "html" or args.results:  # the page draws its own figures into --out
            print("noisy-leaderboard: error: --plots is for markdown and latex; the html page draws its figures "
                  "into its --out folder (drop --plots)", file=sys.stderr)  # fmt: skip
            return 2
        # As a page's --out: the figures would land where the link leads.
        outputs.check_not_link(args.plots, "--plots", "folder")
        outputs.check_outside_runs(args.plots, "--plots")
        check_output_folder(Path(args.plots), "--plots")
        outputs.check_plot_names(args.plots)
        if args.out:  # the figures are written before the report: a clash must be found now
            outputs.check_apart(args.out, args.plots)
    if args.results:
        page, unreadable = web.write_results_page(Path(args.out), Path(args.results), args.bootstrap_reps)
        for problem in unreadable:
            print(f"warning: {problem}", file=sys.stderr)
        print(f"wrote {page}")
        return SKIPPED_EXIT if unreadable else 0
    if not args.runs:
        print("noisy-leaderboard: error: give one or more run directories (or --paper)", file=sys.stderr)
        return 2
    # A mistyped folder beside good ones would leave its runs out of the tables with only a warning.
    missing = [root for root in args.runs if not Path(root).exists() and not Path(root).is_symlink()]
    if missing:
        print(f"noisy-leaderboard: error: no such folder: {', '.join(missing)} (check the RUNS paths)", file=sys.stderr)
        return 2
    runs, problems = [], []
    for root in args.runs:
        found, trouble = load_runs(root)
        runs += found
        problems += trouble
    runs, twice = distinct_runs(runs)  # a folder given twice, or a copy of a run, is one seed
    for problem in [*problems, *twice]:
        print(f"warning: {problem}", file=sys.stderr)
    skipped = [p for p in problems if "unreadable" in p and p.endswith("run skipped")]
    if not runs and skipped:  # runs there, none readable: "no runs found" would send one looking elsewhere
        print(
            f"noisy-leaderboard: no readable runs under {', '.join(args.runs)}: {len(skipped)} skipped "
            "(the warnings above name each file and why)",
            file=sys.stderr,
        )
        return SKIPPED_EXIT
    if not runs:
        print(
            f"noisy-leaderboard: no runs found under {', '.join(args.runs)} (a run is a directory with "
            "config.json and evals.jsonl written by noisy-eval)",
            file=sys.stderr,
        )
        return 1
    plots = Path(args.plots) if args.plots else None
    tables, sections, groups = [], [], []
    incomplete = [r for r in runs if not r.complete]
    left_out: list[str] = []
    if incomplete and not args.include_incomplete:
        # A killed run's last evaluation is at a smaller budget: never mix it into a table.
        runs = [r for r in runs if r.complete]
        left_out = [f"{r.path} ({r.shortfall})" for r in incomplete]
        print(f"note: left out: {web.LEFT_OUT}:", *(f"  {line}" for line in left_out), sep="\n", file=sys.stderr)
        if not runs:
            damaged = f" ({len(skipped)} more skipped as unreadable: the warnings name them)" if skipped else ""
            print(f"noisy-leaderboard: no finished runs yet{damaged}", file=sys.stderr)
            return SKIPPED_EXIT if skipped else 1
    for group in group_by_budget(runs).values():
        budget, paper_budget = group[0].budget_label, group[0].at_paper_budget
        variants = sorted({r.variant for r in group})
        for variant in variants:
            chosen = [r for r in group if r.variant == variant]
            dmc = all(r.env_id.startswith("NoisyDMC/") for r in chosen)
            title = f"{variant or 'other'} envs, budget: {budget}"
            reported = _reported_for(args.reported, paper_budget, variant, dmc)
            table = build_table(title, chosen, reported)
            if args.published and any(r.env_id.startswith("NoisyDMC/") for r in chosen):
                add_published(table, chosen)
            hidden = dmc and variant in TABLE_OF_VARIANT
            if args.reported == "auto" and not paper_budget and hidden:
                table.notes.append("below the paper's budget: reported numbers hidden (--reported all shows them)")
            if dmc and args.reported in TABLES and reported is None:  # the named table has no cell of this variant
                table.notes.append(f"--reported {args.reported} reports no {variant or 'other'} envs: none shown")
            tables.append(table)
            groups.append(chosen)
            if args.format == "html":
                continue
            parts = [_render([table], args.format)] if args.format != "csv" else []
            if not args.no_aggregates and args.format != "csv":
                parts.append(_aggregates(chosen, args.bootstrap_reps, args.format))
            if plots is not None:
                png = learning_curves(chosen, title, _plot_file(plots / f"curves_{slug(title)}.png"))
                parts.append(f"learning curves: {png}" if args.format == "markdown" else f"% curves: {png}")
            sections.append("\n\n".join(p for p in parts if p))
    if args.format == "html":
        results = [None if args.no_aggregates else aggregates.compute(g, args.bootstrap_reps) for g in groups]
        shown = [] if args.no_probes else runs
        print(f"wrote {web.write_runs_page(Path(args.out), tables, groups, results, shown, skipped, left_out)}")
        return SKIPPED_EXIT if skipped else 0
    if not args.no_probes and args.format == "markdown":
        sections.append("\n".join(["Probes (probe.json of each run):", *_probes(runs, plots)]))
    if left_out and args.format == "markdown":  # a report read without its stderr says what it lacks
        sections.append("\n".join([f"Left out: {web.LEFT_OUT}:", *(f"- {md(line)}" for line in left_out)]))
    if skipped and args.format == "markdown":
        sections.append("\n".join(["Skipped run directories (unreadable):", *(f"- {md(p)}" for p in skipped)]))
    text = render_csv(tables) if args.format == "csv" else "\n\n".join(sections) + "\n"
    if args.out:
        try:
            atomic_write_text(args.out, text)
        except NotReplaceableError as error:  # made since the checks above (by another program)
            raise ValueError(f"--out {error}") from None
    else:
        sys.stdout.write(text)
    return SKIPPED_EXIT if skipped else 0


if __name__ == "__main__":
    sys.exit(main())
