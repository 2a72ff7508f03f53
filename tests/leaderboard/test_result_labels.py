"""No silently wrong cell: a run's env keywords name its row, a run or a copy of it counts once,
rows and configs that cannot be right are refused naming the file, and every output names a
skipped run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from support.rundirs import evaluation_of, make_run, set_config

from leaderboard import cli
from leaderboard.records import load_runs
from leaderboard.tables import build_table, render_markdown

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


def _board(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str, str]:
    capsys.readouterr()
    code = cli.main([*argv, "--bootstrap-reps", "20"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_env_keywords_that_differ_from_the_ids_get_a_row_of_their_own(tmp_path: Path) -> None:
    for seed in range(2):
        make_run(tmp_path / "plain", CHEETAH, "ours", seed, 500.0)
        noisy = make_run(tmp_path / "noisy", CHEETAH, "ours", seed, 100.0)
        set_config(noisy, env_kwargs={"camera_noise": "hard", "video_dir": "/data/videos"})
        same = make_run(tmp_path / "same", CHEETAH, "ours", seed + 2, 500.0)
        set_config(same, env_kwargs={"action_repeat": 2})  # the ID's own value: the plain row
    runs = [r for root in ("plain", "noisy", "same") for r in load_runs(tmp_path / root)[0]]
    text = render_markdown(build_table("diverse", runs))
    assert "| Cheetah Run | 500.00 ± 0.00 |" in text
    assert "| Cheetah Run [camera_noise=0.3] | 100.00 ± 0.00 |" in text  # hard is 0.3; video_dir says where
    assert "seeds per cell: 2, 4" in text


def test_a_run_given_twice_or_copied_counts_once(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = tmp_path / "runs"
    for seed in range(2):
        make_run(runs, CHEETAH, "ours", seed, 100.0 + 10 * seed)
    original = runs / "NoisyDMC__CheetahRun-diverse-v0" / "ours" / "seed_1"
    copy = tmp_path / "backup" / "seed_1"
    shutil.copytree(original, copy)
    code, out, err = _board(capsys, str(runs), str(runs), str(copy.parent))
    assert code == 0
    assert "| Cheetah Run | 105.00 ± 7.07 |" in out and "seeds per cell: 2" in out
    assert f"{copy}: a copy of {original}" in err and "counted once" in err
    assert "given twice" in err


def _append_row(run, row: dict) -> None:
    run.evals_path.write_text(run.evals_path.read_text() + json.dumps(row) + "\n")


def _replace_mean(run, text: str) -> None:
    run.evals_path.write_text(run.evals_path.read_text().replace('"mean": 200.0', f'"mean": {text}'))


def _set_protocol(run, **changes: object) -> None:
    config = run.read_config()
    run.config_path.write_text(json.dumps(config | {"protocol": config["protocol"] | changes}))


def _edit_config_text(run, old: str, new: str) -> None:
    run.config_path.write_text(run.config_path.read_text().replace(old, new))


def _drop_config(run, key: str) -> None:
    config = run.read_config()
    del config[key]
    run.config_path.write_text(json.dumps(config))


DAMAGES = {
    "duplicate step": ("evals.jsonl", "env_step 1000000 repeats line",
                       lambda r: _append_row(r, {"env_step": 10**6, "mean": 9.0})),
    "step past the budget": ("evals.jsonl", "env_step 9999999 is outside the run's budget (0 to 1000000",
                             lambda r: _append_row(r, {"env_step": 9_999_999, "mean": 199.0})),
    "eval_only string": ("config.json", "eval_only 'false'", lambda r: set_config(r, eval_only="false")),
    "fractional seed": ("config.json", "seed '1.9' is not a whole number", lambda r: set_config(r, seed=1.9)),
    "budget of True steps": ("config.json", "total_steps must be a whole number, got 'True'",
                             lambda r: _set_protocol(r, total_steps=True)),
    "budget of NaN steps": ("config.json", "total_steps must be a whole number, got 'nan'",
                            lambda r: _set_protocol(r, total_steps=float("nan"))),
    "budget of 401 digits": ("config.json", "got about 10^400", lambda r: _set_protocol(r, total_steps=10**400)),
    "absurd mean": ("evals.jsonl", "1.7e+308", lambda r: _replace_mean(r, "1.7e308")),
    "mean of 401 digits": ("evals.jsonl", "mean 401 digits is beyond any return",
                           lambda r: _replace_mean(r, "1" * 401)),
    "mean not its returns' mean": ("evals.jsonl", "mean 250 is not the mean of its returns (200)",
                                   lambda r: _replace_mean(r, "250.0")),
    "key given twice": ("config.json", "key 'seed' appears twice",
                        lambda r: _edit_config_text(r, '"seed": 1', '"seed": 1, "seed": 0')),
    "no env_id": ("config.json", "no env_id in the config", lambda r: _drop_config(r, "env_id")),
    "no seed": ("config.json", "no seed in the config", lambda r: _drop_config(r, "seed")),
    "env_id a list": ("config.json", "is not a Gymnasium env ID", lambda r: set_config(r, env_id=[CHEETAH])),
    "env_id with a space": ("config.json", "is not a Gymnasium env ID", lambda r: set_config(r, env_id=CHEETAH + " ")),
    "agent null": ("config.json", "agent 'None' is not an agent name", lambda r: set_config(r, agent=None)),
    "agent in capitals": ("config.json", "agent 'Ours' is not an agent name", lambda r: set_config(r, agent="Ours")),
}  # fmt: skip


@pytest.mark.parametrize("damage", DAMAGES)
def test_rows_and_configs_that_cannot_be_right_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture, damage: str
) -> None:
    file, words, apply = DAMAGES[damage]
    runs = tmp_path / "runs"
    make_run(runs, CHEETAH, "ours", 0, 100.0)
    bad = make_run(runs, CHEETAH, "ours", 1, 200.0)
    apply(bad)
    code, out, err = _board(capsys, str(runs))
    assert code == cli.SKIPPED_EXIT
    assert "| Cheetah Run | 100.00 ± 0.00 |" in out  # the bad run counts nowhere
    skipped = out.split("Skipped run directories (unreadable):")[1]
    assert str(bad.root / file) in skipped and words in skipped
    assert f"warning: {bad.root / file}" in err  # the one line names the file (and its line)


def test_a_keyword_given_as_the_variants_own_setting_is_the_plain_row(tmp_path: Path) -> None:
    """Dot registers num_distractors as None (the variant's count): 4 given on diverse is the ID's
    own setup, 2 is not."""
    dot = "NoisySynthetic/Dot-diverse-v0"
    make_run(tmp_path, dot, "ours", 0, 50.0)
    set_config(make_run(tmp_path, dot, "ours", 1, 50.0), env_kwargs={"num_distractors": 4})
    set_config(make_run(tmp_path, dot, "ours", 2, 30.0), env_kwargs={"num_distractors": 2})
    text = render_markdown(build_table("diverse", load_runs(tmp_path)[0]))
    assert "| Dot | 50.00 ± 0.00 |" in text and "| Dot [num_distractors=2] | 30.00 ± 0.00 |" in text
    assert "num_distractors=4" not in text


@pytest.mark.parametrize(
    ("env_id", "at_default", "not_default"),
    [
        ("NoisySynthetic/Dot-diverse-v0", {"random_target": False, "dot_speed": 0.06}, {"random_target": True}),
        (CHEETAH, {"camera_noise": 0, "camera_mode": "static", "layers": False}, {"camera_noise": 0.1}),
        ("NoisyRoboDesk/TVGreen-diverse-v0", {"flicker": True, "tv_video": True}, {"flicker": 0.5}),
        ("NoisyRoboDesk/TVGreen-noiseless-v0", {"camera_jitter": 0, "tv_video": False}, {"tv_video": True}),
    ],
)
def test_a_keyword_given_at_the_envs_own_default_is_the_plain_row(
    tmp_path: Path, env_id: str, at_default: dict, not_default: dict
) -> None:
    """A keyword the ID does not register, passed at the value the env takes without it, runs
    the ID's own setup: it shares the plain row; another value gets a row of its own."""
    variant = env_id.split("-", 1)[1].removesuffix("-v0")
    make_run(tmp_path, env_id, "ours", 0, 50.0)
    set_config(make_run(tmp_path, env_id, "ours", 1, 50.0), env_kwargs=at_default)
    set_config(make_run(tmp_path, env_id, "ours", 2, 30.0), env_kwargs=not_default)
    runs = load_runs(tmp_path)[0]
    assert sorted(run.setup for run in runs) == sorted(
        [
            "",
            "",
            ", ".join(
                f"{key}={json.dumps(value) if not isinstance(value, str) else value}"
                for key, value in not_default.items()
            ),
        ]
    )
    assert "seeds per cell: 1, 2" in render_markdown(build_table(variant, runs))


@pytest.mark.parametrize(
    ("env_id", "one", "other", "label"),
    [
        ("NoisySynthetic/Dot-diverse-v0", {"num_distractors": None}, {}, ""),
        (CHEETAH, {"camera_noise": "easy"}, {"camera_noise": 0.1}, "camera_noise=0.1"),
        (CHEETAH, {"video_classes": "a"}, {"video_classes": ["a"]}, 'video_classes=["a"]'),
        (CHEETAH, {"size": [48, 48]}, {"size": 48}, "size=48"),
    ],
)
def test_one_setup_written_two_ways_is_one_row(tmp_path: Path, env_id: str, one: dict, other: dict, label: str) -> None:
    """A level's name and its strength, one name and a list of it, the ID's own None: one setup,
    one row, labelled in one spelling."""
    set_config(make_run(tmp_path, env_id, "ours", 0, 50.0), env_kwargs=one)
    set_config(make_run(tmp_path, env_id, "ours", 1, 50.0), env_kwargs=other)
    assert [run.setup for run in load_runs(tmp_path)[0]] == [label, label]


@pytest.mark.parametrize(
    ("mean", "episode_steps", "kept"),
    [(500.0, 100, False), (-3.0, None, False), (300.0, None, False), (100.0, 100, True), (200.0, None, True)],
)
def test_a_return_no_episode_can_pay_is_refused(
    tmp_path: Path, mean: float, episode_steps: int | None, kept: bool
) -> None:
    """Every task pays a reward in [0, 1] per env step: 500 over 100-step episodes, or any negative
    return, is no evaluation's (it was tabled as a score of 5 with an optimality gap of 0)."""
    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, mean)
    protocol = run.read_config()["protocol"] | {"episode_steps": episode_steps}
    set_config(run, protocol=protocol)
    runs, problems = load_runs(tmp_path)
    assert bool(runs) == kept
    assert kept or any("outside what an episode can pay" in problem for problem in problems)


