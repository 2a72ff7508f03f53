"""Physics and scene of NoisyRoboDesk: our own desk, sprung button and TV around robosuite's Panda.

The scene is generated here as MJCF text (nothing copied from the original RoboDesk), merged by
robosuite with its Panda arm and gripper, and stepped by robosuite's OSC controller (position
deltas, rotation held). World frame (metres): the desk top is the plane z = ``DESK_TOP``, the arm's
base sits behind the desk at negative x, the TV stands at the far (positive x) edge, the button on
the desk within reach. ``DeskRenderer`` is the one kept camera and owns the screen texture's upload.
"""

from __future__ import annotations

import logging
import os
import tempfile
from collections import OrderedDict
from typing import Any

import mujoco
import numpy as np


class _QuietRobosuiteImport(logging.Filter):
    """Drops robosuite's import-time warnings about extras we do not use; keeps everything else."""

    NOISE = ("robosuite_models", "mink-based whole-body IK", "private macro file", "setup_macros.py")

    def filter(self, record: logging.LogRecord) -> bool:
        return not any(noise in record.getMessage() for noise in self.NOISE)


_ROBOSUITE_LOG = logging.getLogger("robosuite_logs")  # robosuite adds its handler to this logger at import
_ROBOSUITE_LOG.addFilter(_QuietRobosuiteImport())

try:
    import robosuite  # noqa: F401
except ImportError as error:  # pragma: no cover - depends on the install
    raise ImportError(
        "NoisyRoboDesk needs robosuite: pip install 'noisy-control[robodesk]' "
        "(robosuite==1.5.1 with mujoco==3.8.1, opencv-python==5.1.0.95)"
    ) from error
from robosuite.controllers import load_composite_controller_config  # noqa: E402
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import Arena  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402

_ROBOSUITE_LOG.setLevel(logging.WARNING)  # robosuite logs every controller load at INFO

DESK_TOP = 0.80  # z of the desk surface
DESK_HALF = (0.40, 0.60, 0.025)  # half sizes of the desk top (x, y, z)
BUTTON_XY = (0.02, 0.22)  # button centre on the desk
BUTTON_TRAVEL = 0.012  # how far the cap can be pushed down (m)
PRESS_DEPTH = 0.005  # depth counted as "pressed" (the original's 5 mm hue scale)
CAP_REST_Z = 0.026 + 0.01  # height of the cap's top above the desk when released
BUTTON_REST_TOP = np.array([*BUTTON_XY, DESK_TOP + CAP_REST_Z])  # world position of the released cap's top
TV_CENTRE = (0.50, -0.20, 1.10)  # centre of the screen
TV_HALF = (0.24, 0.12)  # half width (y) and half height (z) of the screen: 2:1 like the texture
SCREEN_TEX = (60, 120)  # screen texture (height, width): two 60x60 video strips side by side (the original's)

ARM_BASE = (-0.51, 0.0, 0.912)  # where the arm's base sits (robosuite's Panda-on-mount height)

# Sub-step = one robosuite control step: 10 physics steps of robosuite's 2 ms = 20 ms (original: 10 x 2 ms).
CONTROL_FREQ = 50


def _f(values: Any) -> str:
    return " ".join(f"{float(v):.5g}" for v in np.atleast_1d(values))


