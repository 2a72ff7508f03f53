"""A run that could never hold its buffers is refused before its directory exists, naming the memory."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest
from support.commands import noisy_eval

from agents.adapters.sb3 import SACAgent
from agents.ours import OursAgent
from leaderboard.harness import cli, preflight
from leaderboard.harness.factory import check_env_kwargs
from leaderboard.harness.protocol import get_protocol

GIB = 2**30
CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


def specs(tmp_path: Path, *args: str) -> list:
    return cli.make_specs(cli.build_parser().parse_args([*args, "--out", str(tmp_path / "runs")]))


@pytest.fixture
def one_gib_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    """A machine of 1 GiB of memory and 1 GiB of swap, whatever this one has."""
    monkeypatch.setattr(preflight, "host_memory", lambda: (GIB, 2 * GIB))


def test_a_replay_that_cannot_be_reserved_is_refused_naming_its_size(tmp_path: Path, one_gib_machine) -> None:
    # 200k steps of 12 KiB cheetah frames: 2.3 GiB reserved at once, over memory and swap.
    with pytest.raises(ValueError, match=r"replay_capacity=200000 reserves 2\.3 GiB at once \(12 KiB a step\)"):
        specs(tmp_path, "--agent", "ours", "--env", CHEETAH, "--protocol", "smoke", "--set", "replay_capacity=200000")
    assert not (tmp_path / "runs").exists()


def test_a_replay_that_fills_more_than_memory_is_refused_with_every_fix(tmp_path: Path, one_gib_machine) -> None:
    # 120k steps reserve 1.4 GiB (fits in memory and swap); a 300k-step budget fills them all.
    args = ("--agent", "ours", "--env", CHEETAH, "--protocol", "smoke", "--set", "replay_capacity=120000")
    specs(tmp_path, *args)  # the smoke budget fills 510 steps: accepted
    with pytest.raises(ValueError, match=r"1\.4 GiB of replay \(120,000 steps\) \+ .* of probe frames") as error:
        specs(tmp_path, *args, "--total-steps", "300000", "--probe-episodes", "2")
    assert "--set replay_capacity=..., --total-steps, --probe-episodes" in str(error.value)


def test_runs_at_once_each_hold_their_buffers(tmp_path: Path, one_gib_machine) -> None:
    args = ("--agent", "ours", "--env", CHEETAH, "--protocol", "smoke", "--total-steps", "120000")
    args += ("--set", "replay_capacity=50000", "--probe-episodes", "2", "--seeds", "2")
    specs(tmp_path, *args)  # 0.6 GiB each, one at a time
    with pytest.raises(ValueError, match=r"2 runs at once: 1\.2 GiB.*--workers"):
        specs(tmp_path, *args, "--workers", "2")


def test_the_probe_frames_count_on_their_own(tmp_path: Path, one_gib_machine) -> None:
    # 10,000 probe episodes of 51 cheetah frames: 6 GiB, with a replay that is small.
    with pytest.raises(ValueError, match=r"of probe frames \(10000 episodes of 50 steps\)"):
        specs(tmp_path, "--agent", "ours", "--env", CHEETAH, "--protocol", "smoke", "--probe-episodes", "10000")


def test_a_device_replay_without_a_device_is_resident_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(preflight, "host_memory", lambda: (GIB, 100 * GIB))
    monkeypatch.setattr(preflight, "device_memory", lambda: None)
    config = OursAgent.config_preset("debug")
    protocol = get_protocol("smoke", probe_episodes=2)
    keywords = check_env_kwargs(CHEETAH, "train", protocol.episode_steps, {})
    preflight.check_memory(OursAgent, replace(config, replay_capacity=100_000), protocol, keywords)  # 1.2 GiB, lazy
    on_device = replace(config, replay_capacity=100_000, replay_on_device=True)
    with pytest.raises(ValueError, match=r"1\.2 GiB of replay \(100,000 steps\)"):
        preflight.check_memory(OursAgent, on_device, protocol, keywords)


def test_sac_keeps_two_frames_a_step() -> None:
    memory = SACAgent.memory_needed(SACAgent.config_preset("paper"), (64, 64, 3), 10)
    assert memory.field == "buffer_size" and memory.where == "host"
    assert memory.reserved_bytes == 100_000 * (2 * 64 * 64 * 3 + 160)
    assert memory.filled_bytes == 10 * (2 * 64 * 64 * 3 + 160)


def test_the_checked_keywords_carry_the_protocol_episode_length() -> None:
    keywords = check_env_kwargs(CHEETAH, "test", 100, {})
    assert keywords["episode_length"] == 100 and keywords["size"] == (64, 64) and keywords["split"] == "test"
    assert preflight.run_shape(keywords, get_protocol("smoke")) == ((64, 64, 3), 500, 50, 10)


def test_a_budget_of_prefill_only_is_warned_of() -> None:
    keywords = check_env_kwargs(CHEETAH, "train", 100, {})
    config = OursAgent.config_preset("debug")
    assert preflight.never_trains(config, get_protocol("smoke"), keywords) is None  # prefill 500 of 1000
    warning = preflight.never_trains(config, get_protocol("smoke", total_steps=500), keywords)
    assert warning is not None and "prefill=500" in warning and "never trains" in warning
    sac = replace(SACAgent.config_preset("debug"), learning_starts=250)
    assert "learning_starts=250" in preflight.never_trains(sac, get_protocol("smoke", total_steps=500), keywords)


def test_the_command_refuses_before_any_directory(tmp_path: Path) -> None:
    # 10^9 cheetah steps reserve 11 TiB: no machine this runs on has that much memory and swap.
    result = noisy_eval(
        "--agent", "ours", "--env", CHEETAH, "--protocol", "smoke", "--no-progress",
        "--set", "replay_capacity=1000000000", "--out", str(tmp_path / "runs"),
    )  # fmt: skip
    assert result.returncode == 2 and "reserves 11" in result.stderr and "TiB" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("flag", ["--agent", "--agent-preset", "--out"])
def test_an_empty_flag_value_is_refused_not_read_as_the_default(tmp_path: Path, flag: str) -> None:
    args = ["--agent", "random", "--env", CHEETAH, "--protocol", "smoke", "--no-progress", "--out", str(tmp_path / "r")]
    result = noisy_eval(*args, flag, "")  # the last one given is the one argparse keeps
    assert result.returncode == 2 and f"{flag} takes a value, got an empty one" in result.stderr, result.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("agent", ["../../outside", "Ours", "ours ", "a/b"])
def test_an_agent_name_that_is_no_folder_name_is_refused_before_any_directory(tmp_path: Path, agent: str) -> None:
    """With --eval-only --policy any --agent names the policy, and it names the run's folder."""
    result = noisy_eval(
        "--agent", agent, "--eval-only", "--policy", "os:getcwd", "--env", CHEETAH, "--no-progress",
        "--out", str(tmp_path / "runs"),
    )  # fmt: skip
    assert result.returncode == 2 and "is not an agent name" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("agent", "overrides", "message"),
    [
        ("ours", ("encoder_channels=[8,16,32,32,32,32]",), "encoder_channels has 6 stride-2 conv layers"),
        ("ours", ("noise_decoder_depth=3",), "noise_decoder_depth must be >= 4"),
        ("ifactor", ("sequence_length=1",), "sequence_length must be >= 2"),
        ("dreamerv3", ("continuation_head=false",), "continuation_head must be true"),
        ("ours", ("replay_capacity=3",), "replay_capacity (3) must hold one sequence_length (16)"),
        ("ours", ("device=cuda:0",), "sees no CUDA device"),
        ("sb3-ppo", ("device=nonsense",), "not a torch device"),
        ("ours", ("head_hidden_size=16384", "actor_layers=64", "value_layers=64"), "with gradients and Adam's"),
        ("ours", ("batch_size=4096", "sequence_length=1000"), "one update holds at least"),
    ],
)
def test_a_config_that_cannot_build_or_fit_is_refused_naming_the_field(
    tmp_path: Path, agent: str, overrides: tuple[str, ...], message: str
) -> None:
    import torch

    if "CUDA" in message and torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    args = ["--agent", agent, "--protocol", "smoke"]
    for override in overrides:
        args += ["--set", override]
    with pytest.raises(ValueError, match=re.escape(message)):
        specs(tmp_path / "runs", *args)
    assert not (tmp_path / "runs" / "runs").exists()


