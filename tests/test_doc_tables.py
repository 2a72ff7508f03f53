"""Every generated docs table is what scripts/doc_tables.py writes from the code or the committed
result files: a table and its source cannot drift apart."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from support.benchmarks import BENCHMARKS, load_script

ROOT = BENCHMARKS.parent


def _doc_tables():
    return load_script("doc_tables")


TABLES = _doc_tables().TABLES


@pytest.mark.parametrize(("file", "name"), list(TABLES))
def test_the_table_is_the_generated_one(file: str, name: str) -> None:
    doc_tables = _doc_tables()
    current = doc_tables.current_table((ROOT / file).read_text(encoding="utf-8"), name)
    assert current is not None, f"{file} lacks the markers of {name!r}"
    assert current == TABLES[(file, name)](), f"{file}: {name} is stale; run python scripts/doc_tables.py"


def test_misplaced_or_repeated_markers_are_named_not_read_as_a_stale_table() -> None:
    doc_tables = _doc_tables()
    begin, end = doc_tables.markers("t")
    with pytest.raises(ValueError, match="comes before its begin marker"):
        doc_tables.current_table(f"{end}\nold\n{begin}\n", "t")
    with pytest.raises(ValueError, match="appear more than once"):
        doc_tables.current_table(f"{begin}\na\n{end}\n{begin}\nb\n{end}\n", "t")
    assert doc_tables.current_table(f"x\n{begin}\ntable\n{end}\ny", "t") == "table"


def test_a_changed_result_file_makes_its_table_stale(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    doc_tables = _doc_tables()
    for path in (ROOT / "benchmarks" / "results").glob("behaviour_*.json"):
        (tmp_path / path.name).write_text(path.read_text())
    first = next(tmp_path.glob("behaviour_*.json"))
    result = json.loads(first.read_text())
    table = doc_tables.behaviour_table()
    monkeypatch.setattr(doc_tables, "RESULTS", tmp_path)
    assert doc_tables.behaviour_table() == table
    result["agents"][next(iter(result["agents"]))]["same"] = False
    first.write_text(json.dumps(result))
    assert doc_tables.behaviour_table() != table


def test_every_result_file_says_where_it_came_from() -> None:
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        result = json.loads(path.read_text())
        assert {"command", "commit", "date", "machine", "versions"} <= set(result), path.name


RESULT_TABLES = (
    ("env_speed", "env_speed_table"),
    ("cold_start", "cold_start_table"),
    ("robodesk_speed", "robodesk_speed_table"),
    ("eval_speed", "eval_speed_table"),
    ("agent_speed", "agent_speed_table"),
    ("dmc_evidence_10k", "dmc_evidence_table"),
    ("dmc_evidence_10k", "dmc_visibility_table"),
    ("dmc_evidence_10k", "dmc_claims_table"),
    ("dmc_evidence_10k", "dmc_targets_table"),
    ("dmc_evidence_50k_debug_sizes", "dmc_claims_table"),
    ("dmc_evidence_50k_debug_sizes", "dmc_targets_50k_table"),
    ("paper_objective_tuning", "paper_objective_table"),
    ("probe_episodes", "probe_episodes_table"),
    ("dmc_learning_cpu", "dmc_learning_table"),
    ("dmc_learning_cpu_trial1", "dmc_learning_trial_table"),
    ("run_profile_debug", "run_profile_table"),
    ("run_profile_cpu", "run_profile_cpu_table"),
    ("tia_to_ours_debug_10k", "tia_to_ours_table"),
)


def _scaled(value, factor: float):
    """Every float inside ``value`` multiplied by ``factor`` (ints, strings and flags kept)."""
    if isinstance(value, float):
        return value * factor
    if isinstance(value, dict):
        return {key: _scaled(item, factor) for key, item in value.items()}
    if isinstance(value, list):
        return [_scaled(item, factor) for item in value]
    return value


@pytest.mark.parametrize(("name", "generator"), RESULT_TABLES)
def test_a_benchmarks_table_follows_its_measurements(
    name: str, generator: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    doc_tables = _doc_tables()
    result = json.loads((ROOT / "benchmarks" / "results" / f"{name}.json").read_text())
    table = getattr(doc_tables, generator)()
    # Halved where the file holds shares and R2s (above 1 they are refused), else grown by half.
    scaled = _scaled(
        result, 0.5 if name.startswith(("dmc_evidence", "paper_objective", "probe_episodes", "run_profile")) else 1.5
    )
    if name == "eval_speed":  # its ratios are made from its times, and checked against them
        scaled["speedup"] = scaled["serial_seconds"] / scaled["parallel_seconds"]
        scaled["speedup_per_worker"] = scaled["speedup"] / scaled["eval_workers"]
    if name == "agent_speed":  # its ratios too: to dreamer's seconds
        dreamer = scaled["agents"]["dreamer"]["seconds"]
        scaled["ratio_to_baseline"] = {agent: v["seconds"] / dreamer for agent, v in scaled["agents"].items()}
    for path in (ROOT / "benchmarks" / "results").glob("*.json"):  # a table may read other files beside
        (tmp_path / path.name).write_bytes(path.read_bytes())
    (tmp_path / f"{name}.json").write_text(json.dumps(scaled))
    monkeypatch.setattr(doc_tables, "RESULTS", tmp_path)
    assert getattr(doc_tables, generator)() != table


def _envs(values: dict[str, dict[int, tuple[float, float]]]) -> dict:
    """Env id -> results whose agents "a" and "b" have final returns per seed."""
    envs = {}
    for env_id, by_seed in values.items():
        runs = [
            {"agent": agent, "seed": seed, "state": "done", "final_return": pair[i], "probe": {}}
            for seed, pair in by_seed.items()
            for i, agent in enumerate(("a", "b"))
        ]
        envs[env_id] = {"runs": runs}
    return envs


def _verdict(claims, envs: dict) -> str:
    """``claim_verdict`` of "a's final return < b's" on the tasks One and Two."""
    left, right = claims.value_of("a", "final_return"), claims.value_of("b", "final_return")
    return claims.claim_verdict(envs, left, right, tasks=("One", "Two"))


def test_a_claim_is_supported_only_on_both_tasks_and_the_further_seeds() -> None:
    claims = load_script("paper_claims")
    below = {s: (1.0, 2.0) for s in range(5)}
    assert _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": below})) == (
        "supported (One: 1 vs 2 (seed 3: 1 vs 2, seed 4: 1 vs 2); Two: 1 vs 2 (seed 3: 1 vs 2, seed 4: 1 vs 2))"
    )
    one_task = _verdict(claims, _envs({"X/One-v0": below}))
    assert one_task.startswith("cannot tell yet") and "Two: no runs" in one_task
    three = {s: (1.0, 2.0) for s in range(3)}
    assert "Two: seeds 3, 4 not run" in _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": three}))
    assert "Two: seed 4 not run" in _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": {**three, 3: (1, 2)}}))
    above = {s: (3.0, 2.0) for s in range(3)}
    assert _verdict(claims, _envs({"X/One-v0": above, "X/Two-v0": above})).startswith("contradicted")
    mixed = _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": above}))
    assert mixed == (
        "cannot tell at this budget (holds on One: 1 vs 2 (seed 3: 1 vs 2, seed 4: 1 vs 2); opposite on Two: 3 vs 2)"
    )
    half_in = _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": {0: (3.0, 2.0)}}))
    assert half_in.startswith("cannot tell yet") and "Two: 1 of 3 seeds" in half_in
    partial = _verdict(claims, _envs({"X/One-v0": {0: (1.0, 2.0)}, "X/Two-v0": below}))
    assert "One: 1 of 3 seeds (seed 0: 1 vs 2)" in partial


def test_a_claim_on_an_agent_the_set_does_not_train_is_not_run_at_that_budget() -> None:
    """Issue 36: the 50k set trains four agents first; a claim on another reads "not run at this
    budget", not "cannot tell yet" as if its runs were coming. An agent asked for but unfinished
    is the rule's to judge."""
    claims = load_script("paper_claims")
    left, right = claims.value_of("a", "final_return"), claims.value_of("b", "final_return")
    assert claims.claim_agents(left, right) == ["a", "b"]
    envs = _envs({"X/CheetahRun-v0": {0: (1.0, 2.0)}})
    without_a = {env_id: {"runs": [r for r in env["runs"] if r["agent"] != "a"]} for env_id, env in envs.items()}
    assert claims.verdict_at_budget(without_a, left, right) == "not run at this budget (a not in the set)"
    unfinished = {env_id: {"runs": [r | {"state": "running"} if r["agent"] == "a" else r for r in env["runs"]]}
                  for env_id, env in envs.items()}  # fmt: skip
    assert claims.verdict_at_budget(unfinished, left, right) == claims.claim_verdict(unfinished, left, right)
    assert claims.verdict_at_budget(unfinished, left, right).startswith("cannot tell yet")
    assert claims.verdict_at_budget(envs, left, right) == claims.claim_verdict(envs, left, right)


