"""Disentanglement, measured: linear probes of the latents and reconstruction grids.

``probe_agent(agent, env)`` collects episodes with the agent's policy and fits ridge regressions
from the posterior features ([belief, posterior sample]) of s and of z to the true state
(``info["state"]``) and, where the env exposes it, the true noise (``info["noise"]``); it reports
R2 on held-out episodes. ``reconstruction_grid(agent, env, out_png)`` draws observation,
state-decoder image, noise-decoder image and mask of one episode (the paper's appendix table 5);
``reconstruction_numbers(agent, env)`` makes that table measurable against the frame's true
layers (NoisyDMC).
``load_saved_agent(path)`` rebuilds what ``Agent.save(path)`` wrote, through the zoo's table.

The harness runs these at the end of a run and writes ``probe.json``; ``noisy-probe`` (in the
leaderboard package, which knows run directories) runs them on a saved run.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from noisy_control.fileio import atomic_write, read_json

PROBE_SEED = 12345  # reset seed of a probe's first episode: every probe of a run sees the same episodes

# ---------------------------------------------------------------------------------------------
# Episodes


def collect_episodes(agent: Any, env: Any, episodes: int, seed: int = PROBE_SEED) -> dict[str, np.ndarray]:
    """Run the agent's (stochastic) policy for ``episodes`` episodes of equal length.

    Returns obs (E, T, H, W, 3) uint8, action (E, T, A) (a_{t-1}, zero at t = 0, in the model's
    [-1, 1] range), reward (E, T) (r_t, zero at t = 0), is_first (E, T), state (E, T, S) and
    noise (E, T, K) (K = 0 if absent); with an env that gives ``info["layers"]`` (NoisyDMC's
    ``layers=True``) also ``layer_<name>`` (E, T, ...) for each layer.
    """
    runs: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "action", "reward", "state", "noise")}
    layers: dict[str, list[np.ndarray]] = {}
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        action_size = env.action_space.shape[0]
        rows = {"obs": [obs], "action": [np.zeros(action_size, np.float32)], "reward": [np.float32(0)]}
        rows["state"] = [np.asarray(info.get("state", np.zeros(0)), np.float32)]
        rows["noise"] = [np.asarray(info.get("noise", np.zeros(0)), np.float32)]
        episode_layers = {name: [layer] for name, layer in info.get("layers", {}).items()}
        state, done = None, False
        while not done:
            action, state = agent.predict(obs, state, np.array([state is None]), deterministic=False)
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            rows["obs"].append(obs)
            rows["reward"].append(np.float32(reward))
            rows["action"].append(state[-1][0])
            rows["state"].append(np.asarray(info.get("state", np.zeros(0)), np.float32))
            rows["noise"].append(np.asarray(info.get("noise", np.zeros(0)), np.float32))
            for name, layer in info.get("layers", {}).items():
                episode_layers[name].append(layer)
        for key in runs:
            runs[key].append(np.stack(rows[key]))
        for name, frames in episode_layers.items():
            layers.setdefault(f"layer_{name}", []).append(np.stack(frames))
    runs.update(layers)
    length = min(len(r) for r in runs["obs"])  # equal-length episodes; trim defensively
    out = {k: np.stack([r[:length] for r in v]) for k, v in runs.items()}
    out["is_first"] = np.zeros(out["obs"].shape[:2], bool)
    out["is_first"][:, 0] = True
    return out


def latent_features(agent: Any, data: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Per latent part, posterior features [belief, sample] (E, T, F) of the episodes (from t = 0)."""
    device = agent.device

    def tensor(x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.swapaxes(x, 0, 1), device=device)

    with torch.no_grad(), agent._autocast():
        parts = agent.world_model.probe_features(tensor(data["obs"]), tensor(data["action"]), tensor(data["is_first"]))
    return [np.swapaxes(p.float().cpu().numpy(), 0, 1) for p in parts]


# ---------------------------------------------------------------------------------------------
# Probes: a linear one (ridge, strength cross-validated) and a non-linear one (an MLP)

RIDGE_ALPHAS = np.logspace(-3, 3, 13)  # the candidate strengths, chosen by leave-one-out CV


