"""The page of the committed result files (``noisy-leaderboard --results benchmarks/results``), read
as a reader would: one section per file with its raw values, the DMC evidence as a leaderboard per
task whose every number equals the file's (rounded as shown), aggregates that follow rliable's
definitions, the claims and targets, compact tables for the other kinds, and images that decode.
The checks (tests/support/results_page.py) are shown to fail on a file that says otherwise."""

from __future__ import annotations

import html
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from support import results_page as reader

from leaderboard import claims, cli, published

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"
EVIDENCE = ("dmc_evidence_10k", "dmc_evidence_10k_further", "dmc_evidence_50k_debug_sizes")


def _build(folder: Path, out: Path) -> reader.Page:
    args = ["--results", str(folder), "--format", "html", "--out", str(out), "--bootstrap-reps", "100"]
    assert cli.main(args) == 0
    return reader.page_from(out)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, reader.Page]:
    out = tmp_path_factory.mktemp("results-page")
    return out, _build(RESULTS, out)


def test_one_section_per_file_with_its_raw_values(site: tuple[Path, reader.Page]) -> None:
    _, page = site
    files = reader.read_results(RESULTS)
    assert sorted(page) == sorted(files)
    for stem, result in files.items():
        assert json.loads(page[stem]["raw"]) == result, stem


def test_the_evidence_tables_hold_the_files_numbers(site: tuple[Path, reader.Page]) -> None:
    _, page = site
    files = reader.read_results(RESULTS)
    for stem in EVIDENCE:
        assert reader.evidence_mismatches(page[stem], files[stem]) == [], stem


def test_the_aggregates_follow_rliables_definitions(site: tuple[Path, reader.Page]) -> None:
    """Final return / 1000 (DMC's episodes pay at most 1 per env step), agents with 3 finished seeds on each task."""
    _, page = site
    result = reader.read_results(RESULTS)["dmc_evidence_10k"]
    scores = {}
    for agent in dict.fromkeys(r["agent"] for env in result["envs"].values() for r in env["runs"]):
        columns = [
            [r["final_return"] / 1000 for r in sorted(env["runs"], key=lambda r: r["seed"])
             if r["agent"] == agent and r["state"] == "done"]
            for env in result["envs"].values()
        ]  # fmt: skip
        if min(map(len, columns)) >= 3:
            scores[agent] = np.array([c[:3] for c in columns]).T
    assert len(scores) == 8
    assert reader.aggregate_mismatches(page["dmc_evidence_10k"], scores) == []
    further = page["dmc_evidence_10k_further"]  # one finished seed per agent: no interval, said so
    assert reader.tables(further, "aggregates") == [] and not any("aggregates" in src for src in further["images"])


def test_the_claims_and_targets_are_the_rules_on_the_files(site: tuple[Path, reader.Page]) -> None:
    _, page = site
    files = reader.read_results(RESULTS)
    section = page["dmc_evidence_10k"]
    merged = claims.with_further_seeds(files["dmc_evidence_10k"]["envs"], files["dmc_evidence_10k_further"]["envs"])
    rows = reader.rows_by_header(reader.tables(section, "claims")[0])
    verdicts = [claims.claim_verdict(merged, left, right) for _, left, right in claims.CLAIMS]
    assert [f"{row['verdict']} ({list(row.values())[2]})" for row in rows] == verdicts
    assert [row["claim"] for row in rows] == [claim.replace("`", "") for claim, _, _ in claims.CLAIMS]
    targets = reader.rows_by_header(reader.tables(section, "targets")[0])
    expected = claims.target_rows(files["dmc_evidence_10k"]["envs"])
    assert [tuple(row.values()) for row in targets] == [(t.replace("`", ""), m, v) for t, m, v in expected]
    assert reader.target_return_mismatches(section, files["dmc_evidence_10k"]) == []


def test_the_trials_table_holds_the_tuning_files_numbers(site: tuple[Path, reader.Page]) -> None:
    _, page = site
    result = reader.read_results(RESULTS)["paper_objective_tuning"]
    rows = reader.rows_by_header(reader.tables(page["paper_objective_tuning"], "trials")[0])
    assert [row["trial"].removesuffix(" (borrowed term)") for row in rows] == list(result["trials"])
    for row in rows:
        trial = result["trials"][row["trial"].removesuffix(" (borrowed term)")]
        assert row["targets met"] == f"{trial['targets_met']} of {len(result['targets'])}"
        assert row["margin"] == reader.as_shown(trial["margin"], row["margin"])
        assert row["final return"] == reader.as_shown(trial["final_return"], row["final return"])
        for header, key in reader.PROBE_KEYS.items():
            if header in row:
                value = trial["probe"].get(key)
                assert row[header] == ("–" if value is None else reader.as_shown(value, row[header])), header


