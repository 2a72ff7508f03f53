"""The one kept camera of NoisyRoboDesk: a MuJoCo renderer at default or fast quality.

It also owns the TV's screen texture on the GPU: ``upload_screen`` writes ``model.tex_data`` and
re-uploads that texture with ``mujoco.mjr_uploadTexture`` on this renderer's own GL context.
"""

from __future__ import annotations

import atexit
import weakref

import mujoco
import numpy as np

from noisy_control.robodesk.scene import DeskWorld

# Camera: look-from and look-at points (world, metres), behind and above the arm's left shoulder.
CAMERA_FROM = np.array([-1.0, 0.65, 1.85])
CAMERA_AT = np.array([0.22, -0.12, 0.98])
RENDER_QUALITIES = ("default", "fast")


class DeskRenderer:
    """One kept MuJoCo renderer with a free camera; its GL context also receives the screen texture.

    ``quality="fast"`` turns off the shadow map, multisampling, reflections and skybox before the
    context is created (MuJoCo allocates them with the context).
    """

    def __init__(self, world: DeskWorld, size: int, quality: str) -> None:
        if quality not in RENDER_QUALITIES:
            raise ValueError(f"render_quality must be one of {RENDER_QUALITIES}, got {quality!r}")
        self.model: mujoco.MjModel = world.sim.model._model
        self.data: mujoco.MjData = world.sim.data._data
        self.world = world
        if quality == "fast":
            self.model.vis.quality.shadowsize = 0
            self.model.vis.quality.offsamples = 0
            self.model.light_castshadow[:] = 0
        # Our three lights carry the scene (their ambient lifts the shadows). No headlight: MuJoCo
        # lights per vertex, and each light costs about a fifth of a frame on the 180k-face Panda.
        self.model.vis.headlight.active = 0
        self.renderer = mujoco.Renderer(self.model, height=size, width=size)
        _track(self)
        if quality == "fast":
            for flag in (
                mujoco.mjtRndFlag.mjRND_SHADOW,
                mujoco.mjtRndFlag.mjRND_REFLECTION,
                mujoco.mjtRndFlag.mjRND_SKYBOX,
            ):
                self.renderer.scene.flags[flag] = False
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 0
        self.option.geomgroup[1] = 1  # visual geoms only (robosuite puts collision meshes in group 0)
        self.option.sitegroup[:] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.look(CAMERA_FROM, CAMERA_AT)

    def look(self, look_from: np.ndarray, look_at: np.ndarray) -> None:
        """Point the free camera from ``look_from`` (3,) at ``look_at`` (3,)."""
        forward = np.asarray(look_at, dtype=np.float64) - np.asarray(look_from, dtype=np.float64)
        distance = float(np.linalg.norm(forward))
        forward /= distance
        self.camera.lookat[:] = look_at
        self.camera.distance = distance
        self.camera.azimuth = float(np.degrees(np.arctan2(forward[1], forward[0])))
        self.camera.elevation = float(np.degrees(np.arcsin(np.clip(forward[2], -1.0, 1.0))))

    def upload_screen(self, image: np.ndarray) -> None:
        """Write ``image`` (H, W, 3) uint8 (screen texture size, row 0 = top) and upload it to the GPU."""
        model, tex = self.model, self.world.screen_tex
        height, width = int(model.tex_height[tex]), int(model.tex_width[tex])
        if image.shape != (height, width, 3):
            raise ValueError(f"screen image must be {(height, width, 3)}, got {image.shape}")
        start = int(model.tex_adr[tex])
        model.tex_data[start : start + height * width * 3] = image.reshape(-1)
        self.renderer._gl_context.make_current()
        mujoco.mjr_uploadTexture(model, self.renderer._mjr_context, tex)

    def render(self) -> np.ndarray:
        """(size, size, 3) uint8, row 0 at the top."""
        self.renderer.update_scene(self.data, camera=self.camera, scene_option=self.option)
        return self.renderer.render()

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None  # type: ignore[assignment]
        _LIVE_RENDERERS.discard(self)


# Renderers still open at exit are closed while EGL is alive (their __del__ would fail after
# teardown). Registered after the first GL context exists, so it runs before MuJoCo's eglTerminate.
_LIVE_RENDERERS: weakref.WeakSet[DeskRenderer] = weakref.WeakSet()
_HOOKED: list[bool] = []


def _track(renderer: DeskRenderer) -> None:
    _LIVE_RENDERERS.add(renderer)
    if not _HOOKED:
        atexit.register(_close_live_renderers)
        _HOOKED.append(True)


def _close_live_renderers() -> None:
    for renderer in list(_LIVE_RENDERERS):
        renderer.close()
