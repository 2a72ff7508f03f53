"""The step-counting convention every env of this package shares (used by envs, agents, harness)."""

from __future__ import annotations

from typing import Any


def action_repeat_of(env: Any) -> int:
    """Env steps per decision: the env's ``action_repeat`` attribute, else its registered kwarg, else 1.

    The paper counts env steps (decisions x action repeat); everything that counts steps uses this.
    """
    repeat = getattr(getattr(env, "unwrapped", env), "action_repeat", None)
    if repeat is None:
        spec = getattr(env, "spec", None)
        repeat = ((spec.kwargs if spec is not None else None) or {}).get("action_repeat", 1)
    return int(repeat or 1)
