"""One recurrent state-space model (RSSM) class: a GRU belief plus a Gaussian state.

The same class serves every latent part: Dreamer's single RSSM, the state RSSM of ``ours``
(prior with the action, posterior conditioned on the noise sample) and its noise RSSM (prior
without the action, ``action_size=0``; posterior conditioned on the state belief).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn


class LatentState(NamedTuple):
    """One RSSM's latent: belief (B, deterministic_size) and stochastic sample (B, stochastic_size)."""

    belief: torch.Tensor
    stochastic: torch.Tensor


class Gaussian(NamedTuple):
    """A diagonal Gaussian: mean and std, each (B, stochastic_size)."""

    mean: torch.Tensor
    std: torch.Tensor

    def rsample(self) -> torch.Tensor:
        return self.mean + self.std * torch.randn_like(self.std)

    def detach(self) -> Gaussian:
        """The same Gaussian cut from the graph (the stop-gradient of KL balancing)."""
        return Gaussian(self.mean.detach(), self.std.detach())


def zero_latent(
    batch_size: int, deterministic_size: int, stochastic_size: int, device: torch.device | str
) -> LatentState:
    """The all-zero latent (batch_size, ...): every RSSM's state before the first observation."""
    return LatentState(
        torch.zeros(batch_size, deterministic_size, device=device),
        torch.zeros(batch_size, stochastic_size, device=device),
    )


def split_gaussians(raw: torch.Tensor, sizes: list[int], min_std: float) -> list[Gaussian]:
    """One joint posterior network's output (..., 2 * sum(sizes)), means first, then raw stds,
    -> one Gaussian per part (std = softplus(raw) + min_std), as ``RSSM`` builds its own."""
    mean, raw_std = raw.float().chunk(2, -1)
    return [
        Gaussian(m, nn.functional.softplus(s) + min_std)
        for m, s in zip(mean.split(sizes, -1), raw_std.split(sizes, -1), strict=True)
    ]


class RSSM(nn.Module):
    """GRU belief h_t = f(h_{t-1}, x_{t-1}, a_{t-1}), prior p(x_t | h_t), posterior q(x_t | h_t, e_t, c_t).

    ``action_size=0`` drops the action from the transition (the noise prior p(z_t | z_{t-1})).
    ``condition_size`` is the size of the extra posterior input c_t (0 for none);
    ``transition_condition_size`` the size of an extra transition input (DenoisedMDP's z prior
    reads x and y); ``own_posterior=False`` builds no posterior network (a model with a joint
    posterior over several parts). Shapes: belief (B, deterministic_size), stochastic
    (B, stochastic_size), embedding (B, embedding_size), action (B, action_size), condition
    (B, condition_size).
    """

    def __init__(
        self,
        embedding_size: int,
        action_size: int,
        deterministic_size: int,
        stochastic_size: int,
        hidden_size: int,
        min_std: float = 0.1,
        condition_size: int = 0,
        transition_condition_size: int = 0,
        own_posterior: bool = True,
    ) -> None:
        super().__init__()
        self.action_size = action_size
        self.deterministic_size = deterministic_size
        self.stochastic_size = stochastic_size
        self.condition_size = condition_size
        self.min_std = min_std
        self.transition_condition_size = transition_condition_size
        self.transition_input = nn.Sequential(
            nn.Linear(stochastic_size + action_size + transition_condition_size, hidden_size), nn.ELU()
        )
        self.gru = nn.GRUCell(hidden_size, deterministic_size)
        self.prior_net = nn.Sequential(
            nn.Linear(deterministic_size, hidden_size), nn.ELU(), nn.Linear(hidden_size, 2 * stochastic_size)
        )
        self.posterior_net = (
            nn.Sequential(
                nn.Linear(deterministic_size + embedding_size + condition_size, hidden_size),
                nn.ELU(),
                nn.Linear(hidden_size, 2 * stochastic_size),
            )
            if own_posterior
            else None
        )

    @property
    def feature_size(self) -> int:
        return self.deterministic_size + self.stochastic_size

    def initial(self, batch_size: int, device: torch.device | str) -> LatentState:
        """All-zero latent of batch ``batch_size`` (the state before the first observation)."""
        return zero_latent(batch_size, self.deterministic_size, self.stochastic_size, device)

    def _gaussian(self, raw: torch.Tensor) -> Gaussian:
        return split_gaussians(raw, [self.stochastic_size], self.min_std)[0]

    def transition(
        self, state: LatentState, action: torch.Tensor | None, condition: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The next belief h_t (B, deterministic_size) from x_{t-1} (and a_{t-1} if action_size, and
        the transition condition if transition_condition_size)."""
        inputs = state.stochastic
        if self.action_size:
            if action is None:
                raise ValueError("this RSSM's prior takes the action; pass action")
            inputs = torch.cat([inputs, action], -1)
        if self.transition_condition_size:
            if condition is None:
                raise ValueError("this RSSM's transition takes a condition; pass condition")
            inputs = torch.cat([inputs, condition], -1)
        hidden = self.transition_input(inputs)
        return self.gru(hidden.to(state.belief.dtype), state.belief).float()

    def prior(self, belief: torch.Tensor) -> Gaussian:
        """p(x_t | h_t)."""
        return self._gaussian(self.prior_net(belief))

    def posterior(
        self, belief: torch.Tensor, embedding: torch.Tensor, condition: torch.Tensor | None = None
    ) -> Gaussian:
        """q(x_t | h_t, e_t, c_t)."""
        if self.posterior_net is None:
            raise ValueError("this RSSM has no posterior of its own (its model has a joint one)")
        inputs = [belief, embedding]
        if self.condition_size:
            if condition is None:
                raise ValueError("this RSSM's posterior takes a condition; pass condition")
            inputs.append(condition)
        return self._gaussian(self.posterior_net(torch.cat(inputs, -1)))

    def imagine_step(self, state: LatentState, action: torch.Tensor | None) -> LatentState:
        """One step of the prior: h_t from the transition, x_t sampled from p(x_t | h_t)."""
        belief = self.transition(state, action)
        return LatentState(belief, self.prior(belief).rsample())

    @staticmethod
    def features(state: LatentState) -> torch.Tensor:
        """Concatenated (B, deterministic_size + stochastic_size) features."""
        return torch.cat([state.belief, state.stochastic], -1)

    @staticmethod
    def reset(state: LatentState, keep: torch.Tensor) -> LatentState:
        """Zero the rows where ``keep`` (B, 1) is 0 (first step of an episode)."""
        return LatentState(state.belief * keep, state.stochastic * keep)
