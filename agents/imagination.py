"""Dreamer-style actor-critic learning on trajectories imagined by the policy RSSM (part 0 only).

The actor is trained by back-propagating lambda-returns through the (frozen) learned dynamics;
the value head regresses the (detached) lambda-returns. For ``ours`` the imagined trajectories
hold the state s only (paper section 3.3: no noise in imagination).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

from agents.config import WorldModelConfig
from agents.losses import lambda_returns
from agents.networks import Actor, ScalarHead
from agents.rssm import RSSM, LatentState


@contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Turn off parameter gradients of ``modules`` (gradients still flow through them)."""
    params = [p for m in modules for p in m.parameters()]
    flags = [p.requires_grad for p in params]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p, flag in zip(params, flags, strict=True):
            p.requires_grad_(flag)


class ActorCritic(nn.Module):
    """Actor pi(a | s) and value v(s) on policy-RSSM features (N, feature_size)."""

    def __init__(self, feature_size: int, action_size: int, config: WorldModelConfig) -> None:
        super().__init__()
        self.config = config
        self.actor = Actor(
            feature_size, action_size, config.head_hidden_size, config.actor_layers,
            config.actor_init_std, config.actor_mean_scale,
        )  # fmt: skip
        self.value = ScalarHead(feature_size, config.head_hidden_size, config.value_layers)

    def imagine(self, rssm: RSSM, start: LatentState, horizon: int) -> torch.Tensor:
        """Features (horizon + 1, N, F) of the start states (N, ...) and ``horizon`` imagined steps."""
        state = start
        features = [RSSM.features(state)]
        for _ in range(horizon):
            action = self.actor.act(features[-1].detach())
            state = rssm.imagine_step(state, action)
            features.append(RSSM.features(state))
        return torch.stack(features)

    def losses(
        self, rssm: RSSM, reward_head: nn.Module, start: LatentState
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, float]]:
        """(actor loss, value loss, metrics) from imagined rollouts of ``start`` (N, ...)."""
        cfg = self.config
        with frozen(rssm, reward_head, self.value):
            features = self.imagine(rssm, start, cfg.imagination_horizon)
            rewards = reward_head(features[1:]).float()
            values = self.value(features).float()
        returns = lambda_returns(rewards, values, cfg.discount, cfg.return_lambda)
        # Weight step k by discount^k: later imagined steps matter less (Dreamer v1).
        weights = cfg.discount ** torch.arange(returns.shape[0], device=returns.device).float()
        actor_loss = -(weights[:, None] * returns).mean()
        value_pred = self.value(features[:-1].detach()).float()
        value_loss = 0.5 * (weights[:, None] * (value_pred - returns.detach()) ** 2).mean()
        metrics = {
            "actor_loss": float(actor_loss.detach()),
            "value_loss": float(value_loss.detach()),
            "imagined_return": float(returns[0].mean().detach()),
        }
        return actor_loss, value_loss, metrics
