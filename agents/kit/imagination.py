"""Dreamer-style actor-critic learning on trajectories imagined by the world model's policy parts.

The actor is trained by back-propagating lambda-returns through the (frozen) learned dynamics;
the value head regresses the (detached) lambda-returns. Only the policy parts are imagined
(``WorldModel.policy_parts``): for ``ours`` the state s (paper section 3.3: no noise in
imagination), for DenoisedMDP its x, for TIA the task stream. With a continuation head the
discount of each imagined step is gamma times the predicted probability of going on.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

from agents.kit.config import WorldModelConfig
from agents.kit.losses import detached_metrics, lambda_returns
from agents.kit.networks import Actor, ScalarHead
from agents.kit.rssm import LatentState
from agents.kit.world_model import Latents, WorldModel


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
    """Actor pi(a | s) and value v(s) on the policy parts' features (N, feature_size)."""

    def __init__(self, feature_size: int, action_size: int, config: WorldModelConfig) -> None:
        super().__init__()
        self.config = config
        self.actor = Actor(
            feature_size, action_size, config.head_hidden_size, config.actor_layers,
            config.actor_init_std, config.actor_mean_scale,
        )  # fmt: skip
        self.value = ScalarHead(feature_size, config.head_hidden_size, config.value_layers)

    def after_update(self) -> None:
        """Called after every actor-critic step (DreamerV3 moves its slow critic here); nothing here."""

    def imagine(self, model: WorldModel, start: Latents, horizon: int) -> tuple[torch.Tensor, list[Latents]]:
        """Policy features (horizon + 1, N, F) of the start states (policy parts, each (N, ...)) and
        of ``horizon`` imagined steps, with the latents of every step."""
        latents = start
        trajectory = [latents]
        features = [model.policy_features(latents)]
        for _ in range(horizon):
            action = self.actor.act(features[-1].detach())
            latents = model.imagine_step(latents, action)
            trajectory.append(latents)
            features.append(model.policy_features(latents))
        return torch.stack(features), trajectory

    def losses(self, model: WorldModel, start: Latents) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """(actor loss, value loss, metrics) from imagined rollouts of ``start`` (policy parts, (N, ...))."""
        cfg = self.config
        with frozen(model, self.value):
            features, trajectory = self.imagine(model, start, cfg.imagination_horizon)
            stacked = tuple(
                LatentState(torch.stack([s[i].belief for s in trajectory[1:]]),
                            torch.stack([s[i].stochastic for s in trajectory[1:]]))
                for i in range(len(start))
            )  # fmt: skip
            rewards = model.imagined_reward(stacked).float()
            values = self.value(features).float()
            if model.continuation_head is not None:
                discount = cfg.discount * torch.sigmoid(model.continuation_head(features[1:]).float())
            else:
                discount = None
        if discount is None:
            returns = lambda_returns(rewards, values, cfg.discount, cfg.return_lambda)
            # Weight step k by discount^k: later imagined steps matter less (Dreamer v1).
            weights = cfg.discount ** torch.arange(returns.shape[0], device=returns.device).float()
            weights = weights[:, None]
        else:
            returns = lambda_returns(rewards, values, discount, cfg.return_lambda)
            # The probability of still being in the episode at step k, discounted (Dreamer v1's pcont).
            weights = torch.cumprod(torch.cat([torch.ones_like(discount[:1]), discount[:-1]]), 0).detach()
        actor_loss = -(weights * returns).mean()
        value_pred = self.value(features[:-1].detach()).float()
        value_loss = 0.5 * (weights * (value_pred - returns.detach()) ** 2).mean()
        metrics = {"actor_loss": actor_loss, "value_loss": value_loss, "imagined_return": returns[0].mean()}
        return actor_loss, value_loss, detached_metrics(metrics)