def test_an_r2_above_one_is_left_out_naming_it(tmp_path: Path) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 50.0)
    run.probe_path.write_text(json.dumps({"supported": True, "r2_state_from_s": 7.5, "r2_noise_from_z": 0.4}))
    (loaded,), problems = load_runs(tmp_path)
    assert loaded.probe == {"supported": True, "r2_noise_from_z": 0.4}
    assert any("r2_state_from_s 7.5 is above 1" in problem for problem in problems)


def test_evaluations_of_saved_policies_are_tabled_by_the_policys_steps_and_count_a_seed_once(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """An --eval-only table was titled with a training budget that never ran and averaged a
    3000-step and a 500-step policy as two seeds; two evaluations of seed 0 counted it twice."""
    for folder, step, seed in (("a", 3000, 0), ("b", 500, 1), ("c", 3000, 1), ("d", 3000, 0)):
        run = make_run(tmp_path / folder, CHEETAH, "ours-eval-only", seed, 80.0 + step / 100, last_step=step)
        evaluation_of(run, f"/elsewhere/{folder}/step_{step}")
    code, out, err = _board(capsys, *(str(tmp_path / folder) for folder in "abcd"))
    assert code == 0
    titles = [line for line in out.splitlines() if "eval only" in line]
    assert any("a policy of 3k env steps, eval 10x1000" in title for title in titles), out
    assert any("a policy of 500 env steps" in title for title in titles), out
    assert not any("1M steps" in title for title in titles)
    assert "another run of the same seed as" in err and str(tmp_path / "d") in err  # seed 0 at 3k: counted once
    runs, _ = load_runs(tmp_path / "a")
    assert runs[0].budget_label == "eval only: a policy of 3k env steps, eval 10x1000"


def test_an_evaluation_of_a_policy_trained_past_the_protocols_budget_is_read(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """--eval-only files its row at the steps the policy trained for; a checkpoint of 2M env
    steps evaluated under the 1M protocol is one row, not a damaged run."""
    run = make_run(tmp_path, CHEETAH, "ours-eval-only", 0, 80.0, last_step=2_000_000)
    evaluation_of(run, "elsewhere/checkpoints/step_2000000")
    (trained,) = load_runs(tmp_path)[0]
    assert trained.eval_only and trained.final == 80.0
    set_config(run, eval_only=False)  # a training run's rows stay inside its budget
    runs, problems = load_runs(tmp_path)
    assert not runs and any("outside the run's budget" in str(problem) for problem in problems)


def test_the_page_names_a_skipped_run_as_markdown_does(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = tmp_path / "runs"
    make_run(runs, CHEETAH, "ours", 0, 100.0)
    bad = make_run(runs, CHEETAH, "ours", 1, 200.0)
    bad.config_path.write_text("{not json")
    code, _, _ = _board(capsys, str(runs), "--format", "html", "--out", str(tmp_path / "site"))
    assert code == cli.SKIPPED_EXIT
    page = (tmp_path / "site" / "index.html").read_text(encoding="utf-8")
    assert "Skipped run directories (unreadable)" in page and str(bad.config_path) in page


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("mean", True, "mean 'True' is not a number"),
        ("mean", "200.0", "mean '200.0' is not a number"),
        ("env_step", 1_000_000.5, "env_step '1000000.5' is not a whole number"),
        ("env_step", True, "env_step 'True' is not a whole number"),
    ],
)
def test_a_row_value_that_is_not_its_kind_of_number_is_skipped_naming_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture, field: str, value: object, words: str
) -> None:
    """A bool, a string or a fraction is never read as a step or a return: int(True) and
    float("200.0") would count it silently."""
    runs = tmp_path / "runs"
    make_run(runs, CHEETAH, "ours", 0, 100.0)
    bad = make_run(runs, CHEETAH, "ours", 1, 100.0)
    lines = bad.evals_path.read_text().splitlines()
    last = json.loads(lines[-1]) | {field: value}
    bad.evals_path.write_text("\n".join([*lines[:-1], json.dumps(last)]) + "\n")
    code, out, err = _board(capsys, str(runs))
    assert code == 0
    assert f"warning: {bad.evals_path}:2: {words}; row skipped" in err
    # Its first row (half the budget) is all that is left of the run: never a final at the budget.
    assert "| Cheetah Run | 100.00 ± 0.00 |" in out


