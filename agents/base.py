"""The small interface the evaluation harness calls for every agent.

The harness only needs ``Policy`` (anything with ``predict``, as in stable-baselines3), so SB3
models plug in unchanged. Trainable agents implement ``Agent`` on top of it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

# Called by Agent.learn every `eval_every` env steps with (env_steps_so_far, agent); returning
# False stops training early. The harness evaluates and checkpoints inside it.
EvalCallback = Callable[[int, "Agent"], bool | None]


@runtime_checkable
class Policy(Protocol):
    """Anything that maps observations to actions, with stable-baselines3's signature.

    ``obs``: one observation (e.g. (64, 64, 3) uint8) or a batch (N, ...); ``state``: recurrent
    state returned by the previous call (None at the start); ``episode_start``: bool array (N,)
    marking the first step of an episode (resets recurrent state). Returns (action, state).
    """

    def predict(
        self,
        observation: np.ndarray,
        state: Any | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any | None]: ...


@runtime_checkable
class Agent(Policy, Protocol):
    """A trainable agent.

    ``env_steps`` counts environment steps (decisions x action repeat, as in the paper) taken so
    far, and survives save/load so a resumed run continues where it stopped.
    """

    config: Any
    env_steps: int

    @classmethod
    def build(cls, env: Any, config: Any) -> Agent:
        """Make a fresh agent for ``env`` (a Gymnasium env) with a resolved config."""
        ...

    def learn(self, total_env_steps: int, callback: EvalCallback | None = None, eval_every: int = 5000) -> None:
        """Train until ``env_steps == total_env_steps``, calling ``callback`` every ``eval_every``."""
        ...

    def save(self, path: str | Path) -> None:
        """Write everything needed to resume (weights, optimisers, replay, RNG, env_steps, config)."""
        ...

    @classmethod
    def load(cls, path: str | Path, env: Any | None = None) -> Agent:
        """Inverse of ``save``; tensors are read with ``torch.load(weights_only=True)``."""
        ...
