"""One MuJoCo camera kept for the env's life, at default or fast visual quality.

In software GL nearly all of a 64x64 frame's cost is the shadow map and 4x multisampling
(about 40 frames/s at default visuals); with both off a kept camera reaches 440-950 frames/s.
``fast`` is therefore an explicit choice: its images differ (no shadows, aliased edges).
"""

from __future__ import annotations

from typing import Any

import numpy as np

RENDER_QUALITIES = ("default", "fast")


def configure_quality(physics: Any, quality: str) -> None:
    """Must run before the first render: the GL context allocates buffers from these."""
    if quality not in RENDER_QUALITIES:
        raise ValueError(f"unknown render_quality {quality!r}; choose from {RENDER_QUALITIES}")
    if quality == "fast":
        physics.model.vis.quality.shadowsize = 0
        physics.model.vis.quality.offsamples = 0


class KeptCamera:
    """Renders (H, W, 3) uint8 frames of ``physics`` through one reusable camera."""

    def __init__(self, physics: Any, height: int, width: int, camera_id: int | str = 0) -> None:
        from dm_control.mujoco.engine import Camera

        self._camera = Camera(physics, height=height, width=width, camera_id=camera_id)

    def render(self) -> np.ndarray:
        return self._camera.render()

    def segmentation(self) -> np.ndarray:
        """(H, W) object ids (-1 = sky); used by tests, not by stepping."""
        return self._camera.render(segmentation=True)[..., 0]

    def close(self) -> None:
        self._camera._scene.free()  # dm_control keeps the scene alive otherwise
