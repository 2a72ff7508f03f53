"""The paper's agent: a state RSSM and a noise RSSM with the structured posterior of Eq. 3.

- state prior p(s_t | s_{t-1}, a_{t-1}); noise prior p(z_t | z_{t-1}) (no action);
- posterior, in this order: q(z_t | z_{t-1}, o_t, s_{t-1}, a_{t-1}), then
  q(s_t | s_{t-1}, a_{t-1}, o_t, z_t). (s_{t-1}, a_{t-1}) enter z's posterior through the state
  belief h^s_t = GRU(h^s_{t-1}, s_{t-1}, a_{t-1}), their deterministic summary; z_t enters s's
  posterior as the sample;
- two decoders, state 8 layers and noise 4 (``symmetric_decoders``: both 8), composed by a learned
  mask (TIA) or additively;
- loss (Eq. 4-5): reconstruction + alpha KL_s + beta KL_z - log p(r_t | s_t), plus, when their
  weights are set, TIA's noise-only reconstruction, an s-z independence term and TIA's
  adversarial reward term on z (the noise RSSM alone is pushed to make the reward unpredictable
  from z by a reward head fitted on detached z features; its own optimiser);
- actor and critic on imagined state-only trajectories (part 0).
"""

from __future__ import annotations

from typing import ClassVar

import torch

from agents.config import OursConfig
from agents.losses import compose_images, cross_correlation, image_nll
from agents.networks import ConvDecoder, ScalarHead
from agents.rssm import RSSM, Gaussian, LatentState
from agents.world_model import Latents, OptimizerGroup, WorldModel
from agents.world_model_agent import WorldModelAgent


class OursWorldModel(WorldModel):
    """Parts: 0 = state RSSM (s), 1 = noise RSSM (z). Decoders: state (o^s | s), noise (o^z | z)."""

    config: OursConfig
    probe_parts: ClassVar[dict[str, tuple[int, ...]]] = {"s": (0,), "z": (1,)}

    def build_parts(self) -> list[RSSM]:
        cfg = self.config
        out_channels = 4 if cfg.composition == "mask" else 3
        state_features = cfg.deterministic_size + cfg.stochastic_size
        noise_features = cfg.noise_deterministic_size + cfg.noise_stochastic_size
        self.state_decoder = ConvDecoder(
            state_features, self.image_size, cfg.decoder_channels, cfg.decoder_depth, out_channels,
            cfg.embedding_size,
        )  # fmt: skip
        self.noise_decoder = ConvDecoder(
            noise_features, self.image_size, cfg.resolved_noise_decoder_channels, cfg.resolved_noise_decoder_depth,
            out_channels, cfg.embedding_size,
        )  # fmt: skip
        state = RSSM(
            cfg.embedding_size, self.action_size, cfg.deterministic_size, cfg.stochastic_size,
            cfg.hidden_size, cfg.min_std, condition_size=cfg.noise_stochastic_size,
        )  # fmt: skip
        noise = RSSM(
            cfg.embedding_size, 0, cfg.noise_deterministic_size, cfg.noise_stochastic_size,
            cfg.hidden_size, cfg.min_std, condition_size=cfg.deterministic_size,
        )  # fmt: skip
        if cfg.adversarial_reward_weight > 0:
            self.noise_reward_head = ScalarHead(noise_features, cfg.head_hidden_size, cfg.reward_layers)
        return [state, noise]

    def optimizer_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        if cfg.adversarial_reward_weight <= 0:
            return super().optimizer_groups()
        noise = {id(p) for p in self.parts[1].parameters()}
        head = {id(p) for p in self.noise_reward_head.parameters()}
        rest = tuple(p for p in self.parameters() if id(p) not in noise | head)
        return [
            OptimizerGroup("model", rest, "model_loss", cfg.model_lr, cfg.grad_clip),
            OptimizerGroup("noise", tuple(self.parts[1].parameters()), "noise_loss", cfg.model_lr, cfg.grad_clip),
        ]

    def inner_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        if cfg.adversarial_reward_weight <= 0:
            return []
        head = tuple(self.noise_reward_head.parameters())
        return [OptimizerGroup("noise_reward", head, "noise_reward", cfg.model_lr, cfg.grad_clip)]

    def group_losses(
        self, model_loss: torch.Tensor, latents: Latents, rewards: torch.Tensor
    ) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """TIA's adversarial term for the noise RSSM: its loss is the model's minus the weighted NLL
        of the reward from z, under a head first fitted on detached z features."""
        cfg = self.config
        if cfg.adversarial_reward_weight <= 0:
            return {}, {}
        fitted, adversarial = self.adversarial_reward_nll(
            "noise_reward", self.noise_reward_head, RSSM.features(latents[1]), rewards,
            cfg.adversarial_reward_iterations,
        )  # fmt: skip
        noise_loss = model_loss - cfg.adversarial_reward_weight * adversarial
        return {"noise_loss": noise_loss}, {"noise_reward_fit": fitted, "noise_reward_loss": adversarial}

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        state_rssm, noise_rssm = self.parts
        state_belief = state_rssm.transition(latents[0], action)  # h^s_t from (s_{t-1}, a_{t-1})
        noise_belief = noise_rssm.transition(latents[1], None)  # h^z_t from z_{t-1} only
        state_prior, noise_prior = state_rssm.prior(state_belief), noise_rssm.prior(noise_belief)
        # Eq. 3: z first, conditioned on (s_{t-1}, a_{t-1}) via h^s_t; then s given z_t.
        noise_post = noise_rssm.posterior(noise_belief, embedding, condition=state_belief)
        noise = noise_post.rsample() if sample else noise_post.mean
        state_post = state_rssm.posterior(state_belief, embedding, condition=noise)
        state = state_post.rsample() if sample else state_post.mean
        latents = (LatentState(state_belief, state), LatentState(noise_belief, noise))
        return latents, [state_prior, noise_prior], [state_post, noise_post]

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        state_out = self.state_decoder(RSSM.features(latents[0]))
        noise_out = self.noise_decoder(RSSM.features(latents[1]))
        observation, state_img, noise_img, mask = compose_images(state_out, noise_out, self.config.composition)
        return {"observation": observation, "state": state_img, "noise": noise_img, "mask": mask}

    def auxiliary_loss(
        self, images: dict[str, torch.Tensor], target: torch.Tensor, posteriors: list[Gaussian]
    ) -> tuple[torch.Tensor | float, dict[str, torch.Tensor]]:
        """TIA's distractor-only reconstruction and the s-z independence term, each if weighted."""
        cfg, total, metrics = self.config, 0.0, {}
        if cfg.noise_reconstruction_weight > 0:
            noise_only = image_nll(images["noise"], target)
            total = total + cfg.noise_reconstruction_weight * noise_only
            metrics["noise_only_reconstruction"] = noise_only
        if cfg.independence_weight > 0:
            correlation = cross_correlation(posteriors[0].mean, posteriors[1].mean)
            total = total + cfg.independence_weight * correlation
            metrics["sz_cross_correlation"] = correlation
        return total, metrics

    def kl_weights(self) -> list[tuple[float, float]]:
        cfg = self.config
        scale = cfg.resolved_kl_scale(self.image_size)
        return [
            (scale * cfg.kl_state_weight, cfg.free_nats),
            (scale * cfg.kl_noise_weight, cfg.free_nats_noise),
        ]


