"""A run whose records disagree with each other is skipped naming the file, never tabled under
one of two readings: an episode length that is no whole number or is not the test env's, a row
between the env steps of one decision, keywords that contradict the run's ID, an eval-only folder
of more than one row or of a source noisy-eval never writes, a return beyond its own episodes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.rundirs import evaluation_of, make_run, set_config

from leaderboard.records import load_runs

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


@pytest.mark.parametrize("length", [100.0, "100", True])
def test_an_episode_length_that_is_no_whole_number_skips_the_run(tmp_path: Path, length: object) -> None:
    """It used to turn the return check off: a return of 5e5 was tabled and scored 5000."""
    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 5e5)
    set_config(run, env_kwargs={"episode_length": length})
    runs, problems = load_runs(tmp_path)
    assert not runs and any("episode_length" in p and "not a whole number" in p for p in problems)


def test_the_return_check_and_the_score_read_one_episode_length(tmp_path: Path) -> None:
    """A 100-step test env (its spec) pays at most 100: 150 was accepted and scored 1.5."""
    from leaderboard.aggregates import episode_length

    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 150.0)
    protocol = run.read_config()["protocol"] | {"episode_steps": None}
    hundred = {"test_env_spec": {"kwargs": {"episode_length": 100}}, "env_kwargs": {"episode_length": 100}}
    set_config(run, protocol=protocol, **hundred)
    runs, problems = load_runs(tmp_path)
    assert not runs and any("0 to 100" in p for p in problems)
    set_config(run, test_env_spec={"kwargs": {"episode_length": 200}}, env_kwargs={})
    (loaded,), _ = load_runs(tmp_path)
    assert episode_length(loaded) == 200 and loaded.setup == ""


@pytest.mark.parametrize("protocol_steps", [None, 1000])
def test_a_test_env_of_another_episode_length_than_the_label_skips_the_run(
    tmp_path: Path, protocol_steps: int | None
) -> None:
    """Sweep 8, finding 6: the label read the run's keywords and protocol (or the ID's 200 steps),
    the return check the test env's spec; a spec of 100 steps under a label of 200 or 1000 says
    two things about one run, and neither is ours to pick."""
    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
    protocol = run.read_config()["protocol"] | {"episode_steps": protocol_steps}
    set_config(run, protocol=protocol, test_env_spec={"kwargs": {"episode_length": 100}})
    runs, problems = load_runs(tmp_path)
    asked = protocol_steps or 200
    needle = f"test_env_spec records episode_length 100, but the run's env keywords and protocol give {asked}"
    assert not runs and any(needle in p for p in problems), problems


@pytest.mark.parametrize("eval_only", [False, True])
def test_a_row_between_the_env_steps_of_one_decision_skips_the_run(tmp_path: Path, eval_only: bool) -> None:
    """Sweep 8, finding 3: under action repeat 2 no policy stops at env step 1001 or 499."""
    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0, protocol_name="smoke")
    protocol = run.read_config()["protocol"] | {"eval_every": 499, "total_steps": 998}  # 499: on its cadence
    episodes = protocol["eval_episodes"]
    if eval_only:
        set_config(run, eval_only={"policy": "module:policy"})
        rows = [{"env_step": 1001, "mean": 50.0, "returns": [50.0] * episodes}]
    else:
        set_config(run, protocol=protocol)
        rows = [{"env_step": 499, "mean": 5.0, "returns": [5.0] * episodes},
                {"env_step": 998, "mean": 50.0, "returns": [50.0] * episodes}]  # fmt: skip
    run.evals_path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    runs, problems = load_runs(tmp_path)
    step = rows[0]["env_step"]
    assert not runs and any(f"env_step {step} is no whole number of decisions (action repeat 2)" in p for p in problems)
    set_config(run, test_env_spec={"kwargs": {"action_repeat": 1}}, env_kwargs={"action_repeat": 1})
    (loaded,), _ = load_runs(tmp_path)  # a run of one env step per decision may stop there
    assert int(loaded.steps[0]) == step


def test_a_run_whose_keywords_contradict_its_id_is_skipped(tmp_path: Path) -> None:
    """gymnasium.make refuses them; a config that records one is no run of its ID."""
    for seed, kwargs in enumerate(({"variant": "uniform"}, {"domain": "walker"}, {"camera_noise": 0.3})):
        env_id = "NoisyDMC/CheetahRun-distracting-easy-v0" if "camera_noise" in kwargs else CHEETAH
        set_config(make_run(tmp_path, env_id, "ours", seed, 50.0), env_kwargs=kwargs)
    runs, problems = load_runs(tmp_path)
    assert not runs and sum("stands for" in p for p in problems) == 3
    set_config(
        make_run(tmp_path, "NoisyDMC/CheetahRun-distracting-easy-v0", "ours", 5, 50.0), env_kwargs={"camera_noise": 0.1}
    )
    (run,), _ = load_runs(tmp_path)
    assert run.setup == ""  # easy is 0.1: the ID's own setup


def test_an_eval_only_folder_of_more_than_one_row_or_past_any_policy_is_skipped(tmp_path: Path) -> None:
    """noisy-eval writes one row per --eval-only run: two were tabled at the last without a word,
    and a row at 10^13 steps was labelled "10000000M env steps"."""
    two = make_run(tmp_path / "two", CHEETAH, "ours-eval-only", 0, 80.0, last_step=3000)
    set_config(two, eval_only={"checkpoint": "/elsewhere/step_3000"})
    runs, problems = load_runs(tmp_path / "two")
    assert not runs and any("holds one evaluation, not 2" in p for p in problems)
    far = make_run(tmp_path / "far", CHEETAH, "ours-eval-only", 0, 80.0)
    far.evals_path.write_text(json.dumps({"env_step": 10**13, "mean": 80.0, "returns": [80.0] * 10}) + "\n")
    set_config(far, eval_only={"checkpoint": "/elsewhere/step_huge"})
    runs, problems = load_runs(tmp_path / "far")
    assert not runs and any("beyond any policy's" in p for p in problems)


@pytest.mark.parametrize(
    "source", [{}, {"bogus": "x"}, {"checkpoint": 5}, {"checkpoint": [1, 2]}, {"checkpoint": "a", "policy": "m:b"}]
)
def test_an_eval_only_source_noisy_eval_never_writes_skips_the_run(tmp_path: Path, source: dict) -> None:
    """{} read as a training run; a bogus, non-string or doubled source was tabled as eval only."""
    run = make_run(tmp_path, CHEETAH, "ours-eval-only", 0, 80.0)
    evaluation_of(run, "x")
    set_config(run, eval_only=source)
    runs, problems = load_runs(tmp_path)
    assert not runs and any("is neither true/false nor a policy source" in p for p in problems)


def test_a_return_beyond_its_own_episodes_length_is_refused(tmp_path: Path) -> None:
    """88 over a 10-step episode (the row's own episode_lengths) was tabled."""
    run = make_run(tmp_path, CHEETAH, "ours", 0, 88.0)
    rows = [json.loads(line) for line in run.evals_path.read_text().splitlines()]
    run.evals_path.write_text("".join(json.dumps(row | {"episode_lengths": [10] * 10}) + "\n" for row in rows))
    runs, problems = load_runs(tmp_path)
    assert not runs and any("more than an episode of 10 env steps can pay" in p for p in problems)
    run.evals_path.write_text("".join(json.dumps(row | {"episode_lengths": [1000] * 10}) + "\n" for row in rows))
    assert load_runs(tmp_path)[0]


@pytest.mark.parametrize(
    ("status", "needle"),
    [
        ({"env_step": 500_000}, "says done at env step 500000, where evals.jsonl ends at 1000000"),
        ({"env_step": 1_000_000, "final_mean": 12.0}, "final mean 12, where evals.jsonl's last row has 40"),
        ({"env_step": 1_000_000, "final_mean": float("nan")}, "final mean nan, where evals.jsonl's last row has 40"),
        ({"env_step": 1_000_000, "final_mean": "garbage"}, "final mean 'garbage', which is no number"),  # sweep 13
        ({"env_step": 1_000_000.0}, "which is no whole number"),
    ],
)
def test_a_done_status_that_disagrees_with_the_rows_skips_the_run(
    tmp_path: Path, status: dict[str, float], needle: str
) -> None:
    """Sweep 11's suspicion: the harness writes the last row's env step and mean into status.json
    as a run ends; other numbers there mean the files come from two runs (a copied status, rows
    cut by hand), and which of the two ran is not ours to pick."""
    run = make_run(tmp_path, CHEETAH, "ours", 0, 40.0)
    run.status_path.write_text(json.dumps({"state": "done"} | status))
    runs, problems = load_runs(tmp_path)
    assert not runs and any(str(run.status_path) in p and needle in p for p in problems), problems
    run.status_path.write_text(json.dumps({"state": "done", "env_step": 1_000_000, "final_mean": 40.0}))
    (loaded,), _ = load_runs(tmp_path)
    assert loaded.complete


def test_a_row_skipped_for_its_step_is_named_beside_the_status_it_contradicts(tmp_path: Path) -> None:
    """Sweep 12: a last row whose env_step is 1000000.0 was dropped without a word, and the skip
    blamed status.json alone (done at 1000000, rows ending at 500000)."""
    run = make_run(tmp_path, CHEETAH, "ours", 0, 40.0)
    lines = run.evals_path.read_text().splitlines()
    lines[-1] = lines[-1].replace('"env_step": 1000000', '"env_step": 1000000.0')
    run.evals_path.write_text("\n".join(lines) + "\n")
    run.status_path.write_text(json.dumps({"state": "done", "env_step": 1_000_000}))
    runs, problems = load_runs(tmp_path)
    assert not runs
    assert any(f"{run.evals_path}:2" in p and "not a whole number" in p for p in problems), problems
    assert any(str(run.status_path) in p and "ends at 500000" in p for p in problems), problems


def test_a_nan_final_mean_agrees_with_a_nan_last_row_only() -> None:
    """A diverged agent's last evaluation is NaN in both files: one run, which the tables flag;
    a NaN beside a number is two runs' files (sweep 12: a resume read it back as done)."""
    from leaderboard.run_records import status_disagreement

    nan = float("nan")
    assert status_disagreement({"env_step": 400, "final_mean": nan}, 400, nan) == ""
    assert "final mean nan" in status_disagreement({"env_step": 400, "final_mean": nan}, 400, 40.0)
    assert "last row has nan" in status_disagreement({"env_step": 400, "final_mean": 40.0}, 400, nan)
    assert status_disagreement({"env_step": 400, "final_mean": 40.0}, 400, 40.0) == ""


def test_rows_moved_out_of_step_order_are_named_and_tabled_in_step_order(tmp_path: Path) -> None:
    """Sweep 12: rows in the lines 0, 2, 1 were tabled without a word while a resume refuses them."""
    run = make_run(tmp_path, CHEETAH, "ours", 0, 50.0)
    rows = [
        json.loads(line) | {"eval_index": index} for index, line in enumerate(run.evals_path.read_text().splitlines())
    ]
    run.evals_path.write_text("".join(json.dumps(row) + "\n" for row in reversed(rows)))
    (loaded,), problems = load_runs(tmp_path)
    assert loaded.final == 50.0 and list(loaded.steps) == [500_000, 1_000_000]
    assert any(f"{run.evals_path}:2: env_step 500000 follows env_step 1000000" in p and "moved" in p
               for p in problems), problems  # fmt: skip
    run.evals_path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    assert not load_runs(tmp_path)[1]
