"""NoisyDMC's noise beyond the background: camera pose, colours, camera jitter and sensor noise.

Each axis has a strength s in [0, 1] (0: off, nothing computed or recorded) or a named level
(``LEVELS``: easy 0.1, medium 0.2, hard 0.3, the Distracting Control Suite's scales), and a mode:
``static`` draws its values once per episode, ``dynamic`` also moves them by a bounded random walk
at every control step. Each axis draws from its own stream (``reset(seed)`` spawns one per axis),
and none touches the physics: the camera pose is written into ``data.cam_xpos``/``cam_xmat``
just before a frame is rendered (MuJoCo recomputes both at the next step), colours into
``model.mat_rgba``, and jitter and sensor noise act on the finished image.

- **camera** (the Distracting Control Suite's parameterisation): the camera's position in
  spherical coordinates around the root body's centre of mass (tracking cameras) or the world
  origin (fixed ones): azimuth and polar angle within +-(pi/2) s of the task camera's, never below
  the horizon, radius within [1 - 0.5 s, 1 + 1.5 s] of its own (metres), and a roll within +-(pi/2) s
  about the view axis; the camera keeps looking at the point the task camera looks at. Dynamic:
  the position's velocity walks (noise 0.1 s, speed cap 0.4 s, both x r0/4 m per step), the roll's
  too (noise pi s/300, cap pi s/50 rad per step); a bound stops the motion that reaches it. The
  free camera (``camera_id=-1``) has no pose in the model to move: the env refuses the pair.
- **colour** (the Distracting Control Suite's): every material's RGB drawn uniformly within +-s of
  its own (clipped to [0, 1]); dynamic: plus N(0, (0.03 s)^2) per step, kept in that range. The
  draws are then projected so the background rule still holds: agent and structure materials stay
  not blue-dominant, the floor's and backdrop's stay blue-dominant (margin ``COLOUR_MARGIN``).
  The background mask is not read off the noisy render: the env renders the same frame in the
  task's own colours first (``ColourNoise.own_colours``) and takes the mask from that, so colour
  noise never moves a pixel between the video and the agent.
- **jitter** (Denoised-MDP's camera jitter): the finished image shifted by (dx, dy) pixels, bilinear,
  black where nothing is shifted in; |dx|, |dy| <= s x side / 2 (hard: 9.6 px at 64 px, Denoised-MDP's
  soft radius is 9). Static: one shift per episode; dynamic: Denoised-MDP's smooth random walk
  (acceleration noise radius/15, velocity decay 0.9 per half step, pulled back beyond the radius).
- **sensor**: per-pixel Gaussian noise of standard deviation 64 s grey levels on each channel,
  rounded and clipped to uint8. Static: one fixed pattern per episode (a sensor's fixed-pattern
  noise); dynamic: a new draw every frame.

``info["noise"]`` appends each active axis's current values after the video thumbnail, in the
order of ``AXES`` (``NoisyDMCEnv.noise_layout()`` gives each one's slice): camera (4: azimuth,
polar and roll offsets in rad, radius factor), colour (3 per material, RGB in [0, 1]), jitter (2:
dx, dy in px), sensor (1: the noise's standard deviation in [0, 1] intensity units).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np

from noisy_control import registry
from noisy_control.dmc import physics as dmc_physics

LEVELS: dict[str, float] = dict(registry.NOISE_LEVEL_STRENGTHS)
MODES = ("static", "dynamic")
AXES = registry.NOISE_AXES
COLOUR_MARGIN = 0.05  # RGB units kept between blue and the larger of red and green
SENSOR_GREY_LEVELS = 64.0  # grey levels of standard deviation at strength 1
_TRACKING = {int(m) for m in (1, 2, 3, 4)}  # mjtCamLight: track, trackcom, targetbody, targetbodycom


def strength_of(value: float | str) -> float:
    """A validated strength (a number, or a level's) as a number in [0, 1]."""
    return LEVELS[value] if isinstance(value, str) else float(value)


def _sphere(offset: np.ndarray) -> np.ndarray:
    """Cartesian (3,) -> (radius, azimuth, polar angle from +z)."""
    x, y, z = offset
    return np.array([math.sqrt(x * x + y * y + z * z), math.atan2(y, x), math.atan2(math.hypot(x, y), z)])


def _cartesian(sphere: np.ndarray) -> np.ndarray:
    r, azimuth, polar = sphere
    return r * np.array([math.sin(polar) * math.cos(azimuth), math.sin(polar) * math.sin(azimuth), math.cos(polar)])


def look_at(position: np.ndarray, target: np.ndarray, up: np.ndarray, roll: float) -> np.ndarray:
    """The (3, 3) camera frame (columns x right, y up, z backwards: MuJoCo's) at ``position``
    looking at ``target``, ``up`` kept as near as the view allows, then rolled about the view axis."""
    forward = target - position
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:  # looking along ``up``: any right angle is as good
        right = np.cross(forward, np.array([1.0, 0.0, 0.0]) if abs(forward[0]) < 0.9 else np.array([0.0, 1.0, 0.0]))
    right = right / np.linalg.norm(right)
    back = -forward
    true_up = np.cross(back, right)
    cos, sin = math.cos(roll), math.sin(roll)
    return np.stack([cos * right + sin * true_up, -sin * right + cos * true_up, back], axis=1)


class CameraNoise:
    """The camera's pose around its centre, drawn per episode, walking per step when dynamic."""

    def __init__(self, strength: float, dynamic: bool, camera_id: int, model: Any) -> None:
        self.strength, self.dynamic, self.camera_id = strength, dynamic, camera_id
        self.tracking = int(model.cam_mode[camera_id]) in _TRACKING
        self._rng: np.random.Generator | None = None
        self._reference: np.ndarray | None = None  # (r0, azimuth0, polar0) of the task camera
        self._sphere = np.zeros(3)
        self._roll = 0.0
        self._velocity = np.zeros(3)
        self._roll_velocity = 0.0

    def _centre(self, data: Any) -> np.ndarray:
        return np.array(data.subtree_com[1]) if self.tracking else np.zeros(3)

    def _bounds(self) -> np.ndarray:
        s, (r0, azimuth0, polar0) = self.strength, self._reference
        delta = math.pi / 2 * s
        low = np.array([r0 * (1 - 0.5 * s), azimuth0 - delta, max(polar0 - delta, 0.0)])
        high = np.array([r0 * (1 + 1.5 * s), azimuth0 + delta, min(polar0 + delta, math.pi / 2)])
        return np.stack([low, np.maximum(high, low)])

    def new_episode(self, rng: np.random.Generator, data: Any) -> None:
        self._rng = rng
        self._reference = _sphere(np.array(data.cam_xpos[self.camera_id]) - self._centre(data))
        low, high = self._bounds()
        self._sphere = rng.uniform(low, high)
        roll_delta = math.pi / 2 * self.strength
        self._roll = float(rng.uniform(-roll_delta, roll_delta))
        if self.dynamic:
            scale = self._reference[0] / 4
            direction = rng.standard_normal(3)
            self._velocity = direction / np.linalg.norm(direction) * rng.uniform(0, 0.4 * self.strength * scale)
            cap = math.pi / 50 * self.strength
            self._roll_velocity = float(rng.uniform(-cap, cap))

    def advance(self) -> None:
        if not self.dynamic:
            return
        s, scale, rng = self.strength, self._reference[0] / 4, self._rng
        self._velocity = self._velocity + rng.standard_normal(3) * 0.1 * s * scale
        speed, cap = np.linalg.norm(self._velocity), 0.4 * s * scale
        if speed > cap:
            self._velocity *= cap / speed
        before = _cartesian(self._sphere)
        low, high = self._bounds()
        self._sphere = np.clip(_sphere(before + self._velocity), low, high)
        self._velocity = _cartesian(self._sphere) - before  # what a bound stopped is lost
        roll_cap, roll_delta = math.pi / 50 * s, math.pi / 2 * s
        roll_step = rng.standard_normal() * math.pi / 300 * s
        self._roll_velocity = float(np.clip(self._roll_velocity + roll_step, -roll_cap, roll_cap))
        roll = float(np.clip(self._roll + self._roll_velocity, -roll_delta, roll_delta))
        self._roll_velocity, self._roll = roll - self._roll, roll

    @contextlib.contextmanager
    def moved(self, data: Any) -> Iterator[None]:
        """The camera's pose in ``data`` replaced by the noisy one for a render, then put back (the
        task camera's pose is what the physics computed; nothing else reads the noisy one)."""
        position = np.array(data.cam_xpos[self.camera_id])
        xmat = np.array(data.cam_xmat[self.camera_id])
        frame = xmat.reshape(3, 3)
        centre = self._centre(data)
        target = position - frame[:, 2] * np.linalg.norm(position - centre)  # what the task camera looks at
        pose = centre + _cartesian(self._sphere)
        data.cam_xpos[self.camera_id] = pose
        data.cam_xmat[self.camera_id] = look_at(pose, target, frame[:, 1], self._roll).reshape(-1)
        try:
            yield
        finally:
            data.cam_xpos[self.camera_id] = position
            data.cam_xmat[self.camera_id] = xmat

    def values(self) -> np.ndarray:
        r0, azimuth0, polar0 = self._reference
        r, azimuth, polar = self._sphere
        return np.array([azimuth - azimuth0, polar - polar0, self._roll, r / r0], np.float32)


class ColourNoise:
    """Every material's RGB within +-s of its own, kept on its side of the background rule."""

    def __init__(self, strength: float, dynamic: bool, model: Any, keep_rule: bool = True) -> None:
        self.strength, self.dynamic, self.model, self.keep_rule = strength, dynamic, model, keep_rule
        self.original = np.array(model.mat_rgba[:, :3], np.float64)
        names = [model.mat(i).name for i in range(model.nmat)]
        self.background = np.array([name in dmc_physics.BACKGROUND_MATERIALS for name in names], bool)
        self.low = np.clip(self.original - strength, 0.0, 1.0)
        self.high = np.clip(self.original + strength, 0.0, 1.0)
        self._rng: np.random.Generator | None = None
        self._rgb = self.original.copy()

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._rgb = rng.uniform(self.low, self.high)
        self._write()

    def advance(self) -> None:
        if self.dynamic:
            step = self._rng.standard_normal(self._rgb.shape) * 0.03 * self.strength
            self._rgb = np.clip(self._rgb + step, self.low, self.high)
            self._write()

    def _write(self) -> None:
        self.model.mat_rgba[:, :3] = keep_rule(self._rgb, self.background) if self.keep_rule else self._rgb

    @contextlib.contextmanager
    def own_colours(self) -> Iterator[None]:
        """The task's own colours in ``model.mat_rgba`` for a render, then the noisy ones put back:
        the background mask is taken from that render, so colour noise moves no pixel between the
        video and the agent (multisampled edge pixels blend the agent with the sky, and no bound
        on a material's colour keeps every such blend off the blue side)."""
        noisy = np.array(self.model.mat_rgba[:, :3])
        self.model.mat_rgba[:, :3] = self.original
        try:
            yield
        finally:
            self.model.mat_rgba[:, :3] = noisy

    def values(self) -> np.ndarray:
        return np.asarray(self.model.mat_rgba[:, :3], np.float32).reshape(-1)


def keep_rule(rgb: np.ndarray, background: np.ndarray, margin: float = COLOUR_MARGIN) -> np.ndarray:
    """(M, 3) colours projected so that background rows are blue-dominant by ``margin`` and the
    others are not blue-dominant (blue at most the larger of red and green, less ``margin``)."""
    rgb = np.array(rgb, np.float64)
    top = np.maximum(rgb[:, 0], rgb[:, 1])
    agent = ~background
    rgb[agent, 2] = np.minimum(rgb[agent, 2], np.maximum(top[agent] - margin, 0.0))
    blue = np.maximum(rgb[background, 2], margin)
    rgb[background, 2] = blue
    rgb[background, :2] = np.minimum(rgb[background, :2], (blue - margin)[:, None])
    return rgb


class JitterNoise:
    """The finished image shifted by (dx, dy) px, |dx|, |dy| <= s x side / 2."""

    def __init__(self, strength: float, dynamic: bool, side: int) -> None:
        self.strength, self.dynamic = strength, dynamic
        self.radius = strength * side / 2
        self._rng: np.random.Generator | None = None
        self._shift = np.zeros(2)
        self._velocity = np.zeros(2)

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng = rng
        if self.dynamic:  # Denoised-MDP's start: near the centre, slowly moving
            self._shift = np.clip(rng.normal(0, self.radius / math.sqrt(2), 2), -self.radius, self.radius)
            self._velocity = rng.normal(0, self.radius / 15, 2)
        else:
            self._shift = rng.uniform(-self.radius, self.radius, 2)

    def advance(self) -> None:
        if not self.dynamic:
            return
        for _ in range(2):  # Denoised-MDP's half steps
            pull = np.linalg.norm(self._shift) >= self.radius
            acceleration = -0.1 * self._shift if pull else self._rng.normal(0, self.radius / 15, 2)
            self._velocity = (self._velocity + acceleration / 2) * math.sqrt(0.9)
            self._shift = np.clip(self._shift + self._velocity / 2, -self.radius, self.radius)

    @property
    def shift(self) -> np.ndarray:
        """(dx, dy) px float64, as applied."""
        return self._shift.copy()

    def apply(self, image: np.ndarray) -> np.ndarray:
        return shift_image(image, self._shift)

    def values(self) -> np.ndarray:
        return self._shift.astype(np.float32)


def shift_image(image: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 shifted right by shift[0] and down by shift[1] px (bilinear, black border)."""
    height, width = image.shape[:2]
    matrix = np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]]])
    return cv2.warpAffine(image, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)


class SensorNoise:
    """Per-pixel Gaussian noise, standard deviation 64 s grey levels per channel."""

    def __init__(self, strength: float, dynamic: bool, shape: tuple[int, int, int]) -> None:
        self.strength, self.dynamic, self.shape = strength, dynamic, shape
        self.std = SENSOR_GREY_LEVELS * strength
        self._rng: np.random.Generator | None = None
        self._pattern: np.ndarray | None = None

    def new_episode(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._pattern = self._draw()

    def _draw(self) -> np.ndarray:
        return self._rng.normal(0.0, self.std, self.shape).astype(np.float32)

    def advance(self) -> None:
        pass  # a dynamic sensor draws at every frame (``noise``), a static one keeps its pattern

    def noise(self) -> np.ndarray:
        """(H, W, 3) float32 grey levels added to the frame shown now."""
        if self.dynamic:
            self._pattern = self._draw()
        return self._pattern

    def values(self) -> np.ndarray:
        return np.array([self.std / 255.0], np.float32)


def add_sensor_noise(image: np.ndarray, noise: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(image + noise), 0, 255).astype(np.uint8)


def compose(layers: dict[str, np.ndarray]) -> np.ndarray:
    """The observation from ``info["layers"]``: the render, the video where the mask says, then the
    shift and the sensor noise when those axes are on."""
    image = layers["render"]
    if "video_frame" in layers:
        image = np.where(layers["background_mask"][..., None], layers["video_frame"][..., None], image)
    if "shift" in layers:
        image = shift_image(image, layers["shift"])
    if "sensor_noise" in layers:
        image = add_sensor_noise(image, layers["sensor_noise"])
    return image
