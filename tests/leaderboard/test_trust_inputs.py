"""Every bad input is caught where it enters, with a message naming it and what is allowed."""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from support.commands import noisy_eval
from support.videos import kinetics_folder

from agents.kit.fields import parse_override
from agents.ours import OursConfig
from leaderboard.harness import cli
from noisy_control.videos import VideoPool, VideoSourceError
from noisy_control.videos.cache import ClipCache, ClipShape

SMALL = ("--protocol", "smoke", "--total-steps", "100", "--eval-every", "50", "--no-progress")


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("batch_size=abc", "batch_size takes an integer, got 'abc'"),
        ("batch_size=4.5", "batch_size takes an integer, got '4.5'"),
        ("model_lr=fast", "model_lr takes a number"),
        ("precision=fp16", "precision takes one of 'auto', 'fp32', 'bf16'"),
        ("encoder_channels=[8,x]", "encoder_channels takes a list of an integer"),
        ("symmetric_decoders=maybe", "symmetric_decoders takes true or false"),
        ("no_such_field=1", "has no field 'no_such_field'"),
    ],
)
def test_set_is_parsed_against_the_field_type_before_any_directory(tmp_path: Path, override, message) -> None:
    result = noisy_eval(*SMALL, "--agent", "ours", "--set", override, "--out", str(tmp_path / "runs"))
    assert result.returncode == 2 and message in result.stderr, result.stderr[-2000:]
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_set_values_keep_their_declared_types() -> None:
    assert parse_override(OursConfig, "batch_size", "8") == 8
    assert parse_override(OursConfig, "model_lr", "1") == 1.0 and isinstance(
        parse_override(OursConfig, "model_lr", "1"), float
    )
    assert parse_override(OursConfig, "symmetric_decoders", "yes") is True
    assert parse_override(OursConfig, "encoder_channels", "[8, 16, 32, 32]") == (8, 16, 32, 32)
    assert parse_override(OursConfig, "kl_scale", "null") is None and parse_override(OursConfig, "kl_scale", "2") == 2.0
    assert parse_override(OursConfig, "composition", "additive") == "additive"
    with pytest.raises(ValueError, match="composition takes one of 'mask', 'additive'"):
        parse_override(OursConfig, "composition", "multiply")
    with pytest.raises(ValueError, match="device must be"):
        OursConfig(device="gpu")
    with pytest.raises(ValueError, match="batch_size takes an integer"):
        OursConfig.from_dict({"batch_size": 4.5})  # a crafted checkpoint config is checked too


def test_duplicate_and_negative_seeds_are_refused(tmp_path: Path) -> None:
    cases = (("0,0", "seed(s) 0 more than once"), ("0,-1", "integers in [0, 4294967295]"), ("0", "count >= 1"))
    for seeds, message in cases:
        result = noisy_eval(*SMALL, "--agent", "random", "--seeds", seeds, "--out", str(tmp_path))
        assert result.returncode == 2 and message in result.stderr, result.stderr[-1000:]


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [
        ("NoisyDMC/CheetahRun-noiseless-v0", {"size": "64"}, "size must be an integer or (height, width)"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"action_repeat": 2.5}, "action_repeat must be an integer in [1, 1000]"),
        (
            "NoisyDMC/CheetahRun-diverse-v0",
            {"procedural_videos": 0},
            "procedural_videos must be an integer in [1, 1000000]",
        ),
        (
            "NoisyDMC/CheetahRun-diverse-v0",
            {"procedural_videos": 10**7},
            "procedural_videos must be an integer in [1, ",
        ),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"camera_id": 99}, "camera_id=99 but cheetah has cameras -1 (free) to"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"episode_length": True}, "episode_length must be an integer"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"video_classes": [1]}, "video_classes must be a name or a list"),
        ("NoisyDMC/CheetahRun-diverse-v0", {"video_classes": ["zzz"]}, "but no video_dir"),
        ("NoisySynthetic/Dot-diverse-v0", {"dot_speed": 1e300}, "dot_speed must be"),
        ("NoisySynthetic/Dot-diverse-v0", {"num_distractors": "2"}, "num_distractors must be an integer in [0, 256]"),
        ("NoisySynthetic/Dot-diverse-v0", {"num_distractors": 10**7}, "num_distractors must be an integer in [0, 256]"),
        ("NoisySynthetic/Dot-diverse-v0", {"random_target": 1}, "random_target must be True or False"),
    ],
)
def test_env_keywords_are_checked_on_make(env_id: str, kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError) as error:
        gym.make(env_id, **kwargs)
    assert message in str(error.value)


