"""Existing IDs show exactly what they showed before the noise axes were added: the hashes of a few
seeded frames, recorded on f1ee30e (the commit before), must not change.

Rendering depends on the GL implementation, so the hashes hold for the renderer they were made
on: a frame that our code does not touch (dm_control's own render of cheetah at its initial
state) fingerprints the renderer, and elsewhere the test is skipped with that reason.
"""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np
import pytest

RENDERER = "4d54f009b6c3365f0ec3ae5f002e28e2"  # Mesa llvmpipe (EGL), mujoco 3.8.1
PINNED = {
    ("NoisyDMC/CheetahRun-diverse-v0", ()): "96e57b8af3477ae6781de8d62ec51f85",
    ("NoisyDMC/WalkerRun-uniform-v0", (("render_quality", "fast"),)): "c03bb263e02f16f5355153383a4a1fb9",
    ("NoisyDMC/CartpoleSwingup-noiseless-v0", (("render_quality", "fast"),)): "9607b9f1869d74581fee9926454b2232",
    ("NoisyDMC/ReacherEasy-diverse-v0", (("render_quality", "fast"), ("split", "test"))): (
        "1251d200329e0df52bd66490414eb9bd"
    ),
}


def _renderer() -> str:
    from dm_control import suite

    env = suite.load("cheetah", "run", task_kwargs={"random": 0})
    env.reset()
    return hashlib.sha256(env.physics.render(64, 64, camera_id=0).tobytes()).hexdigest()[:32]


@pytest.mark.parametrize(("env_id", "kwargs"), list(PINNED), ids=[key[0] for key in PINNED])
def test_existing_ids_render_the_frames_they_rendered_before(env_id: str, kwargs: tuple) -> None:
    if _renderer() != RENDERER:
        pytest.skip("another GL renderer than the one the hashes were recorded on")
    env = gym.make(env_id, **dict(kwargs))
    obs, _ = env.reset(seed=7)
    digest = hashlib.sha256(obs.tobytes())
    rng = np.random.default_rng(7)
    for _ in range(3):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        digest.update(obs.tobytes())
    assert digest.hexdigest()[:32] == PINNED[(env_id, kwargs)]
