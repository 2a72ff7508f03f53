"""Pictures for docs/robodesk.md: the task in each variant, and a scripted button press.

    MUJOCO_GL=egl python scripts/robodesk_pictures.py [--out assets]

Writes ``robodesk_variants.png`` (rows: variants; columns: decisions 0, 8, 16, 24, 32 of a random
policy, as the agent sees them, 96x96 shown 2x) and ``robodesk_press.png`` (the scripted oracle of
``noisy_control.robodesk.task.scripted_press`` in noiseless and diverse, G and reward per frame).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import numpy as np

from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli
from noisy_control.robodesk.env import NoisyRoboDeskEnv
from noisy_control.robodesk.task import scripted_press

SCALE = 2


def _tile(frame: np.ndarray, text: str) -> np.ndarray:
    """(96 S + 18, 96 S, 3) RGB: the frame enlarged (nearest) under a caption bar."""
    big = cv2.resize(frame, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
    bar = np.full((18, big.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, text, (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([bar, big], axis=0)


def _row(tiles: list[np.ndarray], label: str) -> np.ndarray:
    side = np.full((tiles[0].shape[0], 92, 3), 255, np.uint8)
    for k, word in enumerate(label.split()):
        cv2.putText(side, word, (4, 40 + 16 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    gap = np.full((tiles[0].shape[0], 4, 3), 255, np.uint8)
    parts = [side]
    for tile in tiles:
        parts += [tile, gap]
    return np.concatenate(parts, axis=1)


def variants_strip() -> np.ndarray:
    rows = []
    shown = (("noiseless", "train"), ("uniform", "train"), ("diverse", "train"), ("diverse", "test"))
    for variant, split in shown:
        env = NoisyRoboDeskEnv(variant=variant, split=split, episode_length=1000)
        rng = np.random.default_rng(0)
        obs, _ = env.reset(seed=0)
        tiles = []
        for decision in range(33):
            if decision % 8 == 0:
                tiles.append(_tile(obs, f"decision {decision}"))
            obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        env.close()
        rows.append(_row(tiles, f"{variant} ({split})"))
    return np.concatenate(rows, axis=0)


def press_strip() -> np.ndarray:
    rows = []
    for variant in ("noiseless", "diverse"):
        env = NoisyRoboDeskEnv(variant=variant, episode_length=1000)
        obs, info = env.reset(seed=2)
        tiles, reward = [], 0.0
        for decision in range(41):
            if decision in (0, 10, 20, 26, 32, 40):
                tiles.append(_tile(obs, f"t={decision} G={info['tv_green']:.2f} r={reward:.2f}"))
            obs, reward, _, _, info = env.step(scripted_press(env.world))
        env.close()
        rows.append(_row(tiles, f"{variant} press"))
    return np.concatenate(rows, axis=0)


def main(argv: list[str] | None = None) -> int:
    return run_cli("robodesk_pictures.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=path_value, default=Path("assets"))
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, image in (("robodesk_variants.png", variants_strip()), ("robodesk_press.png", press_strip())):
        path = args.out / name
        cv2.imwrite(str(path), image[:, :, ::-1])
        print(f"wrote {path} {image.shape[1]}x{image.shape[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