def test_every_keyed_cell_of_the_other_kinds_is_the_files_value(site: tuple[Path, reader.Page]) -> None:
    _, page = site
    for stem, result in reader.read_results(RESULTS).items():
        checked, problems = reader.keyed_mismatches(page[stem], result)
        assert problems == [] and checked > 0, stem
        if stem not in (*EVIDENCE, "paper_objective_tuning"):  # compact: a few tables, not every value
            assert len(page[stem]["tables"]) <= 3 and checked < _leaves(result), stem


def _leaves(value: object) -> int:
    if isinstance(value, dict | list):
        return sum(_leaves(v) for v in (value.values() if isinstance(value, dict) else value))
    return 1


def test_every_image_decodes(site: tuple[Path, reader.Page]) -> None:
    out, page = site
    assert page["dmc_evidence_10k"]["images"], "the evidence has its interval plot"
    for stem, section in page.items():
        assert reader.image_problems(section, out) == [], stem


def test_the_checks_fail_on_a_file_that_says_otherwise(site: tuple[Path, reader.Page], tmp_path: Path) -> None:
    """The page of the committed files against altered copies of them: each check finds the change."""
    _, page = site
    files = reader.read_results(RESULTS)
    evidence = json.loads(json.dumps(files["dmc_evidence_10k"]))
    evidence["envs"]["NoisyDMC/CheetahRun-diverse-v0"]["runs"][0]["final_return"] += 1.0
    assert reader.evidence_mismatches(page["dmc_evidence_10k"], evidence) != []
    assert reader.target_return_mismatches(page["dmc_evidence_10k"], evidence) != []
    speed = json.loads(json.dumps(files["env_speed"]))
    speed["median_decisions_per_second"] = {k: v * 1.01 for k, v in speed["median_decisions_per_second"].items()}
    assert reader.keyed_mismatches(page["env_speed"], speed)[1] != []
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG not a picture")
    assert reader.image_problems({"images": ["broken.png"]}, tmp_path) != []
    assert reader.aggregate_mismatches(page["dmc_evidence_10k"], {"ours": np.full((3, 2), 0.5)}) != []


def _learning_fixture() -> dict:
    """A made-up learning file (test input only, never shown as measured): two seeds of one agent
    and three of another on a task with a published DreamerV3 curve."""
    steps = [10_000, 20_000]
    runs = {str(s): {"env_steps": steps, "returns": [100.0 + s, 200.0 + 10 * s]} for s in range(3)}
    curve = {"env_steps": steps, "mean": [101.0, 210.0], "std": [0.8, 8.2], "min": [100.0, 200.0],
             "max": [102.0, 220.0], "seeds": [0, 1, 2]}  # fmt: skip
    curve["published_mean"] = [published.published_mean_at("CheetahRun", s) for s in steps]
    curve["fraction_of_published"] = [m / p for m, p in zip(curve["mean"], curve["published_mean"], strict=True)]
    two = {**curve, "seeds": [0, 1]}
    agents = {"ours": {"runs": runs, "curve": curve}, "dreamerv3": {"runs": {k: runs[k] for k in "01"}, "curve": two}}
    env = {"task": "CheetahRun", "agents": agents}
    settings = {"agents": ["ours", "dreamerv3"], "preset": "cpu", "steps": 20_000, "eval_every": 10_000,
                "eval_episodes": 10, "seeds": [0, 1, 2], "render_quality": "fast", "target_fraction": 0.5}  # fmt: skip
    provenance = {"command": "made up", "commit": "0" * 40, "date": "2026-01-01", "machine": {"cpu": "x", "cores": 1}}
    return {**provenance, "settings": settings, "envs": {"NoisyDMC/CheetahRun-noiseless-v0": env}}


