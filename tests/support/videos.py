"""Small real video files written with OpenCV, for tests of the file video source."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def write_video(path: Path, frames: int = 12, size: tuple[int, int] = (48, 64), seed: int = 0) -> Path:
    """An mp4 of moving bars whose brightness pattern depends on ``seed``; returns the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    height, width = size
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (width, height))
    assert writer.isOpened(), "OpenCV cannot write mp4v here"
    rng = np.random.default_rng(seed)
    base = rng.integers(30, 220, size=(height, width // 8, 3), dtype=np.uint8).repeat(8, axis=1)
    for index in range(frames):
        writer.write(np.roll(base, 3 * index, axis=1))
    writer.release()
    return path


def kinetics_folder(root: Path, per_split: int = 3, frames: int = 12, class_name: str = "driving_car") -> Path:
    """A Kinetics-400-shaped folder: train/<class>/*.mp4 and val/<class>/*.mp4."""
    for split_index, split in enumerate(("train", "val")):
        for index in range(per_split):
            write_video(root / split / class_name / f"{split}_{index}.mp4", frames, seed=100 * split_index + index)
    return root


def davis_folder(root: Path, sequences: dict[str, int], size: tuple[int, int] = (48, 64)) -> Path:
    """A DAVIS-2017-shaped folder: JPEGImages/480p/<sequence>/00000.jpg ... (frames per sequence)."""
    height, width = size
    for index, (name, frames) in enumerate(sequences.items()):
        folder = root / "JPEGImages" / "480p" / name
        folder.mkdir(parents=True, exist_ok=True)
        rng = np.random.default_rng(index)
        base = rng.integers(30, 220, size=(height, width // 8, 3), dtype=np.uint8).repeat(8, axis=1)
        for frame in range(frames):
            assert cv2.imwrite(str(folder / f"{frame:05d}.jpg"), np.roll(base, 3 * frame, axis=1))
    return root
