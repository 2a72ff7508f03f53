"""The probe's reference from the observation's own pixels: what a latent that keeps the frame
as it is would give.

``probe_pixels(env, episodes)`` collects episodes of uniformly random actions and fits the probe
of ``agents.probe`` from each frame's mean-pooled pixels (E, T, F), F = (H / 4) * (W / 4) * 3,
instead of from a latent, to the true state (E, T, S) and noise (E, T, K).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.probe import PROBE_SEED, _fit_targets, _held_out_split

PIXEL_POOL = 4  # mean-pooled blocks of 4x4 pixels: 64x64x3 -> 16x16x3 = 768 features


def pooled_pixels(obs: np.ndarray, pool: int = PIXEL_POOL) -> np.ndarray:
    """(..., H, W, C) uint8 -> (..., H // pool * W // pool * C) float32 in [0, 1], block means."""
    *lead, height, width, channels = obs.shape
    h, w = height // pool, width // pool
    blocks = obs[..., : h * pool, : w * pool, :].reshape(*lead, h, pool, w, pool, channels)
    return (blocks.mean(axis=(-4, -2)) / 255.0).reshape(*lead, -1).astype(np.float32)


def collect_pixel_episodes(env: Any, episodes: int, seed: int = PROBE_SEED) -> dict[str, np.ndarray]:
    """``episodes`` episodes of uniformly random actions (reset seeds ``seed + e``, as
    ``probe_agent``'s; actions from one generator of ``seed``, so the first n episodes of a longer
    collection are those of a collection of n): pooled pixels (E, T, F), state (E, T, S) and
    noise (E, T, K) of every step."""
    rng = np.random.default_rng(seed)
    data: dict[str, list[np.ndarray]] = {"pixels": [], "state": [], "noise": []}
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        rows: dict[str, list[np.ndarray]] = {key: [] for key in data}
        done = False
        while True:
            rows["pixels"].append(pooled_pixels(np.asarray(obs)))
            rows["state"].append(np.asarray(info.get("state", np.zeros(0)), np.float32))
            rows["noise"].append(np.asarray(info.get("noise", np.zeros(0)), np.float32))
            if done:
                break
            action = rng.uniform(env.action_space.low, env.action_space.high).astype(env.action_space.dtype)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        for key in data:
            data[key].append(np.stack(rows[key]))
    length = min(len(x) for x in data["pixels"])
    return {key: np.stack([x[:length] for x in values]) for key, values in data.items()}


def fit_pixels(data: dict[str, np.ndarray], train_fraction: float = 0.7) -> dict[str, float]:
    """The probe's fits from the pooled pixels of ``collect_pixel_episodes`` to the state and the
    noise, on the first ``train_fraction`` of the episodes, scored on the rest."""
    episodes = len(data["pixels"])
    split = _held_out_split(episodes, train_fraction)
    fits = _fit_targets({"pixels": data["pixels"]}, data, split)
    result = {key: value for key, value in fits.items() if not key.startswith("dims_")}
    result.update(episodes=float(episodes), fit_episodes=float(split), pixel_features=float(data["pixels"].shape[-1]))
    return result


def probe_pixels(env: Any, episodes: int = 20, train_fraction: float = 0.7, seed: int = PROBE_SEED) -> dict[str, float]:
    """The probe's reference: the same fits, from the observation's own pooled pixels (one frame,
    no memory, ``pooled_pixels``) instead of a latent, on ``episodes`` episodes of uniformly
    random actions (``collect_pixel_episodes``). What a latent holding the frame as it is would
    give: an upper reference for the noise (the background is in the frame), none for the state
    (velocities are not in one frame).

    Keys as ``probe_agent``'s with the part ``pixels`` (``r2_noise_from_pixels`` ...), and
    ``episodes``, ``fit_episodes``, ``pixel_features``.
    """
    return fit_pixels(collect_pixel_episodes(env, episodes, seed), train_fraction)


__all__ = ["PIXEL_POOL", "collect_pixel_episodes", "fit_pixels", "pooled_pixels", "probe_pixels"]
