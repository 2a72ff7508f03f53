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
- actor and critic on imagined state-only trajectories (the part "state").

Three switches give TIA's structure instead, for the chain from TIA to ``ours``
(``agents.tia_to_ours``): an encoder per part, an action-conditioned noise prior and independent
posteriors; off in every registered agent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import torch

from agents.kit.agent import WorldModelAgent
from agents.kit.config import ScaledKL, WorldModelConfig
from agents.kit.losses import compose_images, cross_correlation, image_nll
from agents.kit.networks import ConvDecoder, PartEncoders, ScalarHead
from agents.kit.rssm import RSSM, Gaussian, LatentState
from agents.kit.world_model import Latents, LossTerm, ObservedBatch, OptimizerGroup, WorldModel


@dataclass(frozen=True)
class OursConfig(WorldModelConfig, ScaledKL):
    """The paper's agent: a state RSSM and an action-free noise RSSM, two asymmetric decoders."""

    deterministic_size: int = 120
    """Size of the GRU belief of the state RSSM (Denoised-MDP: 120)."""
    stochastic_size: int = 20
    """Size of the Gaussian state s of the state RSSM (Denoised-MDP: 20)."""
    noise_deterministic_size: int = 120
    """Size of the GRU belief of the noise RSSM."""
    noise_stochastic_size: int = 20
    """Size of the Gaussian noise state z."""
    hidden_size: int = 200
    """Width of the ELU MLPs inside the RSSM (prior and posterior)."""
    decoder_depth: int = 8
    """Conv layers of the state decoder (paper section 4.4: 8)."""
    noise_decoder_depth: int = 4
    """Conv layers of the noise decoder (paper: 4; ignored when symmetric_decoders)."""
    noise_decoder_width: float = 0.5
    """Channels of the noise decoder as a fraction of decoder_channels (the paper gives only the
    depths; half width keeps an update of ``ours`` within its speed budget, docs/agents.md)."""
    symmetric_decoders: bool = False
    """The paper's ablation: the noise decoder as deep as the state decoder (both 8 layers)."""
    composition: Literal["mask", "additive"] = "mask"
    """How the two decoder images make the observation: 'mask' (TIA's learned mask) or 'additive'."""
    kl_state_weight: float = 1.0
    """alpha = kl_scale * kl_state_weight multiplies KL_s (Denoised-MDP: 1)."""
    kl_noise_weight: float = 0.25
    """beta = kl_scale * kl_noise_weight multiplies KL_z (Denoised-MDP: 0.25; 0.125 for RoboDesk)."""
    free_nats_noise: float = 0.0
    """Free nats of the noise KL (Denoised-MDP gives free nats to the signal part only)."""
    noise_reconstruction_weight: float = 0.0
    """Weight of TIA's distractor-only reconstruction: the noise decoder's image alone must also
    explain the observation (pulls what the video shows into z). 0 turns it off."""
    adversarial_reward_weight: float = 0.0
    """Weight of TIA's adversarial reward term on z: the noise RSSM (its own optimiser) is pushed
    to raise the NLL of the reward under a head fitted on detached z features. 0 turns it off."""
    adversarial_reward_iterations: int = 5
    """Adam steps fitting that head before each update (TIA: 20)."""
    independence_weight: float = 0.0
    """Weight of the statistical-independence term between s and z (the paper's abstract speaks
    of a correlation-coefficient objective): the mean squared cross-correlation of the
    standardised posterior means of s and z over the batch. 0 turns it off."""
    encoder_per_part: bool = False
    """TIA's encoders: each RSSM reads the frame through a conv encoder of its own (the links
    from TIA to ``ours`` in ``agents.tia_to_ours``); False: one encoder for both (the paper)."""
    noise_prior_action: bool = False
    """TIA's distractor prior: the noise RSSM's transition also takes the action; False: the
    action-free p(z_t | z_{t-1}) of the paper."""
    posterior: Literal["structured", "independent"] = "structured"
    """'structured': Eq. 3 (z's posterior sees the state belief, s's the sample of z);
    'independent': TIA's posteriors, each from its own belief and embedding only."""

    # No free nats on KL_s in debug: the synthetic dot's state is worth far less than a nat per
    # step, so free nats would let s hold the distractors at no cost, while every nat in z is paid
    # for (measured in docs/agents.md: the state is then in s more reliably).
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(hidden_size=64, noise_deterministic_size=32, noise_stochastic_size=8, free_nats=0.0),
        "cpu": dict(hidden_size=128),  # the noise RSSM keeps debug's sizes
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.adversarial_reward_weight > 0 and self.adversarial_reward_iterations < 1:
            raise ValueError(
                "adversarial_reward_iterations must be >= 1 when adversarial_reward_weight > 0 (the head the "
                "term uses is fitted by those steps)"
            )
        if self.resolved_noise_decoder_depth < 4:
            raise ValueError(
                f"noise_decoder_depth must be >= 4 (the up-sampling layers), got {self.noise_decoder_depth}"
            )

    @property
    def resolved_noise_decoder_depth(self) -> int:
        return self.decoder_depth if self.symmetric_decoders else self.noise_decoder_depth

    @property
    def resolved_noise_decoder_channels(self) -> tuple[int, ...]:
        # The width is its own knob: the symmetric ablation changes the depth only (the paper's
        # table 2 varies decoder depth at equal width).
        return tuple(max(1, round(c * self.noise_decoder_width)) for c in self.decoder_channels)