def _fit_predict(kind: str, x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray) -> np.ndarray:
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.linear_model import RidgeCV
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if kind == "linear":
        model = make_pipeline(StandardScaler(), RidgeCV(alphas=RIDGE_ALPHAS))
    else:
        # Small, strongly regularised and early-stopped (on a tenth of the training steps), seeded:
        # held-out episodes punish an MLP that memorises the training ones.
        mlp = MLPRegressor(hidden_layer_sizes=(64, 64), alpha=1.0, max_iter=400, early_stopping=True, random_state=0)
        model = make_pipeline(StandardScaler(), mlp)
    with warnings.catch_warnings():
        # The iteration cap is part of the probe's regularisation, not a failure to report.
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(x_train, y_train)
    return model.predict(x_test).reshape(len(x_test), -1)


def probe_r2(
    x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, y_test: np.ndarray, kind: str = "linear"
) -> tuple[float, list[float | None]]:
    """Held-out R2 of predicting ``y`` (N, K) from ``x`` (N, F): (mean over the dims that vary, per dim).

    Targets are standardised with the training split's statistics, so every dim counts alike; a
    dim that does not vary gets None.
    """
    keep = (y_train.var(0) > 1e-8) & (y_test.var(0) > 1e-8)
    if not keep.any():
        return float("nan"), [None] * y_train.shape[1]
    mean, std = y_train[:, keep].mean(0), y_train[:, keep].std(0)
    prediction = _fit_predict(kind, x_train, (y_train[:, keep] - mean) / std, x_test)
    target = (y_test[:, keep] - mean) / std
    r2 = 1.0 - ((prediction - target) ** 2).mean(0) / target.var(0)
    per_dim: list[float | None] = [None] * y_train.shape[1]
    for index, value in zip(np.flatnonzero(keep), r2, strict=True):
        per_dim[int(index)] = float(value)
    return float(r2.mean()), per_dim


