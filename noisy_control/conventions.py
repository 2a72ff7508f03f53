"""Small helpers for the conventions every env of this package shares (used by envs, agents, harness)."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any


def check_choice(name: str, value: Any, choices: Sequence[Any]) -> None:
    """ValueError naming the choices (and the closest one) when ``value`` is not among them."""
    if value not in choices:
        close = difflib.get_close_matches(str(value), [str(c) for c in choices], n=3, cutoff=0.5)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown {name} {value!r}; choose from {', '.join(map(str, choices))}.{hint}")


def action_repeat_of(env: Any) -> int:
    """Env steps per decision: the env's ``action_repeat`` attribute, else its registered kwarg, else 1.

    The paper counts env steps (decisions x action repeat); everything that counts steps uses this.
    """
    repeat = getattr(getattr(env, "unwrapped", env), "action_repeat", None)
    if repeat is None:
        spec = getattr(env, "spec", None)
        repeat = ((spec.kwargs if spec is not None else None) or {}).get("action_repeat", 1)
    return int(repeat or 1)