class OursWorldModel(WorldModel):
    """Parts: the state RSSM (s) and the noise RSSM (z). Decoders: state (o^s | s), noise (o^z | z)."""

    config: OursConfig
    part_names: ClassVar[tuple[str, ...]] = ("state", "noise")
    probe_parts: ClassVar[dict[str, tuple[str, ...]]] = {"s": ("state",), "z": ("noise",)}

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
        structured = cfg.posterior == "structured"
        state = RSSM(
            cfg.embedding_size, self.action_size, cfg.deterministic_size, cfg.stochastic_size,
            cfg.hidden_size, cfg.min_std, condition_size=cfg.noise_stochastic_size if structured else 0,
        )  # fmt: skip
        noise = RSSM(
            cfg.embedding_size, self.action_size if cfg.noise_prior_action else 0, cfg.noise_deterministic_size,
            cfg.noise_stochastic_size, cfg.hidden_size, cfg.min_std,
            condition_size=cfg.deterministic_size if structured else 0,
        )  # fmt: skip
        if cfg.adversarial_reward_weight > 0:
            self.noise_reward_head = ScalarHead(noise_features, cfg.head_hidden_size, cfg.reward_layers)
        return [state, noise]

    def build_encoder(self) -> torch.nn.Module:
        cfg = self.config
        if not cfg.encoder_per_part:
            return super().build_encoder()
        return PartEncoders(self.image_size, cfg.encoder_channels, cfg.embedding_size, self.part_names)

    def optimizer_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        if cfg.adversarial_reward_weight <= 0:
            return super().optimizer_groups()
        # The noise stream: its RSSM and, with an encoder per part, its encoder (TIA's group).
        stream = [*self.parts["noise"].parameters(), *(self.encoder.noise.parameters() if cfg.encoder_per_part else ())]
        noise = {id(p) for p in stream}
        head = {id(p) for p in self.noise_reward_head.parameters()}
        rest = tuple(p for p in self.parameters() if id(p) not in noise | head)
        return [
            OptimizerGroup("model", rest, "model_loss", cfg.model_lr, cfg.grad_clip),
            OptimizerGroup("noise", tuple(stream), "noise_loss", cfg.model_lr, cfg.grad_clip),
        ]

    def inner_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        if cfg.adversarial_reward_weight <= 0:
            return []
        head = tuple(self.noise_reward_head.parameters())
        return [OptimizerGroup("noise_reward", head, "noise_reward", cfg.model_lr, cfg.grad_clip)]

    @property
    def derived_losses(self) -> dict[str, tuple[str, ...]]:  # type: ignore[override]
        """With TIA's adversarial term, the noise RSSM's own loss: the model loss and that term."""
        return {"noise_loss": ("model_loss",)} if self.config.adversarial_reward_weight > 0 else {}

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        cfg = self.config
        state_rssm, noise_rssm = self.parts["state"], self.parts["noise"]
        state_latent, noise_latent = latents
        state_embedding, noise_embedding = embedding.chunk(2, -1) if cfg.encoder_per_part else (embedding, embedding)
        state_belief = state_rssm.transition(state_latent, action)  # h^s_t from (s_{t-1}, a_{t-1})
        # h^z_t from z_{t-1} only (the paper), or with a_{t-1} too (TIA)
        noise_belief = noise_rssm.transition(noise_latent, action if cfg.noise_prior_action else None)
        state_prior, noise_prior = state_rssm.prior(state_belief), noise_rssm.prior(noise_belief)
        structured = cfg.posterior == "structured"
        # Eq. 3: z first, conditioned on (s_{t-1}, a_{t-1}) via h^s_t; then s given z_t.
        noise_post = noise_rssm.posterior(noise_belief, noise_embedding, condition=state_belief if structured else None)
        noise = noise_post.rsample() if sample else noise_post.mean
        state_post = state_rssm.posterior(state_belief, state_embedding, condition=noise if structured else None)
        state = state_post.rsample() if sample else state_post.mean
        latents = (LatentState(state_belief, state), LatentState(noise_belief, noise))
        return latents, [state_prior, noise_prior], [state_post, noise_post]

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        state_out = self.state_decoder(RSSM.features(self.latent(latents, "state")))
        noise_out = self.noise_decoder(RSSM.features(self.latent(latents, "noise")))
        observation, state_img, noise_img, mask = compose_images(state_out, noise_out, self.config.composition)
        return {"observation": observation, "state": state_img, "noise": noise_img, "mask": mask}

    def auxiliary_terms(
        self, batch: ObservedBatch, images: dict[str, torch.Tensor]
    ) -> tuple[dict[str, LossTerm], dict[str, torch.Tensor]]:
        """TIA's distractor-only reconstruction, the s-z independence term and TIA's adversarial
        reward term on z (the noise loss raises the NLL of the reward from z under a head first
        fitted on detached z features), each if weighted."""
        cfg, terms, metrics = self.config, {}, {}
        if cfg.noise_reconstruction_weight > 0:
            noise_only = image_nll(images["noise"], batch.target)
            terms["noise_only_reconstruction"] = LossTerm(noise_only, cfg.noise_reconstruction_weight)
        if cfg.independence_weight > 0:
            posteriors = self.stack_gaussians(batch.posteriors)
            state, noise = (posteriors[self.index(name)] for name in ("state", "noise"))
            correlation = cross_correlation(state.mean, noise.mean)
            terms["sz_cross_correlation"] = LossTerm(correlation, cfg.independence_weight)
        if cfg.adversarial_reward_weight > 0:
            noise = RSSM.features(self.latent(batch.latents, "noise"))
            fitted, adversarial = self.adversarial_reward_nll(
                "noise_reward", self.noise_reward_head, noise, batch.rewards, cfg.adversarial_reward_iterations
            )
            terms["noise_reward_loss"] = LossTerm(adversarial, -cfg.adversarial_reward_weight, ("noise_loss",))
            metrics["noise_reward_fit"] = fitted
        return terms, metrics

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


