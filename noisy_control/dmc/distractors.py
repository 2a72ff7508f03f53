"""The distractor of NoisyDMC: grey video frames replace the blue sky and floor (Denoised-MDP's rule).

``VideoBackground`` follows the package's distractor protocol (``noisy_control.envbase.Distractor``):
``new_episode(rng)`` draws the episode's clip and start frame from the one stream it is handed,
``advance()`` moves one frame per control step. Nothing here touches the physics.
"""

from __future__ import annotations

import cv2
import numpy as np

from noisy_control.videos import VideoPool

THUMBNAIL_SIDE = 8  # pixels of the grey thumbnail in info["noise"]: coarse, so a model can predict it


def blue_screen_mask(image: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose blue channel beats both red and green (the sky and the floor).

    Exact only once agent colours are patched (noisy_control.dmc.physics.patch_agent_colours).
    """
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    return (blue > red) & (blue > green)


class VideoBackground:
    """Plays one clip per episode behind the agent, one frame per control step, looping.

    ``fixed_clip`` set: every episode shows that clip of the pool (the ``uniform`` variant);
    otherwise each episode draws a clip (``diverse``, and every test split). The start frame is
    random per episode, from a child stream of its own: the uniform and diverse variants of one
    seed start their clips at the same frame.
    """

    def __init__(self, pool: VideoPool, fixed_clip: int | None = None) -> None:
        pool.check_fixed_clip(fixed_clip)
        self.pool = pool
        self.fixed_clip = fixed_clip
        self.clip_index = -1
        self._clip: np.ndarray | None = None
        self._frame = 0

    def new_episode(self, rng: np.random.Generator) -> None:
        choice_rng, start_rng = rng.spawn(2)
        self.clip_index = self.pool.episode_clip_index(choice_rng, self.fixed_clip)
        self._clip = self.pool.clip(self.clip_index)
        self._frame = int(start_rng.integers(len(self._clip)))

    def advance(self) -> None:
        self._frame += 1

    def current_frame(self) -> np.ndarray:
        """(H, W) uint8 grey frame shown now."""
        if self._clip is None:
            raise RuntimeError("VideoBackground.new_episode must be called before drawing")
        return self._clip[self._frame % len(self._clip)]

    def thumbnail(self, side: int = THUMBNAIL_SIDE) -> np.ndarray:
        """(side * side,) float32 in [0, 1]: the frame shown now, area-averaged (the noise target)."""
        small = cv2.resize(self.current_frame(), (side, side), interpolation=cv2.INTER_AREA)
        return small.reshape(-1).astype(np.float32) / 255.0

    def composite(self, image: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image with its background pixels (``mask``, default the blue-screen rule
        on ``image``) replaced by the current grey frame."""
        mask = blue_screen_mask(image) if mask is None else mask
        return np.where(mask[..., None], self.current_frame()[..., None], image)
