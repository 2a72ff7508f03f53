"""Every registered NoisyDMC task is what its name says, generated from the registry table.

On MuJoCo's segmentation render (4x supersampled; a pixel is judged only where all 16 samples
agree, so anti-aliased edges count for no side): the agent is in view of the task's default
camera, at least 99 % of background pixels (sky, floor, terrain, backdrop: see
``noisy_control.dmc.physics``) show the video in the noisy variants, under 1 % of the agent's
pixels are touched, and so are under 1 % of the static structure's (arena walls, rails) where it
spans enough pixels to judge. Every ID (the ``distracting-*`` levels too) also passes Gymnasium's
env checker, same-seed determinism and pickling.
"""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import noisy_control
from noisy_control import registry
from noisy_control.dmc import physics as dmc_physics
from noisy_control.dmc.distractors import blue_screen_mask
from noisy_control.dmc.rendering import KeptCamera, configure_quality

SUPERSAMPLE = 4
SIZE = 64
DMC_ENTRIES = registry.entries("dmc")

# Share of the image the agent covers (pixels at least half agent), averaged over the sampled
# frames, below which a task's default camera does not show its agent. The point mass is a 2 cm
# ball in a 60 cm arena: a few pixels at 64x64 from the upstream camera, which we keep.
AGENT_FLOOR = 0.005
AGENT_FLOOR_OF = {"point_mass": 0.0005}
STRUCTURE_MIN_PIXELS = 200  # thinner static parts (sub-pixel rails at 64 px) are not judged


def _classes(camera: KeptCamera, model) -> np.ndarray:
    """(SIZE, SIZE, 3) shares of background, structure and agent samples per pixel."""
    segmentation = camera.segmentation_with_types()
    classes = dmc_physics.pixel_classes(model, segmentation[..., 0], segmentation[..., 1])
    blocks = np.stack([classes == c for c in (dmc_physics.BACKGROUND, dmc_physics.STRUCTURE, dmc_physics.AGENT)], -1)
    return blocks.reshape(SIZE, SUPERSAMPLE, SIZE, SUPERSAMPLE, 3).mean(axis=(1, 3))


@pytest.mark.parametrize("quality", ["fast", "default"])
@pytest.mark.parametrize("entry", DMC_ENTRIES, ids=lambda e: e.name)
def test_background_is_replaced_and_agent_spared_on_the_default_camera(entry, quality: str) -> None:
    domain, task, camera_id = entry.kwargs["domain"], entry.kwargs["task"], entry.kwargs["camera_id"]
    env = dmc_physics.load_task(domain, task, seed=0)
    configure_quality(env.physics, quality)
    dmc_physics.patch_agent_colours(env.physics.model)
    camera = KeptCamera(env.physics, SIZE, SIZE, camera_id=camera_id)
    segmenter = KeptCamera(env.physics, SIZE * SUPERSAMPLE, SIZE * SUPERSAMPLE, camera_id=camera_id)
    low, high = dmc_physics.action_bounds(env.action_spec())
    rng = np.random.default_rng(0)
    env.reset()
    counts, coverage, frames = np.zeros(6), 0.0, 0
    for step in range(24):
        env.step(rng.uniform(low, high))
        if step % 6:
            continue
        mask = blue_screen_mask(camera.render())
        shares = _classes(segmenter, env.physics.model)
        background, structure, agent = (shares[..., k] == 1.0 for k in range(3))
        counts += [background.sum(), (mask & background).sum(), agent.sum(), (mask & agent).sum(),
                   structure.sum(), (mask & structure).sum()]  # fmt: skip
        coverage += (shares[..., 2] >= 0.5).mean()
        frames += 1
    camera.close()
    segmenter.close()
    floor = AGENT_FLOOR_OF.get(domain, AGENT_FLOOR)
    assert coverage / frames >= floor, f"the agent covers {coverage / frames:.2%} of camera {camera_id}'s image"
    assert counts[1] / counts[0] >= 0.99, f"only {counts[1] / counts[0]:.2%} of the background replaced"
    assert counts[3] / max(counts[2], 1) < 0.01, f"{counts[3] / counts[2]:.2%} of agent pixels replaced"
    if counts[4] >= STRUCTURE_MIN_PIXELS:
        assert counts[5] / counts[4] < 0.01, f"{counts[5] / counts[4]:.2%} of structure pixels replaced"


ONE_VARIANT_EACH = [entry.env_id(registry.VARIANTS[i % 3]) for i, entry in enumerate(DMC_ENTRIES)]
DISTRACTING_IDS = [i for v in registry.DISTRACTING_VARIANTS for i in registry.list_ids(tag="dmc", variant=v)]


@pytest.mark.parametrize("env_id", ONE_VARIANT_EACH + DISTRACTING_IDS)
def test_every_id_passes_the_env_checker_determinism_and_pickling(env_id: str) -> None:
    make = {"render_quality": "fast", "episode_length": 40}
    if not env_id.endswith("-noiseless-v0"):  # a noiseless ID shows no video and refuses video keywords
        make["procedural_videos"] = 2
    env = gym.make(env_id, **make)
    check_env(env.unwrapped, skip_render_check=True)
    first = _rollout(env, seed=3)
    again = _rollout(gym.make(env_id, **make), seed=3)
    copied = _rollout(pickle.loads(pickle.dumps(env.unwrapped)), seed=3)
    for other in (again, copied):
        assert all(np.array_equal(a, b) for a, b in zip(first, other, strict=True))


def _rollout(env: gym.Env, seed: int, steps: int = 6) -> list[np.ndarray]:
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs, info["state"]]
    for _ in range(steps):
        obs, reward, *_, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        assert np.isfinite(reward) and abs(reward) < 1e3, reward
        out += [obs, info["state"], np.array(reward)]
    return out


def test_default_cameras_are_recorded_in_the_spec_and_can_be_overridden() -> None:
    assert gym.make("NoisyDMC/QuadrupedWalk-noiseless-v0").spec.kwargs["camera_id"] == 2
    assert gym.make("NoisyDMC/DogFetch-noiseless-v0").spec.kwargs["camera_id"] == 2
    assert gym.make("NoisyDMC/CheetahRun-noiseless-v0").spec.kwargs["camera_id"] == 0
    env = gym.make("NoisyDMC/QuadrupedWalk-noiseless-v0", camera_id=0)
    assert env.spec.kwargs["camera_id"] == 0 and env.unwrapped.noise_setup()["camera_id"] == 0


def test_unbounded_actuators_get_the_documented_finite_range() -> None:
    env = gym.make("NoisyDMC/LqrLqr21-noiseless-v0").unwrapped
    env.reset(seed=0)
    env.step(np.full(env.action_space.shape, 0.5, np.float32))
    np.testing.assert_allclose(env.physics.data.ctrl, 0.5 * dmc_physics.UNBOUNDED_ACTION_LIMIT)
    assert noisy_control.list_ids(tag="lqr")  # still registered, with the finite range


def test_unpatched_colours_fail_the_mask_on_reacher() -> None:
    """Guard that the check can fail: without the colour patch, reacher's blue walls vanish."""
    env = dmc_physics.load_task("reacher", "easy")
    camera = KeptCamera(env.physics, SIZE, SIZE)
    segmenter = KeptCamera(env.physics, SIZE * SUPERSAMPLE, SIZE * SUPERSAMPLE)
    env.reset()
    structure = _classes(segmenter, env.physics.model)[..., 1] == 1.0
    mask = blue_screen_mask(camera.render())
    assert (mask & structure).sum() / structure.sum() > 0.05
