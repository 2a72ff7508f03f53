"""The synthetic noisy dot env: API, determinism, variants, splits."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from noisy_control.synthetic import NoisyDotEnv

IDS = [f"NoisySynthetic/Dot-{v}-v0" for v in ("noiseless", "uniform", "diverse")]


def rollout(env: gym.Env, seed: int, steps: int = 30) -> tuple[list[np.ndarray], list[dict]]:
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=seed)
    frames, infos = [obs], [info]
    for _ in range(steps):
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        frames.append(obs)
        infos.append(info)
    return frames, infos


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_and_spaces(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=0)
    assert obs.shape == (32, 32, 3) and obs.dtype == np.uint8
    assert info["state"].shape == (4,)
    assert info["noise"].shape == ((0,) if "noiseless" in env_id else (8,))
    assert env.unwrapped.action_repeat == 2


@pytest.mark.parametrize("env_id", IDS)
def test_deterministic_under_seed(env_id: str) -> None:
    a, ia = rollout(gym.make(env_id), seed=3)
    b, ib = rollout(gym.make(env_id), seed=3)
    c, _ = rollout(gym.make(env_id), seed=4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert all(np.array_equal(x["noise"], y["noise"]) for x, y in zip(ia, ib, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))


def test_variants_noise_streams() -> None:
    def first_noise(variant: str, split: str, seed: int) -> np.ndarray:
        return NoisyDotEnv(variant, split).reset(seed=seed)[1]["noise"]

    # uniform: the same distractors whatever the episode seed; diverse: new ones each episode
    assert np.array_equal(first_noise("uniform", "train", 0), first_noise("uniform", "train", 1))
    assert not np.array_equal(first_noise("diverse", "train", 0), first_noise("diverse", "train", 1))
    # the test split draws from another seed set
    assert not np.array_equal(first_noise("uniform", "train", 0), first_noise("uniform", "test", 0))
    assert not np.array_equal(first_noise("diverse", "train", 0), first_noise("diverse", "test", 0))
    env = NoisyDotEnv("diverse")
    env.reset(seed=0)
    seen = {tuple(env.reset()[1]["noise"]) for _ in range(5)}
    assert len(seen) == 5  # successive resets without a seed keep drawing new configurations


def test_noise_entries_are_ordered_by_disc_size() -> None:
    """Entry i of info["noise"] is the i-th largest disc: a label a model can read off the pixels."""
    env = NoisyDotEnv("diverse", num_distractors=4)
    for seed in range(20):
        _, info = env.reset(seed=seed)
        assert np.allclose(info["noise"].reshape(-1, 2), env._noise_pos)
        assert np.all(np.diff(env._noise_radius) <= 0), env._noise_radius


def test_reward_from_state_only_and_truncation() -> None:
    env = NoisyDotEnv("diverse", episode_length=20)
    _, info = env.reset(seed=0)
    # Drive the dot onto the target: reward approaches its maximum (2 per decision at repeat 2).
    rewards, truncated, steps = [], False, 0
    while not truncated:
        state = info["state"]
        direction = np.clip((state[2:] - state[:2]) / env.dot_speed / 2, -1, 1).astype(np.float32)
        _, reward, terminated, truncated, info = env.step(direction)
        assert not terminated
        rewards.append(reward)
        steps += 1
    assert steps == 10
    dist = np.linalg.norm(info["state"][:2] - info["state"][2:])
    assert rewards[-1] == pytest.approx(2 * max(0.0, 1 - dist), abs=0.05)
    # Same state, different noise -> same reward.
    a, b = NoisyDotEnv("diverse"), NoisyDotEnv("noiseless")
    a.reset(seed=5)
    b.reset(seed=5)
    action = np.array([0.3, -0.2], np.float32)
    assert a.step(action)[1] == b.step(action)[1]


def test_bad_input_raises() -> None:
    with pytest.raises(ValueError, match="variant"):
        NoisyDotEnv("cloudy")
    with pytest.raises(ValueError, match="split"):
        NoisyDotEnv(split="val")
    env = NoisyDotEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))


def test_render_draws_no_random_numbers() -> None:
    env = NoisyDotEnv()
    obs, _ = env.reset(seed=0)
    states = [rng.bit_generator.state for rng in env._rngs.values()]
    assert np.array_equal(env.render(), obs)
    assert [rng.bit_generator.state for rng in env._rngs.values()] == states


def test_distractor_count_is_the_one_drawn_and_recorded() -> None:
    """A count the noiseless variant would not draw is refused, never recorded; the variants'
    default is resolved in ``noise_setup`` (what the tables and result files read)."""
    with pytest.raises(ValueError, match=r"noiseless variant draws no distractors, got num_distractors=8"):
        gym.make("NoisySynthetic/Dot-noiseless-v0", num_distractors=8)
    noiseless = gym.make("NoisySynthetic/Dot-noiseless-v0", num_distractors=0).unwrapped
    assert noiseless.num_distractors == 0 and noiseless.noise_setup()["num_distractors"] == 0
    assert gym.make("NoisySynthetic/Dot-noiseless-v0").unwrapped.noise_setup()["num_distractors"] == 0
    diverse = gym.make("NoisySynthetic/Dot-diverse-v0").unwrapped
    _, info = diverse.reset(seed=0)
    assert diverse.noise_setup()["num_distractors"] == 4 and info["noise"].shape == (8,)
    assert gym.make("NoisySynthetic/Dot-uniform-v0", num_distractors=2).unwrapped.noise_setup()["num_distractors"] == 2