def test_a_probe_number_that_is_none_is_left_out_naming_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    runs = tmp_path / "runs"
    run = make_run(runs, CHEETAH, "ours", 0, 100.0)
    run.probe_path.write_text(json.dumps({"r2_state_from_s": 0.5, "r2_state_from_z": True}).replace("true", "1" * 401))
    code, out, err = _board(capsys, str(runs))
    assert code == 0  # the run is tabled (as with an unreadable probe); what was left out is named
    assert f"warning: {run.probe_path}: r2_state_from_z '111" in err and "is not a number (or beyond" in err
    assert "0.500" in out and "1111" not in out


@pytest.mark.parametrize(
    ("probe", "words"),
    [("[0.5]", "probe.json unreadable (the warnings say why)"), ('{"supported": "false"}', "supported 'false'")],
)
def test_a_probe_that_cannot_be_read_is_not_called_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture, probe: str, words: str
) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    run.probe_path.write_text(probe)
    _, out, err = _board(capsys, str(tmp_path))
    assert words in out + err and "no probe.json in the run directory" not in out
    assert "probes not available for agent ours" in out


def test_a_run_whose_every_row_is_refused_is_a_skipped_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    bad = make_run(tmp_path, CHEETAH, "ours", 1, 100.0)
    bad.evals_path.write_text('{"env_step": "500", "mean": 1}\n{"env_step": true, "mean": 2}\n')
    code, out, _ = _board(capsys, str(tmp_path))
    assert code == cli.SKIPPED_EXIT
    assert f"{bad.evals_path}: unreadable (none of its rows can be read); run skipped" in out


