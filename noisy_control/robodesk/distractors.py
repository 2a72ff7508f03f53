"""The noise of NoisyRoboDesk: TV video, flickering swinging lights, camera jitter, button noise.

Each distractor owns no generator: ``new_episode(rng)`` hands it the one stream it may draw from
(spawned by the env's ``reset``), and nothing here touches the physics, so the arm moves the same
with or without them. Time is counted in sub-steps (20 ms, one robosuite control step).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from noisy_control.robodesk.render import CAMERA_AT, CAMERA_FROM
from noisy_control.robodesk.scene import LIGHT_BASE_DIRS, SCREEN_TEX
from noisy_control.videos import VideoPool

# Lights (Denoised-MDP's RoboDesk, SsnL/robodesk): three directional lights swinging on circles
# of these radii, angular speeds [1, sqrt 8, sqrt 28] / 15 rad per sub-step,
# flicker N(0.3 sin(angle) - 0.15, 0.15).
LIGHT_RADII = np.array([0.5, 0.71, 1.0])
LIGHT_SPEEDS = np.array([1.0, np.sqrt(8.0), np.sqrt(28.0)]) / 15.0
LIGHT_BASE_DIFFUSE = 0.5  # steady intensity of each light (the noiseless value)
FLICKER_STD = 0.15

# Camera (Denoised-MDP's RoboDesk: look-from scale 0.3 m, look-at 0.65 m). We walk each point with a smooth
# (second-order AR) random walk whose stationary std per axis is JITTER_STD_FRACTION of that scale,
# clipped at 2.5 std, so the desk, button and TV stay in view at camera_jitter=1.
CAMERA_FROM_SCALE, CAMERA_AT_SCALE = 0.3, 0.65
JITTER_STD_FRACTION = 0.15
JITTER_SMOOTHING = 0.9  # AR coefficient of both walk stages (about 10 sub-steps of memory)

# Button noise (Denoised-MDP's RoboDesk): c_t = a c_(t-1) + (1 - a) N(0, 1), a = sqrt(0.96);
# noise = 0.295 c + 0.0125 N(0, 1).
BUTTON_AR = float(np.sqrt(0.96))
BUTTON_C_SCALE, BUTTON_WHITE = 0.295, 0.0125


@dataclass(frozen=True)
class NoiseConfig:
    """Which distractors are on, and how strong (1.0 = the paper's setting, 0 = off).

    Resolved from the variant; any field given explicitly to the env overrides it.
    """

    tv_video: bool
    """Videos on the TV (off: a blank dark screen, which still turns green)."""
    flicker: float
    """Scale of the lights' random intensity (Denoised-MDP's formula times this)."""
    light_swing: float
    """Scale of the radii on which the three light directions swing."""
    camera_jitter: float
    """Scale of the camera's random walk (look-from and look-at)."""
    button_noise: float
    """Scale of the AR(1) noise added to the button reading that drives the TV's green hue."""

    @classmethod
    def for_variant(cls, variant: str, **overrides: Any) -> NoiseConfig:
        """The variant's setting with the explicitly given (already validated) fields replaced."""
        on = variant != "noiseless"
        values: dict[str, Any] = {
            "tv_video": on,
            "flicker": float(on),
            "light_swing": float(on),
            "camera_jitter": float(on),
            "button_noise": float(on),
        }
        values.update({key: value for key, value in overrides.items() if value is not None})
        return cls(**values)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def make_pool(split: str, video_dir: str | Path | None, classes: Any) -> VideoPool:
    """The colour clip pool of ``split`` at half-screen size."""
    return VideoPool.create(
        split, (SCREEN_TEX[0], SCREEN_TEX[1] // 2), color=True, video_dir=video_dir, classes=classes
    )


class TVScreen:
    """What the TV shows: one colour clip in two half-screen strips, or a blank dark screen.

    Each strip shows the clip from its own start frame, advancing one frame and rolling one pixel
    sideways per sub-step (as the original). ``fixed_clip`` set: every episode shows that clip
    (uniform, train); else each episode draws one from the pool (diverse, and every test split).
    """

    BLANK = np.array([13, 13, 15], dtype=np.uint8)  # the dark screen of an idle TV

    def __init__(self, pool: VideoPool | None, fixed_clip: int | None = None) -> None:
        if pool is not None:
            pool.check_fixed_clip(fixed_clip)
        self.pool, self.fixed_clip = pool, fixed_clip
        self.clip_index = -1
        self._clip: np.ndarray | None = None
        self._green: np.ndarray | None = None  # (T,) mean green of each frame, in [0, 1]
        self._starts = (0, 0)
        self.t = 0
        height, width = SCREEN_TEX
        self._blank = np.broadcast_to(self.BLANK, (height, width, 3)).copy()

    def new_episode(self, rng: np.random.Generator) -> None:
        self.t = 0
        if self.pool is None:
            return
        self.clip_index = self.pool.episode_clip_index(rng, self.fixed_clip)
        self._clip = self.pool.clip(self.clip_index)
        self._green = np.full(len(self._clip), np.nan)  # filled frame by frame: a new clip draws only what it shows
        self._starts = (int(rng.integers(len(self._clip))), int(rng.integers(len(self._clip))))

    def advance(self) -> None:
        self.t += 1

    def raw_green(self) -> float:
        """Mean green of the screen before the hue shift, in [0, 1]."""
        if self._clip is None or self._green is None:
            return float(self.BLANK[1]) / 255.0
        n = len(self._clip)
        left, right = ((start + self.t) % n for start in self._starts)
        return 0.5 * (self._frame_green(left) + self._frame_green(right))

    def _frame_green(self, index: int) -> float:
        """Mean green of frame ``index`` in [0, 1], computed on first use."""
        assert self._clip is not None and self._green is not None
        if np.isnan(self._green[index]):
            self._green[index] = float(self._clip[index][..., 1].mean()) / 255.0
        return float(self._green[index])

    def state_key(self, hue_weight: float) -> tuple[Any, ...]:
        """Everything ``image`` depends on: equal keys, equal images (so the upload can be skipped)."""
        if self._clip is None:
            return ("blank", hue_weight)
        return (self.clip_index, self._starts, self.t, hue_weight)

    def thumbnail(self) -> np.ndarray:
        """(32,) float32 in [0, 1]: the screen before the hue shift, grey, area-averaged to 4 x 8."""
        grey = cv2.cvtColor(self.image(0.0), cv2.COLOR_RGB2GRAY)
        return cv2.resize(grey, (8, 4), interpolation=cv2.INTER_AREA).reshape(-1).astype(np.float32) / 255.0

    def image(self, hue_weight: float) -> np.ndarray:
        """(H, W, 3) uint8 screen image, row 0 at the top, after the green hue shift."""
        if self._clip is None:
            image = self._blank.copy()
        else:
            n, shift = len(self._clip), self.t % (SCREEN_TEX[1] // 2)
            halves = [np.roll(self._clip[(start + self.t) % n], shift, axis=1) for start in self._starts]
            image = np.concatenate(halves, axis=1)
        return apply_hue(image, hue_weight)


def apply_hue(image: np.ndarray, weight: float) -> np.ndarray:
    """Green channel <- g (1 - w) + 255 w (Denoised-MDP's RoboDesk); ``image`` (H, W, 3) uint8 is modified."""
    if weight > 0.0:
        green = image[..., 1].astype(np.float32)
        image[..., 1] = np.round(green * (1.0 - weight) + 255.0 * weight).astype(np.uint8)
    return image


class LightRig:
    """Directions and intensities of the three directional lights, per sub-step."""

    def __init__(self, flicker: float, swing: float) -> None:
        self.flicker, self.swing = flicker, swing
        self.phase = np.zeros(3)
        self.t = 0
        self.diffuse = np.full(3, LIGHT_BASE_DIFFUSE)
        self._rng: np.random.Generator | None = None

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng, self.t = rng, 0
        self.phase = rng.uniform(0.0, 2 * np.pi, 3)
        self._draw()

    def advance(self) -> None:
        self.t += 1
        self._draw()

    def _draw(self) -> None:
        if self.flicker > 0 and self._rng is not None:
            mean = 0.3 * np.sin(self.angles()) - 0.15
            delta = self._rng.normal(mean, FLICKER_STD)
            self.diffuse = np.clip(LIGHT_BASE_DIFFUSE + self.flicker * delta, 0.0, 1.0)

    def angles(self) -> np.ndarray:
        return self.phase + self.t * LIGHT_SPEEDS

    def directions(self) -> np.ndarray:
        """(3, 3) unit directions of the lights now."""
        angles = self.angles()
        circle = np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], axis=1)
        offset = self.swing * LIGHT_RADII[:, None] * circle
        dirs = LIGHT_BASE_DIRS + offset
        return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)

    def apply(self, model: Any, data: Any, light_ids: list[int]) -> None:
        """Write the lights into the model (intensity) and data (direction) right before a render."""
        dirs = self.directions()
        for k, light in enumerate(light_ids):
            model.light_diffuse[light] = self.diffuse[k]
            model.light_dir[light] = dirs[k]
            data.light_xdir[light] = dirs[k]  # world-fixed lights: no kinematics needed