def test_a_tie_is_neither_side_of_a_claim() -> None:
    """Two latents that hold nothing (separations floored at 0) or two constant-push policies'
    returns: equal values contradict nothing and support nothing."""
    claims = load_script("paper_claims")
    below, tied = {s: (1.0, 2.0) for s in range(5)}, {s: (75.1980, 75.1988) for s in range(5)}
    zeros = {s: (0.0, 0.0) for s in range(3)}
    assert _verdict(claims, _envs({"X/One-v0": zeros, "X/Two-v0": zeros})) == (
        "cannot tell at this budget (equal on One: 0 vs 0; equal on Two: 0 vs 0)"
    )
    assert _verdict(claims, _envs({"X/One-v0": below, "X/Two-v0": tied})).startswith("cannot tell at this budget")
    assert claims.compare(75.1, 75.2) == "holds" and claims.compare(2.0, 1.0) == "opposite"


def test_the_further_seeds_file_adds_its_runs_and_refuses_a_run_in_both() -> None:
    claims = load_script("paper_claims")
    three = {s: (1.0, 2.0) for s in range(3)}
    main = _envs({"X/One-v0": three, "X/Two-v0": three})
    assert "seeds 3, 4 not run" in _verdict(claims, main)
    further = _envs({"X/One-v0": {3: (1.0, 2.0), 4: (1.0, 2.0)}, "X/Two-v0": {3: (1.0, 2.0), 4: (2.5, 2.0)}})
    merged = claims.with_further_seeds(main, further)
    # Failing on seed 4 is final: no run is missing that could change it.
    assert _verdict(claims, merged) == (
        "cannot tell at this budget (holds on One: 1 vs 2 (seed 3: 1 vs 2, seed 4: 1 vs 2); "
        "holds on Two: 1 vs 2 (seed 3: 1 vs 2, seed 4: 2.5 vs 2); Two: not on seed 4)"
    )
    # So is failing on seed 3 before seed 4 has run, on either task.
    seed_3_fails = claims.with_further_seeds(main, _envs({"X/One-v0": {3: (1.0, 2.0)}, "X/Two-v0": {3: (2.5, 2.0)}}))
    assert _verdict(claims, seed_3_fails) == (
        "cannot tell at this budget (holds on One: 1 vs 2 (seed 3: 1 vs 2); "
        "holds on Two: 1 vs 2 (seed 3: 2.5 vs 2); Two: not on seed 3)"
    )
    seed_3_holds = claims.with_further_seeds(main, _envs({"X/One-v0": {3: (1.0, 2.0)}, "X/Two-v0": {3: (1.0, 2.0)}}))
    assert _verdict(claims, seed_3_holds).startswith("cannot tell yet")
    assert len(main["X/One-v0"]["runs"]) == 6  # the inputs are left as they were
    with pytest.raises(ValueError, match="X/One-v0: a seed 2, b seed 2 in both result files"):
        claims.with_further_seeds(main, _envs({"X/One-v0": {2: (1.0, 2.0)}}))


