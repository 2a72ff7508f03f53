"""DenoisedMDP (Wang et al., "Denoised MDPs", ICML 2022) on the shared kit.

Latent parts, each a GRU belief + Gaussian state (sizes in ``DenoisedMDPConfig``):

- x: prior p(x_t | x_{t-1}, a_{t-1}) (controllable, reward-relevant signal);
- y: prior p(y_t | y_{t-1}) (no action: uncontrollable);
- z (``z_part``, the paper's Fig. 2c variant): prior p(z_t | x_t, y_t, z_{t-1}, a_{t-1}),
  posterior q(z_t | x_t, y_t, h^z_t, o_t).

One joint posterior q(x_t, y_t | h^x_t, h^y_t, h^z_{t-1}, z_{t-1}, o_t) (an MLP as wide as the
two beliefs); one decoder p(o_t | x_t, y_t, z_t); reward r_t = f_x(x_t) + f_y(y_t) (a head per
part, summed); loss = reconstruction + reward NLL + alpha * (max(KL_x, free nats) + beta_y KL_y
+ beta_z KL_z). Policy, value and imagination use x only (with the x term of the reward).
Shapes as in ``agents.kit.world_model``: beliefs (B, D_part), states (B, S_part), embedding (B, E).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from agents.kit.agent import WorldModelAgent
from agents.kit.config import ScaledKL, WorldModelConfig
from agents.kit.networks import ConvDecoder, ConvEncoder
from agents.kit.rssm import RSSM, Gaussian, LatentState, split_gaussians
from agents.kit.world_model import Latents, WorldModel


@dataclass(frozen=True)
class DenoisedMDPConfig(WorldModelConfig, ScaledKL):
    """DenoisedMDP (Wang et al., ICML 2022; defaults: its official code's DMC settings).

    Parts x (its prior takes the action) and y (without), optionally z (``z_part``, its Fig. 2c
    variant for noise the action moves but the reward ignores). ``deterministic_size`` and
    ``stochastic_size`` are x's; every part's MLPs are as wide as its belief (its code).
    """

    deterministic_size: int = 120
    """Size of x's GRU belief."""
    stochastic_size: int = 20
    """Size of x's Gaussian state."""
    y_deterministic_size: int = 120
    """Size of y's GRU belief (its RoboDesk setting with z: 70)."""
    y_stochastic_size: int = 20
    """Size of y's Gaussian state (with z: 10)."""
    z_part: bool = False
    """Add the z part: prior on [x, y, z_{t-1}, action], posterior on [x, y, z belief, embedding]."""
    z_deterministic_size: int = 70
    """Size of z's GRU belief (when z_part)."""
    z_stochastic_size: int = 10
    """Size of z's Gaussian state (when z_part)."""
    kl_y_weight: float = 0.25
    """beta of y: its KL is weighted kl_scale * kl_y_weight (0.125 in its RoboDesk example)."""
    kl_z_weight: float = 0.25
    """beta of z: its KL is weighted kl_scale * kl_z_weight (when z_part)."""

    RETIRED_FIELDS: ClassVar[frozenset[str]] = frozenset({"hidden_size"})
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(y_deterministic_size=32, y_stochastic_size=8, z_deterministic_size=16, z_stochastic_size=4),
    }


