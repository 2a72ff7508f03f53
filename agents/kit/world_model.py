"""The shared world-model skeleton: encoder, latent parts (RSSMs), decoder(s), heads, optimisers,
and the one loss scaffold.

A world model's latent is a tuple of ``LatentState``, one per RSSM part in the order of its
``part_names`` (Dreamer: state; ``ours``: state and noise; DenoisedMDP: x, y and optionally z;
TIA: task and distractor; IFactor: s1-s4); ``parts[name]``, ``latent(latents, name)`` and
``index(name)`` address a part by its name.
Subclasses define ``step`` (one filtering step of all parts), ``decode`` (latents -> images) and
``kl_weights``; what differs between agents beyond that is declared, not re-coded:

- the loss: ``loss`` filters the batch and sums each optimiser's loss from the named terms of
  ``loss_terms`` (``LossTerm``: value, scale, the losses it joins), in their order. The default
  terms are reconstruction, reward (and continuation), each part's KL (``kl_terms``, with
  ``part_kl`` and free nats per element or after the mean) and ``auxiliary_terms``; agents
  override only the piece their paper changes;
- ``reward_parts``: the parts with a reward head; the predicted reward is the sum of their heads
  (DenoisedMDP: x and y; IFactor: s1 and s2 through one head; everyone else: the first part);
- ``policy_parts``: the parts the actor and critic read and imagination steps (one, or
  several imagined together through ``imagine_step``); imagined rewards sum the heads of the
  policy parts only;
- ``probe_parts``: which parts the disentanglement probe reads as s and as z;
- ``optimizer_groups`` / ``inner_groups``: several optimisers, each on its own loss (TIA), and
  optimisers for inner fitting loops run inside the loss (``fit_inner``);
- a continuation head (``continuation_head``; off for DMC, whose episodes never terminate).
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from agents.kit.config import WorldModelConfig
from agents.kit.losses import detached_metrics, free_nats_kl, gaussian_kl, image_nll, scalar_nll, total_losses
from agents.kit.networks import ConvEncoder, ScalarHead, preprocess
from agents.kit.rssm import RSSM, Gaussian, LatentState

Latents = tuple[LatentState, ...]


@dataclass(frozen=True)
class OptimizerGroup:
    """One optimiser of a world model: Adam over ``parameters`` on the loss named ``loss``."""

    name: str
    parameters: tuple[nn.Parameter, ...]
    loss: str
    lr: float
    grad_clip: float


@dataclass(frozen=True)
class LossTerm:
    """One named term of a world model's loss: ``scale * value`` is added, in the order the terms
    come, to each optimiser loss named in ``losses``. The metrics record ``metric`` under the
    term's name (the value when None), or nothing when ``record`` is False."""

    value: torch.Tensor
    scale: float = 1.0
    losses: tuple[str, ...] = ("model_loss",)
    metric: torch.Tensor | None = None
    record: bool = True


@dataclass(frozen=True)
class ObservedBatch:
    """A replay batch filtered by the world model, what every loss term reads (time-major)."""

    target: torch.Tensor
    """The observations as the decoders' target, ``preprocess(obs)``: (T, B, 3, H, W)."""
    actions: torch.Tensor
    """a_{t-1}, the action that led to o_t (zero at episode starts): (T, B, A)."""
    rewards: torch.Tensor
    """(T, B)."""
    is_terminal: torch.Tensor | None
    """(T, B) bool: o_t ended its episode by termination (None: no terminations)."""
    latents: Latents
    """The posterior latents, one per part, with tensors (T, B, ...)."""
    priors: list
    """Per time step, per part, the prior of ``step`` (Gaussians for the kit's RSSMs)."""
    posteriors: list
    """Per time step, per part, the posterior."""


class SummedHeads(nn.Module):
    """One scalar head per reward part, by the part's name (features (..., F_i) -> (...,)); the
    world model sums the heads of the parts it asks about (``predict_reward``, ``imagined_reward``)."""

    def __init__(self, heads: dict[str, nn.Module]) -> None:
        super().__init__()
        self.heads = nn.ModuleDict(heads)