def test_a_probe_number_past_any_probes_range_is_left_out(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    run.probe_path.write_text(json.dumps({"r2_state_from_s": 0.5, "r2_noise_from_z": 1e300}))
    _, out, err = _board(capsys, str(tmp_path))
    assert f"warning: {run.probe_path}: r2_noise_from_z '1e+300'" in err and "0.500" in out and "e+300" not in out
    assert "0" * 100 not in out  # no cell of 300 digits


@pytest.mark.parametrize("flag", ["--out", "--plots"])
def test_an_empty_output_path_is_an_error_not_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture, flag: str
) -> None:
    make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    code, out, err = _board(capsys, str(tmp_path), flag, "")
    assert code == 2 and out == "" and f"{flag} takes a path, got an empty one" in err


def test_plots_at_a_link_is_refused_as_a_pages_out_is(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    make_run(tmp_path / "runs", CHEETAH, "ours", 0, 100.0)
    elsewhere, link = tmp_path / "elsewhere", tmp_path / "plots"
    elsewhere.mkdir()
    link.symlink_to(elsewhere)
    code, _, err = _board(capsys, str(tmp_path / "runs"), "--plots", str(link))
    assert code == 2 and "is a link" in err and list(elsewhere.iterdir()) == []


def test_a_row_with_a_key_given_twice_is_skipped_not_read_as_one_of_them(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    runs = tmp_path / "runs"
    make_run(runs, CHEETAH, "ours", 0, 100.0)
    bad = make_run(runs, CHEETAH, "ours", 1, 200.0)
    bad.evals_path.write_text(bad.evals_path.read_text().replace('"mean": 200.0', '"mean": 200.0, "mean": 9.0'))
    _, out, err = _board(capsys, str(runs))
    assert "| Cheetah Run | 100.00 ± 0.00 |" in out  # its last row unread, the run is short of its budget
    assert f"{bad.evals_path}" in err and "key 'mean' appears twice" in err


def test_returns_that_are_no_numbers_leave_the_mean_read_and_named(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    run.evals_path.write_text(run.evals_path.read_text().replace("[100.0, 100.0,", '["a", 100.0,'))
    code, out, err = _board(capsys, str(tmp_path))
    assert code == 0 and "| Cheetah Run | 100.00 ± 0.00 |" in out
    assert f"{run.evals_path}:2: returns" in err and "its mean is read unchecked" in err


@pytest.mark.parametrize("state", ["failed", "running"])
def test_a_run_whose_status_is_not_done_is_not_tabled_as_finished(
    tmp_path: Path, capsys: pytest.CaptureFixture, state: str
) -> None:
    """Every row there, the probe not (killed or failed after the last evaluation): unfinished."""
    runs = tmp_path / "runs"
    make_run(runs, CHEETAH, "ours", 0, 100.0).write_status("done", env_step=10**6)
    bad = make_run(runs, CHEETAH, "ours", 1, 200.0)
    bad.write_status(state, env_step=10**6)
    code, out, err = _board(capsys, str(runs))
    assert code == 0 and "| Cheetah Run | 100.00 ± 0.00 |" in out
    assert f"{bad.root} (status {state})" in err
    code, out, _ = _board(capsys, str(runs), "--include-incomplete")
    assert "| Cheetah Run | 150.00 ± 70.71† |" in out


def test_protocols_of_one_budget_under_two_names_share_a_table(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    make_run(tmp_path / "a", CHEETAH, "ours", 0, 100.0, protocol_name="quick")
    renamed = make_run(tmp_path / "b", CHEETAH, "ours", 1, 200.0, protocol_name="quick")
    _set_protocol(renamed, name="paper")  # paper's preset with quick's numbers
    stochastic = make_run(tmp_path / "c", CHEETAH, "ours", 2, 300.0, protocol_name="quick")
    _set_protocol(stochastic, deterministic=False)
    _, out, _ = _board(capsys, str(tmp_path / "a"), str(tmp_path / "b"), str(tmp_path / "c"))
    titles = [line for line in out.splitlines() if line.startswith("### ")]
    assert len(titles) == len(set(titles)) == 2, titles
    assert "| Cheetah Run | 150.00 ± 70.71 |" in out and "| Cheetah Run | 300.00 ± 0.00 |" in out
    assert any("stochastic policy" in title for title in titles)


def test_a_killed_run_does_not_shadow_the_finished_rerun_of_its_seed(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    make_run(tmp_path / "a_killed", CHEETAH, "ours", 0, 5.0, last_step=400_000)
    make_run(tmp_path / "b_rerun", CHEETAH, "ours", 0, 20.0)
    make_run(tmp_path / "b_rerun", CHEETAH, "ours", 1, 40.0)
    code, out, err = _board(capsys, str(tmp_path))
    assert code == 0 and "| Cheetah Run | 30.00 ± 14.14 |" in out  # seeds 0 (the rerun's 20) and 1
    assert "is a finished run of the same seed" in err


@pytest.mark.parametrize("line", ['{"env_step": 1000, "mean": 1, "mean": 2}', "garbage", "[1, 2]"])
def test_an_evals_file_of_corrupt_lines_only_is_a_damaged_run_not_a_fresh_one(
    tmp_path: Path, capsys: pytest.CaptureFixture, line: str
) -> None:
    make_run(tmp_path, CHEETAH, "ours", 0, 100.0)
    bad = make_run(tmp_path, CHEETAH, "ours", 1, 200.0)
    bad.evals_path.write_text(line + "\n")
    code, out, _ = _board(capsys, str(tmp_path))
    assert code == cli.SKIPPED_EXIT and f"{bad.evals_path}: unreadable" in out.split("Skipped run directories")[1]


def test_a_named_paper_table_of_another_variant_puts_no_numbers_beside_the_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    make_run(tmp_path, "NoisyDMC/CheetahRun-noiseless-v0", "ours", 0, 100.0)
    _, out, _ = _board(capsys, str(tmp_path), "--reported", "table1")
    assert "[paper]" not in out and "520.57" not in out  # table 1's diverse CheetahRun
    assert "--reported table1 reports no noiseless envs: none shown" in out
    _, out, _ = _board(capsys, str(tmp_path), "--reported", "table3")
    assert "[paper]" in out


def test_the_pages_run_sections_say_the_setup_and_budget(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    plain = make_run(tmp_path / "a", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 50.0)
    other = make_run(tmp_path / "b", "NoisySynthetic/Dot-diverse-v0", "ours", 0, 30.0)
    set_config(other, env_kwargs={"num_distractors": 8})
    for run in (plain, other):
        run.write_probe({"env_step": 1, "split": "test", "supported": True, "r2_state_from_s": 0.5})
    _board(capsys, str(tmp_path / "a"), str(tmp_path / "b"), "--format", "html", "--out", str(tmp_path / "site"))
    page = (tmp_path / "site" / "index.html").read_text(encoding="utf-8")
    assert "NoisySynthetic/Dot-diverse-v0 · ours · seed 0 · 1M steps" in page
    assert "NoisySynthetic/Dot-diverse-v0 [num_distractors=8] · ours · seed 0 · 1M steps" in page


def test_runs_that_are_all_skipped_are_not_called_no_runs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Every run refused used to end in "no runs found" with exit 1, which sends one looking in
    another folder; the runs are there, unreadable."""
    run = make_run(tmp_path, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 500.0)  # beyond a 200-step episode
    set_config(run, protocol=run.read_config()["protocol"] | {"episode_steps": None})
    code, _, err = _board(capsys, str(tmp_path))
    assert code == 3 and "no readable runs" in err and "1 skipped" in err and "no runs found" not in err


def test_a_lost_row_is_named_and_the_rest_tabled(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = make_run(tmp_path, CHEETAH, "ours", 0, 50.0)
    rows = [json.loads(line) for line in run.evals_path.read_text().splitlines()]
    rows = [row | {"eval_index": index} for row, index in zip(rows, (0, 2), strict=True)]  # row 1 lost
    run.evals_path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    (loaded,), problems = load_runs(tmp_path)
    assert loaded.final == 50.0
    assert any("eval_index 2 where 1 belongs" in p and "an evaluation row was lost" in p for p in problems)


def test_skipped_runs_beside_unfinished_ones_exit_3(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    make_run(tmp_path, CHEETAH, "ours", 0, 50.0, last_step=500_000)  # unfinished
    set_config(make_run(tmp_path, CHEETAH, "ours", 1, 50.0), env_kwargs={"variant": "uniform"})
    code, _, err = _board(capsys, str(tmp_path))
    assert code == 3 and "no finished runs yet (1 more skipped as unreadable" in err


def test_a_mistyped_runs_folder_beside_a_good_one_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """It was a warning and exit 0: the tables silently lacked that folder's runs."""
    make_run(tmp_path / "runs", CHEETAH, "ours", 0, 50.0)
    code, out, err = _board(capsys, str(tmp_path / "runs"), str(tmp_path / "nonexist"))
    assert code == 2 and "no such folder" in err and str(tmp_path / "nonexist") in err and out == ""


def test_a_copy_whose_config_names_another_seed_counts_once(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Sweep 18: a copy of seed 0 whose config.json was edited to seed 7 counted as a second seed
    (the same returns written at the same moments are one run's)."""
    runs = tmp_path / "runs"
    original = make_run(runs, CHEETAH, "ours", 0, 100.0)
    rows = [json.loads(line) for line in original.evals_path.read_text().splitlines()]
    original.evals_path.write_text(
        "".join(json.dumps(row | {"wall_time": 1.8e9 + i}) + "\n" for i, row in enumerate(rows))
    )
    copy = original.root.parent / "seed_7"
    shutil.copytree(original.root, copy)
    config = json.loads((copy / "config.json").read_text())
    (copy / "config.json").write_text(json.dumps(config | {"seed": 7}))
    _, out, err = _board(capsys, str(runs))
    assert "seeds per cell: 1" in out, out
    assert f"{copy}: a copy of {original.root} under seed 7" in err and "counted once" in err
