"""The embedded default video source: seeded procedural driving clips, offline and unlimited.

Each clip is a forward drive along a road: a perspective ground plane with 1/f ("pink") texture,
lane markings, a skyline that pans with the car's yaw, other cars that approach and recede, a
bobbing camera and slow exposure drift. Real driving footage has these statistics (multi-scale
texture, smooth ego-motion, independently moving objects, mean brightness around 0.4); white noise
or a static picture would be far easier to ignore. Frames are drawn at twice the size and
area-averaged, so edges look like a camera's, not aliased.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

TEXTURE_SIZE = 256  # texels, square and periodic (FFT noise), so the ground can wrap forever
ROAD_HALF_WIDTH = 3.5  # metres, where the other cars drive
FRAME_RATE = 30.0  # frames/s, as Kinetics clips


def pink_noise(rng: np.random.Generator, shape: tuple[int, ...], exponent: float = 1.0) -> np.ndarray:
    """Periodic noise with amplitude spectrum 1/f**exponent, scaled to mean 0, std 1."""
    frequencies = np.meshgrid(*[np.fft.fftfreq(n) for n in shape], indexing="ij")
    radius = np.sqrt(sum(f**2 for f in frequencies))
    radius.flat[0] = np.inf  # no DC component
    spectrum = (rng.normal(size=shape) + 1j * rng.normal(size=shape)) / radius**exponent
    field = np.real(np.fft.ifftn(spectrum))
    return ((field - field.mean()) / (field.std() + 1e-8)).astype(np.float32)


def _smooth_path(rng: np.random.Generator, times: np.ndarray, scale: float, periods: Sequence[float]) -> np.ndarray:
    """A smooth random signal: a sum of sines with random phases and amplitudes."""
    signal = np.zeros_like(times)
    for period in periods:
        signal += rng.uniform(0.3, 1.0) * np.sin(2 * np.pi * times / period + rng.uniform(0, 2 * np.pi))
    return scale * signal / len(periods)


class _Scene:
    """Per-clip random scene parameters and textures."""

    def __init__(self, rng: np.random.Generator, color: bool) -> None:
        self.ground = pink_noise(rng, (TEXTURE_SIZE, TEXTURE_SIZE), rng.uniform(0.9, 1.3))
        self.skyline = pink_noise(rng, (TEXTURE_SIZE * 4,), 1.2)
        if rng.random() < 0.5:  # a city (blocky buildings) rather than a tree line
            blocks = rng.integers(4, 24)
            self.skyline = np.repeat(self.skyline[::blocks], blocks)[: TEXTURE_SIZE * 4] * 1.5
        self.horizon = rng.uniform(0.3, 0.6)  # fraction of the height, from the top
        self.camera_height = rng.uniform(0.8, 2.2)  # metres
        self.focal = rng.uniform(0.6, 1.3)  # image widths
        self.road_half_width = rng.uniform(2.0, 6.0)  # metres
        self.sky_brightness = rng.uniform(0.55, 0.95)
        self.facade = pink_noise(rng, (TEXTURE_SIZE, TEXTURE_SIZE), 1.0)
        self.exposure = rng.uniform(0.32, 0.55)
        self.contrast = rng.uniform(0.7, 1.2)
        self.speed = rng.uniform(6.0, 16.0)  # m/s
        self.texture_scale = rng.uniform(6.0, 14.0)  # texels per metre
        self.skyline_height = rng.uniform(0.08, 0.3)  # fraction of image height
        self.lane_offset = rng.uniform(-1.5, 1.5)
        tints = rng.uniform(0.75, 1.25, size=(4, 3)) if color else np.ones((4, 3))
        self.road_tint, self.verge_tint, self.sky_tint, self.building_tint = tints.astype(np.float32)
        self.verge_tint[1] *= 1.15 if color else 1.0  # grass is greener than asphalt
        self.sky_tint[2] *= 1.1 if color else 1.0
        count = int(rng.integers(2, 6))
        self.car_lateral = rng.uniform(-ROAD_HALF_WIDTH + 1, ROAD_HALF_WIDTH - 1, count)
        self.car_depth = rng.uniform(5, 60, count)
        self.car_speed = rng.uniform(-20, 4, count)  # relative to us; negative = oncoming/slower
        self.car_shade = rng.uniform(0.05, 0.95, count)
        self.car_color = rng.uniform(0.4, 1.3, (count, 3)) if color else np.ones((count, 3))


def _draw_frame(
    scene: _Scene, t: float, width: int, height: int, yaw: float, lateral: float, bob: float, gain: float
) -> np.ndarray:
    """One RGB float frame in [0, 1], shape (height, width, 3)."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    horizon = height * (scene.horizon + bob)
    focal = scene.focal * width
    image = np.empty((height, width, 3), np.float32)

    # Ground plane: invert the perspective projection of each pixel below the horizon.
    below = np.maximum(ys - horizon, 0.5)
    depth = scene.camera_height * focal / below
    world_x = (xs - width / 2) * depth / focal + lateral + yaw * depth
    world_z = depth + scene.speed * t
    u = (world_x * scene.texture_scale) % TEXTURE_SIZE
    v = (world_z * scene.texture_scale) % TEXTURE_SIZE
    texture = cv2.remap(scene.ground, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    road = np.abs(world_x - scene.lane_offset) < scene.road_half_width
    dashes = (np.abs(world_x - scene.lane_offset) < 0.12) & ((world_z % 9.0) < 4.0)
    ground = np.where(road, 0.32 + 0.06 * texture, 0.45 + 0.14 * texture)
    ground = np.where(dashes & road, 0.85, ground)
    haze = np.clip(depth / 120.0, 0, 1)  # distant ground fades into the sky's brightness
    ground = ground * (1 - haze) + scene.sky_brightness * haze
    tint = np.where(road[..., None], scene.road_tint, scene.verge_tint)
    ground_rgb = ground[..., None] * tint

    # Sky with a skyline that pans with the yaw (buildings and trees at the horizon).
    sky = scene.sky_brightness - 0.25 * (horizon - ys) / height
    column = ((xs / width - 0.5) * 0.6 + yaw * 3.0) * len(scene.skyline) / 4
    profile = scene.skyline[(column.astype(np.int64)) % len(scene.skyline)]
    skyline_top = horizon - height * scene.skyline_height * (1.0 + 0.6 * profile)
    building = (ys < horizon) & (ys > skyline_top)
    facade = cv2.remap(
        scene.facade,
        (xs * 3 + yaw * 400) % TEXTURE_SIZE,
        (ys * 3) % TEXTURE_SIZE,
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_WRAP,
    )
    upper = np.where(building, 0.28 + 0.1 * facade, sky)
    upper_tint = np.where(building[..., None], scene.building_tint, scene.sky_tint)
    np.copyto(image, ground_rgb, where=(ys >= horizon)[..., None])
    np.copyto(image, upper[..., None] * upper_tint, where=(ys < horizon)[..., None])

    # Other cars: boxes on the road, scaled by perspective, far ones drawn first.
    depths = (scene.car_depth + scene.car_speed * t) % 80.0 + 3.0
    for index in np.argsort(-depths):
        d = depths[index]
        x = width / 2 + focal * (scene.car_lateral[index] + scene.lane_offset - lateral - yaw * d) / d
        y = horizon + scene.camera_height * focal / d
        half_w, box_h = focal * 0.9 / d, focal * 1.4 / d
        top_left = (int(x - half_w), int(y - box_h))
        bottom_right = (int(x + half_w), int(y))
        shade = scene.car_shade[index] * scene.car_color[index]
        cv2.rectangle(image, top_left, bottom_right, tuple(float(c) for c in shade), thickness=-1)
        window = (int(x - 0.7 * half_w), int(y - 0.95 * box_h))
        cv2.rectangle(image, window, (int(x + 0.7 * half_w), int(y - 0.6 * box_h)), (0.12, 0.12, 0.14), -1)

    image = (image - 0.5) * scene.contrast + 0.5
    return image * gain


NOISE_STREAM = 0x5E45  # mixed into each frame's sensor-noise seed, apart from the scene's stream


class ProceduralClip:
    """One procedural clip with random access: frame ``t`` depends on the seed and ``t`` alone.

    The scene and the camera's paths are drawn once from ``seed``; each frame then costs one
    drawing, its sensor noise from its own generator seeded by (seed, t). So a first reset needs
    only the frames it shows, not the whole clip.
    """

    def __init__(
        self, seed: int | Sequence[int], size: tuple[int, int] = (64, 64), length: int = 300, color: bool = False
    ) -> None:
        height, width = size
        if height <= 0 or width <= 0 or length <= 0:
            raise ValueError(f"clip size and length must be positive, got size={size}, length={length}")
        self.size, self.length, self.color = (int(height), int(width)), int(length), color
        self._entropy = [int(seed)] if isinstance(seed, int | np.integer) else [int(s) for s in seed]
        rng = np.random.default_rng(self._entropy)
        self._scene = _Scene(rng, color)
        self._times = np.arange(length, dtype=np.float32) / FRAME_RATE
        self._yaw = _smooth_path(rng, self._times, 0.08, (7.0, 13.0, 29.0))  # radians-ish: gentle curves
        self._lateral = _smooth_path(rng, self._times, 0.8, (5.0, 11.0))  # lane wander, metres
        self._bob = _smooth_path(rng, self._times, 0.015, (0.7, 1.3, 2.9))  # camera shake, fraction of height
        self._gain = 1.0 + _smooth_path(rng, self._times, 0.25, (3.0, 8.0, 17.0))  # exposure drift
        self.frame_shape: tuple[int, ...] = (*self.size, 3) if color else self.size

    def __len__(self) -> int:
        return self.length

    def frame(self, index: int) -> np.ndarray:
        """Frame ``index``: (H, W) uint8 grey or (H, W, 3) uint8 RGB."""
        height, width = self.size
        i = int(index)
        gain = self._gain[i] * self._scene.exposure / 0.5
        path = (self._yaw[i], self._lateral[i], self._bob[i], gain)
        frame = _draw_frame(self._scene, float(self._times[i]), 2 * width, 2 * height, *path)
        noise = np.random.default_rng([*self._entropy, NOISE_STREAM, i])
        frame += noise.normal(0, 0.01, frame.shape).astype(np.float32)  # sensor noise, small
        small = cv2.resize(frame, (width, height), interpolation=cv2.INTER_AREA)
        rgb = np.clip(small * 255.0, 0, 255).astype(np.uint8)
        return rgb if self.color else cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def generate_clip(
    seed: int | Sequence[int], size: tuple[int, int] = (64, 64), length: int = 300, color: bool = False
) -> np.ndarray:
    """A procedural driving clip: (length, H, W) uint8 grey, or (length, H, W, 3) uint8 RGB."""
    clip = ProceduralClip(seed, size, length, color)
    return np.stack([clip.frame(i) for i in range(length)])
