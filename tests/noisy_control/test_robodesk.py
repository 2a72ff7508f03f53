"""NoisyRoboDesk: API conformance, seeding, splits, solvability, distractors, bad input.

Envs are expensive to build (robosuite model + GL context, about 1.5 s), so most tests share one
env per variant at ``render_quality="fast"`` with short episodes.
"""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("robosuite")

from gymnasium.utils.env_checker import check_env

from noisy_control.robodesk.env import NoisyRoboDeskEnv
from noisy_control.robodesk.task import scripted_press

pytestmark = pytest.mark.robodesk

VARIANTS = ("noiseless", "uniform", "diverse")
STILL = np.array([0.0, 0.0, 0.0, -1.0], dtype=np.float32)  # hold the hand, gripper fully open


@pytest.fixture(scope="module")
def envs():
    made = {v: NoisyRoboDeskEnv(variant=v, episode_length=120, render_quality="fast") for v in VARIANTS}
    yield made
    for env in made.values():
        env.close()


def rollout(env: NoisyRoboDeskEnv, seed: int, steps: int, policy=None):
    """Observations (steps + 1), rewards and infos of one seeded rollout."""
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames, rewards, infos = [obs], [], [info]
    for _ in range(steps):
        action = policy(env) if policy else rng.uniform(-1, 1, 4).astype(np.float32)
        obs, reward, terminated, _, info = env.step(action)
        frames.append(obs)
        rewards.append(reward)
        infos.append(info)
        assert not terminated
    return np.stack(frames), np.array(rewards), infos


@pytest.mark.filterwarnings("ignore:.*alternative render modes")  # made directly, so no spec
@pytest.mark.parametrize("variant", VARIANTS)
def test_check_env(envs, variant):
    env = envs[variant]
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=0)
    assert obs.shape == (96, 96, 3) and obs.dtype == np.uint8
    assert env.action_space.shape == (4,)
    assert set(info) >= {"state", "arm_qpos", "gripper_qpos", "button_depth", "tv_green"}
    assert info["state"].shape == (14,) and info["arm_qpos"].shape == (7,)


def test_check_env_default_quality_via_make():
    env = gym.make("NoisyRoboDesk/TVGreen-diverse-v0", episode_length=20)
    try:
        check_env(env.unwrapped)
        assert env.spec.kwargs["size"] == 96 and env.spec.kwargs["variant"] == "diverse"
        setup = env.unwrapped.noise_setup()
        assert setup["tv_video"] and setup["flicker"] == 1.0 and setup["videos"]["split"] == "train"
        env.reset(seed=1)
        for _ in range(9):
            _, _, _, truncated, info = env.step(env.action_space.sample())
            assert not truncated
        _, _, _, truncated, info = env.step(env.action_space.sample())
        assert truncated and info["env_steps"] == 20  # 20 sub-steps = 10 decisions at action repeat 2
    finally:
        env.close()


def test_same_seed_same_bytes(envs):
    env = envs["diverse"]
    frames_a, rewards_a, infos_a = rollout(env, seed=7, steps=12)
    frames_b, rewards_b, infos_b = rollout(env, seed=7, steps=12)
    assert frames_a.tobytes() == frames_b.tobytes()
    assert np.array_equal(rewards_a, rewards_b)
    assert all(np.array_equal(a["state"], b["state"]) for a, b in zip(infos_a, infos_b, strict=True))
    frames_c, _, _ = rollout(env, seed=8, steps=12)
    assert frames_a.tobytes() != frames_c.tobytes()


def test_reset_without_seed_continues_the_seeded_sequence(envs):
    env = envs["diverse"]
    env.reset(seed=3)
    second_a = env.reset()[0]
    env.reset(seed=3)
    second_b = env.reset()[0]
    assert np.array_equal(second_a, second_b)


def test_distractors_never_change_the_arm(envs):
    actions_seed = 11
    _, _, quiet = rollout(envs["noiseless"], seed=actions_seed, steps=15)
    noisy_frames, _, noisy = rollout(envs["diverse"], seed=actions_seed, steps=15)
    for a, b in zip(quiet, noisy, strict=True):
        assert np.array_equal(a["arm_qpos"], b["arm_qpos"])
        assert a["button_depth"] == b["button_depth"]
    assert noisy_frames.std() > 0


