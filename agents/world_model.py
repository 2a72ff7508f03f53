"""The shared world-model skeleton: encoder, latent parts (RSSMs), decoder(s), reward head.

A world model's latent is a tuple of ``LatentState``, one per RSSM part; part 0 is the state the
reward head and the policy see (Dreamer has one part; ``ours`` has state and noise). Subclasses
define only ``step`` (one filtering step of all parts) and ``decode`` (latents -> images).
"""

from __future__ import annotations

import abc
from typing import Any

import torch
from torch import nn

from agents.config import WorldModelConfig
from agents.losses import free_nats_kl, gaussian_kl, image_nll, scalar_nll
from agents.networks import ConvEncoder, ScalarHead, preprocess
from agents.rssm import RSSM, Gaussian, LatentState

Latents = tuple[LatentState, ...]


class WorldModel(nn.Module, abc.ABC):
    """Encoder + RSSM parts + decoders + reward head p(r_t | part-0 features).

    Inputs of ``loss``: observations (T, B, H, W, 3) uint8, actions (T, B, A) (a_{t-1}, the action
    that led to o_t, zero at episode starts), rewards (T, B), is_first (T, B) bool.
    """

    def __init__(self, image_size: int, action_size: int, config: WorldModelConfig) -> None:
        super().__init__()
        self.image_size = image_size
        self.action_size = action_size
        self.config = config
        self.encoder = ConvEncoder(image_size, config.encoder_channels, config.embedding_size)
        self.parts = nn.ModuleList(self.build_parts())
        self.reward_head = ScalarHead(self.parts[0].feature_size, config.head_hidden_size, config.reward_layers)

    # -- what subclasses define ---------------------------------------------------------------
    @abc.abstractmethod
    def build_parts(self) -> list[RSSM]:
        """The RSSMs, part 0 being the policy/reward state."""

    @abc.abstractmethod
    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        """One filtering step: (posterior latents, priors, posteriors), one entry per part.

        ``sample=False`` takes posterior means instead of samples (deterministic acting).
        """

    @abc.abstractmethod
    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        """Images (..., 3, H, W) from latents with leading dims (...): key 'observation' at least."""

    @abc.abstractmethod
    def kl_weights(self) -> list[tuple[float, float]]:
        """(weight, free nats) of each part's KL."""

    def auxiliary_loss(
        self, images: dict[str, torch.Tensor], target: torch.Tensor, posteriors: list[Gaussian]
    ) -> tuple[torch.Tensor | float, dict[str, torch.Tensor]]:
        """Agent-specific terms added to the loss (0 by default); ``posteriors`` per part, (T, B, S)."""
        return 0.0, {}

    # -- shared -------------------------------------------------------------------------------
    def reward_features(self, latents: Latents) -> torch.Tensor:
        """What the reward head reads: the features of part 0 (the state) only."""
        return RSSM.features(latents[0])

    @property
    def policy_rssm(self) -> RSSM:
        return self.parts[0]

    def initial(self, batch_size: int, device: torch.device | str) -> Latents:
        return tuple(part.initial(batch_size, device) for part in self.parts)

    def filter_step(
        self,
        latents: Latents,
        action: torch.Tensor,
        obs: torch.Tensor,
        is_first: torch.Tensor,
        sample: bool = True,
    ) -> tuple[Latents, list[Gaussian]]:
        """One step for acting: obs (B, H, W, 3) uint8, action a_{t-1} (B, A), is_first (B,)."""
        keep = (~is_first).float().unsqueeze(-1)
        latents = tuple(RSSM.reset(lat, keep) for lat in latents)
        embedding = self.encoder(preprocess(obs))
        new, _, posteriors = self.step(latents, action * keep, embedding, sample)
        return new, posteriors

    def observe(
        self, obs: torch.Tensor, actions: torch.Tensor, is_first: torch.Tensor
    ) -> tuple[list[Latents], list[list[Gaussian]], list[list[Gaussian]]]:
        """Filter a batch of sequences from zero latents: per time step, latents, priors, posteriors."""
        embeddings = self.encoder(preprocess(obs))
        keep = (~is_first).float().unsqueeze(-1)
        latents = self.initial(obs.shape[1], obs.device)
        all_latents, all_priors, all_posteriors = [], [], []
        for t in range(obs.shape[0]):
            latents = tuple(RSSM.reset(lat, keep[t]) for lat in latents)
            latents, priors, posteriors = self.step(latents, actions[t] * keep[t], embeddings[t])
            all_latents.append(latents)
            all_priors.append(priors)
            all_posteriors.append(posteriors)
        return all_latents, all_priors, all_posteriors

    @staticmethod
    def stack(latents: list[Latents]) -> Latents:
        """Per-step latents -> one latent per part with tensors (T, B, ...)."""
        return tuple(
            LatentState(
                torch.stack([lat[i].belief for lat in latents]),
                torch.stack([lat[i].stochastic for lat in latents]),
            )
            for i in range(len(latents[0]))
        )

    def loss(
        self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, is_first: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, float], LatentState]:
        """Eq. 4-5: reconstruction + sum_parts weight * KL - log p(r | part 0).

        Returns (loss, metrics, part-0 posterior latents flattened to (T * B, ...), detached), the
        last being the start states of imagination.
        """
        latents, priors, posteriors = self.observe(obs, actions, is_first)
        stacked = self.stack(latents)
        images = self.decode(stacked)
        target = preprocess(obs)
        reconstruction = image_nll(images["observation"], target)
        reward_pred = self.reward_head(self.reward_features(stacked))
        reward_loss = scalar_nll(reward_pred, rewards)
        loss = reconstruction + self.config.reward_loss_scale * reward_loss
        metrics: dict[str, Any] = {"reconstruction": reconstruction, "reward_loss": reward_loss}
        stacked_posteriors = []
        for i, (weight, free_nats) in enumerate(self.kl_weights()):
            post = Gaussian(*(torch.stack([p[i][k] for p in posteriors]) for k in range(2)))
            prior = Gaussian(*(torch.stack([p[i][k] for p in priors]) for k in range(2)))
            kl = gaussian_kl(post, prior)
            loss = loss + weight * free_nats_kl(kl, free_nats)
            metrics[f"kl_{i}"] = kl.mean()
            stacked_posteriors.append(post)
        extra, extra_metrics = self.auxiliary_loss(images, target, stacked_posteriors)
        loss = loss + extra
        metrics.update(extra_metrics)
        metrics["model_loss"] = loss
        start = LatentState(*(x.detach().reshape(-1, x.shape[-1]) for x in stacked[0]))
        return loss, {k: float(v.detach()) for k, v in metrics.items()}, start

    @torch.no_grad()
    def probe_features(self, obs: torch.Tensor, actions: torch.Tensor, is_first: torch.Tensor) -> list[torch.Tensor]:
        """Per part, the features [belief, posterior sample] of each step: (T, B, F).

        Samples, not means: what the decoders and heads consume. A posterior mean that moves by a
        tiny fraction of its std carries almost no information (its KL is near 0), yet a linear
        probe on the mean would still decode it.
        """
        latents, _, _ = self.observe(obs, actions, is_first)
        return [RSSM.features(part) for part in self.stack(latents)]
