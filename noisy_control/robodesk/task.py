"""Rules of the TV-greenness task: the hue the button drives, the per-sub-step reward, the true state.

Denoised-MDP's RoboDesk task ``tv_green_hue`` (SsnL/robodesk): b = depth / 5 mm + button noise, w = clip(0.75 b, 0, 1)
mixes the screen's green channel towards 255; reward per sub-step
r = clip(0.5 G + 0.25 d + 0.25 p, 0, 1), G = mean green of the screen after the hue shift in [0, 1],
d = clip(1 - |gripper - button| (m), 0, 1), p = 1 if the button is pressed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from noisy_control.robodesk.scene import BUTTON_REST_TOP, PRESS_DEPTH, DeskWorld

HUE_SCALE = 0.005  # metres of press depth per unit of button reading
HUE_GAIN = 0.75

STATE_FIELDS = ("arm_qpos (7)", "gripper_qpos (2)", "button_depth (1, m)", "tv_green (1)", "grip_pos (3, m)")


def hue_weight(depth: float, noise: float = 0.0) -> float:
    """w in [0, 1]: how far the screen's green channel is pulled towards 255."""
    return float(np.clip(HUE_GAIN * (depth / HUE_SCALE + noise), 0.0, 1.0))


def screen_green(raw_green: float, weight: float) -> float:
    """G: mean green of the hue-shifted screen, from the mean green ``raw_green`` before it (both in [0, 1]).

    The shift is affine per pixel, so the mean shifts the same way (up to the image's uint8 rounding).
    """
    return float(raw_green * (1.0 - weight) + weight)


def closeness(grip: np.ndarray, button: np.ndarray) -> float:
    """d = clip(1 - distance (m), 0, 1)."""
    return float(np.clip(1.0 - np.linalg.norm(np.asarray(grip) - np.asarray(button)), 0.0, 1.0))


def substep_reward(green: float, close: float, pressed: bool) -> float:
    return float(np.clip(0.5 * green + 0.25 * close + 0.25 * float(pressed), 0.0, 1.0))


@dataclass(frozen=True)
class SubStep:
    """What one sub-step produced (for the reward and ``info``)."""

    reward: float
    green: float  # G
    closeness: float  # d
    pressed: bool  # p
    depth: float  # metres
    hue_weight: float


def evaluate(world: DeskWorld, raw_green: float, button_noise: float) -> SubStep:
    """Reward terms of the current physics state, given the screen's raw green and the button noise."""
    depth = world.button_depth()
    weight = hue_weight(depth, button_noise)
    green = screen_green(raw_green, weight)
    close = closeness(world.grip_pos(), world.button_top())
    pressed = depth >= PRESS_DEPTH
    return SubStep(substep_reward(green, close, pressed), green, close, pressed, depth, weight)


def true_state(world: DeskWorld, green: float) -> np.ndarray:
    """(14,) float64 true state, laid out as ``STATE_FIELDS``."""
    return np.concatenate(
        [world.arm_qpos(), world.gripper_qpos(), [world.button_depth(), green], world.grip_pos()]
    ).astype(np.float64)


def scripted_press(world: DeskWorld, hover: float = 0.06, push: float = 0.02, gain: float = 2.0) -> np.ndarray:
    """(4,) float32 action of an oracle: hover over the released button, then push it down, gripper closed.

    Reads the true gripper position, so it is a test of solvability, not an agent.
    """
    grip = world.grip_pos()
    above = np.linalg.norm((grip - BUTTON_REST_TOP)[:2]) > 0.01
    target = BUTTON_REST_TOP + np.array([0.0, 0.0, hover if above else -push])
    delta = np.clip((target - grip) / 0.05 * gain, -1.0, 1.0)  # 1.0 = the controller's 5 cm per sub-step
    return np.append(delta, 1.0).astype(np.float32)
