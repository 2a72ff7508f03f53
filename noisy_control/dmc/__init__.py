"""Noisy DeepMind Control: suite tasks rendered at 64x64 with video backgrounds."""

import os

# Headless by default: with MUJOCO_GL unset dm_control finds no display and rendering fails.
os.environ.setdefault("MUJOCO_GL", "egl")
