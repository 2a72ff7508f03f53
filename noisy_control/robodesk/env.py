"""``NoisyRoboDeskEnv``: push the button that turns the TV green, seen through noisy pixels.

Layers: ``scene`` (robosuite Panda + our desk, button and TV; the kept renderer), ``task`` (hue,
reward, true state), ``distractors`` (TV video, lights, camera, button noise). One decision is
``action_repeat`` sub-steps of 20 ms; one image is rendered per decision. Distractors never touch
the physics: the same seed and actions give the same arm trajectory in every variant.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from noisy_control.conventions import check_choice
from noisy_control.registry import SPLITS, VARIANTS
from noisy_control.robodesk import task as rules
from noisy_control.robodesk.distractors import (
    ButtonNoise,
    CameraJitter,
    LightRig,
    NoiseConfig,
    TVScreen,
    make_pool,
)
from noisy_control.robodesk.render import RENDER_QUALITIES, DeskRenderer
from noisy_control.robodesk.scene import ACTION_DIM, CONTROL_FREQ, DeskWorld
from noisy_control.videos import fixed_clip_for

_STREAMS = ("arm", "video", "lights", "camera", "button")  # one generator each, spawned per reset
ARM_INIT_STD = 0.02  # rad, per joint (robosuite's default initialisation noise, but from our stream)
MAX_SIZE = 480  # MuJoCo's default offscreen buffer is 640 x 480



def _positive_int(name: str, value: Any, low: int = 1, high: int | None = None) -> int:
    integer = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not integer or value < low or (high is not None and value > high):
        bound = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


class NoisyRoboDeskEnv(gym.Env[np.ndarray, np.ndarray]):
    """A Panda arm at a desk; pressing the green button turns the TV green.

    Observation: (size, size, 3) uint8 from one camera over the arm. Action: Box[-1, 1]^4, the
    end-effector's delta position (x, y, z; up to 5 cm per sub-step) and the gripper (-1 open,
    +1 closed), repeated ``action_repeat`` sub-steps with rewards summed. An episode is
    ``episode_length`` sub-steps, ended by truncation. ``info["state"]``: the true state
    (``noisy_control.robodesk.task.STATE_FIELDS``); its parts are also in ``info`` by name.
    Distractor keywords left ``None`` take the variant's setting (see ``NoiseConfig``).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        variant: str = "noiseless",
        split: str = "train",
        size: int = 96,
        action_repeat: int = 2,
        episode_length: int = 1000,
        render_quality: str = "default",
        video_dir: str | Path | None = None,
        video_classes: Sequence[str] | None = None,
        uniform_video: int = 0,
        tv_video: bool | None = None,
        flicker: bool | float | None = None,
        light_swing: bool | float | None = None,
        camera_jitter: bool | float | None = None,
        button_noise: bool | float | None = None,
        render_mode: str | None = None,
    ) -> None:
        check_choice("variant", variant, VARIANTS)
        check_choice("split", split, SPLITS)
        check_choice("render_quality", render_quality, RENDER_QUALITIES)
        check_choice("render_mode", render_mode, [None, "rgb_array"])
        self.size = _positive_int("size", size, 16, MAX_SIZE)
        self.action_repeat = _positive_int("action_repeat", action_repeat)
        self.episode_length = _positive_int("episode_length", episode_length)
        self.noise = NoiseConfig.for_variant(
            variant, tv_video=tv_video, flicker=flicker, light_swing=light_swing, camera_jitter=camera_jitter,
            button_noise=button_noise,
        )
        self._init_kwargs = dict(
            variant=variant, split=split, size=size, action_repeat=action_repeat,
            episode_length=episode_length, render_quality=render_quality, video_dir=video_dir,
            video_classes=video_classes, uniform_video=uniform_video, tv_video=tv_video, flicker=flicker,
            light_swing=light_swing, camera_jitter=camera_jitter, button_noise=button_noise, render_mode=render_mode,
        )
        self.variant, self.split, self.render_mode = variant, split, render_mode

        fixed_clip = _positive_int("uniform_video", uniform_video, 0)
        pool = None
        if self.noise.tv_video:
            pool = make_pool(split, None if video_dir is None else str(video_dir), video_classes)
        self.screen = TVScreen(pool, fixed_clip=fixed_clip_for(variant, split, fixed_clip))
        self.lights = LightRig(self.noise.flicker, self.noise.light_swing)
        self.camera = CameraJitter(self.noise.camera_jitter)
        self.button_noise = ButtonNoise(self.noise.button_noise)

        self.world = DeskWorld()
        self._renderer: DeskRenderer | None = DeskRenderer(self.world, self.size, render_quality)
        self._uploaded: tuple[Any, ...] | None = None  # what the GPU's screen texture shows now

        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)
        self.observation_space = spaces.Box(0, 255, shape=(self.size, self.size, 3), dtype=np.uint8)
        self.metadata = {**self.metadata, "render_fps": round(CONTROL_FREQ / self.action_repeat)}
        self._last_obs: np.ndarray | None = None
        self._last: rules.SubStep | None = None
        self._sub_steps = 0

    # -- what probes and the harness read -------------------------------------------------------
    def noise_setup(self) -> dict[str, Any]:
        """Everything that decides what the agent sees, resolved (video source included)."""
        setup = {key: value for key, value in self._init_kwargs.items() if key != "render_mode"}
        setup.update(self.noise.as_dict())
        setup["videos"] = self.screen.pool.describe() if self.screen.pool is not None else None
        return setup

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # Child seeds come from np_random, so reset() after reset(seed=s) is reproducible too.
        entropy = self.np_random.integers(0, 2**63, size=4).tolist()
        seqs = np.random.SeedSequence(entropy).spawn(len(_STREAMS))
        rngs = {name: np.random.default_rng(seq) for name, seq in zip(_STREAMS, seqs, strict=True)}
        qpos = self.world.home_qpos + rngs["arm"].normal(0.0, ARM_INIT_STD, size=self.world.home_qpos.shape)
        self.world.reset_arm(qpos)
        self.screen.new_episode(rngs["video"])
        self.lights.new_episode(rngs["lights"])
        self.camera.new_episode(rngs["camera"])
        self.button_noise.new_episode(rngs["button"])
        self._sub_steps = 0
        self._last = rules.evaluate(self.world, self.screen.raw_green(), self.button_noise.value)
        self._last_obs = self._observe()
        return self._last_obs.copy(), self._info()

    def step(self, action: np.ndarray):
        if self._last_obs is None or self._last is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._sub_steps >= self.episode_length:
            raise gym.error.ResetNeeded("the episode was truncated; call reset() before stepping again")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action has shape {action.shape}, expected {self.action_space.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action contains NaN or inf: {action}")
        action = np.clip(action, -1.0, 1.0)  # as robosuite's controllers would
        reward = 0.0
        for _ in range(self.action_repeat):
            self.world.substep(action)
            self._sub_steps += 1
            self.screen.advance()
            self.lights.advance()
            self.camera.advance()
            self.button_noise.advance()
            self._last = rules.evaluate(self.world, self.screen.raw_green(), self.button_noise.value)
            reward += self._last.reward
            if self._sub_steps >= self.episode_length:
                break
        truncated = self._sub_steps >= self.episode_length
        self._last_obs = self._observe()
        return self._last_obs.copy(), float(reward), False, bool(truncated), self._info()

    def render(self) -> np.ndarray | None:
        """The last observation (draws no random numbers, renders nothing new)."""
        if self.render_mode != "rgb_array" or self._last_obs is None:
            return None
        return self._last_obs.copy()

    def screen_image(self) -> np.ndarray:
        """(H, W, 3) uint8: the TV's current screen image, hue applied (what G is the mean green of)."""
        if self._last is None:
            raise gym.error.ResetNeeded("call reset() first")
        return self.screen.image(self._last.hue_weight)

    def close(self) -> None:
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None
        if getattr(self, "world", None) is not None:
            self.world.close()

    def __reduce__(self):
        # A fresh env with the same constructor arguments: GL contexts cannot travel between processes.
        return (_rebuild, (self._init_kwargs,))

    # -- internals -----------------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        if self._renderer is None:
            raise RuntimeError("the environment is closed")
        assert self._last is not None
        key = self.screen.state_key(self._last.hue_weight)
        if key != self._uploaded:  # upload only when the screen changed (noiseless: only when pressed)
            self._renderer.upload_screen(self.screen.image(self._last.hue_weight))
            self._uploaded = key
        self.lights.apply(self._renderer.model, self._renderer.data, self.world.light_ids)
        self._renderer.look(*self.camera.pose())
        return self._renderer.render()

    def _info(self) -> dict[str, Any]:
        assert self._last is not None
        world, last = self.world, self._last
        info: dict[str, Any] = {
            "state": rules.true_state(world, last.green),
            "arm_qpos": world.arm_qpos(),
            "gripper_qpos": world.gripper_qpos(),
            "button_depth": last.depth,
            "button_pressed": last.pressed,
            "tv_green": last.green,
            "grip_to_button": last.closeness,
            "hue_weight": last.hue_weight,
            "sub_steps": self._sub_steps,
        }
        if self.screen.pool is not None:
            info["video_index"] = self.screen.clip_index
        return info


def _rebuild(kwargs: dict[str, Any]) -> NoisyRoboDeskEnv:
    return NoisyRoboDeskEnv(**kwargs)