def test_an_image_claim_compares_with_the_lower_of_the_other_image_and_the_mean_image() -> None:
    claims = load_script("paper_claims")
    runs = [
        {"agent": "ours", "seed": 0, "state": "done", "final_return": 0.0, "probe": {"x": 0.3, "y": 0.1}},
        {"agent": "ours", "seed": 1, "state": "done", "final_return": 0.0, "probe": {"x": 0.05, "y": 0.2}},
        {"agent": "ours", "seed": 2, "state": "done", "final_return": 0.0, "probe": {"x": 0.4}},  # no y: left out
    ]
    assert claims.lowest_of("ours", "x", "y")({"runs": runs}) == {0: 0.1, 1: 0.05}


def test_seed_lists_of_the_settings_read_as_ranges_or_lists() -> None:
    label = _doc_tables()._seeds_label
    assert (label(3), label([0, 1, 2]), label([3, 4]), label([0, 2, 5])) == ("0-2", "0-2", "3, 4", "0, 2, 5")


def test_targets_follow_the_best_separating_variant_and_the_random_policy_on_the_same_seeds() -> None:
    claims = load_script("paper_claims")
    # separation = max(s_s, 0) - max(s_z, 0) + max(n_z, 0) - max(n_s, 0): 0.5 for "ours", 1.2 for "ours-separated"
    weak = {"mlp_r2_state_from_s": 0.5, "mlp_r2_state_from_z": -1.0, "mlp_r2_noise_from_z": 0.0,
            "mlp_r2_noise_from_s": 0.0, "recon_mask_iou": 0.9}  # fmt: skip
    strong = {**weak, "mlp_r2_state_from_s": 0.7, "mlp_r2_noise_from_z": 0.6, "mlp_r2_noise_from_s": 0.1,
              "recon_mask_iou": 0.5}  # fmt: skip
    runs = [{"agent": "ours", "seed": s, "state": "done", "final_return": 5.0, "probe": weak} for s in range(3)]
    runs += [{"agent": "ours-separated", "seed": s, "state": "done", "final_return": 9.0, "probe": strong}
             for s in (0, 1)]  # fmt: skip
    runs += [
        {"agent": "random", "seed": s, "state": "done", "final_return": 4.0 + 2 * s, "probe": {}} for s in range(3)
    ]
    rows = claims.target_rows({"X/CheetahRun-diverse-v0": {"runs": runs}, "X/Other-v0": {"runs": []}})
    assert rows[1] == ("state from z ≤ 0.2 (`ours-separated`)", "0.00", "met so far (2 of 3 seeds)")
    assert rows[0] == ("state from s ≥ 0.6 (`ours-separated`)", "0.70", "met so far (2 of 3 seeds)")
    assert rows[2] == ("noise from z ≥ 0.6 (`ours-separated`)", "0.60", "met so far (2 of 3 seeds)")
    assert rows[4] == (
        "mask IoU with the true agent mask ≥ 0.7 (`ours-separated`)",
        "0.50",
        "not met so far (2 of 3 seeds)",
    )
    # random's mean over the agent's own seeds: 4, 6, 8 for "ours" (6.0); 4, 6 for "ours-separated" (5.0)
    assert rows[5] == ("`ours`: final return above uniformly random actions", "5.0 vs 6.0", "not met")
    assert rows[6] == (
        "`ours-separated`: final return above uniformly random actions",
        "9.0 vs 5.0",
        "met so far (2 of 3 seeds)",
    )


