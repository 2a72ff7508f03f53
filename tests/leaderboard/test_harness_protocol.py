"""Protocol presets, suites, bad input, reproducible evaluation and --set overrides."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from support.tinyenv import ENV_ID

from agents.adapters.random_agent import RandomAgent
from agents.adapters.sb3 import PPOAgent
from leaderboard.harness import cli
from leaderboard.harness.evaluation import episode_seed, evaluate
from leaderboard.harness.factory import apply_overrides
from leaderboard.harness.protocol import PROTOCOLS, get_protocol, get_suite


def test_paper_protocol_is_section_4_1() -> None:
    paper = PROTOCOLS["paper"]
    assert (paper.total_steps, paper.eval_every, paper.eval_episodes, paper.episode_steps, paper.seeds) == (
        1_000_000,
        5_000,
        10,
        1_000,
        3,
    )
    assert paper.deterministic and (paper.train_split, paper.test_split) == ("train", "test")
    assert paper.label == "1M steps, eval 10x1000 every 5k"
    assert get_protocol("paper", total_steps=50_000).label == "50k steps, eval 10x1000 every 5k"
    with pytest.raises(ValueError, match="smoke"):
        get_protocol("tiny")


def test_suites_come_from_the_registry() -> None:
    diverse = get_suite("paper-diverse").env_ids
    assert diverse == (
        "NoisyDMC/CartpoleSwingup-diverse-v0",
        "NoisyDMC/CheetahRun-diverse-v0",
        "NoisyDMC/BallInCupCatch-diverse-v0",
        "NoisyDMC/FingerSpin-diverse-v0",
        "NoisyDMC/ReacherEasy-diverse-v0",
        "NoisyDMC/WalkerRun-diverse-v0",
    )
    assert all("-noiseless-" in e for e in get_suite("paper-noiseless").env_ids)
    assert len(get_suite("paper-uniform").env_ids) == 6
    assert get_suite("robodesk").env_ids == ("NoisyRoboDesk/TVGreen-diverse-v0",)
    with pytest.raises(ValueError, match="paper-diverse"):
        get_suite("paper-divers")


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--agent", "ourz"], "choose from denoised-mdp, dreamer, dreamerv3, ifactor, ours"),
        (["--agent", "random", "--env", "NoisyDMC/CheetahRunn-diverse-v0"], "NoisyDMC/CheetahRun-diverse-v0"),
        (["--agent", "random", "--suite", "nope"], "choose from paper-diverse"),
    ],
)
def test_bad_input_lists_the_choices(argv: list[str], expected: str, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(argv) == 2
    assert expected in capsys.readouterr().err


def test_episode_seeds_are_distinct_and_stable() -> None:
    seeds = {episode_seed(s, i, k) for s in range(3) for i in range(4) for k in range(10)}
    assert len(seeds) == 120
    assert episode_seed(1, 2, 3) == episode_seed(1, 2, 3)


def test_evaluation_is_reproducible_from_its_coordinates() -> None:
    env = gymnasium.make(ENV_ID, split="test", episode_length=20)
    agent = RandomAgent.build(env, RandomAgent.config_preset("debug"))
    first = evaluate(agent, env, env_step=100, run_seed=0, eval_index=3, episodes=3)
    env.reset(seed=999)  # whatever happened in between
    again = evaluate(agent, env, env_step=100, run_seed=0, eval_index=3, episodes=3)
    other = evaluate(agent, env, env_step=100, run_seed=0, eval_index=4, episodes=3)
    assert first.returns == again.returns != other.returns
    assert first.episode_lengths == [20, 20, 20]  # env steps (10 decisions x action repeat 2)
    assert first.mean == pytest.approx(np.mean(first.returns))


def test_set_overrides_keep_field_types() -> None:
    config = PPOAgent.config_preset("debug")
    changed = apply_overrides(config, (("learning_rate", "1"), ("net_arch", "[8, 8]"), ("policy", "CnnPolicy")))
    assert changed.learning_rate == 1.0 and isinstance(changed.learning_rate, float)
    assert changed.net_arch == (8, 8) and changed.policy == "CnnPolicy"
    assert (
        dataclasses.replace(changed, learning_rate=config.learning_rate, net_arch=config.net_arch, policy=config.policy)
        == config
    )
    with pytest.raises(ValueError, match="no field 'lr'"):
        apply_overrides(config, (("lr", "1"),))


def test_tensorboard_scalars_and_summary(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")
    from leaderboard.harness.progress import summary_table
    from leaderboard.harness.workers import RunSpec, run_all
    from leaderboard.rundir import RunDir

    protocol = get_protocol("smoke", total_steps=100, eval_every=50, eval_episodes=1, episode_steps=10)
    run = RunDir.for_run(tmp_path, ENV_ID, "random", 0)
    spec = RunSpec(ENV_ID, "random", 0, protocol, str(run.root), tensorboard=True, progress=False)
    [result] = run_all([spec])
    assert result.state == "done" and result.env_steps == 100
    assert list(run.tensorboard_dir.glob("events.out.tfevents.*"))
    table = summary_table([result])
    assert "final mean" in table.splitlines()[0] and f"{result.final_mean:.2f}" in table


def test_local_workers_share_the_cores_unless_the_user_set_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    import torch

    from leaderboard.harness.cores import share_cores

    threads = torch.get_num_threads()
    try:
        for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            monkeypatch.delenv(name, raising=False)
        share_cores(1)
        assert os.environ["OMP_NUM_THREADS"] == "1" and torch.get_num_threads() == 1
        monkeypatch.setenv("OMP_NUM_THREADS", "2")
        share_cores(1)
        assert os.environ["OMP_NUM_THREADS"] == "2" and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(threads)


def test_the_same_seed_gives_the_same_evaluations(tmp_path: Path) -> None:
    """Two trainings of one seed on one machine write identical evaluation rows (timings aside)."""
    from leaderboard.harness.workers import RunSpec, run_all
    from leaderboard.rundir import RunDir
    from noisy_control.fileio import read_jsonl

    protocol = get_protocol(
        "smoke", total_steps=200, eval_every=100, eval_episodes=1, episode_steps=20, probe_episodes=0
    )
    rows = []
    for name in ("a", "b"):
        run = RunDir.for_run(tmp_path / name, "NoisySynthetic/Dot-diverse-v0", "ours", 0)
        spec = RunSpec(
            "NoisySynthetic/Dot-diverse-v0", "ours", 0, protocol, str(run.root), progress=False,
            overrides=(("prefill", "60"), ("train_every", "60"), ("train_steps", "1")),
        )  # fmt: skip
        [result] = run_all([spec], workers=1)
        assert result.state == "done", result.error
        timed = ("seconds", "time")  # when it ran, not what it computed
        rows.append([{k: v for k, v in r.items() if not k.endswith(timed)} for r in read_jsonl(run.evals_path)[0]])
    assert len(rows[0]) == 2 and rows[0] == rows[1]


def test_budget_labels_are_exact_so_two_budgets_never_share_one() -> None:
    from leaderboard.harness.protocol import Protocol

    labels = {Protocol(total_steps=steps).label for steps in (123_456_700, 123_457_000, 1_234_567_800)}
    assert len(labels) == 3 and any(label.startswith("123456.7k steps") for label in labels)
    assert Protocol(total_steps=1_500, eval_every=500).label.startswith("1.5k steps, eval 10x1000 every 500")
