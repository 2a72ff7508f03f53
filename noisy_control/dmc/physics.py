"""Loading a dm_control suite task, the visual patch that makes the blue-screen mask exact, and
the rule that says which pixels are background, structure or agent.

Only visuals change here (material colours); masses, geometry and every dynamics constant stay
those of the upstream task, which is loaded, never forked.

The background rule (the same for every domain): the sky (MuJoCo's skybox, no object), every
geom with the floor's material ``grid`` (floors, and the grid walls of manipulator and stacker),
the backdrop plane of material ``background`` (manipulator, stacker) and every height field (the
terrain of quadruped escape) are **background**: the noisy variants show the video there. Other
static geoms of the world body (arena walls of reacher, point mass, dog fetch and quadruped
fetch; cartpole's rail; targets fixed in the world) are **structure**: they keep their colour (a
blue-dominant one swapped red/blue, so the mask spares it). Geoms and skins of moving bodies are
the **agent** (and the objects it moves).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

BACKGROUND_MATERIALS = ("grid", "background")  # floors/grid walls and the backdrop plane
SKY_OBJECT_ID = -1  # segmentation renders give object id -1 where nothing was hit
_GEOM, _SKIN = int(mujoco.mjtObj.mjOBJ_GEOM), int(mujoco.mjtObj.mjOBJ_SKIN)
_HFIELD = int(mujoco.mjtGeom.mjGEOM_HFIELD)
STRUCTURE, BACKGROUND, AGENT = 0, 1, 2  # pixel classes of ``pixel_classes``

# Actuators without control limits (lqr) report +-1e10; [-1, 1] is mapped onto this many units
# (newtons for lqr's sliders) instead, so an action of 0.5 means 0.5, not 5e9.
UNBOUNDED_ACTION_LIMIT = 1.0
_UNBOUNDED = 1e6  # bounds beyond this (or not finite) count as "no limit"


# dm_control seeds a task's RandomState with this at load; the env replaces that RandomState at
# every reset. lqr also draws its model (random springs, dampers and actuated joints) from it at
# load, so a fixed value gives every lqr env the same model, as same-seed determinism needs.
MODEL_SEED = 0


def load_task(domain: str, task: str, seed: int | None = MODEL_SEED) -> Any:
    """The upstream dm_control task with an unbounded time limit (we truncate episodes ourselves)."""
    from dm_control import suite

    return suite.load(domain, task, task_kwargs={"random": seed, "time_limit": float("inf")})


def action_bounds(spec: Any) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float64 of an action spec, unbounded entries replaced by +-UNBOUNDED_ACTION_LIMIT."""
    low, high = np.asarray(spec.minimum, np.float64).copy(), np.asarray(spec.maximum, np.float64).copy()
    low[~np.isfinite(low) | (low <= -_UNBOUNDED)] = -UNBOUNDED_ACTION_LIMIT
    high[~np.isfinite(high) | (high >= _UNBOUNDED)] = UNBOUNDED_ACTION_LIMIT
    return low, high


def _blue_dominant(rgb: np.ndarray) -> np.ndarray:
    return (rgb[..., 2] > rgb[..., 0]) & (rgb[..., 2] > rgb[..., 1])


def background_geoms(model: Any) -> np.ndarray:
    """(ngeom,) bool: geoms that are background by the module's rule."""
    materials = {index for index in range(model.nmat) if model.mat(index).name in BACKGROUND_MATERIALS}
    return np.array(
        [model.geom_matid[g] in materials or model.geom_type[g] == _HFIELD for g in range(model.ngeom)], dtype=bool
    )


def background_geom_ids(model: Any) -> np.ndarray:
    """Ids of the background geoms, for segmentation checks."""
    return np.flatnonzero(background_geoms(model))


def patch_agent_colours(model: Any) -> list[str]:
    """Give every blue-dominant non-background colour its red/blue-swapped twin; return what changed.

    Current dm_control ships a blue ``decoration`` (rgba .3 .5 .7: reacher's and point mass's
    walls, finger's decorations) and a blue ``eye``; under the blue-screen mask they would vanish
    into the video. The older suite used by Denoised-MDP had decoration .7 .5 .3, which the swap
    restores. Background materials and geoms (the terrain too) stay blue: the mask replaces them.
    """
    changed = []
    background = background_geoms(model)
    for index in range(model.nmat):
        name = model.mat(index).name
        if name in BACKGROUND_MATERIALS or not _blue_dominant(model.mat_rgba[index, :3]):
            continue
        model.mat_rgba[index, [0, 2]] = model.mat_rgba[index, [2, 0]]
        changed.append(f"material:{name}")
    for index in range(model.ngeom):
        if background[index] or model.geom_matid[index] >= 0 or not _blue_dominant(model.geom_rgba[index, :3]):
            continue
        model.geom_rgba[index, [0, 2]] = model.geom_rgba[index, [2, 0]]
        changed.append(f"geom:{model.geom(index).name or index}")
    return changed


def pixel_classes(model: Any, object_ids: np.ndarray, object_types: np.ndarray) -> np.ndarray:
    """(H, W) int8 STRUCTURE / BACKGROUND / AGENT of a segmentation render (ids and types)."""
    background = background_geoms(model)
    moving = np.asarray(model.geom_bodyid) != 0
    is_geom = (object_types == _GEOM) & (object_ids >= 0)
    ids = np.where(is_geom, object_ids, 0)
    classes = np.full(object_ids.shape, STRUCTURE, dtype=np.int8)
    classes[object_ids == SKY_OBJECT_ID] = BACKGROUND
    classes[is_geom & background[ids]] = BACKGROUND
    classes[(is_geom & moving[ids]) | (object_types == _SKIN)] = AGENT
    return classes


def flat_state(observation: dict[str, np.ndarray]) -> np.ndarray:
    """dm_control's observation dict flattened in key order: the true low-dimensional state."""
    return np.concatenate([np.asarray(value, dtype=np.float64).ravel() for value in observation.values()])