def test_a_targets_r2_is_floored_at_0_per_seed_before_the_mean() -> None:
    """Two seeds with the state in z and one with none (R2 -3): the mean holds 0.6 of it, not -0.4."""
    claims = load_script("paper_claims")
    others = {"mlp_r2_state_from_s": 0.0, "mlp_r2_noise_from_z": 0.0, "mlp_r2_noise_from_s": 0.0}
    probes = [{**others, "mlp_r2_state_from_z": value} for value in (0.9, 0.9, -3.0)]
    runs = [
        {"agent": "ours", "seed": s, "state": "done", "final_return": 0.0, "probe": p} for s, p in enumerate(probes)
    ]
    rows = claims.target_rows({"X/CheetahRun-diverse-v0": {"runs": runs}})
    assert rows[1] == ("state from z ≤ 0.2 (`ours`)", "0.60", "not met")


def test_the_best_trials_confirmation_is_a_row_per_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    doc_tables = _doc_tables()
    result = json.loads((ROOT / "benchmarks" / "results" / "paper_objective_tuning.json").read_text())
    probe = {"mlp_r2_state_from_s": 0.5, "mlp_r2_state_from_z": 0.1, "mlp_r2_noise_from_z": 0.7,
             "mlp_r2_noise_from_s": 0.0, "recon_mask_iou": 0.4}  # fmt: skip
    higher = {**probe, "mlp_r2_state_from_s": 0.7}
    result["confirmation"] = {
        "X/One-v0": {"0": {"probe": probe, "final_return": 10.0}, "1": {"probe": higher, "final_return": 20.0}}
    }
    (tmp_path / "paper_objective_tuning.json").write_text(json.dumps(result))
    monkeypatch.setattr(doc_tables, "RESULTS", tmp_path)
    table = doc_tables.paper_objective_table()
    assert f"`{result['best']}` on more seeds" in table
    name, trial = next((name, trial) for name, trial in result["trials"].items() if trial["overrides"])
    knobs = ", ".join(f"{k}={v}" for k, v in trial["overrides"].items())
    assert f"| `{name}` | {knobs} | {trial['targets_met']} of 5 | {trial['margin']:.2f} |" in table
    # mask mean and the three agent MSEs are not in the probes here: – in their cells
    row = "| `X/One-v0` | 0, 1 | 0.60 ± 0.14 | 0.10 ± 0.00 | 0.70 ± 0.00 | 0.00 ± 0.00 | 0.40 ± 0.00 | – | – | – | – "
    row += "| 15.0 ± 7.1 |"
    assert row in table


