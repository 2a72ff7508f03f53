"""The blue-screen mask against MuJoCo's segmentation render on the paper's six tasks."""

from __future__ import annotations

import numpy as np
import pytest

from noisy_control.dmc import physics as dmc_physics
from noisy_control.dmc.distractors import blue_screen_mask
from noisy_control.dmc.rendering import KeptCamera, configure_quality
from noisy_control.registry import PAPER_DMC_TASKS

SUPERSAMPLE = 4  # segmentation is rendered 4x larger: a pixel is "pure" if all 16 samples agree


def _pure_masks(segmentation: np.ndarray, background_ids: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(pure background, pure agent) at ``size``; anti-aliased edge pixels belong to neither."""
    background = (segmentation == dmc_physics.SKY_OBJECT_ID) | np.isin(segmentation, background_ids)
    blocks = background.reshape(size, SUPERSAMPLE, size, SUPERSAMPLE).mean(axis=(1, 3))
    return blocks == 1.0, blocks == 0.0


@pytest.mark.parametrize("quality", ["default", "fast"])
@pytest.mark.parametrize(("domain", "task"), sorted(PAPER_DMC_TASKS))
def test_mask_replaces_sky_and_floor_and_spares_the_agent(domain: str, task: str, quality: str) -> None:
    size = 64
    env = dmc_physics.load_task(domain, task, seed=0)
    configure_quality(env.physics, quality)
    dmc_physics.patch_agent_colours(env.physics.model)
    camera = KeptCamera(env.physics, size, size)
    segmenter = KeptCamera(env.physics, size * SUPERSAMPLE, size * SUPERSAMPLE)
    background_ids = dmc_physics.background_geom_ids(env.physics.model)
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    env.reset()
    counts = np.zeros(4)
    for step in range(40):
        env.step(rng.uniform(spec.minimum, spec.maximum))
        if step % 8:
            continue
        mask = blue_screen_mask(camera.render())
        background, agent = _pure_masks(segmenter.segmentation(), background_ids, size)
        counts += [background.sum(), (mask & background).sum(), agent.sum(), (mask & agent).sum()]
    assert counts[0] > 0 and counts[2] > 0
    assert counts[1] / counts[0] >= 0.99, f"only {counts[1] / counts[0]:.2%} of sky/floor replaced"
    assert counts[3] / counts[2] < 0.01, f"{counts[3] / counts[2]:.2%} of agent pixels replaced"


def test_unpatched_colours_fail_the_mask_on_reacher() -> None:
    """Guard that the test can fail: today's blue walls vanish without the patch."""
    env = dmc_physics.load_task("reacher", "easy", seed=0)
    camera = KeptCamera(env.physics, 64, 64)
    segmenter = KeptCamera(env.physics, 256, 256)
    env.reset()
    _, agent = _pure_masks(segmenter.segmentation(), dmc_physics.background_geom_ids(env.physics.model), 64)
    mask = blue_screen_mask(camera.render())
    assert (mask & agent).sum() / agent.sum() > 0.05
