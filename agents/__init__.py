"""Reference agents for noisy-control: world-model agents and adapters, behind one interface."""

from agents.base import Agent, EvalCallback, Policy

__all__ = ["Agent", "EvalCallback", "Policy"]