class _SmoothWalk:
    """A (3,) second-order AR random walk: smooth, stationary, unit std per axis, clipped at 2.5."""

    def __init__(self) -> None:
        self.velocity = np.zeros(3)
        self.position = np.zeros(3)

    # Stationary std of the second stage driven by a unit-variance AR(1) with the same coefficient.
    NORM = float(np.sqrt((1 + JITTER_SMOOTHING**2) / (1 - JITTER_SMOOTHING**2)))

    def reset(self, rng: np.random.Generator) -> None:
        self.velocity = rng.normal(size=3)
        self.position = self.NORM * rng.normal(size=3)

    def step(self, rng: np.random.Generator) -> None:
        a = JITTER_SMOOTHING
        self.velocity = a * self.velocity + np.sqrt(1 - a * a) * rng.normal(size=3)
        self.position = a * self.position + np.sqrt(1 - a * a) * self.velocity

    def value(self) -> np.ndarray:
        return np.clip(self.position / self.NORM, -2.5, 2.5)


class CameraJitter:
    """Look-from and look-at points of the camera: the fixed pose plus two smooth random walks."""

    def __init__(self, scale: float) -> None:
        self.scale = scale
        self._from, self._at = _SmoothWalk(), _SmoothWalk()
        self._rng: np.random.Generator | None = None

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._from.reset(rng)
        self._at.reset(rng)

    def advance(self) -> None:
        if self.scale > 0 and self._rng is not None:
            self._from.step(self._rng)
            self._at.step(self._rng)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(look_from (3,), look_at (3,)) in world metres."""
        if self.scale <= 0:
            return CAMERA_FROM.copy(), CAMERA_AT.copy()
        k = self.scale * JITTER_STD_FRACTION
        return (
            CAMERA_FROM + k * CAMERA_FROM_SCALE * self._from.value(),
            CAMERA_AT + k * CAMERA_AT_SCALE * self._at.value(),
        )


def noise_vector(screen: TVScreen, lights: LightRig, camera: CameraJitter, button: ButtonNoise) -> np.ndarray:
    """(51,) float32, the true noise of a sub-step: TV thumbnail (32), light intensities (3) and
    directions (9), camera look-from and look-at offsets in metres (6), button noise (1)."""
    look_from, look_at = camera.pose()
    parts = [
        screen.thumbnail(),
        lights.diffuse,
        lights.directions().reshape(-1),
        look_from - CAMERA_FROM,
        look_at - CAMERA_AT,
        [button.value],
    ]
    return np.concatenate([np.asarray(p, np.float32).reshape(-1) for p in parts])


class ButtonNoise:
    """The AR(1) noise added to the button reading (in units of the 5 mm hue scale)."""

    def __init__(self, scale: float) -> None:
        self.scale = scale
        self.c = 0.0
        self.value = 0.0
        self._rng: np.random.Generator | None = None

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng, self.c, self.value = rng, 0.0, 0.0
        self.advance()

    def advance(self) -> None:
        if self.scale <= 0 or self._rng is None:
            self.value = 0.0
            return
        self.c = BUTTON_AR * self.c + (1 - BUTTON_AR) * self._rng.normal()
        self.value = self.scale * (BUTTON_C_SCALE * self.c + BUTTON_WHITE * self._rng.normal())
