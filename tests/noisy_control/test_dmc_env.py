"""NoisyDMC envs, tests generated from the ID table with tiny rollouts."""

from __future__ import annotations

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from support.commands import TESTS
from support.rollouts import rollout_digest

import noisy_control
from noisy_control import registry

# The paper's IDs at default visuals here; every registered ID (fast visuals) in test_every_task.py.
PAPER_IDS = noisy_control.list_ids(tag="paper")


@pytest.mark.parametrize("env_id", PAPER_IDS)
def test_check_env_and_observation_in_space(env_id: str) -> None:
    env = gym.make(env_id, episode_length=8)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and obs.shape == (64, 64, 3)
    assert info["state"].ndim == 1 and np.all(np.isfinite(info["state"]))
    env.close()


@pytest.mark.parametrize("env_id", ["NoisyDMC/CheetahRun-diverse-v0", "NoisyDMC/ReacherEasy-uniform-v0"])
def test_same_seed_same_bytes(env_id: str) -> None:
    first, second = gym.make(env_id), gym.make(env_id)
    assert rollout_digest(first, 7)[0] == rollout_digest(second, 7)[0]
    assert rollout_digest(first, 7)[0] != rollout_digest(first, 8)[0]


def test_same_bytes_in_another_process() -> None:
    env_id = "NoisyDMC/FingerSpin-diverse-v0"
    code = (
        f"import gymnasium as gym, sys; sys.path.insert(0, {str(TESTS)!r})\n"
        "from support.rollouts import rollout_digest\n"
        f"print(rollout_digest(gym.make({env_id!r}), 3)[0])\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == rollout_digest(gym.make(env_id), 3)[0]


def test_background_never_changes_the_physics() -> None:
    states = [rollout_digest(gym.make(f"NoisyDMC/WalkerRun-{v}-v0"), 11, steps=6)[1] for v in registry.VARIANTS]
    for other in states[1:]:
        np.testing.assert_array_equal(np.stack(states[0]), np.stack(other))


def test_episode_is_500_decisions_ended_by_truncation() -> None:
    env = gym.make("NoisyDMC/CartpoleSwingup-noiseless-v0", render_quality="fast")
    env.reset(seed=0)
    decisions, done = 0, False
    while not done:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        decisions += 1
        assert not terminated and 0.0 <= reward <= 2.0  # two control steps of reward in [0, 1]
        done = truncated
    assert decisions == 500 and info["env_steps"] == 1000
    with pytest.raises(gym.error.ResetNeeded, match="ended"):
        env.unwrapped.step(env.action_space.sample())


def test_actions_map_onto_the_action_spec() -> None:
    env = gym.make("NoisyDMC/CheetahRun-noiseless-v0").unwrapped
    env.reset(seed=0)
    spec = env.dm_env.action_spec()
    env.step(np.ones(env.action_space.shape, np.float32))
    np.testing.assert_allclose(env.physics.data.ctrl, spec.maximum)
    env.step(-np.ones(env.action_space.shape, np.float32))
    np.testing.assert_allclose(env.physics.data.ctrl, spec.minimum)


def test_uniform_repeats_one_video_diverse_draws_new_ones() -> None:
    uniform = gym.make("NoisyDMC/CheetahRun-uniform-v0", episode_length=2)
    diverse = gym.make("NoisyDMC/CheetahRun-diverse-v0", episode_length=2)
    assert {uniform.reset(seed=s)[1]["video_index"] for s in range(4)} == {0}
    assert len({diverse.reset(seed=s)[1]["video_index"] for s in range(4)}) == 4


def test_test_split_never_shows_training_videos() -> None:
    train = gym.make("NoisyDMC/CheetahRun-diverse-v0").unwrapped
    test = gym.make("NoisyDMC/CheetahRun-uniform-v0", split="test").unwrapped
    train_first = {train.background.pool.clip(i)[0].tobytes() for i in range(5)}
    seen, indices = set(), set()
    for seed in range(4):
        test.reset(seed=seed)
        indices.add(test.background.clip_index)
        seen.add(test.background.pool.clip(test.background.clip_index)[0].tobytes())
    assert len(indices) >= 3 and len(seen) == len(indices) and not seen & train_first


def test_render_returns_last_observation_without_randomness() -> None:
    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    state = env.unwrapped.np_random.bit_generator.state
    np.testing.assert_array_equal(env.render(), obs)
    assert env.unwrapped.np_random.bit_generator.state == state


def test_pickle_and_async_vector_env() -> None:
    env = gym.make("NoisyDMC/CheetahRun-diverse-v0").unwrapped
    clone = pickle.loads(pickle.dumps(env))
    assert clone.noise_setup() == env.noise_setup()
    vec = gym.make_vec(
        "NoisyDMC/CheetahRun-diverse-v0", num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}
    )
    obs, _ = vec.reset(seed=[0, 1])
    assert obs.shape == (2, 64, 64, 3) and not np.array_equal(obs[0], obs[1])
    obs, *_ = vec.step(vec.action_space.sample())
    assert obs.shape == (2, 64, 64, 3)
    vec.close()


