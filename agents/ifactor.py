"""IFactor (Liu et al., "Learning World Models with Identifiable Factorization", NeurIPS 2023),
re-implemented on the kit: no official code exists. What is not in the paper's text comes from
a public research repository that appears to hold the authors' earlier code on DreamerV2
(docs/agents.md lists each choice and its source).

Four Gaussian latent blocks by action and reward relevance, each a GRU belief and a state:

- s1 (controllable, reward-relevant): h1 from [s1, s2, a] at t-1;
- s2 (uncontrollable, reward-relevant): h2 from [s1, s2] (no action);
- s3 (controllable, reward-irrelevant): h3 from [s3, a];
- s4 (uncontrollable, reward-irrelevant): h4 from [s4].

Posteriors: (s1, s2) jointly from [h1, h2, e_t]; s3 from [h3, e_t]; s4 from [h4, e_t]. One
decoder on all blocks; reward (and continuation) heads on [h1, s1, h2, s2]. Loss: image NLL +
reward_loss_scale reward NLL + sum_i w_i KL_i (KL balancing: balance KL(sg(q) || p) + (1 -
balance) KL(q || sg(p))) + mi_weight (- I_r(s1, s2) - I_a(s1, s3) + I_r(s3, s4) + I_a(s2, s4)),
the four mutual informations estimated by MINE critics (``mi_terms``). Policy, value and
imagination on s1 and s2 together (their priors depend on each other and on nothing else).
Shapes: beliefs (B, D_i), states (B, S_i), embedding (B, E).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import torch
from torch import nn

from agents.kit.agent import WorldModelAgent
from agents.kit.config import WorldModelConfig
from agents.kit.losses import balanced_kl, gaussian_kl
from agents.kit.networks import MLP, ConvDecoder, ScalarHead
from agents.kit.rssm import RSSM, Gaussian, LatentState, split_gaussians
from agents.kit.world_model import Latents, LossTerm, ObservedBatch, OptimizerGroup, SummedHeads, WorldModel


@dataclass(frozen=True)
class IFactorConfig(WorldModelConfig):
    """IFactor (Liu et al., NeurIPS 2023), re-implemented: block s1 has ``deterministic_size`` /
    ``stochastic_size``, blocks s2-s4 ``other_*`` (the authors' RoboDesk sizes: 120/20 and
    40/10); loss weights from the same source."""

    deterministic_size: int = 120
    """Size of s1's GRU belief (Denoised-MDP's size for the controllable reward-relevant part)."""
    stochastic_size: int = 20
    """Size of s1's Gaussian state."""
    other_deterministic_size: int = 40
    """Size of the GRU beliefs of s2, s3 and s4."""
    other_stochastic_size: int = 10
    """Size of the Gaussian states of s2, s3 and s4."""
    hidden_size: int = 400
    """Width of the blocks' MLPs and of the joint posterior of (s1, s2)."""
    block_kl_weights: tuple[float, float, float, float] = (2.0, 2.0, 0.25, 0.25)
    """KL weight of each block (reward-relevant blocks 2, the others 0.25)."""
    kl_balance: float = 0.8
    """DreamerV2's KL balancing: this share trains the prior, the rest the posterior."""
    free_nats: float = 0.0
    """Free nats per block KL (none in the authors' setting)."""
    reward_loss_scale: float = 5.0
    """Weight of the reward NLL."""
    continuation_loss_scale: float = 10.0
    """Weight of the continuation NLL (when continuation_head)."""
    mi_weight: float = 0.1
    """Weight of each of the four mutual-information terms."""
    mi_critic_hidden_size: int = 256
    """Width of the MINE critics (2 hidden ELU layers; the authors' module is not public)."""
    mi_critic_lr_scale: float = 2.0
    """The critics' learning rate as a multiple of model_lr."""
    mi_critic_steps: int = 1
    """Adam steps of the critics per world-model update, on the same batch."""
    mi_warmup_updates: int = 300
    """World-model updates before the MI terms join the loss (the critics train from the start)."""

    RETIRED_FIELDS: ClassVar[frozenset[str]] = frozenset({"kl_scale"})
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(
            hidden_size=64, other_deterministic_size=16, other_stochastic_size=4, mi_critic_hidden_size=32,
            mi_warmup_updates=100, free_nats=0.0,
        ),
        "cpu": dict(hidden_size=128),  # the other three parts keep debug's sizes
    }  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.sequence_length < 2:  # the MI terms pair each step with the next
            raise ValueError(
                f"IFactorConfig.sequence_length must be >= 2 (the MI terms pair each step with the next), "
                f"got {self.sequence_length}"
            )


class MITerm(NamedTuple):
    """One of IFactor's four mutual-information terms: I(states of ``blocks`` at t; ``target``
    | states of ``condition`` at t-1), raised (``sign`` +1) or lowered (-1) by the loss."""

    name: str
    sign: int
    blocks: tuple[str, ...]
    target: str
    condition: tuple[str, ...]