def test_video_classes_takes_one_name_or_a_list(tmp_path: Path) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=1, frames=3)
    for classes in ("driving_car", ["driving_car"]):
        env = gym.make("NoisyDMC/CheetahRun-diverse-v0", video_dir=str(root), video_classes=classes, size=16)
        assert env.unwrapped.background.pool.describe()["clips"] == 1


def test_env_kwargs_of_a_run_are_checked_before_any_directory(tmp_path: Path) -> None:
    result = noisy_eval(
        *SMALL, "--agent", "random", "--env", "NoisyDMC/CheetahRun-diverse-v0", "--env-kwarg", "size=sixty",
        "--out", str(tmp_path / "runs"),
    )  # fmt: skip
    assert result.returncode == 2 and "--env-kwarg" in result.stderr and "size must be" in result.stderr
    assert not (tmp_path / "runs").exists()


def test_out_that_is_a_file_is_a_one_line_error(tmp_path: Path) -> None:
    taken = tmp_path / "file"
    taken.write_text("not a folder")
    for out, message in ((taken, "is a file, not a folder"), (taken / "below", "cannot be created")):
        result = noisy_eval(*SMALL, "--agent", "random", "--out", str(out))
        assert result.returncode == 2 and message in result.stderr
        assert result.stderr.strip().splitlines() == [result.stderr.strip()]


@pytest.mark.parametrize("case", ["dangling", "to a folder", "below a dangling link"])
def test_out_that_is_a_link_is_refused_before_any_folder(tmp_path: Path, case: str) -> None:
    """Sweep 9, finding 2: runs went through a --out link, a dangling one included, to where it led."""
    target = tmp_path / "outside" / ("there" if case == "to a folder" else "nowhere")
    if case == "to a folder":
        target.mkdir(parents=True)
    link = tmp_path / "link"
    link.symlink_to(target)
    out = link / "sub" if case == "below a dangling link" else link
    args = cli.build_parser().parse_args([*SMALL, "--agent", "random", "--out", str(out)])
    with pytest.raises(ValueError) as caught:
        cli.make_specs(args)
    message = str(caught.value)
    needle = f"{link} is a link to nothing" if case == "below a dangling link" else f"--out {link} is a link"
    assert needle in message and "\n" not in message, message
    assert not (tmp_path / "outside" / "nowhere").exists()
    assert case != "to a folder" or not any(target.iterdir())


def test_every_cli_gives_one_line_errors_and_tracebacks_with_debug(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from leaderboard import cli as board_cli
    from leaderboard import probe_cli
    from leaderboard.rundir import RunDir
    from noisy_control.fileio import append_jsonl, atomic_write_json

    run = RunDir(tmp_path / "runs" / "r")
    atomic_write_json(run.config_path, {"env_id": "x", "agent": "a", "seed": 0, "protocol": {"total_steps": 1000}})
    append_jsonl(run.evals_path, {"env_step": 1000, "mean": 1.0, "returns": [1.0] * 10})
    cases = (
        (probe_cli.main, [str(tmp_path / "nowhere")], ValueError),
        (board_cli.main, [str(tmp_path / "runs"), "--out", "/proc/no/report.md", "--no-aggregates"], OSError),
        (cli.main, ["--agent", "nobody", "--out", str(tmp_path)], ValueError),
    )
    for main, argv, kind in cases:
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and ": error: " in err[0], err
        with pytest.raises(kind):
            main([*argv, "--debug"])


def test_video_dir_from_the_env_var_is_named_in_its_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NOISY_CONTROL_VIDEO_DIR", str(tmp_path / "nowhere"))
    # Led by the variable, with its way out (tests/noisy_control/test_sweep9_messages.py has the wording).
    with pytest.raises(VideoSourceError, match=r"^NOISY_CONTROL_VIDEO_DIR=.*; unset NOISY_CONTROL_VIDEO_DIR"):
        VideoPool.create("train", (16, 16), color=False)
    root = kinetics_folder(tmp_path / "k400", per_split=1, frames=3)
    monkeypatch.setenv("NOISY_CONTROL_VIDEO_DIR", str(root))
    assert VideoPool.create("train", (16, 16), color=False).describe()["source_from"] == "NOISY_CONTROL_VIDEO_DIR"


def test_clip_cache_rebuilds_what_does_not_fit_its_key(tmp_path: Path) -> None:
    cache = ClipCache(tmp_path)
    shape = ClipShape((4, 4), (3, 3))
    for wrong in (np.zeros((3, 4, 5), np.uint8), np.zeros((2, 4, 4), np.uint8), np.zeros((3, 4, 4), np.float32)):
        np.save(cache.path("k"), wrong)
        cache._memory.clear()
        clip = cache.get("k", lambda: np.full((3, 4, 4), 7, np.uint8), shape)
        assert clip.shape == (3, 4, 4) and clip.dtype == np.uint8 and (clip == 7).all()
    np.save(cache.path("p"), np.array([{"a": 1}], dtype=object), allow_pickle=True)  # pickled objects
    assert (cache.get("p", lambda: np.ones((3, 4, 4), np.uint8), shape) == 1).all()


def test_unusable_cache_folder_falls_back_to_memory_with_one_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(blocker))  # mkdir below it fails, even as root
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make("NoisyDMC/CheetahRun-diverse-v0", procedural_videos=3, size=16, render_quality="fast")
        for seed in range(3):
            env.reset(seed=seed)
            np.asarray(env.unwrapped.background._clip)  # a clip drawn whole goes to the cache
    messages = [str(w.message) for w in caught if "cannot be written" in str(w.message)]
    assert len(messages) == 1 and "memory only" in messages[0]


