"""Where ``noisy-leaderboard`` may write, checked before anything is read or written.

A report (``--out FILE``) replaces only a regular file: renaming over a FIFO, a device or a link
would destroy what a reader or another program relies on (the rename replaces the node itself,
not what it leads to). A page (``--format html --out DIR``) goes only into a folder that is new,
empty, or one this tool wrote (``assets/`` and an ``index.html`` whose head is the page's own:
``PAGE_MARKER``, or the head pages had before it), and never through a link inside it: a link
would let a file land outside the requested folder. Each check looks at paths only (a FIFO is
never opened; an index.html is read for its head alone) and fails with one line naming the flag,
the path and the way out.
"""

from __future__ import annotations

import os
from pathlib import Path

from leaderboard.cli_checks import check_no_dangling_parent
from leaderboard.rundir import RunDir
from noisy_control.fileio import check_replaceable

PAGE_ENTRIES = frozenset({"index.html", "assets"})
"""What ``leaderboard.web`` writes into a page's folder (and nothing else)."""
PAGE_MARKER = '<meta name="generator" content="noisy-leaderboard">'
"""In the head of every page ``leaderboard.web`` writes: an index.html without it is someone else's."""
PAGE_MARKER_BYTES = 512
"""How far into an index.html the marker is looked for (the page writes it first in its head)."""
EARLIER_PAGE_HEAD = (
    '<!doctype html><html lang="en"><head><meta charset="utf-8">'
    '<meta name="viewport" content="width=device-width, initial-scale=1"><title>noisy-control '
)
"""How the pages of versions before ``PAGE_MARKER`` began: their folders stay the tool's."""


def _temporary(name: str) -> bool:
    """A temporary file an atomic write killed midway left behind (``.index.html.XXXX.tmp``)."""
    return name.startswith(".index.html.") and name.endswith(".tmp")


def _writable_parent(path: Path, flag: str) -> None:
    """The nearest existing ancestor of ``path`` is a folder this user can write (the rest is made)."""
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
                raise ValueError(f"{flag} {path}: {parent} is not a folder this user can write; give another path")
            return


def check_report_file(given: str, flag: str = "--out") -> Path:
    """The text report's path: absent (made, with its folders) or a regular file (replaced)."""
    if given.endswith(("/", os.sep)) or Path(given).name in ("", ".", ".."):
        # pathlib drops a trailing slash: without this check "DIR/" would become a file named DIR.
        raise ValueError(
            f"{flag} {given} names a folder; give the report's file (e.g. {given.rstrip('/' + os.sep)}/report.md), "
            f"or leave {flag} out to print it"
        )
    path = Path(given)
    if path.is_dir() and not path.is_symlink():
        raise ValueError(f"{flag} {path} is a folder; give the report's file in it, or leave {flag} out to print it")
    try:
        check_replaceable(path)
    except ValueError as error:
        raise ValueError(f"{flag} {error}, or leave {flag} out to print to standard output") from None
    _writable_parent(path, flag)
    return path


def check_page_folder(given: str, flag: str = "--out") -> Path:
    """The page's folder: absent (made), empty, or a page this tool wrote, with no link inside."""
    path = Path(given)
    if path.is_symlink() or (path.exists() and not path.is_dir()):
        raise ValueError(f"{flag} {path}: not a folder (a file or a link); the page is a folder: give a new one")
    way_out = "give a new or empty folder (the page writes index.html and assets/ there)"
    if path.is_dir():
        names = sorted(child.name for child in path.iterdir() if not _temporary(child.name))
        strangers = [name for name in names if name not in PAGE_ENTRIES]
        if strangers:
            raise ValueError(f"{flag} {path} holds {strangers[0]!r}, which this tool did not write; {way_out}")
        if "index.html" in names and "assets" not in names:  # the tool makes assets/ before index.html
            raise ValueError(f"{flag} {path} holds an index.html this tool did not write; {way_out}")
        index, assets = path / "index.html", path / "assets"
        if index.is_symlink() or (index.exists() and not index.is_file()):
            raise ValueError(f"{flag} {path}: {index} is a link or not a regular file; {way_out}")
        if index.is_file() and not _our_page(index):
            raise ValueError(f"{flag} {path} holds an index.html this tool did not write; {way_out}")
        if assets.is_symlink() or (assets.exists() and not assets.is_dir()):
            raise ValueError(f"{flag} {path}: {assets} is a link or not a folder; {way_out}")
        if (path / "assets").is_dir():
            for child in (path / "assets").iterdir():
                if child.is_symlink() or not child.is_file():
                    raise ValueError(
                        f"{flag} {path}: {child} is a link or not a regular file (the page would write through "
                        f"it); remove it or {way_out}"
                    )
    _writable_parent(path, flag)
    return path


