"""Loading a dm_control suite task and the visual patch that makes the blue-screen mask exact.

Only visuals change here (material colours); masses, geometry and every dynamics constant stay
those of the upstream task, which is loaded, never forked.
"""

from __future__ import annotations

from typing import Any

import numpy as np

BACKGROUND_MATERIALS = ("grid",)  # the floor's material; the sky is MuJoCo's skybox (no geom)
SKY_OBJECT_ID = -1  # segmentation renders give object id -1 where nothing was hit


def load_task(domain: str, task: str, seed: int | None = None) -> Any:
    """The upstream dm_control task with an unbounded time limit (we truncate episodes ourselves)."""
    from dm_control import suite

    return suite.load(domain, task, task_kwargs={"random": seed, "time_limit": float("inf")})


def _blue_dominant(rgb: np.ndarray) -> np.ndarray:
    return (rgb[..., 2] > rgb[..., 0]) & (rgb[..., 2] > rgb[..., 1])


def patch_agent_colours(model: Any) -> list[str]:
    """Give every blue-dominant agent colour its red/blue-swapped twin; return what changed.

    Current dm_control ships a blue ``decoration`` (rgba .3 .5 .7, reacher's walls, finger's
    decorations) and a blue ``eye``; under the blue-screen mask they would vanish into the video.
    The older suite used by Denoised-MDP had decoration .7 .5 .3, which the swap restores.
    """
    changed = []
    for index in range(model.nmat):
        name = model.mat(index).name
        if name in BACKGROUND_MATERIALS or not _blue_dominant(model.mat_rgba[index, :3]):
            continue
        model.mat_rgba[index, [0, 2]] = model.mat_rgba[index, [2, 0]]
        changed.append(f"material:{name}")
    for index in range(model.ngeom):
        if model.geom_matid[index] >= 0 or not _blue_dominant(model.geom_rgba[index, :3]):
            continue
        model.geom_rgba[index, [0, 2]] = model.geom_rgba[index, [2, 0]]
        changed.append(f"geom:{model.geom(index).name or index}")
    return changed


def background_geom_ids(model: Any) -> np.ndarray:
    """Ids of the geoms that show the floor (material ``grid``), for segmentation checks."""
    materials = {index for index in range(model.nmat) if model.mat(index).name in BACKGROUND_MATERIALS}
    return np.array([g for g in range(model.ngeom) if model.geom_matid[g] in materials], dtype=np.int64)


def flat_state(observation: dict[str, np.ndarray]) -> np.ndarray:
    """dm_control's observation dict flattened in key order: the true low-dimensional state."""
    return np.concatenate([np.asarray(value, dtype=np.float64).ravel() for value in observation.values()])
