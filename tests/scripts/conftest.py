"""Fixtures of the scripts' tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def fake_episode(monkeypatch: pytest.MonkeyPatch) -> None:
    """``agent_row``'s agent and episode (26 frames of 8x8), without building an agent."""
    import numpy as np

    from agents import probe
    from leaderboard import probe_cli

    class Env:
        def close(self) -> None:
            pass

    monkeypatch.setattr(probe_cli, "load_run_agent", lambda run: (None, Env(), None, None))
    monkeypatch.setattr(probe, "collect_episodes", lambda *a: {"obs": np.zeros((1, 26, 8, 8, 3), np.uint8)})
    monkeypatch.setattr(probe, "decoded_images", lambda *a: {"observation": np.zeros((26, 8, 8, 3), np.uint8)})