def test_the_best_separating_variant_is_chosen_on_the_seeds_every_variant_has() -> None:
    """A seed one variant lacks cannot decide: on seeds 0 and 1 `ours-separated` separates better,
    though `ours`'s seed 2 lifts its own mean above it."""
    claims = load_script("paper_claims")

    def run(agent: str, seed: int, state_from_s: float) -> dict:
        probe = {"mlp_r2_state_from_s": state_from_s, "mlp_r2_state_from_z": 0.0, "mlp_r2_noise_from_z": 0.0,
                 "mlp_r2_noise_from_s": 0.0}  # fmt: skip
        return {"agent": agent, "seed": seed, "state": "done", "final_return": 0.0, "probe": probe}

    runs = [run("ours", 0, 0.4), run("ours", 1, 0.4), run("ours", 2, 1.0)]
    runs += [run("ours-separated", 0, 0.5), run("ours-separated", 1, 0.5)]
    assert claims.best_separating_variant({"runs": runs}) == "ours-separated"
    assert claims.best_separating_variant({"runs": runs[:3]}) == "ours"
    assert claims.best_separating_variant({"runs": []}) is None


def test_the_cpu_line_sums_every_run_and_ranges_over_the_agents_runs_alone() -> None:
    """The random policy's runs only evaluate: in the CPU-hours, not in what an agent's run costs."""
    evidence = load_script("evidence_tables")
    result = json.loads((ROOT / "benchmarks" / "results" / "dmc_evidence_10k.json").read_text())
    runs = [r for env in result["envs"].values() for r in env["runs"]]
    for run in runs:
        run["cpu_seconds"] = None
    done = [r for r in runs if r["state"] == "done"]
    next(r for r in done if r["agent"] == "random")["cpu_seconds"] = 60.0
    agent_runs = [r for r in done if r["agent"] != "random"]
    agent_runs[0]["cpu_seconds"], agent_runs[1]["cpu_seconds"] = 600.0, 1800.0
    table = evidence.dmc_evidence_table(result)
    line = f"CPU time of the 3 of {len(done)} finished runs that counted it: 0.7 CPU-hours in all, "
    assert line + "10 to 30 CPU minutes an agent's run." in table