def test_fork_after_rendering_fails_clearly_instead_of_hanging() -> None:
    code = (
        "import gymnasium as gym\n"
        "gym.make('NoisyDMC/CheetahRun-noiseless-v0').reset(seed=0)\n"
        "vec = gym.make_vec('NoisyDMC/CheetahRun-noiseless-v0', num_envs=1, vectorization_mode='async',\n"
        "                   vector_kwargs={'context': 'fork'})\n"
        "vec.reset(seed=0)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode != 0 and "context': 'spawn'" in result.stderr


def test_stable_baselines3_subproc_vec_env() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vec = make_vec_env("NoisyDMC/ReacherEasy-diverse-v0", n_envs=2, vec_env_cls=SubprocVecEnv, seed=0)
    obs = vec.reset()
    assert obs.shape == (2, 64, 64, 3)
    vec.step(np.zeros((2, *vec.action_space.shape), np.float32))
    vec.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"domain": "cheetah", "task": "runn"}, "cheetah/run"),
        ({"domain": "cheetah", "task": "run", "variant": "divers"}, "diverse"),
        ({"domain": "cheetah", "task": "run", "split": "val"}, "train"),
        ({"domain": "cheetah", "task": "run", "size": 0}, "size must be an integer"),
        ({"domain": "cheetah", "task": "run", "action_repeat": 0}, r"in \[1, 1000\]"),
        ({"domain": "cheetah", "task": "run", "render_quality": "ultra"}, "fast"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, message: str) -> None:
    from noisy_control.dmc.env import NoisyDMCEnv

    with pytest.raises(ValueError, match=message):
        NoisyDMCEnv(**kwargs)


def test_bad_actions_and_step_before_reset() -> None:
    env = gym.make("NoisyDMC/CheetahRun-noiseless-v0").unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(6, np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(6, np.nan, np.float32))


def test_info_noise_is_the_background_frame_shown() -> None:
    import cv2

    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", render_quality="fast", procedural_videos=3).unwrapped
    _, info = env.reset(seed=0)
    for _ in range(3):
        expected = cv2.resize(env.background.current_frame(), (8, 8), interpolation=cv2.INTER_AREA) / 255.0
        np.testing.assert_allclose(info["noise"], expected.reshape(-1), atol=1e-6)
        _, _, _, _, info = env.step(np.zeros(6, np.float32))
    assert info["noise"].shape == (64,) and info["noise"].dtype == np.float32
    assert gym.make("NoisyDMC/CheetahRun-noiseless-v0").reset(seed=0)[1]["noise"].shape == (0,)


@pytest.mark.parametrize("variant", ["noiseless", "uniform", "diverse"])
def test_layers_are_the_ground_truth_the_observation_is_composed_of(variant: str) -> None:
    """``layers=True``: the observation is exactly where(background_mask, video_frame, render),
    bit for bit, and equals the observation of the same env without layers."""
    env_id = f"NoisyDMC/CheetahRun-{variant}-v0"
    kwargs = {"render_quality": "fast", **({"procedural_videos": 2} if variant != "noiseless" else {})}
    with_layers = gym.make(env_id, layers=True, **kwargs)
    plain = gym.make(env_id, **kwargs)
    assert "layers" not in plain.spec.kwargs and "layers" not in plain.unwrapped.noise_setup()
    assert with_layers.spec.kwargs["layers"] is True
    obs, info = with_layers.reset(seed=5)
    plain_obs, plain_info = plain.reset(seed=5)
    assert "layers" not in plain_info
    rng = np.random.default_rng(0)
    for step in range(4):
        layers = info["layers"]
        mask, render = layers["background_mask"], layers["render"]
        assert mask.shape == obs.shape[:2] and mask.dtype == bool and render.shape == obs.shape
        if variant == "noiseless":
            assert "video_frame" not in layers
            np.testing.assert_array_equal(obs, render)
        else:
            frame = layers["video_frame"]
            assert frame.shape == obs.shape[:2] and frame.dtype == np.uint8
            np.testing.assert_array_equal(obs, np.where(mask[..., None], frame[..., None], render))
            assert mask.any() and (~mask).any()  # both the video and the agent are in the frame
        np.testing.assert_array_equal(obs, plain_obs)
        np.testing.assert_array_equal(info["state"], plain_info["state"])
        if step == 3:
            break
        action = rng.uniform(-1, 1, with_layers.action_space.shape).astype(np.float32)
        obs, *_, info = with_layers.step(action)
        plain_obs, *_, plain_info = plain.step(action)
    copy = pickle.loads(pickle.dumps(with_layers.unwrapped))
    assert "layers" in copy.reset(seed=1)[1]
    with pytest.raises(ValueError, match="layers must be True or False"):
        gym.make(env_id, layers=1)
