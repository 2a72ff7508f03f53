"""The leaderboard as a static page: the same numbers as the CSV, escaped strings, nothing from
outside the given folders, and (in a real headless Chromium, from file://) no console errors,
every image decoded, the tables' numbers equal to the CSV's and the payload never run; then the
page of the committed result files in the same browser, its numbers equal to the files'
(tests/leaderboard/test_results_page.py reads the same page without a browser)."""

from __future__ import annotations

import csv
import io
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import cv2
import numpy as np
import pytest
from support import results_page
from support.rundirs import make_run

from leaderboard import cli, web
from leaderboard.rundir import RunDir

ROOT = Path(__file__).resolve().parents[2]
PAYLOAD = '<script>window.pwned = 1</script><img src=x onerror="window.pwned = 2">'
FINALS = {
    ("NoisyDMC/CheetahRun-diverse-v0", "ours"): [500.0, 520.0, 540.0],
    ("NoisyDMC/CheetahRun-diverse-v0", "dreamer"): [100.0, 150.0, 200.0],
    ("NoisyDMC/WalkerRun-diverse-v0", "ours"): [400.0, 440.0, float("nan")],
    ("NoisyDMC/WalkerRun-diverse-v0", "dreamer"): [500.0, 500.0, 500.0],
}


@pytest.fixture
def runs_dir(tmp_path: Path) -> Path:
    runs = tmp_path / "runs"
    for (env_id, agent), finals in FINALS.items():
        for seed, final in enumerate(finals):
            run = make_run(runs, env_id, agent, seed, final)
            if agent == "ours" and seed == 0:
                config = run.read_config() | {"agent_config": {"note": PAYLOAD}}
                run.config_path.write_text(__import__("json").dumps(config))
                run.write_probe({"env_step": 1_000_000, "split": "test", "supported": True, "r2_state_from_s": 0.875})
                grid = np.zeros((40, 60, 3), np.uint8)
                grid[:, :30] = (0, 0, 255)
                cv2.imwrite(str(run.grid_path), grid)
    # a run whose grid is a link to a file outside every run directory
    outside = tmp_path / "secret.png"
    cv2.imwrite(str(outside), np.full((8, 8, 3), 7, np.uint8))
    linked = RunDir.for_run(runs, "NoisyDMC/CheetahRun-diverse-v0", "dreamer", 0)
    linked.grid_path.symlink_to(outside)
    return runs


def _site(runs_dir: Path, out: Path) -> Path:
    assert cli.main([str(runs_dir), "--format", "html", "--out", str(out), "--bootstrap-reps", "100"]) == 0
    return out / "index.html"


def _csv(runs_dir: Path, capsys: pytest.CaptureFixture) -> list[dict[str, str]]:
    capsys.readouterr()
    assert cli.main([str(runs_dir), "--format", "csv"]) == 0
    return list(csv.DictReader(io.StringIO(capsys.readouterr().out)))


