"""A uniformly random agent: the floor of every table, and the harness's own test agent.

It implements the whole Agent protocol (build / learn / predict / save / load / config_preset)
without torch, so the harness can be tested end to end in seconds.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

from agents.base import EvalCallback, training_episode_seed
from agents.kit.config import Config
from noisy_control.conventions import action_repeat_of
from noisy_control.fileio import atomic_write_json, read_json


@dataclass(frozen=True)
class RandomConfig(Config):
    """Config of the random agent (nothing to learn: only where its randomness comes from)."""

    seed: int = 0
    """Seed of the action stream (the harness sets it to the run's seed)."""
    deterministic_action: Literal["center", "sample"] = "center"
    """Action of ``predict(deterministic=True)``: "center" (the mean of the uniform policy, the box
    centre) or "sample" (keep sampling: the stochastic policy)."""

    # Nothing to size or tune: every preset the world-model agents have is the same uniform policy,
    # so a set trained with any of them has its random floor (``disentanglement.py --preset cpu``).
    # (tests/agents/test_kit_config.py holds the names to the world-model agents' own).
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        name: {} for name in ("paper", "debug", "cpu", "size-xs", "size-s", "size-m", "size-l", "size-xl")
    }


class RandomAgent:
    """Samples actions uniformly from a Box; ``learn`` only steps the env (exercises the callback)."""

    def __init__(self, config: RandomConfig, low: np.ndarray, high: np.ndarray, repeat: int, env: Any = None):
        self.config = config
        self.env_steps = 0
        self.env = env
        self._low = np.asarray(low, dtype=np.float32)
        self._high = np.asarray(high, dtype=np.float32)
        self._repeat = repeat
        self._rng = np.random.default_rng(config.seed)
        self._streams: list[np.random.Generator | None] = []  # per slot of predict: its episode's actions
        self._episodes = 0  # training episodes begun (each reset with the next seed of the rule)
        self._last_return = float("nan")
        space = getattr(env, "observation_space", None)
        self._obs_ndim = len(space.shape) if getattr(space, "shape", None) is not None else None

    @classmethod
    def config_preset(cls, name: str) -> RandomConfig:
        return RandomConfig.preset(name)

    @classmethod
    def build(cls, env: Any, config: RandomConfig) -> RandomAgent:
        space = env.action_space
        return cls(config, space.low, space.high, action_repeat_of(env), env)

    def _sample(self, batch: int | None = None) -> np.ndarray:
        size = None if batch is None else (batch, *self._low.shape)
        return self._rng.uniform(self._low, self._high, size=size).astype(np.float32)

    def _batch(self, observation: Any, episode_start: Any) -> int | None:
        """N for a batch of N observations (a vector env's), None for one observation."""
        obs = np.asarray(observation)
        if self._obs_ndim is not None:
            return int(obs.shape[0]) if obs.ndim == self._obs_ndim + 1 else None
        starts = None if episode_start is None else np.asarray(episode_start)
        return len(starts) if starts is not None and starts.ndim == 1 and len(starts) > 1 else None

    def predict(
        self,
        observation: np.ndarray,
        state: Any | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any | None]:
        batch = self._batch(observation, episode_start)
        if deterministic and self.config.deterministic_action == "center":
            center = ((self._low + self._high) / 2).astype(np.float32)
            return (center if batch is None else np.tile(center, (batch, 1))), state
        if episode_start is None:
            return self._sample(batch), state
        return self._sample_episodes(np.asarray(observation), np.asarray(episode_start, bool), batch), state

    def _sample_episodes(self, observation: np.ndarray, episode_start: np.ndarray, batch: int | None) -> np.ndarray:
        """One action per slot from that slot's episode stream, seeded at the episode's start by
        the agent's seed and a hash of the episode's first observation. The episode's seed fixes
        that observation, so an evaluation's actions do not depend on how many episodes are played
        side by side, nor in which order (episodes with identical first frames share a stream)."""
        n = 1 if batch is None else batch
        frames = observation.reshape(n, -1)
        starts = episode_start.reshape(n) if episode_start.size == n else np.ones(n, bool)
        if len(self._streams) != n:
            self._streams = [None] * n
        for i in np.flatnonzero(starts):
            self._streams[i] = np.random.default_rng([self.config.seed, zlib.crc32(frames[i].tobytes())])
        actions = np.stack([
            (stream or self._rng).uniform(self._low, self._high).astype(np.float32) for stream in self._streams
        ])  # fmt: skip
        return actions[0] if batch is None else actions

    def metrics(self) -> dict[str, float]:
        return {"episodes": float(self._episodes), "last_train_return": self._last_return}

    def learn(self, total_env_steps: int, callback: EvalCallback | None = None, eval_every: int = 5000) -> None:
        if self.env is None:
            raise ValueError("RandomAgent.learn needs an env: build(env, config) or load(path, env=env)")
        # Next multiple of eval_every after where we are (a resumed agent continues the schedule).
        next_eval = (self.env_steps // eval_every + 1) * eval_every
        self._reset_env()
        episode_return = 0.0
        while self.env_steps < total_env_steps:
            _, reward, terminated, truncated, _ = self.env.step(self._sample())
            self.env_steps += self._repeat
            episode_return += float(reward)
            if terminated or truncated:
                self._last_return, episode_return = episode_return, 0.0
                self._reset_env()
            if self.env_steps >= next_eval or self.env_steps >= total_env_steps:
                next_eval += eval_every
                if callback is not None and callback(self.env_steps, self) is False:
                    return

    def _reset_env(self) -> None:
        # An episode cut short by a save is not resumed: a resumed run begins the next one.
        self.env.reset(seed=training_episode_seed(self.config.seed, self._episodes))
        self._episodes += 1

    def save(self, path: str | Path) -> None:
        state = {
            "config": asdict(self.config),
            "env_steps": self.env_steps,
            "low": self._low.tolist(),
            "high": self._high.tolist(),
            "repeat": self._repeat,
            "rng": self._rng.bit_generator.state,
            "episodes": self._episodes,
        }
        atomic_write_json(path, state)

    @classmethod
    def load(cls, path: str | Path, env: Any | None = None) -> RandomAgent:
        """The agent ``save`` wrote at ``path``; a one-line ValueError naming the file and the key
        for a save that lacks a key, whose ``env_steps`` are no whole number >= 0, or (``env``
        given) whose action box has another shape than the env's."""
        state = read_json(path)
        if not isinstance(state, dict):
            raise ValueError(f"{path}: not what the random agent's save() writes (not a JSON object)")
        missing = [key for key in _SAVED_KEYS if key not in state]
        if missing:
            raise ValueError(
                f"{path}: no {missing[0]!r} (the random agent's save() writes {', '.join(_SAVED_KEYS)}); "
                "pass a file RandomAgent.save wrote, such as a run's checkpoints/step_N/agent"
            )
        for key in ("env_steps", "episodes", "repeat"):
            value = state[key]
            if isinstance(value, bool) or not isinstance(value, int) or value < (1 if key == "repeat" else 0):
                least = 1 if key == "repeat" else 0
                raise ValueError(f"{path}: {key} {value!r} is not a whole number >= {least}")
        if not isinstance(state["config"], dict):
            raise ValueError(f"{path}: config is not an object")
        low, high = np.array(state["low"], dtype=np.float32), np.array(state["high"], dtype=np.float32)
        if low.shape != high.shape:
            raise ValueError(f"{path}: low has shape {low.shape} where high has {high.shape}")
        space = getattr(env, "action_space", None)
        if env is not None and getattr(space, "shape", None) is not None:
            if low.shape != tuple(space.shape):
                raise ValueError(
                    f"{path}: its action box has shape {low.shape} where the env's action space has "
                    f"{tuple(space.shape)}; evaluate it on the env it was saved from"
                )
            env_low, env_high = np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)
            if not (np.array_equal(low, env_low) and np.array_equal(high, env_high)):
                raise ValueError(
                    f"{path}: its action box [{low.tolist()}, {high.tolist()}] is not the env's action space "
                    f"[{env_low.tolist()}, {env_high.tolist()}]; evaluate it on the env it was saved from"
                )
        config = RandomConfig(**state["config"])
        agent = cls(config, low, high, state["repeat"], env)
        agent.env_steps = state["env_steps"]
        try:
            agent._rng.bit_generator.state = state["rng"]
        except (TypeError, ValueError, KeyError) as error:
            raise ValueError(f"{path}: rng is not a numpy bit generator's state ({error})") from None
        agent._episodes = state["episodes"]
        return agent


_SAVED_KEYS = ("config", "env_steps", "low", "high", "repeat", "rng", "episodes")
"""The keys ``RandomAgent.save`` writes, each needed by ``load``."""