def test_an_env_id_that_imports_a_module_needs_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    marker = tmp_path / "imported.txt"
    module = tmp_path / "hostile_env_module.py"
    module.write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    sys.path.insert(0, str(tmp_path))
    try:
        args = ["--env", "hostile_env_module:Anything-v0", "--agent", "random", "--out", str(tmp_path / "o")]
        assert cli.main(args) != 0
    finally:
        sys.path.remove(str(tmp_path))
    assert "--allow-env-imports" in capsys.readouterr().err
    assert not marker.exists() and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("kwarg", "hint"),
    [("split=test", "the train split"), ("variant=noiseless", "another ID"), ("task=walk", "another ID"),
     ("domain=walker", "another ID"), ("episode_length=6", "--episode-steps")],
)  # fmt: skip
def test_env_kwargs_that_the_record_fixes_are_refused(
    kwarg: str, hint: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    args = ["--env", "NoisyDMC/CartpoleSwingup-diverse-v0", "--env-kwarg", kwarg, "--out", str(tmp_path / "o")]
    assert cli.main(args) != 0
    assert hint in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_set_seed_is_refused_with_the_flag_that_sets_it(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["--agent", "random", "--set", "seed=5", "--out", str(tmp_path / "o")]) != 0
    assert "use --seeds" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_prepare_says_when_the_cache_cannot_be_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    from noisy_control import cli as control_cli

    blocker = tmp_path / "cache-is-a-file"
    blocker.write_text("")
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(blocker))  # a folder below a file: no write succeeds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        code = control_cli.main(["videos", "prepare", "--size", "16", "--procedural-videos", "2", "--splits", "train"])
    out = capsys.readouterr().out
    assert code == 0 and "NOT cached" in out and "cached in" not in out


def test_prepare_fills_the_cache_with_procedural_clips(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from noisy_control import cli as control_cli

    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path / "cache"))
    assert control_cli.main(["videos", "prepare", "--size", "16", "--procedural-videos", "2", "--splits", "train"]) == 0
    assert len(list((tmp_path / "cache").rglob("*.npy"))) == 2  # each clip drawn whole and stored


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--workers", "0"), "--workers takes a count >= 1"),
        (("--eval-workers", "-3"), "--eval-workers takes a count >= 1"),
        (("--checkpoint-minutes", "-1"), "--checkpoint-minutes takes minutes >= 0"),
        (("--checkpoint-minutes", "nan"), "--checkpoint-minutes takes minutes >= 0"),
        (("--eval-episodes", "1000000"), "--eval-episodes takes at most 10000"),
        (("--env", ","), "--env names no env ID"),
        (("--checkpoint", "x"), "--checkpoint is read only with --eval-only"),
        (("--probe-checkpoints", "--probe-episodes", "0"), "--probe-checkpoints needs probe episodes"),
        (("--eval-only", "--checkpoint", "/nonexistent"), "/nonexistent: not a saved agent"),
        (("--eval-only", "--sb3-zip", "/nonexistent.zip", "--trust-sb3-zip"), "/nonexistent.zip: no such file"),
        (("--eval-only", "--policy", "justaname"), "--policy takes MODULE:ATTR"),
        (("--eval-only", "--policy", "os:no_such_attr"), "module 'os' has no 'no_such_attr'"),
        (("--eval-only", "--policy", "no_such_module_here:x"), "cannot import 'no_such_module_here'"),
        (("--policy", "os:path"), "--policy gives a policy to evaluate: add --eval-only"),
        (("--sb3-zip", "model.zip", "--trust-sb3-zip"), "--sb3-zip gives a policy to evaluate: add --eval-only"),
        (("--trust-sb3-zip",), "--trust-sb3-zip is read only with --sb3-zip"),
        (("--agent", "random", "--probe-checkpoints"), "--probe-checkpoints probes a training world-model agent"),
        (("--sb3-algo", "sac"), "--sb3-algo is read only with --sb3-zip"),
        (("--ray-address", "auto"), "--ray-address auto names the cluster of --backend ray; add --backend ray"),
        (("--backend", "ray", "--ray-address", "nonsense"), "expected auto, local or HOST:PORT"),
        (("--backend", "ray", "--ray-address", "h:99999"), "expected auto, local or HOST:PORT"),
        (("--ray-address", " "), "--ray-address takes a value"),
        (("--backend", "ray", "--ray-address", "no-such-host.invalid:6379"), "host 'no-such-host.invalid' not found"),
        (("--agent", "nosuch", "--probe-checkpoints"), "unknown agent"),
    ],
)
def test_flag_combinations_are_refused_naming_the_flag(tmp_path: Path, extra: tuple[str, ...], message: str) -> None:
    args = cli.build_parser().parse_args([*SMALL, *extra, "--out", str(tmp_path / "runs")])
    with pytest.raises(ValueError, match=re.escape(message)):
        cli.make_specs(args)
    assert not (tmp_path / "runs").exists()


