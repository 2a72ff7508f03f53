"""An evidence result file that contradicts itself is refused by the docs' tables and the page (sweep 18)."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

from leaderboard.evidence_checks import evidence_problem

ROOT = Path(__file__).resolve().parents[2]


def _result() -> dict:
    run = {"agent": "ours", "seed": 0, "state": "done", "final_return": 2.0, "returns": [1.0, 3.0],
           "train_and_eval_seconds": 60.0, "cpu_seconds": 50.0,
           "probe": {"env_step": 100, "episodes": 2, "recon_mask_iou": 0.5, "mlp_r2_state_from_s": 0.4}}  # fmt: skip
    other = {**copy.deepcopy(run), "seed": 1}
    return {"settings": {"steps": 100, "seeds": [0, 1]}, "envs": {"E": {"runs": [run, other]}}}


@pytest.mark.parametrize(("edit", "said"), [
    (lambda r: r["envs"]["E"]["runs"][0].update(final_return=999.0), "runs[0].final_return is 999.0, not the mean"),
    (lambda r: r["envs"]["E"]["runs"][1].update(seed=0), "ours seed 0 a second time on E, one run counted twice"),
    (lambda r: r["envs"]["E"]["runs"][0].update(train_and_eval_seconds=-100), "train_and_eval_seconds is -100"),
    (lambda r: r["envs"]["E"]["runs"][0]["probe"].update(recon_mask_iou=7), "recon_mask_iou is 7, a share outside"),
    (lambda r: r["envs"]["E"]["runs"][0]["probe"].update(mlp_r2_state_from_s=1.5), "is 1.5, an R2 above 1"),
    (lambda r: r["envs"]["E"]["runs"][0]["probe"].update(env_step=50), "env_step is 50, not the set's budget of 100"),
    (lambda r: r["envs"]["E"]["runs"][0]["probe"].update(episodes=0), "probe.episodes is 0, no count"),
    (lambda r: r["settings"].update(seeds=[0, 0]), "settings.seeds is [0, 0], a seed named twice"),
    (lambda r: r["envs"]["E"]["runs"][1].update(seed=7), "runs[1].seed is 7, not one of settings.seeds [0, 1]"),
    (lambda r: r["envs"]["E"]["runs"][0]["probe"].update(fit_episodes=3), "fit_episodes is 3, more than its 2"),
])  # fmt: skip
def test_each_contradiction_is_named(edit, said: str) -> None:
    result = _result()
    assert evidence_problem(result) == ""
    edit(result)
    assert said in evidence_problem(result)


def test_the_docs_and_the_page_refuse_an_edited_final_return(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Sweep 18: a final return of 999 beside returns averaging 7.25 became 335.4 ± 574.7 in the
    docs' table and on the page, and flipped four claims."""
    import importlib.util
    import sys

    from leaderboard import results_page

    for path in (ROOT / "benchmarks" / "results").glob("*.json"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    data = json.loads((tmp_path / "dmc_evidence_10k.json").read_text())
    data["envs"]["NoisyDMC/CheetahRun-diverse-v0"]["runs"][0]["final_return"] = 999.0
    (tmp_path / "dmc_evidence_10k.json").write_text(json.dumps(data))
    sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location("doc_tables_for_checks", ROOT / "scripts" / "doc_tables.py")
    doc_tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(doc_tables)
    monkeypatch.setattr(doc_tables, "RESULTS", tmp_path)
    with pytest.raises(ValueError, match=re.escape("runs[0].final_return is 999.0, not the mean of its returns")):
        doc_tables.dmc_evidence_table()
    _, problems = results_page.write(tmp_path / "site", tmp_path, reps=10)
    assert any("dmc_evidence_10k.json: envs.NoisyDMC/CheetahRun-diverse-v0.runs[0].final_return" in p for p in problems)


@pytest.mark.parametrize(("edit", "said"), [
    (lambda d: d.update(best="nosuch"), "best is 'nosuch', no trial of the file"),
    (lambda d: next(iter(d["trials"].values()))["probe"].update(recon_mask_iou=3), "recon_mask_iou is 3, a share"),
    (lambda d: d["settings"].update(steps=0), "steps is 0, not a whole number"),
])  # fmt: skip
def test_the_tuning_table_refuses_a_best_trial_or_numbers_the_file_cannot_hold(edit, said: str) -> None:
    """Sweep 18: a best trial that is not in the file, a mask IoU of 3 and 0 env steps were printed."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import evidence_tables

    data = json.loads((ROOT / "benchmarks" / "results" / "paper_objective_tuning.json").read_text())
    evidence_tables.paper_objective_table(copy.deepcopy(data))  # the committed file passes
    edit(data)
    with pytest.raises(ValueError, match=re.escape(said)):
        evidence_tables.paper_objective_table(data)


def test_a_number_beyond_a_floats_range_is_refused_where_infinity_would_be_shown(tmp_path: Path) -> None:
    """Sweep 18: a literal 1e999 in a result file was shown as inf on the page, unflagged."""
    from leaderboard import results_page
    from noisy_control.fileio import loads

    assert loads('{"a": NaN, "b": 2.5}')["b"] == 2.5  # what our writers write still reads
    text = (ROOT / "benchmarks" / "results" / "run_profile_cpu.json").read_text()
    (tmp_path / "run_profile_cpu.json").write_text(text.replace('"cpu_seconds_per_env_step": ', '"x": 1e999, "y": ', 1))
    _, problems = results_page.write(tmp_path / "site", tmp_path, reps=10)
    assert any("run_profile_cpu.json" in p and "1e999 is beyond a float's range" in p for p in problems), problems
