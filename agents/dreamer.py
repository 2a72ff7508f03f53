"""A no-disentanglement baseline: one action-conditioned RSSM and one decoder (Dreamer v1 style).

The kit's minimal agent, with the same Gaussian RSSM, decoder and actor-critic as ``ours``: the
closest contrast to it. The paper's Dreamer column is DreamerV3 (``agents.dreamerv3``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch

from agents.kit.agent import WorldModelAgent
from agents.kit.config import ScaledKL, WorldModelConfig
from agents.kit.networks import ConvDecoder
from agents.kit.rssm import RSSM, Gaussian, LatentState
from agents.kit.world_model import Latents, WorldModel


@dataclass(frozen=True)
class DreamerConfig(WorldModelConfig, ScaledKL):
    """The no-disentanglement baseline: one RSSM (Dreamer v1 sizes 200/30) and one decoder."""

    hidden_size: int = 200
    """Width of the ELU MLPs inside the RSSM (prior and posterior)."""

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(hidden_size=64),
        "cpu": dict(hidden_size=128),
    }


class DreamerWorldModel(WorldModel):
    """Single RSSM h_t = f(h_{t-1}, x_{t-1}, a_{t-1}), q(x_t | h_t, o_t); decoder p(o_t | h_t, x_t)."""

    config: DreamerConfig

    def build_parts(self) -> list[RSSM]:
        cfg = self.config
        self.decoder = ConvDecoder(
            cfg.deterministic_size + cfg.stochastic_size, self.image_size, cfg.decoder_channels,
            cfg.decoder_depth, 3, cfg.embedding_size,
        )  # fmt: skip
        return [
            RSSM(cfg.embedding_size, self.action_size, cfg.deterministic_size, cfg.stochastic_size,
                 cfg.hidden_size, cfg.min_std)
        ]  # fmt: skip

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        rssm, (state,) = self.parts["state"], latents
        belief = rssm.transition(state, action)
        prior = rssm.prior(belief)
        posterior = rssm.posterior(belief, embedding)
        stochastic = posterior.rsample() if sample else posterior.mean
        return (LatentState(belief, stochastic),), [prior], [posterior]

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        image = self.decoder(RSSM.features(self.latent(latents, "state")))
        return {"observation": image}

    def kl_weights(self) -> list[tuple[float, float]]:
        return [(self.config.resolved_kl_scale(self.image_size), self.config.free_nats)]


class DreamerAgent(WorldModelAgent):
    """Dreamer (v1-style) on the shared world-model kit."""

    config_class: ClassVar[type[DreamerConfig]] = DreamerConfig
    world_model_class: ClassVar[type[WorldModel]] = DreamerWorldModel
    agent_name: ClassVar[str] = "dreamer"
