"""``compile=True`` (torch.compile of the recurrent and imagination steps) gives the eager update.

Inductor draws its own random numbers unless ``fallback_random`` is set; with it, the compiled
and the eager agent sample the same noise, so one update from the same weights must give the
same losses and weights up to floating-point reassociation.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import pytest
import torch
import torch._inductor.config as inductor_config

from agents.zoo import agent_class, world_model_agents

# ours (the Gaussian kit's step) and dreamerv3 (its own categorical RSSM) in the default run;
# each compilation costs 10-25 s on one CPU core, so the other agents run with -m slow.
DEFAULT_RUN = ("ours", "dreamerv3")
AGENTS = [name if name in DEFAULT_RUN else pytest.param(name, marks=pytest.mark.slow) for name in world_model_agents()]


def _agent(name: str, compile_steps: bool):
    cls = agent_class(name)
    cfg = cls.config_preset("debug")
    cfg = dataclasses.replace(
        cfg, compile=compile_steps, prefill=100, train_every=1000, train_steps=1, pretrain_updates=0
    )
    agent = cls.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1), cfg)
    agent.learn(60)  # 30 random decisions in the replay, no update yet
    return agent


@pytest.mark.timeout(600)
@pytest.mark.parametrize("name", AGENTS)
def test_compiled_update_equals_eager(name: str) -> None:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    # Inductor's own patch context, not pytest's monkeypatch (whose undo on the config module
    # left the attribute gone for the next test on torch 2.13): the setting ends with the test.
    try:
        with inductor_config.patch(fallback_random=True):
            eager, compiled = _agent(name, False), _agent(name, True)
            assert "step" in vars(compiled.world_model) and "step" not in vars(eager.world_model)
            results = []
            for agent in (eager, compiled):
                torch.manual_seed(1)
                metrics = agent.update()
                results.append({k: float(v) for k, v in metrics.items()})
    finally:
        torch.set_num_threads(threads)
    assert results[0].keys() == results[1].keys()
    for key, value in results[0].items():
        assert results[1][key] == pytest.approx(value, rel=1e-4, abs=1e-5), key
    # Adam's step m / (sqrt(v) + eps) turns float-level differences of a near-zero gradient into
    # up to a whole step (the debug learning rates: 1e-3 to 6e-3): the weights agree to a tenth of
    # the smallest step (measured: 2.5e-5 at most, in IFactor's MINE critics).
    for a, b in zip(eager.world_model.parameters(), compiled.world_model.parameters(), strict=True):
        torch.testing.assert_close(b.detach(), a.detach(), rtol=1e-4, atol=1e-4)


def test_the_inductor_patch_restores_the_setting() -> None:
    """What lets the compile tests run in any order: the patch leaves the setting as it was."""
    before = inductor_config.fallback_random
    with inductor_config.patch(fallback_random=not before):
        assert inductor_config.fallback_random is (not before)
    assert inductor_config.fallback_random is before