def probe_agent(
    agent: Any, env: Any, episodes: int = 20, train_fraction: float = 0.7, seed: int = PROBE_SEED,
    swap_latents: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """R2 of the true state (and noise) from the features of each latent part, on held-out episodes.

    Keys: ``r2_{target}_from_{part}`` (linear) and ``mlp_r2_{target}_from_{part}`` (non-linear):
    the mean R2 over the target's dims, for target ``state`` and, where the env exposes it,
    ``noise``, and parts ``s`` and ``z`` (agents with one latent: ``s`` only); ``dims_`` before a
    key gives the R2 of each target dim; ``episodes``, ``steps`` (time steps per episode) and
    ``fit_episodes`` (the first ones, the probe's training split). ``swap_latents`` exchanges the roles
    of s and z (a control: a swapped model must fail the disentanglement checks).
    """
    # A private, seeded torch RNG: the same episodes and samples on every call, and the caller's
    # RNG stream (training, resuming) is left untouched.
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        data = collect_episodes(agent, env, episodes, seed)
        parts = latent_features(agent, data)
    names = list(agent.world_model.probe_parts)
    if swap_latents and len(parts) == 2:
        parts = parts[::-1]
    split = _held_out_split(episodes, train_fraction)
    result = _fit_targets(dict(zip(names, parts, strict=True)), data, split)
    result.update(episodes=float(episodes), steps=float(data["obs"].shape[1]), fit_episodes=float(split))
    return result


MIN_PROBE_EPISODES = 2  # the probe holds episodes out: one at least to fit on, one to score on


def probe_episode_count(requested: int) -> int:
    """The episodes a probe asked for ``requested`` runs on (``MIN_PROBE_EPISODES`` at least)."""
    return max(requested, MIN_PROBE_EPISODES)


def probed_on(row: dict[str, Any], requested: int) -> bool:
    """Whether a ``probe.json`` row was fitted on the episodes a probe asked for ``requested`` runs on."""
    return row.get("episodes") == float(probe_episode_count(requested))


def _held_out_split(episodes: int, train_fraction: float) -> int:
    """How many of the first episodes the probe fits on (the others are scored)."""
    split = max(1, round(train_fraction * episodes))
    if split >= episodes:
        raise ValueError(f"need at least 2 episodes to hold some out (got {episodes})")
    return split


def _fit_targets(features: dict[str, np.ndarray], data: dict[str, np.ndarray], split: int) -> dict[str, Any]:
    """Both probes from each part's features (E, T, F) to ``data``'s state and noise (E, T, K),
    fitted on the first ``split`` episodes: ``{r2_,mlp_r2_}{target}_from_{part}`` and their
    ``dims_`` (targets with no dims skipped)."""
    result: dict[str, Any] = {}
    for target in ("state", "noise"):
        y = data[target]
        if y.shape[-1] == 0:
            continue
        for name, x in features.items():
            flat = [a.reshape(-1, a.shape[-1]) for a in (x[:split], y[:split], x[split:], y[split:])]
            for prefix, kind in (("r2_", "linear"), ("mlp_r2_", "mlp")):
                key = f"{prefix}{target}_from_{name}"
                result[key], result[f"dims_{key}"] = probe_r2(*flat, kind=kind)
    return result


def probe_with_cost(
    agent: Any, env: Any, episodes: int, seed: int = PROBE_SEED, grid: Path | None = None
) -> dict[str, Any]:
    """``probe_agent`` and ``reconstruction_numbers`` (and the grid into ``grid``), with what they
    cost: ``probe_seconds`` (wall) and ``probe_cpu_seconds`` (this process)."""
    start, cpu_start = time.perf_counter(), time.process_time()
    numbers = probe_agent(agent, env, episodes=episodes, seed=seed)
    numbers.update(reconstruction_numbers(agent, env))
    if grid is not None:
        reconstruction_grid(agent, env, grid, seed=seed)
    numbers.update(probe_seconds=time.perf_counter() - start, probe_cpu_seconds=time.process_time() - cpu_start)
    return numbers


def supports_probe(agent: Any) -> bool:
    """True for agents with a world model that exposes per-part posterior features."""
    return hasattr(getattr(agent, "world_model", None), "probe_features")


def supports_class(cls: Any) -> bool:
    """True for the zoo's world-model agents: the only ones probed, and the only ones whose
    checkpoints are opened here (tensors with ``weights_only=True``, arrays without pickle)."""
    from agents.kit.agent import WorldModelAgent

    return isinstance(cls, type) and issubclass(cls, WorldModelAgent)


def load_saved_agent(path: str | Path, env: Any | None = None) -> Any:
    """The agent ``save(path)`` wrote, its class found by the saved zoo name (never by a module path)."""
    from agents.zoo import agent_class

    path = Path(path)
    meta_path = path / "agent_config.json"
    if not meta_path.exists():
        raise ValueError(f"{path} holds no agent_config.json: pass a directory a world-model agent's save() wrote")
    meta = read_json(meta_path)
    name = meta.get("agent_name") if isinstance(meta, dict) else None
    if not isinstance(name, str):
        raise ValueError(f"{meta_path} names no agent (agent_name)")
    cls = agent_class(name)
    if not supports_class(cls):
        raise ValueError(f"{meta_path}: agent {name!r} has no world model to probe")
    return cls.load(path, env=env)


# ---------------------------------------------------------------------------------------------
# Reconstruction in numbers: what each decoder draws, against the frame's true layers


def layered_env(env: Any) -> Any | None:
    """A copy of ``env`` that also returns its frame's layers (NoisyDMC's ``layers=True``), or
    None when the env has no such keyword."""
    import gymnasium as gym

    spec = getattr(env, "spec", None)
    keywords = getattr(type(getattr(env, "unwrapped", env)), "KEYWORDS", {})
    if spec is None or "layers" not in keywords:
        return None
    return gym.make(spec.id, **{**spec.kwargs, "layers": True})


def _mse(image: np.ndarray, target: np.ndarray, where: np.ndarray) -> float | None:
    """Mean squared error in [0, 1] units over the pixels ``where`` (..., H, W) of (..., H, W, 3)."""
    if not where.any():
        return None
    return float((((image.astype(np.float64) - target) / 255.0) ** 2)[where].mean())


ACTION_BOUND_MARGIN = 0.01  # an action component this close to -1 or 1 counts as at the bound
# Reconstruction numbers every agent gets on a layered env, added after the first long runs
# finished: a probe.json without one of them gets the numbers it lacks, without refitting its
# probe (leaderboard.probe_cli.add_reconstruction_numbers; ``recon_mask_mean`` comes with them).
ADDED_NUMBERS = frozenset({
    "recon_foreground_share", "recon_foreground_share_at_reset", "recon_actions_at_one_bound",
    "recon_mse_agent_from_mean_render", "recon_mse_video_from_mean_frame",
})  # fmt: skip
RECONSTRUCTION_KEYS = ADDED_NUMBERS | {"recon_mse_observation"}


def lacks_reconstruction_numbers(row: dict[str, Any]) -> bool:
    """Whether a probed run's ``probe.json`` row lacks some of the reconstruction numbers."""
    return bool(row.get("supported")) and not RECONSTRUCTION_KEYS.issubset(row)


def reconstruction_numbers(agent: Any, env: Any, episodes: int = 2, seed: int = 777) -> dict[str, float | None]:
    """How much of the agent and of the video each decoder image draws, on ``episodes`` test
    episodes of an env with true layers (NoisyDMC; {} for other envs).

    Keys (mean squared error per pixel and channel, images in [0, 1]): ``recon_mse_observation``
    (the reconstruction against the observation, every agent); for models that draw a state and a
    noise image, ``recon_mse_agent_from_{state,noise}_image`` (against the true render on the
    pixels the background rule leaves to the agent and the scene's structure: low for the image
    that draws the agent) and ``recon_mse_video_from_{state,noise}_image`` (against the true video
    frame on the background: low for the image that draws the video; absent for ``noiseless``);
    for mask-composing models ``recon_mask_iou``, the intersection over union of the learned mask
    (> 0.5: the state image's pixels) with the true non-background pixels, and ``recon_mask_mean``,
    the mask's mean weight on the state image (an IoU near the foreground share below can be a
    mask of 1 everywhere; this tells it from a mask of 0).

    Beside them, from the episodes alone, what the agent's own policy shows and does there:
    ``recon_foreground_share``, the share of non-background pixels (the agent and the scene's
    structure the video does not replace) over the episodes' frames, and
    ``recon_foreground_share_at_reset`` over their first frames, which no action has moved yet (a
    policy that parks the agent out of the camera's view shows a share far below the reset's); and
    ``recon_actions_at_one_bound``, the share of steps each action component spends at the one
    bound of [-1, 1] it visits more (within ``ACTION_BOUND_MARGIN``), averaged over components and
    episodes: 1 for a constant push, about half or less for a policy whose noise reaches both
    bounds. And the errors of an image that knows nothing of the step: ``recon_mse_agent_from_mean_render``,
    the per-pixel mean of the true renders over the episodes' frames against each frame's render on
    the agent's pixels, and ``recon_mse_video_from_mean_frame``, the same for the video on the
    background (absent for ``noiseless``). A decoder image draws the agent's pose (or the video's
    frame) only where its error is below that: a fixed template of the agent scores it.
    """
    layered = layered_env(env)
    if layered is None:
        return {}
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            data = collect_episodes(agent, layered, episodes, seed)
            images = [decoded_images(agent, data, episode) for episode in range(episodes)]
    finally:
        layered.close()
    stacked = {key: np.stack([image[key] for image in images]) for key in images[0]}
    render, background = data["layer_render"], data["layer_background_mask"]
    agent_pixels = ~background
    out: dict[str, float | None] = {
        "recon_mse_observation": _mse(stacked["reconstruction"], data["obs"], agent_pixels | background),
        "recon_foreground_share": float(agent_pixels.mean()),
        "recon_foreground_share_at_reset": float(agent_pixels[:, 0].mean()),
        "recon_actions_at_one_bound": _at_one_bound(data["action"][:, 1:]),  # t = 0 holds no action
        "recon_mse_agent_from_mean_render": _mse(_mean_frame(render), render, agent_pixels),
    }
    video = np.repeat(data["layer_video_frame"][..., None], 3, -1) if "layer_video_frame" in data else None
    if video is not None:
        out["recon_mse_video_from_mean_frame"] = _mse(_mean_frame(video), video, background)
    if "state" in stacked and "noise" in stacked:
        for name in ("state", "noise"):
            out[f"recon_mse_agent_from_{name}_image"] = _mse(stacked[name], render, agent_pixels)
            if video is not None:
                out[f"recon_mse_video_from_{name}_image"] = _mse(stacked[name], video, background)
    if "mask" in stacked:
        learned = stacked["mask"][..., 0] > 127
        union = (learned | agent_pixels).sum()
        out["recon_mask_iou"] = float((learned & agent_pixels).sum() / union) if union else None
        out["recon_mask_mean"] = float(stacked["mask"][..., 0].mean() / 255.0)
    return out


def _mean_frame(frames: np.ndarray) -> np.ndarray:
    """The per-pixel mean of (E, T, H, W, 3) frames over episodes and time, (1, 1, H, W, 3): it
    broadcasts against the frames in ``_mse`` without a full-size copy."""
    return frames.mean((0, 1), keepdims=True, dtype=np.float64)


def _at_one_bound(actions: np.ndarray) -> float:
    """Mean over episodes and components of the share of steps at the component's more visited
    bound; ``actions`` (E, T, A) in [-1, 1]."""
    high = (actions >= 1.0 - ACTION_BOUND_MARGIN).mean(1)
    low = (actions <= -1.0 + ACTION_BOUND_MARGIN).mean(1)
    return float(np.maximum(high, low).mean())


# ---------------------------------------------------------------------------------------------
# Reconstruction grid


# Rows of the grid and their labels: the observation, the model's reconstruction, then the per-part
# images of agents that have them (state/task and noise/distractor decoders, the mask, TIA's
# distractor-only decoder).
GRID_ROWS = ("observation", "reconstruction", "state", "noise", "mask", "noise_only")
_LABELS = {"observation": "obs", "reconstruction": "recon", "noise_only": "z only"}


def decoded_images(agent: Any, data: dict[str, np.ndarray], episode: int = 0) -> dict[str, np.ndarray]:
    """Decoder images of one episode, (T, H, W, 3) uint8 (the mask (T, H, W, 3) grey), keyed by
    ``GRID_ROWS`` where the agent has them."""
    device = agent.device
    sl = slice(episode, episode + 1)
    tensors = [torch.as_tensor(np.swapaxes(data[k][sl], 0, 1), device=device) for k in ("obs", "action", "is_first")]
    with torch.no_grad(), agent._autocast():
        latents, _, _ = agent.world_model.observe(*tensors)
        images = agent.world_model.decode(agent.world_model.stack(latents))
    out = {"observation": data["obs"][episode]}
    images = {"reconstruction": images["observation"], **{k: v for k, v in images.items() if k != "observation"}}
    for key in GRID_ROWS[1:]:
        if key not in images:
            continue
        img = images[key].float()[:, 0].movedim(-3, -1).cpu().numpy()  # (T, H, W, C)
        img = img if key == "mask" else img + 0.5
        if img.shape[-1] == 1:
            img = np.repeat(img, 3, -1)
        out[key] = (np.clip(img, 0.0, 1.0) * 255).astype(np.uint8)
    return out


def reconstruction_grid(
    agent: Any, env: Any, out_png: str | Path, columns: int = 8, seed: int = PROBE_SEED, scale: int = 3
) -> Path:
    """Write a PNG: rows ``GRID_ROWS`` (those the agent has), columns time steps."""
    import cv2

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        data = collect_episodes(agent, env, 1, seed)
        images = decoded_images(agent, data)
    steps = np.linspace(0, data["obs"].shape[1] - 1, columns).astype(int)
    label_width = 60
    rows = []
    for key in GRID_ROWS:
        if key not in images:
            continue
        row = np.concatenate([np.pad(images[key][t], ((1, 1), (1, 1), (0, 0))) for t in steps], 1)
        row = cv2.resize(row, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        label = np.zeros((row.shape[0], label_width, 3), np.uint8)
        cv2.putText(
            label, _LABELS.get(key, key), (2, row.shape[0] // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1
        )
        rows.append(np.concatenate([label, row], 1))
    grid = np.concatenate(rows, 0)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("OpenCV could not encode the reconstruction grid")
    out_png = Path(out_png)
    atomic_write(out_png, lambda stream: stream.write(encoded.tobytes()))
    return out_png


__all__ = [
    "ACTION_BOUND_MARGIN",
    "ADDED_NUMBERS",
    "PROBE_SEED",
    "RECONSTRUCTION_KEYS",
    "collect_episodes",
    "lacks_reconstruction_numbers",
    "load_saved_agent",
    "probe_agent",
    "reconstruction_grid",
    "reconstruction_numbers",
    "supports_class",
    "supports_probe",
]
