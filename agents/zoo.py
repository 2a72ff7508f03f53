"""Agent names the harness accepts, each mapped lazily to its class (no torch import until used)."""

from __future__ import annotations

import difflib
import importlib
from typing import Any

# name -> "module:Class". Every class implements agents.base.Agent and offers
# `Class.config_preset(name)` returning its frozen config dataclass for a named preset.
AGENTS: dict[str, str] = {
    "ours": "agents.ours:OursAgent",
    "ours-symmetric": "agents.ours:OursSymmetricAgent",
    "ours-separated": "agents.ours:OursSeparatedAgent",
    "dreamer": "agents.dreamer:DreamerAgent",
    "denoised-mdp": "agents.denoised_mdp:DenoisedMDPAgent",
    "tia": "agents.tia:TIAAgent",
    "dreamerv3": "agents.dreamerv3.agent:DreamerV3Agent",
    "ifactor": "agents.ifactor:IFactorAgent",
    "random": "agents.adapters.random_agent:RandomAgent",
    "sb3-ppo": "agents.adapters.sb3:PPOAgent",
    "sb3-sac": "agents.adapters.sb3:SACAgent",
}


def agent_class(name: str) -> Any:
    """The class behind an agent name, or a ValueError that lists the choices."""
    if name not in AGENTS:
        close = difflib.get_close_matches(name, AGENTS, n=3)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"unknown agent {name!r}; choose from {', '.join(sorted(AGENTS))}.{hint}")
    module_name, class_name = AGENTS[name].split(":")
    return getattr(importlib.import_module(module_name), class_name)


def world_model_agents() -> list[str]:
    """Zoo names of the world-model agents (the ones the probe and the benchmarks train), in zoo order."""
    from agents.kit.agent import WorldModelAgent

    return [name for name in AGENTS if issubclass(agent_class(name), WorldModelAgent)]