def test_splits_and_video_choice():
    short = {"episode_length": 10, "render_quality": "fast"}
    diverse_test = NoisyRoboDeskEnv(variant="diverse", split="test", **short)
    uniform_train = NoisyRoboDeskEnv(variant="uniform", split="train", **short)
    uniform_test = NoisyRoboDeskEnv(variant="uniform", split="test", **short)
    try:
        assert uniform_test.screen.pool.split == "test" and uniform_test.screen.fixed_clip is None
        assert diverse_test.screen.pool.split == "test" and uniform_train.screen.pool.split == "train"
        test_videos = {diverse_test.reset(seed=s)[1]["video_index"] for s in range(4)}
        assert len(test_videos) > 1  # a new unseen clip each episode
        uniform_videos = {uniform_train.reset(seed=s)[1]["video_index"] for s in range(4)}
        assert uniform_videos == {0}  # one training video for every training episode
        # the same clip index shows different pictures in the two pools
        train_clip, test_clip = uniform_train.screen.pool.clip(0), diverse_test.screen.pool.clip(0)
        assert not np.array_equal(train_clip, test_clip)
    finally:
        for env in (diverse_test, uniform_train, uniform_test):
            env.close()


def test_diverse_draws_a_new_video_each_episode(envs):
    env = envs["diverse"]
    env.reset(seed=5)
    videos = {env.reset()[1]["video_index"] for _ in range(4)}
    assert len(videos) > 1


@pytest.mark.parametrize("variant", ["noiseless", "diverse"])
def test_scripted_press_turns_the_tv_green(envs, variant):
    env = envs[variant]
    frames, rewards, infos = rollout(env, seed=2, steps=45, policy=lambda e: scripted_press(e.world))
    green = np.array([info["tv_green"] for info in infos])
    assert infos[-1]["button_pressed"] and infos[-1]["button_depth"] > 0.006
    assert green[-5:].mean() > green[0] + 0.3  # G rises clearly
    assert green[-5:].mean() > 0.9
    assert rewards[-5:].mean() > rewards[:3].mean() + 0.5  # and so does the reward (max 2 per decision)
    # the screen's pixels really are greener (G is read from the screen image, not invented)
    assert abs(env.screen_image()[..., 1].mean() / 255.0 - infos[-1]["tv_green"]) < 0.01
    if variant == "noiseless":  # the image is the right way up: the TV that turned green is in the top half
        first, last = frames[0].astype(int), frames[-1].astype(int)
        greener = (last[..., 1] - last[..., 0] > 100) & (first[..., 1] - first[..., 0] < 30)
        rows = np.nonzero(greener)[0]
        assert rows.size > 100 and rows.mean() < 40, (rows.size, rows.mean())


def test_still_arm_noiseless_constant_diverse_changing(envs):
    quiet, _, _ = rollout(envs["noiseless"], seed=4, steps=20, policy=lambda e: STILL)
    changed = (np.abs(np.diff(quiet[5:].astype(np.int16), axis=0)).sum(-1) > 0).mean(axis=(1, 2))
    # robosuite's OSC lets a held hand creep by ~1e-5 rad a step: at most a few edge pixels flip
    assert changed.max() < 0.002, changed
    noisy, _, _ = rollout(envs["diverse"], seed=4, steps=20, policy=lambda e: STILL)
    changed = (np.abs(np.diff(noisy.astype(np.int16), axis=0)).sum(-1) > 0).mean(axis=(1, 2))
    assert changed.min() > 0.2, changed  # flicker, jitter and video change most pixels every decision


def test_noiseless_uploads_screen_only_when_it_changes(envs):
    env = envs["noiseless"]
    renderer = env._renderer
    calls = []
    original = renderer.upload_screen
    renderer.upload_screen = lambda image: (calls.append(1), original(image))
    try:
        rollout(env, seed=6, steps=8, policy=lambda e: STILL)
        assert len(calls) <= 1  # at most once after the reset (the texture was from another episode)
        before = len(calls)
        rollout(env, seed=6, steps=40, policy=lambda e: scripted_press(e.world))
        assert len(calls) > before  # pressing changes the hue
    finally:
        del renderer.upload_screen