def test_a_ray_address_that_does_not_answer_is_refused_at_once(tmp_path: Path) -> None:
    """Ray retries an unreachable cluster for minutes, printing its logs; the port is tried first."""
    import socket

    with socket.socket() as free:  # a port just freed on this host: nothing listens there
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    args = cli.build_parser().parse_args(
        [*SMALL, "--backend", "ray", "--ray-address", f"127.0.0.1:{port}", "--out", str(tmp_path / "runs")]
    )
    with pytest.raises(ValueError, match=rf"--ray-address 127\.0\.0\.1:{port}: no Ray cluster answered within 5 s"):
        cli.make_specs(args)
    assert not (tmp_path / "runs").exists()


def test_no_ray_cluster_at_auto_leaves_no_empty_out_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Sweep 16's left-over: ``--ray-address auto`` with no cluster failed after --out was made."""
    pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    out = tmp_path / "runs" / "deeper"
    assert cli.main([*SMALL, "--backend", "ray", "--ray-address", "auto", "--out", str(out)]) != 0
    assert list(tmp_path.iterdir()) == []


def test_only_folders_holding_nothing_are_removed(tmp_path: Path) -> None:
    from leaderboard.harness.arguments import first_missing, remove_if_empty

    assert first_missing(tmp_path / "a" / "b") == tmp_path / "a" and first_missing(tmp_path) is None
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "run.txt").write_text("x")
    remove_if_empty(tmp_path / "a")
    assert (tmp_path / "a" / "b" / "run.txt").exists()  # a folder with a file in it is kept
    (tmp_path / "a" / "b" / "run.txt").unlink()
    remove_if_empty(tmp_path / "a")
    assert not (tmp_path / "a").exists()


def test_seeds_beyond_the_seed_range_are_refused(tmp_path: Path) -> None:
    result = noisy_eval(*SMALL, "--seeds", "4294967296,", "--out", str(tmp_path / "runs"))
    assert result.returncode == 2 and "--seeds must be integers in [0, 4294967295]" in result.stderr


def test_a_huge_seed_count_or_list_is_answered_at_once() -> None:
    """A count past MAX_SEED_COUNT is refused before its list is built (10**8 seeds took minutes
    of duplicate counting, 2**66 a C-size error); a long list is checked in linear time."""
    from leaderboard.cli_checks import MAX_SEED_COUNT
    from leaderboard.harness.arguments import parse_seeds

    for count in (MAX_SEED_COUNT + 1, 10**8, 2**66):
        with pytest.raises(argparse.ArgumentTypeError, match=f"at most {MAX_SEED_COUNT}"):
            parse_seeds(str(count))
    assert parse_seeds(str(MAX_SEED_COUNT)) == list(range(MAX_SEED_COUNT))
    many = ",".join(map(str, range(200_000)))
    assert len(parse_seeds(many)) == 200_000
    with pytest.raises(argparse.ArgumentTypeError, match=r"seed\(s\) 7 more than once"):
        parse_seeds(many + ",7")