class _Cells(HTMLParser):
    """The leaderboard tables' cells: (table title, task, column) -> text."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: dict[tuple[str, str, str], str] = {}
        self.tags: list[str] = []
        self._title, self._key, self._text = "", None, []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        self.tags.append(tag)
        if tag == "table" and "data-title" in values:
            self._title = values["data-title"] or ""
        if tag == "td" and "data-task" in values:
            self._key, self._text = (self._title, values["data-task"], values["data-column"]), []

    def handle_data(self, data: str) -> None:
        if self._key:
            self._text.append(data)

    def handle_endtag(self, tag: str) -> None:
        if tag == "td" and self._key:
            self.cells[self._key] = "".join(self._text)
            self._key = None


def _expected(row: dict[str, str]) -> str:
    if int(row["n"]) == 0:
        return "NaN/inf"
    text = f"{float(row['mean']):.2f} ± {float(row['std']):.2f}"
    return text + ("†" if int(row["incomplete"]) else "") + (f"‡{row['nonfinite']}" if int(row["nonfinite"]) else "")


def test_the_page_shows_the_csvs_numbers(runs_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    page = _site(runs_dir, tmp_path / "site")
    parser = _Cells()
    parser.feed(page.read_text(encoding="utf-8"))
    rows = _csv(runs_dir, capsys)
    assert rows and {(r["table"], r["task"], r["column"]): _expected(r) for r in rows} == parser.cells
    assert "‡1" in "".join(parser.cells.values())  # the NaN seed is flagged as in the text table


def test_the_page_is_self_contained_and_escapes_every_string(runs_dir: Path, tmp_path: Path) -> None:
    page = _site(runs_dir, tmp_path / "site")
    text = page.read_text(encoding="utf-8")
    parser = _Cells()
    parser.feed(text)
    assert "script" not in parser.tags and "link" not in parser.tags and "iframe" not in parser.tags
    assert "http://" not in text and "https://" not in text
    assert "&lt;script&gt;window.pwned = 1&lt;/script&gt;" in text and "<script" not in text
    assets = sorted((tmp_path / "site" / "assets").iterdir())
    grids = [p for p in assets if p.suffix == ".png"]
    assert [p.name for p in assets if p.suffix == ".svg"] == ["aggregates_0.svg", "curves_0.svg"]
    assert len(grids) == 2  # ours seed 0 on both tasks; the linked grid is not copied
    assert all(cv2.imread(str(p)).shape == (40, 60, 3) for p in grids)
    assert "IQM" in text and "optimality gap" in text and "P(ours &gt; X)" in text
    assert "config and noise setup" in text and "r2_state_from_s" in text


def test_a_grid_not_shown_is_named_on_the_page(runs_dir: Path, tmp_path: Path) -> None:
    """Sweep 11's suspicion: an unreadable reconstruction.png (or a link) left the run's section
    without its grid and without a word, where the Markdown report names it."""
    broken = RunDir.for_run(runs_dir, "NoisyDMC/WalkerRun-diverse-v0", "dreamer", 1)
    broken.grid_path.write_bytes(b"not a png")
    text = _site(runs_dir, tmp_path / "site").read_text(encoding="utf-8")
    assert text.count("reconstruction grid not shown: reconstruction.png is no PNG") == 1
    assert text.count("reconstruction grid not shown: reconstruction.png is a link or not a regular file") == 1
    assert text.count("reconstruction grid not shown") == 2  # runs without a grid get no note


def test_the_escape_check_fails_on_a_writer_that_does_not_escape(
    runs_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(web, "escape", str)
    text = _site(runs_dir, tmp_path / "site").read_text(encoding="utf-8")
    assert "<script>window.pwned = 1</script>" in text


def test_a_page_of_the_committed_results(tmp_path: Path) -> None:
    out = tmp_path / "results"
    folder = ROOT / "benchmarks" / "results"
    assert cli.main(["--results", str(folder), "--format", "html", "--out", str(out), "--bootstrap-reps", "100"]) == 0
    text = (out / "index.html").read_text(encoding="utf-8")
    for path in folder.glob("*.json"):
        assert f"<h2>{path.stem}</h2>" in text
    assert "<script" not in text


def test_html_needs_an_out_folder(runs_dir: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main([str(runs_dir), "--format", "html"]) == 2
    assert "--out DIR" in capsys.readouterr().err


def _browser():
    """A headless Chromium through Selenium; skipped where none is installed, except in CI."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        webdriver = None
    if webdriver is None or not chromium or not driver_path:
        if os.environ.get("CI"):
            pytest.fail("CI needs chromium, chromium-driver and selenium (.ci/run installs them)")
        pytest.skip("needs chromium, chromium-driver and selenium (README: Development)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,900", "--hide-scrollbars"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver_path), options=options)


def test_in_a_real_browser_from_file(runs_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    page = _site(runs_dir, tmp_path / "site")
    rows = _csv(runs_dir, capsys)
    browser = _browser()
    try:
        browser.get(page.as_uri())
        errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
        assert errors == []
        widths = browser.execute_script("return Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)")
        assert len(widths) == 4 and all(w > 0 for w in widths), widths  # 2 plots, 2 grids
        cells = browser.execute_script(
            "return Array.from(document.querySelectorAll('td[data-task]')).map(td => "
            "[td.closest('table').dataset.title, td.dataset.task, td.dataset.column, td.textContent])"
        )
        assert {(t, k, c): text for t, k, c, text in cells} == {
            (r["table"], r["task"], r["column"]): _expected(r) for r in rows
        }
        assert browser.execute_script("return window.pwned === undefined")
        assert PAYLOAD.split("<img")[0] in browser.execute_script("return document.body.textContent")  # as text
    finally:
        browser.quit()


def test_the_committed_results_in_a_real_browser(tmp_path: Path) -> None:
    """The page of benchmarks/results/ as Chromium shows it: no console error, every image drawn,
    one section per file, and the numbers of its tables (read from the rendered DOM) the files'.
    ``NOISY_PAGE_SCREENSHOT=assets/leaderboard_page.png`` keeps a screenshot of its top (the README's)."""
    folder, out = ROOT / "benchmarks" / "results", tmp_path / "results"
    browser = _browser()
    try:
        assert (
            cli.main(["--results", str(folder), "--format", "html", "--out", str(out), "--bootstrap-reps", "200"]) == 0
        )
        browser.get((out / "index.html").as_uri())
        assert [e for e in browser.get_log("browser") if e["level"] == "SEVERE"] == []
        widths = browser.execute_script("return Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)")
        assert widths and all(w > 0 for w in widths), widths
        page = browser.execute_script(results_page.BROWSER_SCRIPT)
        files = results_page.read_results(folder)
        assert sorted(page) == sorted(files)
        for stem in ("dmc_evidence_10k", "dmc_evidence_10k_further"):
            assert results_page.evidence_mismatches(page[stem], files[stem]) == [], stem
        for stem, result in files.items():
            checked, problems = results_page.keyed_mismatches(page[stem], result)
            assert problems == [] and checked > 0, stem
            assert results_page.image_problems(page[stem], out) == [], stem
        shot = Path(os.environ.get("NOISY_PAGE_SCREENSHOT", tmp_path / "page.png"))
        shot.parent.mkdir(parents=True, exist_ok=True)
        browser.set_window_size(1200, 1300)
        assert browser.save_screenshot(str(shot))
    finally:
        browser.quit()
