"""A run's reconstruction grid copied into a report's plots folder or a page's assets.

Only pixels leave the run folder: the grid is copied when it is a regular file inside its run
directory (a link could copy any file of the machine), decoded with OpenCV and written again as a
PNG (maximum compression), so a file that is no image, or a crafted one, never reaches a report.
Both outputs (``noisy-leaderboard --plots`` and the HTML page) copy through ``copy_grid`` and say
the same thing about a grid they do not copy. The PNG's header is read before its pixels: a
small file can hold a grid of billions of pixels, which decoding would hold in memory and a page
would pass on at full size.
"""

from __future__ import annotations

import struct
from pathlib import Path

from leaderboard.rundir import RunDir

MAX_GRID_SIDE = 4096
"""Pixels a side of a grid a report copies: the probe's grids of 64 px frames are about 1650 x 990,
of 96 px frames about 2500 x 1500."""
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's header (its IHDR chunk), None when the file is no PNG."""
    with path.open("rb") as file:
        head = file.read(24)
    if len(head) < 24 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def copy_grid(run_dir: RunDir, destination: Path) -> str:
    """``run_dir``'s ``reconstruction.png`` decoded and written to ``destination``: '' when done
    (or when the run has no grid: check ``has_grid`` first), else why not, in a few words."""
    import cv2

    grid = run_dir.grid_path
    try:
        inside = grid.resolve().parent == run_dir.root.resolve()
        if grid.is_symlink() or not grid.is_file() or not inside:
            return "reconstruction.png is a link or not a regular file"
        size = png_size(grid)
        if size is None:
            return "reconstruction.png is no PNG"
        if max(size) > MAX_GRID_SIDE:
            return f"reconstruction.png is {size[0]} x {size[1]} px, over the {MAX_GRID_SIDE} px a side reports copy"
        image = cv2.imread(str(grid), cv2.IMREAD_COLOR)
        if image is None:
            return "reconstruction.png is no image OpenCV can read"
        if not cv2.imwrite(str(destination), image, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            return f"reconstruction.png could not be written to {destination}"
    except (OSError, cv2.error) as error:
        first = str(error).strip().splitlines()[-1:] or [type(error).__name__]
        return f"reconstruction.png unreadable ({first[0][:120]})"
    return ""


def has_grid(run_dir: RunDir) -> bool:
    """Whether the run folder has an entry named ``reconstruction.png`` (a link to nothing too)."""
    return run_dir.grid_path.exists() or run_dir.grid_path.is_symlink()
