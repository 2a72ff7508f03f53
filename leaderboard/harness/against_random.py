"""Runs of agents beside the uniformly random policy on the same seeds and episodes: the learning
check of ``benchmarks/disentanglement.py`` and ``benchmarks/learning_curve.py``.

The random agent is evaluated sampling its actions (``deterministic_action="sample"``): the
uniform policy itself, not the box centre its deterministic action would be.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from leaderboard.harness.protocol import Protocol
from leaderboard.harness.workers import RunSpec
from leaderboard.rundir import RunDir

RANDOM_ACTIONS: tuple[tuple[str, Any], ...] = (("deterministic_action", "sample"),)


def overrides_for(agent: str, overrides: tuple[tuple[str, Any], ...]) -> tuple[tuple[str, Any], ...]:
    """The ``--set`` pairs an agent of a set of several gets: every ``KEY=VALUE``, then its own
    ``AGENT:KEY=VALUE`` ones (the prefix dropped, so they win), none of another agent's."""
    shared = tuple((key, value) for key, value in overrides if ":" not in key)
    own = tuple(
        (key.partition(":")[2], value) for key, value in overrides if key.partition(":")[0] == agent and ":" in key
    )
    return shared + own


def specs_against_random(
    env_id: str,
    agents: Sequence[str],
    seeds: Sequence[int],
    protocol: Protocol,
    out: str | Path,
    overrides: tuple[tuple[str, Any], ...] = (),
    env_kwargs: tuple[tuple[str, Any], ...] = (),
) -> list[RunSpec]:
    """One forced, bar-less run per (agent, seed) for ``agents`` and then ``random``, on ``seeds``,
    under ``out``; ``overrides`` go to every agent but the random one (``AGENT:KEY`` ones to that
    agent only: ``overrides_for``)."""
    return [
        RunSpec(
            env_id=env_id,
            agent=agent,
            seed=seed,
            protocol=protocol,
            run_dir=str(RunDir.for_run(out, env_id, agent, seed).root),
            overrides=overrides_for(agent, overrides) if agent != "random" else RANDOM_ACTIONS,
            env_kwargs=env_kwargs,
            force=True,
            progress=False,
        )
        for agent in [*agents, "random"]
        for seed in seeds
    ]