def test_the_set_cost_fills_a_cost_not_counted_with_its_agents_mean_on_the_task_else_overall() -> None:
    tables = load_script("evidence_tables")

    def run(agent: str, state: str, cpu: float | None, probe: float | None) -> dict:
        return {"agent": agent, "state": state, "cpu_seconds": cpu,
                "probe": {} if probe is None else {"probe_cpu_seconds": probe}}  # fmt: skip

    result = {"envs": {
        "X/A-v0": {"runs": [run("x", "done", 100.0, 10.0), run("x", "done", None, None),
                            run("x", "missing", None, None)]},
        "X/B-v0": {"runs": [run("x", "done", None, 20.0), run("r", "done", 5.0, None),
                            run("y", "missing", None, None)]},
    }}  # fmt: skip
    # A: 100 + 10, then the unfinished and the missing run both filled from A's own run (110 each);
    # B: x's training from A (100) + its probe 20, the random policy's 5 and no probe (it finished
    # without one), and y, with no finished run at all, at every counted run's means (35 + 15).
    assert tables.set_cpu_seconds(result) == 110 + 110 + 110 + 120 + 5 + (100 + 5) / 2 + (10 + 20) / 2


def test_the_chain_table_follows_its_file() -> None:
    _doc_tables()  # puts scripts/ on the path, as doc_tables.py runs the table modules
    tables = load_script("evidence_tables")
    probe = {"mlp_r2_state_from_s": 0.5, "mlp_r2_noise_from_z": 0.25, "recon_mse_observation": 0.0125}
    tia_seeds = {
        "0": {"final_return": 80.0, "probe": probe, "cpu_seconds": 600.0},
        "1": {"final_return": 90.0, "probe": probe, "cpu_seconds": 1200.0},
    }
    result = {
        "command": "python benchmarks/tia_to_ours.py", "commit": "0123456789", "date": "2026-12-22",
        "machine": {"cpu": "test cpu", "cores": 2},
        "settings": {"env": "NoisyDMC/CheetahRun-diverse-v0", "preset": "cpu", "steps": 10_000, "eval_every": 5_000,
                     "eval_episodes": 10, "probe_episodes": 30, "seeds": [0, 1, 2]},
        "links": {
            "tia": {"change": "TIA itself", "seeds": tia_seeds},
            "ours": {"change": "one|two", "seeds": {"0": {"final_return": 5.0, "probe": {}, "cpu_seconds": None}}},
        },
        "break": {"link": "ours", "after": "tia", "drop": 80.0, "change": "one|two", "seeds": ["0"]},
    }  # fmt: skip
    table = tables.tia_to_ours_table("tia_to_ours_10k", result)
    tia_row = (
        "| 0 | `tia` | TIA itself | 2 | 85.0 ± 7.1 | 0.50 ± 0.00 | – | – | 0.25 ± 0.00 | – | 0.013 ± 0.000 | 15 ± 7 |"
    )
    assert tia_row in table
    assert "| 1 | `ours` | one\\|two | 1 | 5.0 | – | – | – | – | – | – | – |" in table  # a pipe adds no cell
    assert "`ours` (one\\|two), 80.0 below `tia` (seeds 0)." in table


