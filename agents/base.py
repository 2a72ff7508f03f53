"""The small interface the evaluation harness calls for every agent, and the seed rule they share.

The harness only needs ``Policy`` (anything with ``predict``, as in stable-baselines3), so SB3
models and user policies plug in unchanged. Trainable agents implement ``Agent`` on top of it:
exactly the methods below are what the harness calls.

Seeds: the harness owns one seed per run and hands it to the agent as ``config.seed``. The agent
derives every training episode's reset seed from it with ``training_episode_seed`` (episode
``k`` of the run resets with ``training_episode_seed(seed, k)``); the harness derives the
evaluation episodes' seeds from the same run seed by a rule of its own, disjoint from this one.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

# Called by Agent.learn every `eval_every` env steps with (env_steps_so_far, agent); returning
# False stops training early. The harness evaluates and checkpoints inside it.
EvalCallback = Callable[[int, "Agent"], bool | None]

# Called by the learn of agents that take ``on_episode_end`` each time a training episode ends,
# with (env_steps_so_far, agent), after that step's update and evaluation: no episode is in
# progress there, so ``save`` then ``load`` continues exactly as if training never stopped.
# Returning False stops training early. The harness saves its checkpoints between evaluations
# inside it.
EpisodeEndCallback = Callable[[int, "Agent"], bool | None]


# A buffered step beyond its frame(s): the action (up to 38 float32, dm_control's largest), the
# reward and a few flags or scalars.
STEP_EXTRA_BYTES = 160


class Memory(NamedTuple):
    """What an agent's run holds beyond its networks (``memory_needed``, an optional classmethod
    the harness checks before a run starts): the buffer named by config field ``field``."""

    field: str
    """The config field that sizes the buffer (what to lower)."""
    reserved_bytes: int
    """Allocated at once when the agent is built (numpy maps the pages lazily)."""
    filled_bytes: int
    """Resident by the end of the run: the part the run's steps fill."""
    where: str
    """'host' (RAM) or 'device' (the accelerator's memory)."""


_TRAINING_STREAM = 2  # mixed into training seeds; evaluation seeds use a stream of their own


def training_episode_seed(run_seed: int, episode: int) -> int:
    """The reset seed of training episode ``episode`` (0, 1, ...) of the run seeded ``run_seed``."""
    return int(np.random.SeedSequence([int(run_seed), _TRAINING_STREAM, int(episode)]).generate_state(1)[0])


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
    def config_preset(cls, name: str) -> Any:
        """The frozen config of a named preset (``paper``, ``debug``); ValueError for others."""
        ...

    @classmethod
    def build(cls, env: Any, config: Any) -> Agent:
        """Make a fresh agent for ``env`` (a Gymnasium env) with a resolved config."""
        ...

    def learn(self, total_env_steps: int, callback: EvalCallback | None = None, eval_every: int = 5000) -> None:
        """Train until ``env_steps == total_env_steps``, calling ``callback`` every ``eval_every``."""
        ...

    def metrics(self) -> dict[str, float]:
        """The latest training metrics (plain floats; {} when there are none yet)."""
        ...

    def save(self, path: str | Path) -> None:
        """Write everything needed to resume (weights, optimisers, replay, RNG, env_steps, config)."""
        ...

    @classmethod
    def load(cls, path: str | Path, env: Any | None = None) -> Agent:
        """Inverse of ``save``; tensors are read with ``torch.load(weights_only=True)``."""
        ...
