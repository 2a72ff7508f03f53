"""TIA, Task Informed Abstractions (Fu et al., ICML 2021) on the shared kit.

Two full streams, each with its own conv encoder and RSSM (both priors take the action):
parts "task" and "distractor". Decoders:

- each stream's mask decoder gives RGB (..., 3, H, W) and 3 mask-feature channels; a learned
  1x1 conv + sigmoid over the 6 mask features of both gives m (..., 1, H, W) and the joint image
  o = m * o_task + (1 - m) * o_distractor, Normal(o, 1);
- a further decoder reconstructs the observation from the distractor stream alone.

Losses, each with its own Adam (its official code's split):

- task (encoder, RSSM, reward head): kl_scale * max(mean KL_task, free nats) - log p(o | joint)
  - log p(r | task);
- distractor (encoder, RSSM, distractor-only decoder): distractor_kl_scale * max(mean KL_dist,
  free nats) - adversarial_reward_scale * NLL(r | fitted distractor reward head) - log p(o |
  joint) - distractor_reconstruction_scale * log p(o | distractor alone);
- joint decoder (both mask decoders and the 1x1 conv): the sum of the two;
- distractor reward head: fitted by its own optimiser for ``distractor_reward_iterations`` steps
  on detached distractor features inside every update, before the adversarial term reads it.

Free nats apply after the mean over time and batch (TIA's ``tf.maximum(mean KL, free_nats)``).
Policy, value and imagination use the task stream only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from agents.kit.agent import WorldModelAgent
from agents.kit.config import ScaledKL, WorldModelConfig
from agents.kit.losses import image_nll
from agents.kit.networks import ConvDecoder, PartEncoders, ScalarHead
from agents.kit.rssm import RSSM, Gaussian, LatentState
from agents.kit.world_model import Latents, LossTerm, ObservedBatch, OptimizerGroup, WorldModel


@dataclass(frozen=True)
class TIAConfig(WorldModelConfig, ScaledKL):
    """TIA, Task Informed Abstractions (Fu et al., ICML 2021; defaults: its official DMC config).

    Two full streams, task and distractor, each with its own encoder, RSSM (both priors take the
    action) and mask decoder; the shared fields (encoder_channels, decoder_channels, ...) size
    both streams, as its config sizes them alike (cnn depth 26, RSSM 200/30).
    """

    encoder_channels: tuple[int, ...] = (26, 52, 104, 208)
    """Conv channels of each stream's encoder (TIA's cnn depth 26: 1, 2, 4, 8 x 26)."""
    embedding_size: int = 832
    """Each stream's embedding (32 x cnn depth: the flattened conv output, no linear layer)."""
    decoder_channels: tuple[int, ...] = (104, 52, 26)
    """Transposed-conv channels of every decoder (4, 2, 1 x cnn depth)."""
    hidden_size: int = 200
    """Width of the RSSM MLPs (TIA: the belief size)."""
    kl_scale: float | None = 1.0
    """Weight of the task stream's KL (TIA: 1 at every image size)."""
    distractor_deterministic_size: int = 200
    """Size of the distractor stream's GRU belief."""
    distractor_stochastic_size: int = 30
    """Size of the distractor stream's Gaussian state."""
    distractor_kl_scale: float = 1.0
    """Weight of the distractor stream's KL (free nats as the task stream's)."""
    adversarial_reward_scale: float = 20000.0
    """Weight of the adversarial term: the distractor stream is pushed to raise the fitted
    distractor reward head's NLL (TIA's disen_neg_rew_scale)."""
    distractor_reconstruction_scale: float = 1.5
    """Weight of the distractor-only reconstruction (TIA's disen_rec_scale)."""
    distractor_reward_iterations: int = 20
    """Adam steps fitting the distractor reward head on detached features before each update."""
    distractor_reward_lr: float = 6e-4
    """Learning rate of the distractor reward head's optimiser."""
    pretrain_updates: int = 100
    """Updates of the first burst (TIA: pretrain 100)."""

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(
            embedding_size=128, hidden_size=32, distractor_deterministic_size=32, distractor_stochastic_size=8,
            distractor_reward_iterations=5, adversarial_reward_scale=100.0, pretrain_updates=0,
        ),
        "cpu": dict(hidden_size=128),  # the distractor stream keeps debug's belief, as ``ours``' noise RSSM
    }  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.adversarial_reward_scale > 0 and self.distractor_reward_iterations < 1:
            raise ValueError(
                "distractor_reward_iterations must be >= 1 when adversarial_reward_scale > 0 (the head the "
                "adversarial term uses is fitted by those steps)"
            )


