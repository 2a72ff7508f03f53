"""NoisyRoboDesk: the TV-greenness task on robosuite (needs the ``robodesk`` extra).

Only a default is set here (headless EGL unless the user chose a MuJoCo GL backend; MuJoCo reads
it when first imported), so ``import noisy_control`` stays free of robosuite. The env lives in
``noisy_control.robodesk.env`` (``gymnasium.make("NoisyRoboDesk/TVGreen-diverse-v0")``).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
