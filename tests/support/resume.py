"""One check shared by the agents' tests: a run killed at an evaluation point and resumed from its
checkpoint ends exactly as a run that never stopped."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch


def assert_resume_is_exact(agent_class: Any, config: Any, tmp_path: Path) -> Any:
    """Train 800 env steps straight and, separately, stop at 400, save, load and finish; compare
    every parameter and buffer of the world model and the actor-critic. Returns the straight agent."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # two intra-op threads on a shared 2-core machine thrash
    try:
        cfg = dataclasses.replace(config, prefill=300, train_every=100, train_steps=2, pretrain_updates=3)

        def make_env() -> gym.Env:
            return gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=2)

        straight = agent_class.build(make_env(), cfg)
        straight.learn(800, eval_every=400)

        def stop_at_400(steps: int, agent: Any) -> bool:
            if steps == 400:
                agent.save(tmp_path / "ckpt")
                return False
            return True

        agent_class.build(make_env(), cfg).learn(800, callback=stop_at_400, eval_every=400)
        resumed = agent_class.load(tmp_path / "ckpt", make_env())
        resumed.learn(800, eval_every=400)
        assert resumed.updates == straight.updates == 3 + 2 * 5  # bursts at 300 (pretraining), 400, ..., 800
        pairs = [
            *zip(straight.world_model.parameters(), resumed.world_model.parameters(), strict=True),
            *zip(straight.world_model.buffers(), resumed.world_model.buffers(), strict=True),
            *zip(straight.actor_critic.parameters(), resumed.actor_critic.parameters(), strict=True),
            *zip(straight.actor_critic.buffers(), resumed.actor_critic.buffers(), strict=True),
        ]
        assert all(torch.allclose(p.float(), q.float(), atol=1e-6) for p, q in pairs)
        return straight
    finally:
        torch.set_num_threads(threads)