class TIAWorldModel(WorldModel):
    """Parts: the task stream and the distractor stream."""

    config: TIAConfig
    part_names: ClassVar[tuple[str, ...]] = ("task", "distractor")
    reward_parts: ClassVar[tuple[str, ...]] = ("task",)
    policy_parts: ClassVar[tuple[str, ...]] = ("task",)
    probe_parts: ClassVar[dict[str, tuple[str, ...]]] = {"s": ("task",), "z": ("distractor",)}

    def build_encoder(self) -> nn.Module:
        cfg = self.config
        return PartEncoders(self.image_size, cfg.encoder_channels, cfg.embedding_size, self.part_names)

    def build_parts(self) -> list[RSSM]:
        cfg = self.config
        task = RSSM(
            cfg.embedding_size, self.action_size, cfg.deterministic_size, cfg.stochastic_size, cfg.hidden_size,
            cfg.min_std,
        )  # fmt: skip
        distractor = RSSM(
            cfg.embedding_size, self.action_size, cfg.distractor_deterministic_size, cfg.distractor_stochastic_size,
            cfg.hidden_size, cfg.min_std,
        )  # fmt: skip

        def decoder(features: int, channels: int) -> ConvDecoder:
            return ConvDecoder(
                features, self.image_size, cfg.decoder_channels, cfg.decoder_depth, channels, cfg.embedding_size,
                activation_after_linear=False,
            )  # fmt: skip

        self.task_decoder = decoder(task.feature_size, 6)
        self.distractor_decoder = decoder(distractor.feature_size, 6)
        self.mask_conv = nn.Conv2d(6, 1, 1)
        self.distractor_only_decoder = decoder(distractor.feature_size, 3)
        self.distractor_reward_head = ScalarHead(distractor.feature_size, cfg.head_hidden_size, cfg.reward_layers)
        return [task, distractor]

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        new, priors, posteriors = [], [], []
        for rssm, latent, part_embedding in zip(self.parts.values(), latents, embedding.chunk(2, -1), strict=True):
            belief = rssm.transition(latent, action)
            posterior = rssm.posterior(belief, part_embedding)
            priors.append(rssm.prior(belief))
            posteriors.append(posterior)
            new.append(LatentState(belief, posterior.rsample() if sample else posterior.mean))
        return tuple(new), priors, posteriors

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        task, distractor = (RSSM.features(self.latent(latents, name)) for name in ("task", "distractor"))
        task_out = self.task_decoder(task)
        distractor_out = self.distractor_decoder(distractor)
        mask_features = torch.cat([task_out[..., 3:, :, :], distractor_out[..., 3:, :, :]], -3)
        lead = mask_features.shape[:-3]
        logits = self.mask_conv(mask_features.reshape(-1, *mask_features.shape[-3:]))
        mask = torch.sigmoid(logits.float()).reshape(*lead, 1, *logits.shape[-2:])
        task_img, distractor_img = task_out[..., :3, :, :], distractor_out[..., :3, :, :]
        return {
            "observation": mask * task_img + (1 - mask) * distractor_img,
            "state": task_img,
            "noise": distractor_img,
            "mask": mask,
            # A features tensor of its own: sharing the one above changes the order in which the
            # gradients accumulate, and the trained weights in their last bits (measured).
            "noise_only": self.distractor_only_decoder(RSSM.features(self.latent(latents, "distractor"))),
        }

    def kl_weights(self) -> list[tuple[float, float]]:
        cfg = self.config
        return [(cfg.resolved_kl_scale(self.image_size), cfg.free_nats), (cfg.distractor_kl_scale, cfg.free_nats)]

    def optimizer_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        task = [*self.encoder.task.parameters(), *self.parts["task"].parameters(), *self.reward_head.parameters()]
        if self.continuation_head is not None:
            task += list(self.continuation_head.parameters())
        distractor = [
            *self.encoder.distractor.parameters(), *self.parts["distractor"].parameters(),
            *self.distractor_only_decoder.parameters(),
        ]  # fmt: skip
        joint = [*self.task_decoder.parameters(), *self.distractor_decoder.parameters(), *self.mask_conv.parameters()]
        return [
            OptimizerGroup("model", tuple(task), "model_loss", cfg.model_lr, cfg.grad_clip),
            OptimizerGroup("distractor", tuple(distractor), "distractor_loss", cfg.model_lr, cfg.grad_clip),
            OptimizerGroup("decoder", tuple(joint), "decoder_loss", cfg.model_lr, cfg.grad_clip),
        ]

    def inner_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        parameters = tuple(self.distractor_reward_head.parameters())
        return [
            OptimizerGroup(
                "distractor_reward", parameters, "distractor_reward", cfg.distractor_reward_lr, cfg.grad_clip
            )
        ]

    derived_losses: ClassVar[dict[str, tuple[str, ...]]] = {"decoder_loss": ("model_loss", "distractor_loss")}
    free_nats_after_mean: ClassVar[bool] = True

    def loss_terms(self, batch: ObservedBatch) -> tuple[dict[str, LossTerm], dict[str, torch.Tensor]]:
        """The task stream's terms on ``model_loss``, the distractor stream's on
        ``distractor_loss``, the joint reconstruction on both (TIA's order of summation)."""
        cfg = self.config
        images = self.decode(batch.latents)
        kl = self.kl_terms(batch)
        fitted, adversarial = self.adversarial_reward_nll(
            "distractor_reward", self.distractor_reward_head, RSSM.features(self.latent(batch.latents, "distractor")),
            batch.rewards,
            cfg.distractor_reward_iterations,
        )  # fmt: skip
        distractor, both = ("distractor_loss",), ("model_loss", "distractor_loss")
        joint = image_nll(images["observation"], batch.target)
        distractor_only = image_nll(images["noise_only"], batch.target)
        drs = cfg.distractor_reconstruction_scale
        terms = {
            "kl_0": kl["kl_0"],
            "kl_1": dataclasses.replace(kl["kl_1"], losses=distractor),
            "distractor_reward_loss": LossTerm(adversarial, -cfg.adversarial_reward_scale, distractor),
            "reconstruction": LossTerm(joint, losses=both),
            **self.reward_terms(batch),
            "distractor_only_reconstruction": LossTerm(distractor_only, drs, distractor),
        }
        return terms, {"distractor_reward_fit": fitted}


class TIAAgent(WorldModelAgent):
    """TIA's agent: Dreamer v1's actor-critic on the task stream."""

    config_class: ClassVar[type[TIAConfig]] = TIAConfig
    world_model_class: ClassVar[type[WorldModel]] = TIAWorldModel
    agent_name: ClassVar[str] = "tia"