class DenoisedMDPWorldModel(WorldModel):
    """Parts x, y and z (when ``z_part``). One decoder on all parts."""

    config: DenoisedMDPConfig
    reward_parts: ClassVar[tuple[str, ...]] = ("x", "y")
    policy_parts: ClassVar[tuple[str, ...]] = ("x",)

    @property
    def part_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("x", "y", "z") if self.config.z_part else ("x", "y")

    @property
    def probe_parts(self) -> dict[str, tuple[str, ...]]:  # type: ignore[override]
        """s is x; z is everything else (y, and z when on)."""
        return {"s": ("x",), "z": self.part_names[1:]}

    def build_encoder(self) -> nn.Module:
        cfg = self.config
        return ConvEncoder(self.image_size, cfg.encoder_channels, cfg.embedding_size, always_project=True)

    def build_parts(self) -> list[RSSM]:
        cfg = self.config
        x = RSSM(
            cfg.embedding_size, self.action_size, cfg.deterministic_size, cfg.stochastic_size,
            cfg.deterministic_size, cfg.min_std, own_posterior=False,
        )  # fmt: skip
        y = RSSM(
            cfg.embedding_size, 0, cfg.y_deterministic_size, cfg.y_stochastic_size,
            cfg.y_deterministic_size, cfg.min_std, own_posterior=False,
        )  # fmt: skip
        parts = [x, y]
        z_features = 0
        if cfg.z_part:
            xy_features = x.feature_size + y.feature_size
            z = RSSM(
                cfg.embedding_size, self.action_size, cfg.z_deterministic_size, cfg.z_stochastic_size,
                cfg.z_deterministic_size, cfg.min_std, condition_size=xy_features,
                transition_condition_size=xy_features,
            )  # fmt: skip
            parts.append(z)
            z_features = z.feature_size
        joint_width = cfg.deterministic_size + cfg.y_deterministic_size
        self.joint_posterior = nn.Sequential(
            nn.Linear(joint_width + z_features + cfg.embedding_size, joint_width),
            nn.ELU(),
            nn.Linear(joint_width, 2 * (cfg.stochastic_size + cfg.y_stochastic_size)),
        )
        self.decoder = ConvDecoder(
            sum(p.feature_size for p in parts), self.image_size, cfg.decoder_channels, cfg.decoder_depth, 3,
            cfg.embedding_size,
        )  # fmt: skip
        return parts

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        cfg = self.config
        x_rssm, y_rssm = self.parts["x"], self.parts["y"]
        x_latent, y_latent, *z_latent = latents
        x_belief = x_rssm.transition(x_latent, action)
        y_belief = y_rssm.transition(y_latent, None)
        priors = [x_rssm.prior(x_belief), y_rssm.prior(y_belief)]
        previous_z = [RSSM.features(z_latent[0])] if cfg.z_part else []
        raw = self.joint_posterior(torch.cat([x_belief, y_belief, *previous_z, embedding], -1))
        x_post, y_post = split_gaussians(raw, [cfg.stochastic_size, cfg.y_stochastic_size], cfg.min_std)
        posteriors = [x_post, y_post]
        x = x_post.rsample() if sample else x_post.mean
        y = y_post.rsample() if sample else y_post.mean
        new = [LatentState(x_belief, x), LatentState(y_belief, y)]
        if cfg.z_part:
            z_rssm = self.parts["z"]
            xy = torch.cat([RSSM.features(new[0]), RSSM.features(new[1])], -1)
            z_belief = z_rssm.transition(z_latent[0], action, condition=xy)
            z_post = z_rssm.posterior(z_belief, embedding, condition=xy)
            priors.append(z_rssm.prior(z_belief))
            posteriors.append(z_post)
            new.append(LatentState(z_belief, z_post.rsample() if sample else z_post.mean))
        return tuple(new), priors, posteriors

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        image = self.decoder(torch.cat([RSSM.features(lat) for lat in latents], -1))
        return {"observation": image}

    def kl_weights(self) -> list[tuple[float, float]]:
        cfg = self.config
        alpha = cfg.resolved_kl_scale(self.image_size)
        weights = [(alpha, cfg.free_nats), (alpha * cfg.kl_y_weight, 0.0)]
        if cfg.z_part:
            weights.append((alpha * cfg.kl_z_weight, 0.0))
        return weights


class DenoisedMDPAgent(WorldModelAgent):
    """DenoisedMDP's agent: Dreamer-style actor-critic on x alone."""

    config_class: ClassVar[type[DenoisedMDPConfig]] = DenoisedMDPConfig
    world_model_class: ClassVar[type[WorldModel]] = DenoisedMDPWorldModel
    agent_name: ClassVar[str] = "denoised-mdp"
