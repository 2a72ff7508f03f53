"""One MuJoCo camera kept for the env's life, at default or fast visual quality.

In software GL nearly all of a 64x64 frame's cost is the shadow map and 4x multisampling
(about 40 frames/s at default visuals); with both off a kept camera reaches 440-950 frames/s.
``fast`` is therefore an explicit choice: its images differ (no shadows, aliased edges).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

# The process that first made a GL context; a fork of it inherits a broken EGL state and hangs
# on its first render, so such children get a clear error instead.
_GL_OWNER_PID: int | None = None

FORK_MESSAGE = (
    "this process was forked from one that already rendered with EGL, and EGL cannot be used after "
    "fork (it would hang). Start worker processes with spawn: gymnasium.make_vec(..., "
    "vectorization_mode='async', vector_kwargs={'context': 'spawn'}) or SubprocVecEnv(..., "
    "start_method='spawn'); or render nothing in the parent before forking."
)

RENDER_QUALITIES = ("default", "fast")
MAX_SIZE = 480  # pixels: MuJoCo's default offscreen buffer is 640 x 480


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
        global _GL_OWNER_PID
        if os.environ.get("MUJOCO_GL", "egl") == "egl":
            if _GL_OWNER_PID is not None and os.getpid() != _GL_OWNER_PID:
                raise RuntimeError(FORK_MESSAGE)
            _GL_OWNER_PID = os.getpid()
        from dm_control.mujoco.engine import Camera

        self._camera = Camera(physics, height=height, width=width, camera_id=camera_id)

    def render(self) -> np.ndarray:
        return self._camera.render()

    def segmentation(self) -> np.ndarray:
        """(H, W) object ids (-1 = sky); used by tests, not by stepping."""
        return self._camera.render(segmentation=True)[..., 0]

    def segmentation_with_types(self) -> np.ndarray:
        """(H, W, 2) object ids and ``mjtObj`` types (ids alone collide: geom 3 vs skin 3)."""
        return self._camera.render(segmentation=True)

    def close(self) -> None:
        self._camera._scene.free()  # dm_control keeps the scene alive otherwise