class OursAgent(WorldModelAgent):
    """The paper's disentangling agent (asymmetric decoders unless ``symmetric_decoders``)."""

    config_class: ClassVar[type[OursConfig]] = OursConfig
    world_model_class: ClassVar[type[WorldModel]] = OursWorldModel
    agent_name: ClassVar[str] = "ours"


class OursSymmetricAgent(OursAgent):
    """The paper's ablation (section 4.4): ``ours`` with both decoders 8 layers deep."""

    agent_name: ClassVar[str] = "ours-symmetric"

    @classmethod
    def config_preset(cls, name: str) -> OursConfig:
        return OursConfig(**{**OursConfig.preset_overrides(name), "symmetric_decoders": True})


# What separates s and z on the disentanglement benchmark (docs/agents.md, the trial table): equal
# KL prices with free nats on both parts (no latent collapses), TIA's distractor-only
# reconstruction (the noise lands in z) and TIA's adversarial reward term on z (the state stays out).
SEPARATION: dict[str, float] = {
    "kl_noise_weight": 1.0, "noise_reconstruction_weight": 1.0, "adversarial_reward_weight": 10.0,
}  # fmt: skip


class OursSeparatedAgent(OursAgent):
    """``ours`` with the remedies of ``SEPARATION`` on: the paper's model, not its loss weights
    (the paper keeps Denoised-MDP's alpha and beta). Free nats: 1 on both parts in ``debug`` (as
    measured), the state part's 3 on both in ``paper`` (not measured at that size)."""

    agent_name: ClassVar[str] = "ours-separated"

    @classmethod
    def config_preset(cls, name: str) -> OursConfig:
        overrides = OursConfig.preset_overrides(name)
        free_nats = 1.0 if name == "debug" else overrides.get("free_nats", OursConfig.free_nats)
        return OursConfig(**{**overrides, **SEPARATION, "free_nats": free_nats, "free_nats_noise": free_nats})