def test_the_chain_tables_verdict_without_a_break_says_why() -> None:
    """No break with two links finished means no link falls; with fewer, nothing compares yet."""
    _doc_tables()
    tables = load_script("evidence_tables")
    seed = {"0": {"final_return": 5.0, "probe": {}, "cpu_seconds": None}}
    result = {
        "command": "python benchmarks/tia_to_ours.py", "commit": "0123456789", "date": "2026-12-22",
        "machine": {"cpu": "test cpu", "cores": 2},
        "settings": {"env": "NoisyDMC/CheetahRun-diverse-v0", "preset": "debug", "steps": 10_000, "eval_every": 5_000,
                     "eval_episodes": 10, "probe_episodes": 30, "seeds": [0]},
        "links": {"tia": {"change": "TIA itself", "seeds": seed}, "ours": {"change": "all off", "seeds": seed}},
        "break": None,
    }  # fmt: skip
    assert "No link's mean return falls below the link before it, on the seeds both" in tables.tia_to_ours_table(
        "x", result
    )
    result["links"]["ours"]["seeds"] = {}
    assert "No two links have finished seeds yet." in tables.tia_to_ours_table("x", result)


def test_the_best_latent_is_chosen_on_the_seeds_every_agent_has_and_names_them() -> None:
    """`a` finished seeds 0-2, `b` seed 0 only: `a`'s mean over its three seeds (0.63) was set
    against `b`'s one seed (0.50); on seed 0, the one both have, `b` holds more."""
    evidence = load_script("evidence_tables")

    def run(agent: str, seed: int, state_from_s: float) -> dict:
        return {"agent": agent, "seed": seed, "state": "done", "probe": {"mlp_r2_state_from_s": state_from_s}}

    runs = [run("a", 0, 0.1), run("a", 1, 0.9), run("a", 2, 0.9), run("b", 0, 0.5)]
    assert evidence._best_latents({"runs": runs}).endswith("state 0.50 (`b`, s; seed 0, the ones every agent has)")
    alone = [run("a", 1, 0.9), run("b", 0, 0.5)]
    assert evidence._best_latents({"runs": alone}).endswith(
        "state 0.90 (`a`, s; seed 1, its own: the agents share none)"
    )
    same = [run("a", 0, 0.1), run("b", 0, 0.5)]
    assert evidence._best_latents({"runs": same}).endswith("state 0.50 (`b`, s)")  # same seeds: nothing to name
    random_only = [{"agent": "random", "seed": 0, "state": "done", "probe": {}}]
    assert evidence._best_latents({"runs": random_only}) == "no agent's latent is probed yet"


