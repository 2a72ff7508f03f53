"""One backward pass per class of terms gives every optimiser group the gradient of its own loss,
as one pass per group does (TIA's three groups, ``ours-separated``'s two)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from agents.kit.losses import Losses, total_losses
from agents.kit.world_model import LossTerm
from agents.zoo import agent_class


def test_classes_count_each_term_as_its_losses_do() -> None:
    a, b, c = (torch.tensor(v, requires_grad=True) for v in (1.0, 2.0, 3.0))
    terms = {
        "shared": LossTerm(a, 1.0, ("model_loss", "noise_loss")),
        "own": LossTerm(b, 2.0, ("noise_loss",)),
        "also_shared": LossTerm(c, 0.5, ("model_loss", "noise_loss")),
    }
    losses = total_losses(terms, {"joint": ("model_loss", "noise_loss")})
    assert isinstance(losses, Losses)
    classes = losses.gradient_classes(("model_loss", "noise_loss", "joint"))
    assert [counts for _, counts in classes] == [
        {"model_loss": 1, "noise_loss": 1, "joint": 2},
        {"noise_loss": 1, "joint": 1},
    ]
    assert [float(value.detach()) for value, _ in classes] == [1.0 + 0.5 * 3.0, 2.0 * 2.0]
    for name in ("model_loss", "noise_loss", "joint"):  # each loss is its classes' counted sum
        assert float(losses[name].detach()) == sum(
            counts.get(name, 0) * float(value.detach()) for value, counts in classes
        )


def _grads(agent, batch: dict, by_classes: bool) -> dict[str, torch.Tensor]:
    torch.manual_seed(5)  # the same posterior samples in both passes
    losses, _, _ = agent.world_model.loss(batch["obs"], batch["action"], batch["reward"], batch["is_first"],
                                          batch["is_terminal"])  # fmt: skip
    if not by_classes:
        losses = dict(losses)  # a plain dict: one backward pass per group
    agent._step_model(losses)
    return {name: p.grad.clone() for name, p in agent.world_model.named_parameters() if p.grad is not None}


@pytest.mark.parametrize("name", ["tia", "ours-separated"])
def test_the_classes_give_each_group_the_gradient_of_its_own_loss(name: str, monkeypatch) -> None:
    monkeypatch.setattr(torch.optim.Adam, "step", lambda self, closure=None: None)  # compare the same weights
    env = gym.make("NoisySynthetic/Dot-diverse-v0")
    cls = agent_class(name)
    agent = cls.build(env, dataclasses.replace(cls.config_preset("debug"), seed=3))
    assert len(agent.model_groups) > 1
    rng = np.random.default_rng(0)
    for i in range(64):
        obs = rng.integers(0, 256, env.observation_space.shape, dtype=np.uint8)
        agent.replay.add(obs, rng.uniform(-1, 1, 2).astype(np.float32), float(rng.normal()), i % 32 == 0)
    batch = agent.sample_batch()
    per_group, per_class = _grads(agent, batch, False), _grads(agent, batch, True)
    assert per_group.keys() == per_class.keys() and per_group
    for key, want in per_group.items():
        torch.testing.assert_close(per_class[key], want, rtol=1e-4, atol=1e-6 * float(want.abs().max()) + 1e-9)