def test_ablation_keywords():
    env = NoisyRoboDeskEnv(
        variant="diverse",
        flicker=False,
        camera_jitter=0.0,
        light_swing=0,
        button_noise=0,
        episode_length=20,
        render_quality="fast",
    )
    try:
        assert env.noise.tv_video and env.noise.flicker == 0 and env.noise.camera_jitter == 0
        env.reset(seed=0)
        assert np.allclose(env.lights.diffuse, 0.5)
        env.step(STILL)
        assert np.allclose(env.lights.diffuse, 0.5) and env.button_noise.value == 0.0
    finally:
        env.close()


def test_render_draws_nothing(envs):
    env = envs["diverse"]
    env.render_mode = "rgb_array"
    try:
        env.reset(seed=9)
        first = env.step(STILL)[0]
        env.render()
        env.render()
        env.reset(seed=9)
        assert np.array_equal(env.step(STILL)[0], first)
        assert np.array_equal(env.render(), first)
    finally:
        env.render_mode = None


def test_pickle_rebuilds(envs):
    clone = pickle.loads(pickle.dumps(envs["uniform"]))
    try:
        assert clone.variant == "uniform" and clone.episode_length == 120
        assert np.array_equal(clone.reset(seed=1)[0], envs["uniform"].reset(seed=1)[0])
    finally:
        clone.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"variant": "noisy"}, "variant"),
        ({"split": "validation"}, "split"),
        ({"size": 0}, "size"),
        ({"size": 96.5}, "size"),
        ({"size": 4096}, "size"),
        ({"action_repeat": 0}, "action_repeat"),
        ({"episode_length": -1}, "episode_length"),
        ({"render_quality": "ultra"}, "render_quality"),
        ({"camera_jitter": -1.0}, "camera_jitter"),
        ({"flicker": float("nan")}, "flicker"),
        ({"tv_video": "yes"}, "tv_video"),
        ({"variant": "uniform", "uniform_video": -2}, "uniform_video"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NoisyRoboDeskEnv(**kwargs)


def test_bad_actions_and_order(envs):
    env = NoisyRoboDeskEnv(variant="noiseless", episode_length=2, render_quality="fast")
    try:
        with pytest.raises(gym.error.ResetNeeded):
            env.step(STILL)
        env.reset(seed=0)
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(7, dtype=np.float32))
        with pytest.raises(ValueError, match="NaN"):
            env.step(np.array([0, np.nan, 0, 0], dtype=np.float32))
        _, _, _, truncated, _ = env.step(STILL)
        assert truncated
        with pytest.raises(gym.error.ResetNeeded):
            env.step(STILL)
    finally:
        env.close()


@pytest.mark.slow
def test_full_episode_is_500_decisions():
    env = gym.make("NoisyRoboDesk/TVGreen-diverse-v0", render_quality="fast")
    try:
        env.reset(seed=0)
        decisions, total, truncated = 0, 0.0, False
        while not truncated:
            _, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert not terminated and 0.0 <= reward <= 2.0
            decisions, total = decisions + 1, total + reward
        assert decisions == 500 and info["env_steps"] == 1000
        assert 0.0 < total < 1000.0
    finally:
        env.close()


def test_info_noise_exposes_every_distractor(envs):
    _, _, infos = rollout(envs["diverse"], seed=3, steps=4, policy=lambda e: STILL)
    noise = np.stack([info["noise"] for info in infos])
    assert noise.shape == (5, 51) and np.all(np.isfinite(noise))
    assert (np.abs(np.diff(noise, axis=0)) > 0).any(axis=0)[32:].sum() >= 15  # lights, camera, button move
    _, _, quiet = rollout(envs["noiseless"], seed=3, steps=1, policy=lambda e: STILL)
    assert quiet[-1]["noise"].shape == (0,)