def _our_page(index: Path) -> bool:
    """Whether ``index`` (a regular file) is a page ``leaderboard.web`` wrote: its marker near the top."""
    try:
        fd = os.open(index, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return False
    with os.fdopen(fd, "rb") as file:
        head = file.read(PAGE_MARKER_BYTES)
    return PAGE_MARKER.encode() in head or head.startswith(EARLIER_PAGE_HEAD.encode())


def check_results_folder(given: str, runs: list[str], flag: str = "--results") -> Path:
    """The folder of result files a ``--results`` page is built from (given without RUNS)."""
    if runs:
        raise ValueError(
            f"{flag} builds a page of the result files alone: give RUNS or {flag}, not both "
            f"(RUNS given: {', '.join(runs)})"
        )
    path = Path(given)
    if not path.exists():
        raise ValueError(f"{flag} {path}: no such folder; give the folder of result files (e.g. benchmarks/results)")
    if not path.is_dir():
        raise ValueError(f"{flag} {path} is not a folder; give the folder that holds the result files (*.json)")
    if not any(path.glob("*.json")):
        raise ValueError(f"{flag} {path} holds no result files (*.json); give the folder that holds them")
    return path


def check_not_link(given: str, flag: str, kind: str) -> None:
    """``given`` is no link, to something or to nothing: whatever is written lands where the link
    leads, and a dangling one would otherwise be judged by its target's folder (a run folder, a
    missing parent), which names the wrong problem. Checked before any other check of the path."""
    path = Path(given)
    if path.is_symlink():
        dangling = "" if path.exists() else " (to nothing)"
        raise ValueError(f"{flag} {given} is a link{dangling}; give a {kind} of your own")
    check_no_dangling_parent(given, flag)


def check_apart(report: str, plots: str) -> None:
    """The report file (``--out``) and the figures' folder (``--plots``) do not overlap: the
    figures are written first, so a report at the plots folder, or above it, would find a folder
    made where its file goes (and fail after the figures were written), and a report named as a
    figure in that folder would replace it. Compared resolved, so a link above either is seen through."""
    out, figures = Path(report).resolve(), Path(plots).resolve()
    if out == figures or out in figures.parents:
        where = "is also the --plots folder" if out == figures else f"holds the --plots folder {plots}"
        raise ValueError(
            f"--out {report}: {where} (the figures would make it a folder); give the report a file of its own, "
            f"e.g. {Path(plots) / 'report.md'}"
        )
    if out.parent == figures and out.suffix == ".png" and out.name.startswith(("curves_", "reconstruction_")):
        raise ValueError(
            f"--out {report}: a name the --plots figures in {plots} take (curves_*.png, reconstruction_*.png); "
            "give the report another name"
        )


PLOT_PATTERNS = ("curves_*.png", "reconstruction_*.png")
"""The names ``noisy-leaderboard --plots`` writes (``leaderboard.cli``): which ones depends on the
tables, known only after the runs are read, so every name of these forms is checked up front."""


def check_plot_names(given: str, flag: str = "--plots") -> None:
    """No figure name in the plots folder is a link or a node other than a regular file: the
    figures are replaced one by one, so one such name met midway would stop the command after
    the figures before it were written (the writer refuses it there too)."""
    folder = Path(given)
    if not folder.is_dir():
        return  # made afresh: nothing in it yet
    for pattern in PLOT_PATTERNS:
        for path in sorted(folder.glob(pattern)):
            if path.is_symlink() or not path.is_file():
                raise ValueError(
                    f"{flag} {given}: {path} is a link or not a regular file; not replaced: remove it or use "
                    "another folder"
                )


def check_outside_runs(given: str, flag: str) -> None:
    """``given`` lies in no run folder (a folder whose ``config.json`` is a run's): a report named
    ``evals.jsonl`` there, or a page or plots folder inside one, would replace or add to the very
    files the tables are read from."""
    path = Path(given).resolve()
    for folder in (path, *path.parents):
        config = folder / "config.json"
        if config.is_file() and not config.is_symlink() and RunDir(folder).is_run():  # the run folder itself too
            raise ValueError(f"{flag} {given}: in the run folder {folder}; write the output elsewhere")
