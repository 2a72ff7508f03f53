"""Background videos: the embedded procedural source and real files, cached as uint8 clips."""

from noisy_control.videos.files import VideoSourceError
from noisy_control.videos.pool import (
    MAX_PROCEDURAL_CLIPS,
    MAX_VIDEO_SIZE,
    PROCEDURAL_POOL_MEMORY,
    VIDEO_DIR_ENV_VAR,
    VIDEO_SIZE_COST,
    VideoPool,
    check_video_keywords,
    fixed_clip_for,
)

__all__ = [
    "MAX_PROCEDURAL_CLIPS",
    "MAX_VIDEO_SIZE",
    "PROCEDURAL_POOL_MEMORY",
    "VIDEO_DIR_ENV_VAR",
    "VIDEO_SIZE_COST",
    "VideoPool",
    "VideoSourceError",
    "check_video_keywords",
    "fixed_clip_for",
]