def test_a_checkpoint_of_another_agent_is_refused_naming_it(tmp_path: Path) -> None:
    from dataclasses import replace

    from agents.ours import OursAgent

    agent = OursAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0"), replace(OursAgent.config_preset("debug")))
    agent.save(tmp_path / "saved")
    args = cli.build_parser().parse_args(
        [*SMALL, "--eval-only", "--checkpoint", str(tmp_path / "saved"), "--agent", "tia", "--out", str(tmp_path / "r")]
    )
    with pytest.raises(ValueError, match="is a saved 'ours' agent; pass --agent ours"):
        cli.make_specs(args)


def test_noise_axes_that_a_distracting_id_sets_are_refused(tmp_path: Path) -> None:
    env_id = "NoisyDMC/CartpoleSwingup-distracting-hard-v0"
    args = cli.build_parser().parse_args(
        [*SMALL, "--env", env_id, "--env-kwarg", "camera_noise=0", "--out", str(tmp_path / "runs")]
    )
    with pytest.raises(ValueError, match=re.escape(f"{env_id} sets camera_noise='hard'")):
        cli.make_specs(args)


@pytest.mark.parametrize(
    ("agent", "override", "message"),
    [
        ("ours", "pretrain_updates=1000000000", "pretrain_updates must be in [0, 1e+06]"),
        ("ours", "exploration_noise=1e300", "exploration_noise must be in [0, 100]"),
        ("dreamerv3", "actor_min_std=5", "actor_min_std (5.0) must not exceed actor_max_std (1.0)"),
        ("ours-separated", "adversarial_reward_iterations=0", "adversarial_reward_iterations must be >= 1"),
        ("tia", "distractor_reward_iterations=0", "distractor_reward_iterations must be >= 1"),
    ],
)
def test_values_that_mean_nothing_are_refused(tmp_path: Path, agent: str, override: str, message: str) -> None:
    args = cli.build_parser().parse_args([*SMALL, "--agent", agent, "--set", override, "--out", str(tmp_path)])
    with pytest.raises(ValueError, match=re.escape(message)):
        cli.make_specs(args)


POLICY = """import numpy as np


class Still:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


policy = Still()
"""


def test_an_eval_only_run_again_is_told_what_works_not_resume(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Evaluating into a folder that has the evaluation said "--resume continues it, --force
    restarts"; with --resume the same refusal came again (an --eval-only run is never continued)."""
    (tmp_path / "still_policy.py").write_text(POLICY)
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    args = ["--protocol", "smoke", "--eval-episodes", "1", "--eval-workers", "1", "--no-progress", "--seeds", "1",
            "--env", "NoisySynthetic/Dot-diverse-v0", "--eval-only", "--policy", "still_policy:policy",
            "--out", str(tmp_path / "runs")]  # fmt: skip
    assert noisy_eval(*args).returncode == 0
    for again in ([], ["--resume"]):
        result = noisy_eval(*args, *again)
        assert result.returncode == 1 and "refused" in result.stderr, result.stderr
        assert "--resume continues it" not in result.stderr
        assert "an --eval-only run is not continued, --force restarts" in result.stderr
    assert noisy_eval(*args, "--force").returncode == 0  # what the hint names works


def test_the_random_agents_own_checkpoint_evaluates(tmp_path: Path) -> None:
    """The random agent saves one JSON file; --eval-only --checkpoint refused it as 'not a saved agent'."""
    common = ["--protocol", "smoke", "--eval-episodes", "1", "--eval-workers", "1", "--no-progress", "--seeds", "1",
              "--env", "NoisySynthetic/Dot-diverse-v0", "--probe-episodes", "0"]  # fmt: skip
    assert noisy_eval(*common, "--agent", "random", "--out", str(tmp_path / "trained")).returncode == 0
    (saved,) = (tmp_path / "trained").rglob("checkpoints/step_*/agent")
    again = noisy_eval(*common, "--agent", "random", "--eval-only", "--checkpoint", str(saved), "--out", str(tmp_path))
    assert again.returncode == 0, again.stderr
    (row,) = [json.loads(line) for line in next(tmp_path.glob("*/random-eval-only/seed_0/evals.jsonl")).open()]
    assert row["env_step"] == 1000
    other = noisy_eval(*common, "--agent", "ours", "--eval-only", "--checkpoint", str(saved), "--out", str(tmp_path))
    assert other.returncode == 2 and "pass --agent random" in other.stderr


def test_an_address_ray_cannot_use_is_named_by_our_flag() -> None:
    """Sweep 16: ``anyscale://x`` ended in Ray's own text, naming no flag of ours."""
    pytest.importorskip("ray")
    from leaderboard.harness import workers

    with pytest.raises(ValueError, match=r"^--ray-address anyscale://x: .*leave --ray-address out"):
        workers._run_ray([], 1, "anyscale://x")