MI_TERMS: tuple[MITerm, ...] = (
    MITerm("reward_s1s2", +1, ("s1", "s2"), "reward", ("s1", "s2")),
    MITerm("action_s1s3", +1, ("s1", "s3"), "action", ("s1", "s2", "s3", "s4")),
    MITerm("reward_s3s4", -1, ("s3", "s4"), "reward", ("s3", "s4")),
    MITerm("action_s2s4", -1, ("s2", "s4"), "action", ("s1", "s2", "s3", "s4")),
)


def mine_lower_bound(critic: nn.Module, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """MINE's Donsker-Varadhan bound on I(X; Y) from N paired samples x (N, Dx), y (N, Dy):
    mean T(x, y) - log mean exp T(x, y') with y' the y of another sample (a fixed shift)."""
    joint = critic(torch.cat([x, y], -1)).squeeze(-1)
    shuffled = torch.roll(y, shifts=max(1, len(y) // 2), dims=0)
    marginal = critic(torch.cat([x, shuffled], -1)).squeeze(-1)
    return joint.mean() - (torch.logsumexp(marginal, 0) - math.log(len(marginal)))


class IFactorWorldModel(WorldModel):
    """Parts: the blocks s1-s4."""

    config: IFactorConfig
    part_names: ClassVar[tuple[str, ...]] = ("s1", "s2", "s3", "s4")
    reward_parts: ClassVar[tuple[str, ...]] = ("s1", "s2")
    policy_parts: ClassVar[tuple[str, ...]] = ("s1", "s2")
    probe_parts: ClassVar[dict[str, tuple[str, ...]]] = {
        "s": ("s1", "s2"), "z": ("s3", "s4"), "s1": ("s1",), "s2": ("s2",), "s3": ("s3",), "s4": ("s4",),
    }  # fmt: skip

    def build_parts(self) -> list[RSSM]:
        cfg = self.config
        e, a, h = cfg.embedding_size, self.action_size, cfg.hidden_size
        d, s = cfg.other_deterministic_size, cfg.other_stochastic_size
        blocks = [
            RSSM(e, a, cfg.deterministic_size, cfg.stochastic_size, h, cfg.min_std, transition_condition_size=s,
                 own_posterior=False),
            RSSM(e, 0, d, s, h, cfg.min_std, transition_condition_size=cfg.stochastic_size, own_posterior=False),
            RSSM(e, a, d, s, h, cfg.min_std),
            RSSM(e, 0, d, s, h, cfg.min_std),
        ]  # fmt: skip
        self.joint_posterior = nn.Sequential(
            nn.Linear(cfg.deterministic_size + d + e, h), nn.ELU(), nn.Linear(h, 2 * (cfg.stochastic_size + s))
        )
        self.decoder = ConvDecoder(
            sum(b.feature_size for b in blocks), self.image_size, cfg.decoder_channels, cfg.decoder_depth, 3, e
        )
        sizes = {"reward": 1, "action": self.action_size}
        states = dict(zip(self.part_names, (block.stochastic_size for block in blocks), strict=True))

        def critic_inputs(term: MITerm) -> int:
            inputs = sum(states[name] for name in (*term.blocks, *term.condition))
            return inputs + (a if term.target == "reward" else 0) + sizes[term.target]

        self.mi_critics = nn.ModuleDict(
            {term.name: MLP(critic_inputs(term), 1, cfg.mi_critic_hidden_size, 2) for term in MI_TERMS}
        )
        self.register_buffer("updates_seen", torch.zeros((), dtype=torch.long))
        return blocks

    def build_heads(self) -> tuple[SummedHeads, nn.Module | None]:
        cfg = self.config
        size = self.parts["s1"].feature_size + self.parts["s2"].feature_size
        continuation = ScalarHead(size, cfg.head_hidden_size, cfg.reward_layers) if cfg.continuation_head else None
        return SummedHeads({"s1_s2": ScalarHead(size, cfg.head_hidden_size, cfg.reward_layers)}), continuation

    def predict_reward(self, latents: Latents, parts: tuple[str, ...] | None = None) -> torch.Tensor:
        """One head on [h1, s1, h2, s2] (the reward-relevant blocks together); ``latents`` starts
        with s1 and s2 (a full latent tuple, or the policy parts')."""
        s1, s2 = latents[self.index("s1")], latents[self.index("s2")]
        return self.reward_head.heads["s1_s2"](torch.cat([RSSM.features(s1), RSSM.features(s2)], -1))

    def imagined_reward(self, policy_latents: Latents) -> torch.Tensor:
        return self.predict_reward(policy_latents)

    def imagine_step(self, latents: Latents, action: torch.Tensor) -> Latents:
        b1, b2 = self.parts["s1"], self.parts["s2"]
        s1, s2 = latents
        h1 = b1.transition(s1, action, condition=s2.stochastic)
        h2 = b2.transition(s2, None, condition=s1.stochastic)
        return LatentState(h1, b1.prior(h1).rsample()), LatentState(h2, b2.prior(h2).rsample())

    def step(
        self, latents: Latents, action: torch.Tensor, embedding: torch.Tensor, sample: bool = True
    ) -> tuple[Latents, list[Gaussian], list[Gaussian]]:
        cfg = self.config
        b1, b2, b3, b4 = self.parts.values()
        s1, s2, s3, s4 = latents
        beliefs = [
            b1.transition(s1, action, condition=s2.stochastic),
            b2.transition(s2, None, condition=s1.stochastic),
            b3.transition(s3, action),
            b4.transition(s4, None),
        ]
        priors = [block.prior(h) for block, h in zip(self.parts.values(), beliefs, strict=True)]
        raw = self.joint_posterior(torch.cat([beliefs[0], beliefs[1], embedding], -1))
        joint = split_gaussians(raw, [cfg.stochastic_size, cfg.other_stochastic_size], cfg.min_std)
        posteriors = [*joint, b3.posterior(beliefs[2], embedding), b4.posterior(beliefs[3], embedding)]
        states = [p.rsample() if sample else p.mean for p in posteriors]
        return tuple(LatentState(h, z) for h, z in zip(beliefs, states, strict=True)), priors, posteriors

    def decode(self, latents: Latents) -> dict[str, torch.Tensor]:
        return {"observation": self.decoder(torch.cat([RSSM.features(lat) for lat in latents], -1))}

    def kl_weights(self) -> list[tuple[float, float]]:
        cfg = self.config
        return [(w, cfg.free_nats) for w in cfg.block_kl_weights]

    def optimizer_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        critics = {id(p) for p in self.mi_critics.parameters()}
        model = tuple(p for p in self.parameters() if id(p) not in critics)
        return [OptimizerGroup("model", model, "model_loss", cfg.model_lr, cfg.grad_clip)]

    def inner_groups(self) -> list[OptimizerGroup]:
        cfg = self.config
        lr = cfg.mi_critic_lr_scale * cfg.model_lr
        return [OptimizerGroup("mi_critics", tuple(self.mi_critics.parameters()), "mi", lr, cfg.grad_clip)]

    def mi_terms(self, stacked: Latents, actions: torch.Tensor, rewards: torch.Tensor) -> dict[str, torch.Tensor]:
        """Each term's MINE estimate at the steps t >= 1 of the sequences, with the conditioning
        variables (blocks at t-1 and, for reward terms, a_{t-1}) detached, as the critics' input."""
        out = {}
        for name, _, blocks, target, condition_blocks in MI_TERMS:
            x = [self.latent(stacked, block).stochastic[1:] for block in blocks]
            condition = [self.latent(stacked, block).stochastic[:-1].detach() for block in condition_blocks]
            if target == "reward":
                condition.append(actions[1:].detach())
                y = rewards[1:].unsqueeze(-1)
            else:
                y = actions[1:]
            inputs = torch.cat([*x, *condition], -1)
            out[name] = mine_lower_bound(
                self.mi_critics[name], inputs.reshape(-1, inputs.shape[-1]), y.reshape(-1, y.shape[-1])
            )
        return out

    def part_kl(self, posterior: Gaussian, prior: Gaussian) -> torch.Tensor:
        """DreamerV2's KL balancing: balance KL(sg(q) || p) + (1 - balance) KL(q || sg(p)), (T, B)."""
        balance = self.config.kl_balance
        prior_side, posterior_side = balanced_kl(gaussian_kl, posterior, prior)
        return balance * prior_side + (1 - balance) * posterior_side

    def auxiliary_terms(
        self, batch: ObservedBatch, images: dict[str, torch.Tensor]
    ) -> tuple[dict[str, LossTerm], dict[str, torch.Tensor]]:
        """The four MI terms, after ``mi_warmup_updates`` world-model updates: each MINE estimate,
        clamped at 0, raised (sign +1) or lowered (-1) with weight ``mi_weight``; the metric is the
        estimate itself. The critics first take their step on detached inputs, then the world
        model reads them."""
        cfg = self.config
        detached = tuple(LatentState(lat.belief.detach(), lat.stochastic.detach()) for lat in batch.latents)
        self.fit_inner(
            "mi_critics", lambda: -sum(self.mi_terms(detached, batch.actions, batch.rewards).values()),
            cfg.mi_critic_steps,
        )  # fmt: skip
        if torch.is_grad_enabled():
            self.updates_seen += 1
        if int(self.updates_seen) <= cfg.mi_warmup_updates:
            return {}, {}
        estimates = self.mi_terms(batch.latents, batch.actions, batch.rewards)
        terms = {
            f"mi_{name}": LossTerm(estimates[name].clamp(min=0.0), -sign * cfg.mi_weight, metric=estimates[name])
            for name, sign, *_ in MI_TERMS
        }
        return terms, {}


class IFactorAgent(WorldModelAgent):
    """IFactor's agent: Dreamer-style actor-critic on s1 and s2."""

    config_class: ClassVar[type[IFactorConfig]] = IFactorConfig
    world_model_class: ClassVar[type[WorldModel]] = IFactorWorldModel
    agent_name: ClassVar[str] = "ifactor"
