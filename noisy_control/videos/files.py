"""Real video files (Kinetics-400 or any folder), decoded with OpenCV into grey or RGB clips."""

from __future__ import annotations

import difflib
import hashlib
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".webm", ".mov", ".m4v")
DEFAULT_CLASSES = ("driving_car", "driving car")  # the paper's Kinetics-400 class, both spellings
KINETICS_SPLITS = {"train": "train", "test": "val"}
TEST_FRACTION_DENOMINATOR = 5  # flat folders: 1 file in 5 (by name hash) is a test video
MAX_FRAMES = 1000  # frames kept per clip: one per control step of a full episode


class VideoSourceError(ValueError):
    """A video folder that cannot give clips; the message says what to set or run."""


HOW_TO_FIX = (
    "Pass video_dir=PATH to gymnasium.make (or set NOISY_CONTROL_VIDEO_DIR=PATH) to a folder of videos "
    "(Kinetics-400 layout train/<class>/*.mp4 and val/<class>/*.mp4, or a flat folder), then run "
    "`noisy-control videos prepare --video-dir PATH` to decode them once; leave both unset to use the "
    "embedded procedural videos."
)


def _videos_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() in VIDEO_SUFFIXES and p.is_file())


def is_kinetics_layout(video_dir: Path) -> bool:
    return all((video_dir / sub).is_dir() for sub in KINETICS_SPLITS.values())


def stable_split(path: Path) -> str:
    """``test`` for one file name in five, chosen by a hash that never changes between runs."""
    digest = hashlib.sha1(path.name.encode()).digest()
    return "test" if digest[0] % TEST_FRACTION_DENOMINATOR == 0 else "train"


def list_video_files(video_dir: str | Path, split: str, classes: Sequence[str] | None = None) -> list[Path]:
    """The files of one split. Kinetics layout: ``train``/``val`` class folders; else a hash split."""
    root = Path(video_dir).expanduser()
    if not root.is_dir():
        raise VideoSourceError(f"video folder {str(root)!r} does not exist. {HOW_TO_FIX}")
    if is_kinetics_layout(root):
        split_dir = root / KINETICS_SPLITS[split]
        wanted = tuple(classes) if classes else DEFAULT_CLASSES
        found = [split_dir / name for name in wanted if (split_dir / name).is_dir()]
        if not found:
            available = sorted(p.name for p in split_dir.iterdir() if p.is_dir())
            close = difflib.get_close_matches(wanted[0], available, n=5, cutoff=0.4)
            raise VideoSourceError(
                f"no class folder {list(wanted)} in {split_dir}; close matches: {close or available[:10]}. "
                "Choose classes with video_classes=[...] (or --video-classes)."
            )
        files = [path for folder in found for path in _videos_in(folder)]
    else:
        files = [path for path in _videos_in(root) if stable_split(path) == split]
    if not files:
        raise VideoSourceError(f"no video files for split {split!r} under {root}. {HOW_TO_FIX}")
    return files


def _center_crop(frame: np.ndarray, aspect: float) -> np.ndarray:
    """Crop to the target width/height ratio so resizing does not squash the picture."""
    height, width = frame.shape[:2]
    if width / height > aspect:
        new_width = round(height * aspect)
        start = (width - new_width) // 2
        return frame[:, start : start + new_width]
    new_height = round(width / aspect)
    start = (height - new_height) // 2
    return frame[start : start + new_height]


def decode_clip(path: str | Path, size: tuple[int, int], color: bool, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Decode a video: (T, H, W) uint8 grey or (T, H, W, 3) uint8 RGB; raises VideoSourceError."""
    height, width = size
    capture = cv2.VideoCapture(str(path))
    frames = []
    try:
        while capture.isOpened() and len(frames) < max_frames:
            ok, frame = capture.read()
            if not ok:
                break
            frame = cv2.resize(_center_crop(frame, width / height), (width, height), interpolation=cv2.INTER_AREA)
            code = cv2.COLOR_BGR2RGB if color else cv2.COLOR_BGR2GRAY
            frames.append(cv2.cvtColor(frame, code))
    finally:
        capture.release()
    if not frames:
        raise VideoSourceError(f"could not decode any frame of {path}")
    return np.stack(frames)