def test_images_the_networks_cannot_take_are_refused_naming_the_size(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="ours cannot be built for 48-px images"):
        specs(tmp_path, "--agent", "ours", "--protocol", "smoke", "--env-kwarg", "size=48")


@pytest.mark.parametrize(
    ("overrides", "field"),
    [(("train_steps=0",), "train_steps=0"), (("sequence_length=600", "replay_capacity=1000"), "sequence_length=600")],
)
def test_a_run_that_makes_no_update_is_warned_of(overrides: tuple[str, ...], field: str) -> None:
    from leaderboard.harness.factory import apply_overrides

    keywords = check_env_kwargs(CHEETAH, "train", 100, {})
    config = apply_overrides(
        replace(OursAgent.config_preset("debug"), prefill=100), tuple(o.split("=", 1) for o in overrides)
    )
    warning = preflight.never_trains(config, get_protocol("smoke"), keywords)
    assert warning is not None and field in warning


def test_ppo_reserves_its_rollout(tmp_path: Path) -> None:
    from agents.adapters.sb3 import PPOAgent

    memory = PPOAgent.memory_needed(PPOAgent.config_preset("paper"), (64, 64, 3), 100)
    assert memory.field == "n_steps" and memory.reserved_bytes == 2048 * (64 * 64 * 3 + 160)
    # 10^8 rollout steps of 32x32 frames reserve 300 GiB at once: refused, whatever this machine has.
    with pytest.raises(ValueError, match="n_steps=100000000 reserves"):
        specs(tmp_path, "--agent", "sb3-ppo", "--protocol", "smoke", "--set", "n_steps=100000000")
