"""``NoisyDMCEnv``: a dm_control suite task as a Gymnasium pixel env with a video background.

Layers: ``physics`` (upstream task, visual patch, true state), ``rendering`` (one kept camera),
``distractors.background`` (the video). The variant picks the background; nothing here changes
the task's dynamics, so the same seed and actions give the same ``info["state"]`` in every variant.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from noisy_control.conventions import check_choice
from noisy_control.distractors import VideoBackground
from noisy_control.dmc import physics as dmc_physics
from noisy_control.dmc.rendering import RENDER_QUALITIES, KeptCamera, configure_quality
from noisy_control.registry import DMC_SUITE_TASKS, SPLITS, VARIANTS
from noisy_control.videos import VideoPool, fixed_clip_for

_STREAMS = ("physics", "video_choice", "video_start")  # one generator each, spawned per reset



def _as_size(size: int | Sequence[int]) -> tuple[int, int]:
    height, width = (size, size) if isinstance(size, int | np.integer) else tuple(size)
    if int(height) <= 0 or int(width) <= 0:
        raise ValueError(f"size must be positive, got {size!r}")
    return int(height), int(width)


class NoisyDMCEnv(gym.Env[np.ndarray, np.ndarray]):
    """A dm_control task seen through pixels, optionally over video backgrounds.

    Observation: (H, W, 3) uint8, channel-last, from camera ``camera_id``. Action: Box[-1, 1]
    mapped linearly onto the task's action spec, repeated ``action_repeat`` control steps with
    rewards summed. An episode is ``episode_length`` control steps, ended by truncation.
    ``info["state"]``: the flattened dm_control observation (true low-dimensional state).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        domain: str,
        task: str,
        variant: str = "noiseless",
        split: str = "train",
        size: int | Sequence[int] = 64,
        camera_id: int = 0,
        action_repeat: int = 2,
        episode_length: int = 1000,
        render_quality: str = "default",
        video_dir: str | Path | None = None,
        video_classes: Sequence[str] | None = None,
        uniform_video: int = 0,
        procedural_videos: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        tasks = [f"{d}/{t}" for d, t in DMC_SUITE_TASKS]
        check_choice("dm_control task", f"{domain}/{task}", tasks)
        check_choice("variant", variant, VARIANTS)
        check_choice("split", split, SPLITS)
        check_choice("render_quality", render_quality, RENDER_QUALITIES)
        check_choice("render_mode", render_mode, [None, "rgb_array"])
        if int(action_repeat) < 1 or int(episode_length) < 1:
            raise ValueError(f"action_repeat and episode_length must be >= 1, got {action_repeat}, {episode_length}")
        self._init_kwargs = dict(
            domain=domain, task=task, variant=variant, split=split, size=size, camera_id=camera_id,
            action_repeat=action_repeat, episode_length=episode_length, render_quality=render_quality,
            video_dir=video_dir, video_classes=video_classes, uniform_video=uniform_video,
            procedural_videos=procedural_videos, render_mode=render_mode,
        )
        self.domain, self.task_name, self.variant, self.split = domain, task, variant, split
        self.action_repeat, self.episode_length = int(action_repeat), int(episode_length)
        self.render_mode = render_mode
        self.size = _as_size(size)

        self._env = dmc_physics.load_task(domain, task)
        configure_quality(self._env.physics, render_quality)
        self.background: VideoBackground | None = None
        if variant != "noiseless":
            dmc_physics.patch_agent_colours(self._env.physics.model)
            pool = VideoPool.create(split, self.size, color=False, video_dir=video_dir, classes=video_classes,
                                   procedural_pool_size=procedural_videos)
            self.background = VideoBackground(pool, fixed_clip=fixed_clip_for(variant, split, uniform_video))
        # The camera (and its GL context) is made at the first render, not here: vector envs build
        # a throwaway env in the parent before forking, and a forked GL context deadlocks.
        self._camera: KeptCamera | None = None
        self._camera_id = camera_id

        spec = self._env.action_spec()
        self._action_low = spec.minimum.astype(np.float64)
        self._action_high = spec.maximum.astype(np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=spec.shape, dtype=np.float32)
        self.observation_space = spaces.Box(0, 255, shape=(*self.size, 3), dtype=np.uint8)
        decision_seconds = self._env.control_timestep() * self.action_repeat
        self.metadata = {**self.metadata, "render_fps": round(1.0 / decision_seconds)}
        self._last_obs: np.ndarray | None = None
        self._control_steps = 0

    # -- what the disentanglement probes and the harness read ---------------------------------
    @property
    def physics(self) -> Any:
        """The dm_control ``Physics`` of the task (named measurements live here)."""
        return self._env.physics

    @property
    def dm_env(self) -> Any:
        return self._env

    def noise_setup(self) -> dict[str, Any]:
        """Everything that decides what the agent sees, resolved (video source included)."""
        setup = {key: value for key, value in self._init_kwargs.items() if key != "render_mode"}
        setup["size"] = list(self.size)
        setup["videos"] = self.background.pool.describe() if self.background else None
        return setup

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # Child seeds come from np_random, so reset() after reset(seed=s) is reproducible too.
        entropy = self.np_random.integers(0, 2**63, size=4).tolist()
        streams = dict(zip(_STREAMS, np.random.SeedSequence(entropy).spawn(len(_STREAMS)), strict=True))
        self._env.task._random = np.random.RandomState(np.random.MT19937(streams["physics"]))
        timestep = self._env.reset()
        if self.background is not None:
            self.background.reset(np.random.default_rng(streams["video_choice"]),
                                  np.random.default_rng(streams["video_start"]))
        self._control_steps = 0
        self._last_obs = self._observe()
        return self._last_obs.copy(), self._info(timestep.observation)

    def step(self, action: np.ndarray):
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._control_steps >= self.episode_length:
            raise gym.error.ResetNeeded("the episode was truncated: call reset() before stepping again")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action has shape {action.shape}, expected {self.action_space.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action contains NaN or inf: {action}")
        scaled = self._action_low + (np.clip(action, -1.0, 1.0) + 1.0) * 0.5 * (self._action_high - self._action_low)
        reward, terminated = 0.0, False
        for _ in range(self.action_repeat):
            timestep = self._env.step(scaled)
            reward += timestep.reward or 0.0
            self._control_steps += 1
            if self.background is not None:
                self.background.advance(1)
            if timestep.last():  # only tasks with a termination rule (e.g. lqr) get here
                terminated = timestep.discount == 0.0
                break
            if self._control_steps >= self.episode_length:
                break
        truncated = not terminated and self._control_steps >= self.episode_length
        self._last_obs = self._observe()
        return self._last_obs.copy(), float(reward), bool(terminated), bool(truncated), self._info(timestep.observation)

    def render(self) -> np.ndarray | None:
        """The last observation (draws no random numbers, renders nothing new)."""
        if self.render_mode != "rgb_array":
            return None
        return None if self._last_obs is None else self._last_obs.copy()

    def close(self) -> None:
        if getattr(self, "_camera", None) is not None:
            self._camera.close()
            self._camera = None

    def __reduce__(self):
        # A fresh env with the same constructor arguments: GL contexts cannot travel between processes.
        return (_rebuild, (self._init_kwargs,))

    # -- internals -----------------------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        if self._camera is None:
            self._camera = KeptCamera(self._env.physics, *self.size, camera_id=self._camera_id)
        image = self._camera.render()
        return image if self.background is None else self.background.composite(image)

    def _info(self, observation: dict[str, np.ndarray]) -> dict[str, Any]:
        info: dict[str, Any] = {"state": dmc_physics.flat_state(observation), "control_steps": self._control_steps}
        if self.background is not None:
            info["video_index"] = self.background.clip_index
        return info


def _rebuild(kwargs: dict[str, Any]) -> NoisyDMCEnv:
    return NoisyDMCEnv(**kwargs)