@dataclass(frozen=True)
class OursSymmetricConfig(OursConfig):
    """``ours``'s config with the paper's ablation on by default."""

    symmetric_decoders: bool = True
    """The paper's ablation (section 4.4): the noise decoder as deep as the state decoder (8)."""


class OursSymmetricAgent(OursAgent):
    """The paper's ablation (section 4.4): ``ours`` with both decoders 8 layers deep."""

    config_class: ClassVar[type[OursConfig]] = OursSymmetricConfig
    agent_name: ClassVar[str] = "ours-symmetric"


# The terms `ours-separated` adds (docs/agents.md measures what they reach): equal KL prices with
# free nats on both parts (so neither latent collapses), TIA's distractor-only reconstruction (meant
# to put the noise in z) and TIA's adversarial reward term on z (meant to keep the state out of it).
SEPARATION: dict[str, float] = {
    "kl_noise_weight": 1.0, "noise_reconstruction_weight": 1.0, "adversarial_reward_weight": 10.0,
}  # fmt: skip


@dataclass(frozen=True)
class OursSeparatedConfig(OursConfig):
    """``ours``'s config with the terms of ``SEPARATION`` on by default: the paper's model, not
    its loss weights (the paper keeps Denoised-MDP's alpha and beta). Free nats: 1 on both parts
    in ``debug`` (as measured), the state part's 3 on both in ``paper`` (not measured at that size)."""

    kl_noise_weight: float = SEPARATION["kl_noise_weight"]
    """beta = kl_scale * kl_noise_weight: the state's price (alpha's weight 1) for z too."""
    noise_reconstruction_weight: float = SEPARATION["noise_reconstruction_weight"]
    """Weight of TIA's distractor-only reconstruction."""
    adversarial_reward_weight: float = SEPARATION["adversarial_reward_weight"]
    """Weight of TIA's adversarial reward term on z."""
    free_nats_noise: float = 3.0
    """Free nats of the noise KL: the state part's."""

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {"paper": {}, "debug": dict(free_nats=1.0, free_nats_noise=1.0)}


class OursSeparatedAgent(OursAgent):
    """``ours`` with the terms of ``SEPARATION`` on (``OursSeparatedConfig``)."""

    config_class: ClassVar[type[OursConfig]] = OursSeparatedConfig
    agent_name: ClassVar[str] = "ours-separated"
