"""DreamerV3's config: the training loop's fields and its own model's, with its size presets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from agents.kit.config import TrainingConfig

# DreamerV3's model sizes (its paper's table of sizes): GRU belief, dense units, MLP layers, CNN
# depth. The DMC-vision setting of the paper uses size S.
DREAMERV3_SIZES: dict[str, tuple[int, int, int, int]] = {
    "xs": (256, 256, 1, 24),
    "s": (512, 512, 2, 32),
    "m": (1024, 640, 3, 48),
    "l": (2048, 768, 4, 64),
    "xl": (4096, 1024, 5, 96),
}


ACTOR_GRADIENTS = ("dynamics", "reinforce")
"""The ways the actor's loss reaches it (``DreamerV3Config.actor_gradient``)."""


@dataclass(frozen=True)
class DreamerV3Config(TrainingConfig):
    """DreamerV3 (defaults: size S with its DMC-vision settings, from its 2023 code and the
    PyTorch port). Presets: ``paper`` (size S), ``debug``, ``size-xs`` ... ``size-xl``.

    The training loop's fields with DreamerV3's own model: the categorical state is
    ``stochastic_groups`` x ``stochastic_classes`` and the convs follow ``cnn_depth``.
    """

    deterministic_size: int = 512
    """Size of the LayerNorm GRU belief."""
    hidden_size: int = 512
    """Width of the RSSM's MLPs."""
    head_hidden_size: int = 512
    """Width of the reward, continuation, actor and critic MLPs."""
    reward_layers: int = 2
    """Hidden layers of the reward and continuation heads."""
    value_layers: int = 2
    """Hidden layers of the critic."""
    actor_layers: int = 2
    """Hidden layers of the actor."""
    cnn_depth: int = 32
    """Channels of the first conv (doubling per stage down to 4x4)."""
    stochastic_groups: int = 32
    """Categorical latents per step."""
    stochastic_classes: int = 32
    """Classes of each categorical latent."""
    unimix: float = 0.01
    """Share of the uniform distribution mixed into every categorical (latents)."""
    dyn_scale: float = 0.5
    """Weight of the dynamics KL, KL(sg(q) || p)."""
    rep_scale: float = 0.1
    """Weight of the representation KL, KL(q || sg(p))."""
    free_nats: float = 1.0
    """Free bits: each KL term is clipped below at this value per step and batch element."""
    continuation_head: bool = True
    """The continuation head (DreamerV3 always has one; DMC episodes just never end)."""
    return_ema_rate: float = 0.01
    """Rate of the EMA of the returns' 5th and 95th percentiles (the normaliser)."""
    entropy_scale: float = 3e-4
    """Weight of the actor's entropy bonus."""
    slow_critic_rate: float = 0.02
    """EMA rate of the slow critic, updated after every actor-critic step."""
    slow_critic_regularizer: float = 1.0
    """Weight of the critic's cross-entropy towards the slow critic's prediction."""
    actor_gradient: str = "dynamics"
    """How the return reaches the actor: ``dynamics`` backpropagates it through the imagined
    states and reparameterised actions (the 2023 code's choice for continuous actions);
    ``reinforce`` weights each sampled action's log-probability by its normalised advantage, with
    no gradient through the model (the dreamerv3 repository's code behind its published DMC
    scores, for every action space)."""
    actor_min_std: float = 0.1
    """Smallest std of the actor's Normal."""
    actor_max_std: float = 1.0
    """Largest std of the actor's Normal."""
    model_lr: float = 1e-4
    """Adam learning rate of the world model."""
    actor_lr: float = 3e-5
    """Adam learning rate of the actor."""
    value_lr: float = 3e-5
    """Adam learning rate of the critic."""
    adam_eps: float = 1e-8
    """Adam epsilon of the world model."""
    policy_adam_eps: float | None = 1e-5
    """Adam epsilon of the actor and the critic."""
    grad_clip: float = 1000.0
    """Gradient-norm clip of the world model."""
    policy_grad_clip: float | None = 100.0
    """Gradient-norm clip of the actor and the critic."""
    batch_size: int = 16
    """Sequences per update."""
    sequence_length: int = 64
    """Steps per sequence."""
    train_every: int = 4
    """Env steps between updates: one update of 16 x 64 replayed steps every 2 decisions at action
    repeat 2 is its train ratio of 512 replayed steps per policy step."""
    train_steps: int = 1
    """Updates per burst."""
    prefill: int = 5000
    """Env steps of random actions first (its 2500 policy steps at action repeat 2)."""
    pretrain_updates: int = 100
    """Updates of the first burst."""
    exploration_noise: float = 0.0
    """DreamerV3 explores by sampling its actor only."""
    discount: float = 0.997
    """Gamma (1 - 1/333)."""

    RETIRED_FIELDS: ClassVar[frozenset[str]] = frozenset(
        {
            "encoder_channels", "embedding_size", "decoder_channels", "decoder_depth", "stochastic_size", "min_std",
            "actor_init_std", "actor_mean_scale", "kl_scale",
        }
    )  # fmt: skip
    """The kit's Gaussian and conv fields, which DreamerV3's configs carried unread before."""
    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(
            deterministic_size=32, hidden_size=64, head_hidden_size=64, cnn_depth=8, stochastic_groups=8,
            stochastic_classes=8, batch_size=16, sequence_length=16, train_every=100, train_steps=20, prefill=500,
            pretrain_updates=0, imagination_horizon=10, model_lr=1e-3, actor_lr=3e-4, value_lr=3e-4, discount=0.99,
            replay_capacity=100_000,
        ),
        # DreamerV3's own gamma (1 - 1/333) over the kit's cpu entry; the belief and the hidden
        # layers of the sizes trial (docs/agents.md, Learning DMC on a CPU).
        "cpu": dict(discount=0.997, deterministic_size=128, hidden_size=128),
        **{
            f"size-{size}": dict(
                deterministic_size=deter, hidden_size=units, head_hidden_size=units, reward_layers=layers,
                value_layers=layers, actor_layers=layers, cnn_depth=depth,
            )
            for size, (deter, units, layers, depth) in DREAMERV3_SIZES.items()
        },
    }  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.continuation_head:  # imagination discounts by the head's predictions
            raise ValueError("DreamerV3Config.continuation_head must be true: DreamerV3 always has the head")
        if self.actor_gradient not in ACTOR_GRADIENTS:
            raise ValueError(
                f"DreamerV3Config.actor_gradient {self.actor_gradient!r}: choose from {', '.join(ACTOR_GRADIENTS)}"
            )
        if self.actor_min_std > self.actor_max_std:
            raise ValueError(
                f"DreamerV3Config.actor_min_std ({self.actor_min_std}) must not exceed actor_max_std "
                f"({self.actor_max_std})"
            )
