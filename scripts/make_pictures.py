"""Pictures for the README: the six paper tasks in the three variants, a procedural video strip,
one picture of every registered NoisyDMC task (noiseless | diverse | the background rule), and one
picture per paper task of the noise levels (noiseless | distracting easy | medium | hard).

python scripts/make_pictures.py [--out assets] [--only-tasks] [--only-levels]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from noisy_control import registry
from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli
from noisy_control.videos import procedural


def frame_after(env_id: str, steps: int) -> np.ndarray:
    """The observation after ``steps`` seeded random actions from ``reset(seed=0)``: the same seed
    and actions give the same pose in every variant of a task."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    env.close()
    return obs


def variant_grid(out: Path, steps: int = 30) -> None:
    entries = registry.entries("paper")
    figure, axes = plt.subplots(len(entries), 3, figsize=(5.4, 1.9 * len(entries)))
    for row, entry in enumerate(entries):
        for column, variant in enumerate(registry.VARIANTS):
            obs = frame_after(entry.env_id(variant), steps)
            axis = axes[row, column]
            axis.imshow(obs, interpolation="nearest")
            axis.set_xticks([])
            axis.set_yticks([])
            if row == 0:
                axis.set_title(variant, fontsize=10)
            if column == 0:
                axis.set_ylabel(entry.name, fontsize=9)
    figure.tight_layout()
    figure.savefig(out / "dmc_variants.png", dpi=110)
    plt.close(figure)


# Colours of the background-rule panel (noisy_control.dmc.physics.pixel_classes).
CLASS_COLOURS = np.array([[150, 150, 150], [70, 110, 200], [240, 140, 40]], np.uint8)  # structure, background, agent


def task_pictures(out: Path, steps: int = 20, size: int = 64, scale: int = 2) -> list[Path]:
    """``out/<Task>.png`` for every NoisyDMC task: noiseless and diverse after the same seed and
    actions, and the pixel classes of the rule (blue: background, grey: structure, orange: agent)."""
    import cv2

    from noisy_control.dmc import physics as dmc_physics
    from noisy_control.dmc.rendering import KeptCamera

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for entry in registry.entries("dmc"):
        panels = []
        for variant in ("noiseless", "diverse"):
            env = gym.make(entry.env_id(variant), size=size)
            obs, _ = env.reset(seed=0)
            rng = np.random.default_rng(0)
            for _ in range(steps):
                obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            panels.append(obs)
            if variant == "diverse":
                physics = env.unwrapped.physics
                segmentation = KeptCamera(physics, size, size, camera_id=entry.kwargs["camera_id"])
                ids_types = segmentation.segmentation_with_types()
                segmentation.close()
                classes = dmc_physics.pixel_classes(physics.model, ids_types[..., 0], ids_types[..., 1])
                panels.append(CLASS_COLOURS[classes])
            env.close()
        strip = np.concatenate([np.pad(p, ((1, 1), (1, 1), (0, 0)), constant_values=255) for p in panels], 1)
        strip = cv2.resize(strip, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        path = out / f"{entry.name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(strip, cv2.COLOR_RGB2BGR))
        written.append(path)
    return written


LEVEL_COLUMNS = ("noiseless", *registry.DISTRACTING_VARIANTS)


def level_pictures(out: Path, steps: int = 30, scale: int = 3) -> list[Path]:
    """``out/<Task>.png`` for each paper task: noiseless and the three ``distracting-*`` levels
    after the same seed and actions, at default visuals."""
    import cv2

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for entry in registry.entries("paper"):
        if "dmc" not in entry.tags:
            continue
        frames = []
        for variant in LEVEL_COLUMNS:
            obs = frame_after(entry.env_id(variant), steps)
            frames.append(cv2.resize(obs, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST))
        gap = np.full((frames[0].shape[0], 4, 3), 255, np.uint8)
        row = np.concatenate([part for frame in frames for part in (frame, gap)][:-1], axis=1)
        path = out / f"{entry.name}.png"
        cv2.imwrite(str(path), cv2.cvtColor(row, cv2.COLOR_RGB2BGR))
        written.append(path)
    return written


def procedural_strip(out: Path, frames: int = 8, every: int = 20) -> None:
    figure, axes = plt.subplots(2, frames, figsize=(frames * 1.1, 2.5))
    for row, seed in enumerate(((0x7EA1, 0), (0x7EA1, 1))):  # two clips of the training pool
        clip = procedural.generate_clip(seed, (64, 64), length=frames * every)
        for column in range(frames):
            axes[row, column].imshow(clip[column * every], cmap="gray", vmin=0, vmax=255)
            axes[row, column].axis("off")
            if row == 0:
                axes[row, column].set_title(f"t={column * every}", fontsize=7)
    figure.tight_layout()
    figure.savefig(out / "procedural_strip.png", dpi=110)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    return run_cli("make_pictures.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=path_value, default=Path("assets"))
    parser.add_argument("--only-tasks", action="store_true", help="only the per-task pictures")
    parser.add_argument("--only-levels", action="store_true", help="only the noise-level pictures")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    levels = level_pictures(args.out / "levels")
    print(f"wrote {len(levels)} noise-level pictures to {args.out / 'levels'}")
    if args.only_levels:
        return 0
    tasks = task_pictures(args.out / "tasks")
    print(f"wrote {len(tasks)} task pictures to {args.out / 'tasks'}")
    if args.only_tasks:
        return 0
    procedural_strip(args.out)
    variant_grid(args.out)
    print(f"wrote {args.out / 'dmc_variants.png'} and {args.out / 'procedural_strip.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
