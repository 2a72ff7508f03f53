"""Agents that are not world models, behind the same ``Agent`` protocol: stable-baselines3's
algorithms (``sb3``) and uniformly random actions (``random_agent``)."""
