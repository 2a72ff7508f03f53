"""Physics and scene of NoisyRoboDesk: our own desk, sprung button and TV around robosuite's Panda.

The scene is generated here as MJCF text (nothing copied from the original RoboDesk), merged by
robosuite with its Panda arm and gripper, and stepped by robosuite's OSC_POSITION controller. World
frame (metres): the desk top is the plane z = ``DESK_TOP``, the arm's base sits behind the desk at
negative x, the TV stands at the far (positive x) edge, the button on the desk within reach.
"""

from __future__ import annotations

import os
import tempfile
from collections import OrderedDict
from typing import Any

import mujoco
import numpy as np

# robosuite prints warnings about optional extras (robosuite_models, mink IK) at import; they do not
# concern the Panda arm used here.
os.environ.setdefault("MUJOCO_GL", "egl")
import robosuite  # noqa: E402,F401  (import order: MUJOCO_GL first)
from robosuite.controllers import load_composite_controller_config  # noqa: E402
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import Arena  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402

DESK_TOP = 0.80  # z of the desk surface
DESK_HALF = (0.40, 0.60, 0.025)  # half sizes of the desk top (x, y, z)
BUTTON_XY = (0.02, 0.22)  # button centre on the desk
BUTTON_TRAVEL = 0.012  # how far the cap can be pushed down (m)
PRESS_DEPTH = 0.005  # depth counted as "pressed" (the original's 5 mm hue scale)
TV_CENTRE = (0.50, -0.20, 1.13)  # centre of the screen
TV_HALF = (0.24, 0.16)  # half width (y) and half height (z) of the screen
SCREEN_TEX = (64, 96)  # screen texture (height, width) in texels: two 48-wide strips side by side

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
        f'<light name="light{i}" directional="true" castshadow="{"true" if i == 0 else "false"}" '
        f'pos="0 0 3" dir="{_f(d)}" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1" ambient="0.05 0.05 0.05"/>'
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
    <material name="housing_mat" rgba="0.15 0.15 0.17 1" specular="0.2"/>
    <material name="button_mat" rgba="0.1 0.75 0.15 1" specular="0.3" shininess="0.3"/>
    <material name="tv_body_mat" rgba="0.08 0.08 0.09 1" specular="0.3" shininess="0.4"/>
    <texture name="tv_screen_tex" type="2d" builtin="flat" width="{SCREEN_TEX[1]}" height="{SCREEN_TEX[0]}"
             rgb1="0.05 0.05 0.06" rgb2="0.05 0.05 0.06"/>
    <material name="tv_screen_mat" texture="tv_screen_tex" emission="0.8" specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="4 4 0.1" material="floor_mat" group="1"/>
    <geom name="wall_far" type="box" size="0.02 3 1.5" pos="1.6 0 1.5" material="wall_mat" group="1"
          contype="0" conaffinity="0"/>
    <geom name="wall_side" type="box" size="3 0.02 1.5" pos="0 -1.8 1.5" material="wall_mat" group="1"
          contype="0" conaffinity="0"/>
    {lights}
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
               stiffness="300" springref="0.01" damping="3" armature="0.01"/>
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
      <geom name="tv_screen" type="box" size="0.004 {tw} {th}" material="tv_screen_mat" group="1"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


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
    """Panda's default composite controller with the arm switched to delta end-effector position."""
    config = load_composite_controller_config(robot="Panda")
    arm = config["body_parts"]["right"]
    arm.update(
        type="OSC_POSITION",
        output_max=[0.05, 0.05, 0.05],
        output_min=[-0.05, -0.05, -0.05],
    )
    for key in ("orientation_limits", "uncouple_pos_ori"):
        arm.pop(key, None)
    return config


class DeskWorld(ManipulationEnv):
    """robosuite task holding the physics: Panda + our desk scene, no observables, no rendering.

    Rendering, rewards, noise and time limits live in the Gymnasium env; this class only builds the
    model and steps robosuite's controllers. ``step`` runs one 20 ms sub-step (10 physics steps).
    """

    def __init__(self) -> None:
        super().__init__(
            robots="Panda",
            controller_configs=controller_config(),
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
        robot.robot_model.set_base_xpos(robot.robot_model.base_xpos_offset["table"](2 * DESK_HALF[0] - 0.1))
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
        self.light_ids = [int(mujoco.mj_name2id(raw, mujoco.mjtObj.mjOBJ_LIGHT, f"light{i}")) for i in range(3)]

    def _setup_observables(self) -> OrderedDict:
        # No robosuite observables: they would be recomputed every physics step and we never read them.
        return OrderedDict()

    def reward(self, action: Any = None) -> float:
        return 0.0  # computed by noisy_control.robodesk.task

    def _check_success(self) -> bool:
        return False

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