def test_an_evidence_cell_over_fewer_runs_than_its_row_says_how_many() -> None:
    evidence = load_script("evidence_tables")
    result = json.loads((ROOT / "benchmarks" / "results" / "dmc_evidence_10k.json").read_text())
    env_id, env = next(iter(result["envs"].items()))
    ours = [r for r in env["runs"] if r["agent"] == "ours" and r["state"] == "done"]
    assert len(ours) == 3
    del ours[0]["probe"]["mlp_r2_state_from_s"]
    table = evidence.dmc_evidence_table(result)
    section = table.split(f"`{env_id}`:", 1)[1]
    row = next(line for line in section.splitlines() if line.startswith("| `ours` |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    column = 3 + [key for _, key, _ in evidence.EVIDENCE_COLUMNS].index("mlp_r2_state_from_s")
    assert cells[1] == "3 of 3" and cells[column].endswith("(2 of 3)"), row


@pytest.mark.parametrize(("name", "generator", "edit", "said"), [
    ("agent_speed", "parameter_table", lambda d: d["agents"]["ours"].update(params=-1), "params is -1"),
    ("agent_speed", "agent_speed_table", lambda d: d["agents"]["ours"].update(seconds=-0.5), "seconds is -0.5"),
    ("agent_speed", "agent_speed_table", lambda d: d["ratio_to_baseline"].update(ours=99), "ours is 99"),
    ("agent_speed", "agent_speed_table", lambda d: d.update(agents={}), "agents is empty"),
    ("agent_speed", "agent_speed_table", lambda d: d.update(threads=-1), "threads is -1"),
    ("cold_start", "cold_start_table", lambda d: d.update(resets=0), "resets is 0"),
    ("env_speed", "env_speed_table", lambda d: d.update(decisions=-1), "decisions is -1"),
    ("robodesk_speed", "robodesk_speed_table", lambda d: d.update(rounds=0), "rounds is 0"),
    ("eval_speed", "eval_speed_table", lambda d: d["machine"].update(cores=0), "cores is 0"),
])  # fmt: skip
def test_a_speed_table_refuses_counts_and_times_no_run_measured(
    name: str, generator: str, edit, said: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Sweep 18: a parameter count of -1, a time of -0.5 s, a ratio its times contradict, 0 resets
    or -1 threads went into the docs as they stood; no agent at all ended in StopIteration."""
    _refused(name, generator, edit, said, tmp_path, monkeypatch)


def _refused(name: str, generator: str, edit, said: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``generator`` over the committed result files with ``name``'s edited by ``edit`` refuses it, saying ``said``."""
    doc_tables = _doc_tables()
    for path in (ROOT / "benchmarks" / "results").glob("*.json"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    result = json.loads((tmp_path / f"{name}.json").read_text())
    edit(result)
    (tmp_path / f"{name}.json").write_text(json.dumps(result))
    monkeypatch.setattr(doc_tables, "RESULTS", tmp_path)
    with pytest.raises(ValueError, match=re.escape(said)):
        getattr(doc_tables, generator)()


def _ours_100k(d: dict) -> dict:
    return d["envs"]["NoisyDMC/CheetahRun-noiseless-v0"]["agents"]["ours"]


@pytest.mark.parametrize(("name", "generator", "edit", "said"), [
    ("run_profile_debug", "run_profile_table", lambda d: d["agents"]["ours"]["current"].update(update_share=1.7),
     "update_share is 1.7, a share above 1"),
    ("probe_episodes", "probe_episodes_table",
     lambda d: next(iter(d["envs"].values()))["fits"]["10"].update(r2_noise_from_pixels=1.5), "is 1.5, an R2 above 1"),
    ("dmc_learning_cpu_100k", "dmc_learning_100k_table", lambda d: _ours_100k(d)["curve"]["mean"].__setitem__(9, 999.0),
     "curve.mean[9] is 999.0, where the mean of its runs' returns there"),
    ("dmc_learning_cpu_100k", "dmc_learning_100k_table",
     lambda d: _ours_100k(d)["runs"]["0"]["returns"].__setitem__(9, 5000.0), "a return of 5000.0 at 100000, above"),
    ("dmc_learning_cpu_100k", "dmc_learning_100k_table",
     lambda d: _ours_100k(d)["curve"]["seeds_at_step"].__setitem__(9, 5), "seeds_at_step[9] is not the 1 runs"),
    ("eval_speed", "eval_speed_table", lambda d: d.update(date="2026-02-30T10:00:00"), "not an ISO date"),
])  # fmt: skip
def test_a_table_refuses_numbers_its_own_file_contradicts(
    name: str, generator: str, edit, said: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Sweep 19: a share of 170 %, an R2 of 1.5, a curve's mean its runs' returns contradict, a
    return of 5000 in an episode that pays at most 1000 and 30 February went into the docs."""
    _refused(name, generator, edit, said, tmp_path, monkeypatch)
