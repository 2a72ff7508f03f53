"""noisy-control: noisy DeepMind Control and RoboDesk benchmarks for RL from pixels.

``gymnasium.make("NoisyDMC/CheetahRun-diverse-v0")`` works without importing this package (see
``noisy_control._autoregister``); importing it registers the IDs too.
"""

from __future__ import annotations

from noisy_control import _autoregister
from noisy_control.registry import VARIANTS, all_tags, list_ids, register_envs

__version__ = "0.1.0"
__all__ = ["VARIANTS", "__version__", "all_tags", "list_ids", "register_envs"]

# Cheap: registers now if gymnasium is loaded, else when it is (no gymnasium import here).
_autoregister.install()