class WorldModel(nn.Module, abc.ABC):
    """Encoder + RSSM parts (named by ``part_names``) + decoders + reward heads on ``reward_parts``.

    Inputs of ``loss``: observations (T, B, H, W, 3) uint8, actions (T, B, A) (a_{t-1}, the action
    that led to o_t, zero at episode starts), rewards (T, B), is_first (T, B) bool and
    is_terminal (T, B) bool (o_t ended its episode by termination).
    """

    part_names: ClassVar[tuple[str, ...]] = ("state",)
    """The RSSM parts' names, in the order of ``build_parts`` and of every latent tuple."""
    reward_parts: ClassVar[tuple[str, ...]] = ("state",)
    policy_parts: ClassVar[tuple[str, ...]] = ("state",)
    probe_parts: ClassVar[dict[str, tuple[str, ...]]] = {"s": ("state",)}

    def __init__(self, image_size: int, action_size: int, config: WorldModelConfig) -> None:
        super().__init__()
        self.image_size = image_size
        self.action_size = action_size
        self.config = config
        self.encoder = self.build_encoder()
        parts = self.build_parts()
        if len(parts) != len(self.part_names):
            raise ValueError(f"{type(self).__name__} built {len(parts)} parts for the names {self.part_names}")
        self.parts = nn.ModuleDict(zip(self.part_names, parts, strict=True))
        self.reward_head, self.continuation_head = self.build_heads()
        self.inner_optimizers: dict[str, torch.optim.Optimizer] = {}  # set by the agent (inner_groups)

    # -- what subclasses define ---------------------------------------------------------------
    def build_encoder(self) -> nn.Module:
        """Images (..., 3, H, W) -> the embedding ``step`` receives (one conv encoder by default)."""
        cfg = self.config
        return ConvEncoder(self.image_size, cfg.encoder_channels, cfg.embedding_size)

    def build_heads(self) -> tuple[SummedHeads, nn.Module | None]:
        """The reward heads (one per reward part, each mapping features to the predicted reward)
        and the continuation head (features -> logit) if ``continuation_head``."""
        cfg = self.config
        heads = SummedHeads(
            {
                name: ScalarHead(self.parts[name].feature_size, cfg.head_hidden_size, cfg.reward_layers)
                for name in self.reward_parts
            }
        )
        continuation = (
            ScalarHead(self.policy_feature_size, cfg.head_hidden_size, cfg.reward_layers)
            if cfg.continuation_head
            else None
        )
        return heads, continuation

    @abc.abstractmethod
    def build_parts(self) -> list[RSSM]:
        """The RSSMs, in the order of ``part_names``."""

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

    def optimizer_groups(self) -> list[OptimizerGroup]:
        """The optimisers of the world model: one Adam on ``model_loss`` over every parameter."""
        cfg = self.config
        return [OptimizerGroup("model", tuple(self.parameters()), "model_loss", cfg.model_lr, cfg.grad_clip)]

    def inner_groups(self) -> list[OptimizerGroup]:
        """Optimisers of inner fitting loops that ``loss`` runs itself (``fit_inner``); none by default."""
        return []

    def imagine_step(self, latents: Latents, action: torch.Tensor) -> Latents:
        """One prior step of the policy parts (a tuple in ``policy_parts`` order), each by its own
        prior; models whose policy parts depend on each other override this."""
        parts = [self.parts[name] for name in self.policy_parts]
        return tuple(
            part.imagine_step(lat, action if part.action_size else None)
            for part, lat in zip(parts, latents, strict=True)
        )

    # -- shared -------------------------------------------------------------------------------
    def index(self, name: str) -> int:
        """The position of part ``name`` in the latent tuples."""
        return self.part_names.index(name)

    def latent(self, latents: Latents, name: str) -> LatentState:
        """Part ``name``'s entry of a full latent tuple."""
        return latents[self.index(name)]

    def predict_reward(self, latents: Latents, parts: tuple[str, ...] | None = None) -> torch.Tensor:
        """The summed reward heads of ``parts`` (default: all of ``reward_parts``); ``latents`` has
        one entry per part of the model."""
        chosen = self.reward_parts if parts is None else parts
        return self._summed_heads({name: self.latent(latents, name) for name in chosen})

    def imagined_reward(self, policy_latents: Latents) -> torch.Tensor:
        """Reward of imagined policy-part latents: the heads of the policy parts that have one."""
        return self._summed_heads(dict(zip(self.policy_parts, policy_latents, strict=True)))

    def _summed_heads(self, latents: dict[str, LatentState]) -> torch.Tensor:
        """The sum of the reward heads of the parts (part name -> latent) that have one."""
        return sum(
            head(RSSM.features(latents[name])) for name, head in self.reward_head.heads.items() if name in latents
        )

    def policy_features(self, policy_latents: Latents) -> torch.Tensor:
        """What the actor and critic read: the features of the policy parts, concatenated (..., F)."""
        return torch.cat([RSSM.features(lat) for lat in policy_latents], -1)

    @property
    def policy_feature_size(self) -> int:
        return sum(self.parts[name].feature_size for name in self.policy_parts)

    def select_policy(self, latents: Latents) -> Latents:
        """The policy parts of a full latent tuple."""
        return tuple(self.latent(latents, name) for name in self.policy_parts)

    def imagination_start(self, stacked: Latents) -> Latents:
        """The policy parts of posterior latents (T, B, ...), flattened to (T * B, ...) and detached."""
        return tuple(
            LatentState(*(x.detach().reshape(-1, x.shape[-1]) for x in part)) for part in self.select_policy(stacked)
        )

    def continuation_loss(self, stacked: Latents, is_terminal: torch.Tensor | None) -> torch.Tensor | None:
        """Cross-entropy of the continuation head (on the policy parts) against "the episode goes
        on" (1 - is_terminal); None without the head."""
        if self.continuation_head is None:
            return None
        logits = self.continuation_head(self.policy_features(self.select_policy(stacked))).float()
        alive = torch.ones_like(logits) if is_terminal is None else (~is_terminal).float()
        return nn.functional.binary_cross_entropy_with_logits(logits, alive)

    def fit_inner(self, name: str, loss_fn: Callable[[], torch.Tensor], steps: int) -> torch.Tensor:
        """Run ``steps`` Adam steps of the inner optimiser ``name`` on ``loss_fn()``; the last loss.

        Under ``torch.no_grad`` (evaluating a loss) nothing is fitted: the loss is only computed.
        """
        if not torch.is_grad_enabled():
            return loss_fn().detach()
        optimizer = self.inner_optimizers[name]
        clip = next(g.grad_clip for g in self.inner_groups() if g.name == name)
        parameters = optimizer.param_groups[0]["params"]  # the group's, as the agent built it
        loss = torch.zeros(())
        for _ in range(steps):
            loss = loss_fn()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(parameters, clip)
            optimizer.step()
        return loss.detach()

    def adversarial_reward_nll(
        self, name: str, head: nn.Module, features: torch.Tensor, rewards: torch.Tensor, steps: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """TIA's adversarial reward term: ``steps`` steps of the inner optimiser ``name`` fit
        ``head`` to the rewards (T, B) from detached ``features`` (T, B, F); then the reward's NLL
        under that head with gradients into the features, for the caller's part to raise.
        Returns (the fitted loss, that NLL)."""
        fitted = self.fit_inner(name, lambda: scalar_nll(head(features.detach()), rewards), steps)
        return fitted, scalar_nll(head(features), rewards)

    def initial(self, batch_size: int, device: torch.device | str) -> Latents:
        return tuple(part.initial(batch_size, device) for part in self.parts.values())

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
        self, obs: torch.Tensor, actions: torch.Tensor, is_first: torch.Tensor, images: torch.Tensor | None = None
    ) -> tuple[list[Latents], list[list[Gaussian]], list[list[Gaussian]]]:
        """Filter a batch of sequences from zero latents: per time step, latents, priors, posteriors.

        ``images``: ``preprocess(obs)`` when the caller has it already (the loss's target).
        """
        embeddings = self.encoder(preprocess(obs) if images is None else images)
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

    @staticmethod
    def stack_gaussians(per_step: list[list[Gaussian]]) -> list[Gaussian]:
        """Per-step, per-part Gaussians -> per part one Gaussian of (T, B, S) tensors."""
        return [
            Gaussian(*(torch.stack([step[i][k] for step in per_step]) for k in range(2)))
            for i in range(len(per_step[0]))
        ]

    # The optimiser losses that are sums of others (TIA's joint decoder: model + distractor); a
    # derived loss may add terms of its own (``ours``'s noise loss: the model loss and its
    # adversarial term).
    derived_losses: ClassVar[dict[str, tuple[str, ...]]] = {}

    def loss(
        self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor, is_first: torch.Tensor,
        is_terminal: torch.Tensor | None = None,
    ) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], Latents]:  # fmt: skip
        """The loss scaffold: filter the batch, ask ``loss_terms`` for the named terms, sum each
        optimiser's loss from them (``total_losses``).

        Inputs as the class docstring says. Returns (losses, metrics, start): ``losses`` maps
        each optimiser group's loss name to its tensor (``model_loss`` always); ``start`` holds
        the policy parts' posterior latents flattened to (T * B, ...) and detached, the start
        states of imagination; ``metrics`` are 0-d tensors on the device (``detached_metrics``):
        each recorded term and each loss.
        """
        target = preprocess(obs)
        latents, priors, posteriors = self.observe(obs, actions, is_first, target)
        batch = ObservedBatch(target, actions, rewards, is_terminal, self.stack(latents), priors, posteriors)
        terms, extra_metrics = self.loss_terms(batch)
        losses = total_losses(terms, self.derived_losses)
        metrics: dict[str, Any] = {
            name: term.value if term.metric is None else term.metric for name, term in terms.items() if term.record
        }
        metrics.update(extra_metrics)
        metrics.update(losses)
        return losses, detached_metrics(metrics), self.imagination_start(batch.latents)

    def loss_terms(self, batch: ObservedBatch) -> tuple[dict[str, LossTerm], dict[str, torch.Tensor]]:
        """The named terms of Eq. 4-5 in the order they are summed: reconstruction, reward (and
        continuation), each part's KL (``kl_terms``), then ``auxiliary_terms``; and metrics that
        are no term. Agents whose papers add or weigh terms differently override the pieces."""
        images = self.decode(batch.latents)
        terms = {
            "reconstruction": LossTerm(image_nll(images["observation"], batch.target)),
            **self.reward_terms(batch),
            **self.kl_terms(batch),
        }
        auxiliary, metrics = self.auxiliary_terms(batch, images)
        return {**terms, **auxiliary}, metrics

    def reward_terms(self, batch: ObservedBatch, losses: tuple[str, ...] = ("model_loss",)) -> dict[str, LossTerm]:
        """The reward NLL (weighted ``reward_loss_scale``) and, with the head, the continuation
        cross-entropy (``continuation_loss_scale``), added to ``losses``."""
        cfg = self.config
        reward = scalar_nll(self.predict_reward(batch.latents), batch.rewards)
        terms = {"reward_loss": LossTerm(reward, cfg.reward_loss_scale, losses)}
        continuation = self.continuation_loss(batch.latents, batch.is_terminal)
        if continuation is not None:
            terms["continuation_loss"] = LossTerm(continuation, cfg.continuation_loss_scale, losses)
        return terms

    # Free nats on the KL's mean (TIA) instead of per time step and batch element.
    free_nats_after_mean: ClassVar[bool] = False

    def part_kl(self, posterior: Gaussian, prior: Gaussian) -> torch.Tensor:
        """The KL of one part, (T, B): KL(q || p) (IFactor balances it)."""
        return gaussian_kl(posterior, prior)

    def kl_terms(self, batch: ObservedBatch) -> dict[str, LossTerm]:
        """Each part's KL (``part_kl``) with its weight and free nats (``kl_weights``); the
        metric is the KL's mean before the free nats."""
        terms = {}
        posteriors, priors = self.stack_gaussians(batch.posteriors), self.stack_gaussians(batch.priors)
        for i, ((weight, free_nats), post, prior) in enumerate(zip(self.kl_weights(), posteriors, priors, strict=True)):
            kl = self.part_kl(post, prior)
            value = free_nats_kl(kl, free_nats, self.free_nats_after_mean)
            terms[f"kl_{i}"] = LossTerm(value, weight, metric=kl.mean())
        return terms

    def auxiliary_terms(
        self, batch: ObservedBatch, images: dict[str, torch.Tensor]
    ) -> tuple[dict[str, LossTerm], dict[str, torch.Tensor]]:
        """Agent-specific terms after the KLs, and metrics that are no term (none by default)."""
        return {}, {}

    @torch.no_grad()
    def probe_features(self, obs: torch.Tensor, actions: torch.Tensor, is_first: torch.Tensor) -> list[torch.Tensor]:
        """Per ``probe_parts`` entry (s, then z), the features [belief, posterior sample] of its
        parts, concatenated: (T, B, F).

        Samples, not means: what the decoders and heads consume. A posterior mean that moves by a
        tiny fraction of its std carries almost no information (its KL is near 0), yet a linear
        probe on the mean would still decode it.
        """
        latents, _, _ = self.observe(obs, actions, is_first)
        stacked = self.stack(latents)
        return [
            torch.cat([RSSM.features(self.latent(stacked, name)) for name in parts], -1)
            for parts in self.probe_parts.values()
        ]

    # Checkpoints from before the parts and reward heads had names hold ``parts.<i>.`` and
    # ``reward_head.heads.<i>.`` (positions in part_names and reward_parts order).
    def load_state_dict(self, state_dict: Any, strict: bool = True, assign: bool = False) -> Any:
        return super().load_state_dict(self.named_state_dict(state_dict), strict, assign)

    def named_state_dict(self, state_dict: dict[str, Any]) -> dict[str, Any]:
        """``state_dict`` with positional part and reward-head keys renamed to the names."""
        heads = list(self.reward_head.heads)
        renamed = {}
        for key, value in state_dict.items():
            prefix, _, rest = key.partition(".")
            if prefix == "parts" and rest.split(".")[0].isdigit():
                position, _, tail = rest.partition(".")
                key = f"parts.{self.part_names[int(position)]}.{tail}"
            elif key.startswith("reward_head.heads.") and key.split(".")[2].isdigit():
                position, tail = key.split(".")[2], ".".join(key.split(".")[3:])
                key = f"reward_head.heads.{heads[int(position)]}.{tail}"
            renamed[key] = value
        return renamed
