"""The robodesk extra next to the core install: DMC and RoboDesk envs import and run in one process."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("robosuite")
pytestmark = pytest.mark.robodesk

SCRIPT = textwrap.dedent(
    """
    import cv2, mujoco, numpy
    import noisy_control.dmc.env as dmc_env
    import noisy_control.robodesk.env as robodesk_env
    import gymnasium as gym

    assert mujoco.__version__ == "3.8.1", mujoco.__version__
    assert int(numpy.__version__.split(".")[0]) >= 2, numpy.__version__
    cv2.resize(numpy.zeros((4, 4, 3), numpy.uint8), (2, 2))  # the shared cv2 folder is intact
    dmc = gym.make("NoisyDMC/CartpoleSwingup-noiseless-v0")
    desk = gym.make("NoisyRoboDesk/TVGreen-noiseless-v0", episode_length=4, render_quality="fast")
    for env in (dmc, desk):
        obs, _ = env.reset(seed=0)
        obs, *_ = env.step(env.action_space.sample())
        assert obs.dtype == numpy.uint8 and obs.ndim == 3
        env.close()
    print("ok", type(dmc.unwrapped).__name__, type(desk.unwrapped).__name__)
    """
)


def test_dmc_and_robodesk_in_one_fresh_process():
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ok NoisyDMCEnv NoisyRoboDeskEnv" in result.stdout