def test_a_learning_file_gets_its_curves_beside_the_published_ones(tmp_path: Path) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    result = _learning_fixture()
    (folder / "dmc_learning_fixture.json").write_text(json.dumps(result))
    page = _build(folder, tmp_path / "site")
    section = page["dmc_learning_fixture"]
    assert reader.image_problems(section, tmp_path / "site") == [] and len(section["images"]) == 2
    # dreamerv3 has 2 seeds, fewer than a bootstrap needs: the aggregates are ours's alone (last returns / 1000)
    assert reader.aggregate_mismatches(section, {"ours": np.array([[0.2], [0.21], [0.22]])}) == []
    rows = reader.rows_by_header(reader.tables(section, "curve")[0])
    env = result["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]
    expected = [(agent, i) for agent, data in env["agents"].items() for i in range(len(data["curve"]["env_steps"]))]
    assert [(row["agent"], int(row["env step"])) for row in rows] == [
        (agent, env["agents"][agent]["curve"]["env_steps"][i]) for agent, i in expected
    ]
    for row, (agent, i) in zip(rows, expected, strict=True):
        curve = env["agents"][agent]["curve"]
        mean, std = row["return (mean ± std)"].split(" ± ")
        assert (mean, std) == (reader.as_shown(curve["mean"][i], mean), reader.as_shown(curve["std"][i], std))
        shown = row["DreamerV3 published (noiseless)"]
        assert shown == reader.as_shown(curve["published_mean"][i], shown) and row["seeds"] == str(len(curve["seeds"]))
    assert reader.keyed_mismatches(section, result)[1] == []


def test_a_task_without_runs_gets_a_note_and_no_empty_panel(tmp_path: Path) -> None:
    """A set's second task not run yet drew an empty panel with a legend of nothing (matplotlib's
    "No artists with labels" warning) and an empty table."""
    import warnings

    from PIL import Image

    folder = tmp_path / "results"
    folder.mkdir()
    result = _learning_fixture()
    result["envs"]["NoisyDMC/CartpoleSwingup-noiseless-v0"] = {"task": "CartpoleSwingup", "agents": {}}
    (folder / "dmc_learning_fixture.json").write_text(json.dumps(result))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the legend warning included
        page = _build(folder, tmp_path / "site")
    section = page["dmc_learning_fixture"]
    assert "No run of this task has an evaluation yet." in (tmp_path / "site" / "index.html").read_text()
    assert len(reader.tables(section, "curve")) == 1
    (curves,) = (tmp_path / "site" / "assets").glob("*_curves.png")
    with Image.open(curves) as image:  # one panel of 4.6 x 3.4 inches at 100 dpi, not two
        assert image.size == (460, 340)


def test_a_file_of_a_known_kind_but_another_shape_gets_a_note(tmp_path: Path) -> None:
    folder = tmp_path / "results"
    folder.mkdir()
    shutil.copy(RESULTS / "env_speed.json", folder)
    broken = {"command": "x", "trials": {"a": {"probe": None}}, "targets": {"k": [0.5, True]}, "speed": 1.5}
    (folder / "odd.json").write_text(json.dumps(broken))
    page = _build(folder, tmp_path / "site")
    text = html.unescape((tmp_path / "site" / "index.html").read_text(encoding="utf-8"))
    assert "not of the shape of its kind (KeyError: 'targets_met')" in text
    assert reader.keyed_mismatches(page["odd"], broken) == (1, [])  # its one top-level number, as the file has it


def test_an_evidence_sets_curve_is_over_the_steps_every_finished_seed_reached() -> None:
    from leaderboard.results_evidence import seed_curve

    runs = [
        {"seed": 0, "state": "done", "final_return": 4.0, "curve": [[5, 1.0], [10, 4.0]]},
        {"seed": 1, "state": "done", "final_return": 8.0, "curve": [[5, 3.0], [10, 8.0], [15, 9.0]]},
        {"seed": 2, "state": "running", "final_return": None, "curve": [[5, 100.0]]},  # unfinished: left out
    ]
    assert seed_curve(runs) == {"env_steps": [5, 10], "mean": [2.0, 6.0], "min": [1.0, 4.0], "max": [3.0, 8.0],
                                "seeds": [0, 1]}  # fmt: skip
    assert seed_curve(runs[2:])["env_steps"] == []


def test_the_evidence_section_shows_its_runs_curves(site: tuple[Path, reader.Page]) -> None:
    images = site[1]["dmc_evidence_50k_debug_sizes"]["images"]
    assert any(src.endswith("_curves.png") for src in images), images


def test_the_longest_set_of_a_kind_comes_first(tmp_path: Path) -> None:
    """The README's picture is the page's top: the validation at 100k, not a trial of 20k before it."""
    folder = tmp_path / "results"
    folder.mkdir()
    for name, steps in (("a_short", 20_000), ("b_long", 100_000)):
        result = _learning_fixture()
        result["settings"]["steps"] = steps
        (folder / f"{name}.json").write_text(json.dumps(result))
    assert list(_build(folder, tmp_path / "site")) == ["b_long", "a_short"]