def scene_mjcf() -> str:
    """The MJCF text of the arena: floor, walls, desk, button, TV, three directional lights."""
    dx, dy, dz = DESK_HALF
    bx, by = BUTTON_XY
    tx, ty, tz = TV_CENTRE
    tw, th = TV_HALF
    legs = "".join(
        f'<geom name="desk_leg{i}" type="box" size="0.025 0.025 {(DESK_TOP - 2 * dz) / 2:.4f}" '
        f'pos="{sx * (dx - 0.05):.3f} {sy * (dy - 0.05):.3f} {-(DESK_TOP - 2 * dz) / 2 - dz:.4f}" '
        'material="desk_leg_mat" group="1" contype="0" conaffinity="0"/>'
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    )
    lights = "".join(
        f'<light name="light{i}" directional="true" castshadow="false" '
        f'pos="0 0 3" dir="{_f(d)}" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1" ambient="0.1 0.1 0.1"/>'
        for i, d in enumerate(LIGHT_BASE_DIRS)
    )
    return f"""<mujoco model="noisy_desk">
  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" width="64" height="64"
             rgb1="0.42 0.40 0.38" rgb2="0.36 0.34 0.32"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8" specular="0" shininess="0"/>
    <material name="wall_mat" rgba="0.72 0.70 0.66 1" specular="0" shininess="0"/>
    <material name="desk_mat" rgba="0.62 0.45 0.28 1" specular="0.1" shininess="0.1"/>
    <material name="desk_leg_mat" rgba="0.25 0.22 0.2 1" specular="0"/>
    <material name="pedestal_mat" rgba="0.12 0.12 0.13 1" specular="0.3" shininess="0.3"/>
    <material name="housing_mat" rgba="0.15 0.15 0.17 1" specular="0.2"/>
    <material name="button_mat" rgba="0.1 0.75 0.15 1" specular="0.3" shininess="0.3"/>
    <material name="tv_body_mat" rgba="0.08 0.08 0.09 1" specular="0.3" shininess="0.4"/>
    <texture name="tv_screen_tex" type="2d" builtin="flat" width="{SCREEN_TEX[1]}" height="{SCREEN_TEX[0]}"
             rgb1="0.05 0.05 0.06" rgb2="0.05 0.05 0.06"/>
    <material name="tv_screen_mat" texture="tv_screen_tex" emission="0.8" specular="0" shininess="0"/>
    {_screen_mesh()}
  </asset>
  <worldbody>
    <!-- a coarse render grid (size[2]): lighting is per vertex, and directional light is even -->
    <geom name="floor" type="plane" size="4 4 1" material="floor_mat" group="1"/>
    <geom name="wall_far" type="box" size="0.02 3 1.5" pos="1.6 0 1.5" material="wall_mat" group="1"
          contype="0" conaffinity="0"/>
    <geom name="wall_side" type="box" size="3 0.02 1.5" pos="0 -1.8 1.5" material="wall_mat" group="1"
          contype="0" conaffinity="0"/>
    {lights}
    <body name="pedestal" pos="{ARM_BASE[0]} {ARM_BASE[1]} 0">
      <geom name="pedestal_column" type="cylinder" size="0.09 {ARM_BASE[2] / 2 - 0.03:.4f}"
            pos="0 0 {ARM_BASE[2] / 2 - 0.03:.4f}" material="pedestal_mat" group="1"/>
      <geom name="pedestal_top" type="cylinder" size="0.13 0.03" pos="0 0 {ARM_BASE[2] - 0.03:.4f}"
            material="pedestal_mat" group="1"/>
      <geom name="pedestal_foot" type="cylinder" size="0.2 0.02" pos="0 0 0.02" material="pedestal_mat"
            group="1"/>
    </body>
    <body name="desk" pos="0 0 {DESK_TOP - dz:.4f}">
      <geom name="desk_top" type="box" size="{dx} {dy} {dz}" material="desk_mat" group="1"
            friction="1 0.005 0.0001"/>
      {legs}
    </body>
    <body name="button_base" pos="{bx} {by} {DESK_TOP:.4f}">
      <geom name="button_housing" type="box" size="0.055 0.055 0.008" pos="0 0 0.008"
            material="housing_mat" group="1" contype="0" conaffinity="0"/>
      <body name="button_cap" pos="0 0 0.026">
        <joint name="button_slide" type="slide" axis="0 0 1" range="{-BUTTON_TRAVEL} 0" limited="true"
               stiffness="300" springref="0.01" damping="3" armature="0.01"
               solreflimit="0.004 1" solimplimit="0.99 0.999 0.001"/>
        <!-- robosuite's compiler takes inertia from group-0 geoms only: state it explicitly -->
        <inertial pos="0 0 0" mass="0.05" diaginertia="2e-5 2e-5 3e-5"/>
        <geom name="button_cap_geom" type="cylinder" size="0.035 0.01" material="button_mat" group="1"/>
      </body>
    </body>
    <body name="tv" pos="{tx} {ty} {tz}">
      <geom name="tv_frame" type="box" size="0.03 {tw + 0.02} {th + 0.02}" pos="0.035 0 0"
            material="tv_body_mat" group="1" contype="0" conaffinity="0"/>
      <geom name="tv_stand" type="box" size="0.05 0.04 {(tz - th - DESK_TOP) / 2:.4f}"
            pos="0.04 0 {-(tz - DESK_TOP + th) / 2:.4f}" material="tv_body_mat" group="1"
            contype="0" conaffinity="0"/>
      <geom name="tv_screen" type="mesh" mesh="tv_screen_mesh" material="tv_screen_mat" group="1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


def _screen_mesh() -> str:
    """A thin slab whose front face (towards -x, the camera) carries the whole texture, upright.

    A mesh with explicit texture coordinates, since MuJoCo's automatic mapping on box faces would
    stretch and turn the image. Texture row 0 (the image's top) maps to v = 0.
    """
    tw, th = TV_HALF
    front = [(-0.004, tw, th), (-0.004, -tw, th), (-0.004, -tw, -th), (-0.004, tw, -th)]
    back = [(0.004, y, z) for _, y, z in front]
    # u runs left to right as seen from -x (that is, towards -y); v runs top to bottom.
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)] * 2
    faces = [
        (0, 2, 1),
        (0, 3, 2),
        (4, 5, 6),
        (4, 6, 7),
        (0, 1, 5),
        (0, 5, 4),
        (1, 2, 6),
        (1, 6, 5),
        (2, 3, 7),
        (2, 7, 6),
        (3, 0, 4),
        (3, 4, 7),
    ]
    return (
        f'<mesh name="tv_screen_mesh" vertex="{_f(np.array(front + back).ravel())}" '
        f'texcoord="{_f(np.array(uv).ravel())}" face="{" ".join(str(i) for f in faces for i in f)}"/>'
    )


# Base directions of the three directional lights (they swing on circles around these).
LIGHT_BASE_DIRS = np.array([[0.3, 0.2, -1.0], [-0.4, -0.5, -1.0], [0.6, -0.3, -1.0]])


class DeskArena(Arena):
    """Our arena, loaded from the generated MJCF (robosuite's Arena wants a file)."""

    def __init__(self) -> None:
        with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as handle:
            handle.write(scene_mjcf())
            path = handle.name
        try:
            super().__init__(path)
        finally:
            os.unlink(path)


def controller_config() -> dict[str, Any]:
    """Panda's default composite controller: OSC on the end-effector pose, deltas in the base frame.

    The env sends zero rotation, so the hand keeps pointing down: with OSC_POSITION the four
    uncontrolled degrees of freedom let a "still" arm creep (0.2 rad in 30 decisions).
    """
    config = load_composite_controller_config(robot="Panda")
    arm = config["body_parts"]["right"]
    if arm["type"] != "OSC_POSE":
        raise RuntimeError(f"robosuite's Panda default controller is now {arm['type']}; expected OSC_POSE")
    return config


ACTION_DIM = 4  # (dx, dy, dz, gripper) in [-1, 1]; 1 = 5 cm per sub-step


class DeskWorld(ManipulationEnv):
    """robosuite task holding the physics: Panda + our desk scene, no observables, no rendering.

    Rendering, rewards, noise and time limits live in the Gymnasium env; this class only builds the
    model and steps robosuite's controllers. ``step`` runs one 20 ms sub-step (10 physics steps).
    """

    def __init__(self) -> None:
        super().__init__(
            robots="Panda",
            controller_configs=controller_config(),
            base_types="NullMount",  # our own low-poly pedestal (robosuite's mount mesh: 33k faces)
            initialization_noise=None,  # ours comes from the env's own generator (robosuite's is global)
            use_camera_obs=False,
            has_renderer=False,
            has_offscreen_renderer=False,
            control_freq=CONTROL_FREQ,
            horizon=10**9,
            ignore_done=True,  # the Gymnasium env truncates
            hard_reset=False,  # keep one model so the kept renderer and texture stay valid
            renderer="mujoco",
        )
        self.home_qpos = np.array(self.robots[0].init_qpos, dtype=np.float64)

    def _check_robot_configuration(self, robots: Any) -> None:
        super()._check_robot_configuration(robots)

    def _load_model(self) -> None:
        super()._load_model()
        robot = self.robots[0]
        robot.robot_model.set_base_xpos(np.array(ARM_BASE))
        arena = DeskArena()
        arena.set_origin([0, 0, 0])
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot.robot_model], mujoco_objects=[])

    def _setup_references(self) -> None:
        super()._setup_references()
        model = self.sim.model
        self.button_qpos_adr = int(model.get_joint_qpos_addr("button_slide"))
        self.button_body = int(model.body_name2id("button_cap"))
        self.grip_site = int(model.site_name2id(self.robots[0].gripper["right"].important_sites["grip_site"]))
        raw = model._model
        self.screen_tex = int(mujoco.mj_name2id(raw, mujoco.mjtObj.mjOBJ_TEXTURE, "tv_screen_tex"))
        self.screen_geom = int(model.geom_name2id("tv_screen"))
        light = mujoco.mjtObj.mjOBJ_LIGHT
        self.light_ids = [int(mujoco.mj_name2id(raw, light, f"light{i}")) for i in range(3)]

    def _setup_observables(self) -> OrderedDict:
        # No robosuite observables: they would be recomputed every physics step and we never read them.
        return OrderedDict()

    def reward(self, action: Any = None) -> float:
        return 0.0  # computed by noisy_control.robodesk.task

    def _check_success(self) -> bool:
        return False

    def substep(self, action: np.ndarray) -> None:
        """One 20 ms sub-step with ``action`` (4,) = (dx, dy, dz, gripper), rotation held."""
        full = np.zeros(7)
        full[:3], full[6] = action[:3], action[3]
        self.step(full)

    def reset_arm(self, qpos: np.ndarray) -> None:
        """Reset the physics with the arm at ``qpos`` (7,), the button up, the gripper open."""
        self.robots[0].init_qpos = np.asarray(qpos, dtype=np.float64)
        self.reset()

    # -- true state ---------------------------------------------------------------------------
    def button_depth(self) -> float:
        """How far the cap is pushed down, metres, >= 0."""
        return float(max(0.0, -self.sim.data.qpos[self.button_qpos_adr]))

    def grip_pos(self) -> np.ndarray:
        """(3,) world position of the gripper's grip site."""
        return np.array(self.sim.data.site_xpos[self.grip_site])

    def button_top(self) -> np.ndarray:
        """(3,) world position of the top centre of the cap."""
        return np.array(self.sim.data.xpos[self.button_body]) + np.array([0.0, 0.0, 0.01])

    def arm_qpos(self) -> np.ndarray:
        return np.array(self.sim.data.qpos[self.robots[0]._ref_joint_pos_indexes])

    def gripper_qpos(self) -> np.ndarray:
        return np.array(self.sim.data.qpos[self.robots[0]._ref_gripper_joint_pos_indexes["right"]])
