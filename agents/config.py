"""Frozen configs of the world-model agents, with the ``paper`` and ``debug`` presets.

Every field has a docstring (the string under it). Override with ``dataclasses.replace``; the
resolved config is written as JSON beside every checkpoint (``agent_config.json``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

from agents.fields import check_fields

C = TypeVar("C", bound="WorldModelConfig")


@dataclass(frozen=True)
class WorldModelConfig:
    """Fields shared by every world-model agent (defaults: Denoised-MDP's PyTorch code)."""

    seed: int = 0
    """Seeds torch, the exploration/prefill generator and the env reset seeds."""
    device: str = "auto"
    """'auto' (CUDA if available, else CPU), 'cpu', 'cuda' or 'cuda:N'."""
    precision: Literal["auto", "fp32", "bf16"] = "auto"
    """'auto' (bf16 autocast on CUDA, fp32 on CPU), 'fp32' or 'bf16'."""
    compile: bool = False
    """``torch.compile`` the world model's recurrent step (``step``) and its imagination step
    (``imagine_step``): fewer kernel launches per step on a GPU; the first updates pay the
    compilation. Results equal the eager ones within floating-point tolerance."""
    encoder_channels: tuple[int, ...] = (32, 64, 128, 256)
    """Channels of the 4 stride-2 conv layers of the encoder (kernel 4, ReLU)."""
    embedding_size: int = 1024
    """Size of the encoder's output (a linear layer is added if the conv stack gives another size)."""
    decoder_channels: tuple[int, ...] = (128, 64, 32)
    """Channels of the up-sampling transposed convs before the last (RGB) layer."""
    decoder_depth: int = 4
    """Conv layers of the (main) decoder: the up-sampling ones plus stride-1 3x3 refinement layers."""
    deterministic_size: int = 200
    """Size of the GRU belief h of the (state) RSSM."""
    stochastic_size: int = 30
    """Size of the Gaussian state of the (state) RSSM."""
    hidden_size: int = 200
    """Width of the ELU MLPs inside the RSSM (prior and posterior)."""
    min_std: float = 0.1
    """Floor on the RSSM Gaussians' std (std = softplus(raw) + min_std)."""
    head_hidden_size: int = 400
    """Width of the reward, value and actor MLPs (ELU)."""
    reward_layers: int = 2
    """Hidden layers of the reward head."""
    value_layers: int = 3
    """Hidden layers of the value head."""
    actor_layers: int = 4
    """Hidden layers of the actor."""
    actor_init_std: float = 5.0
    """Initial std of the actor's pre-tanh Normal."""
    actor_mean_scale: float = 5.0
    """The actor's pre-tanh mean is mean_scale * tanh(raw / mean_scale)."""
    kl_scale: float | None = None
    """Global KL scale alpha; None picks Denoised-MDP's: 1 for images up to 64 px, 2 above."""
    free_nats: float = 3.0
    """Free nats of the state KL, clamped per time step and batch element before the mean."""
    reward_loss_scale: float = 1.0
    """Weight of -log p(r | s) (paper and Denoised-MDP: 1; the debug preset uses more to learn fast)."""
    model_lr: float = 6e-4
    """Adam learning rate of the world model."""
    actor_lr: float = 8e-5
    """Adam learning rate of the actor."""
    value_lr: float = 8e-5
    """Adam learning rate of the value head."""
    adam_eps: float = 1e-7
    """Adam epsilon (all optimisers unless policy_adam_eps)."""
    grad_clip: float = 100.0
    """Gradient-norm clip (all optimisers unless policy_grad_clip)."""
    policy_adam_eps: float | None = None
    """Adam epsilon of the actor and the critic (None: adam_eps)."""
    policy_grad_clip: float | None = None
    """Gradient-norm clip of the actor and the critic (None: grad_clip)."""
    batch_size: int = 50
    """Sequences per update."""
    sequence_length: int = 50
    """Steps per sampled sequence."""
    train_every: int = 1000
    """Env steps between two bursts of updates."""
    train_steps: int = 100
    """Updates per burst."""
    prefill: int = 5000
    """Env steps of uniformly random actions before the first update."""
    exploration_noise: float = 0.3
    """Std of the Gaussian noise added to the actor's sampled action while training."""
    imagination_horizon: int = 15
    """Steps imagined from each posterior state for actor-critic learning."""
    discount: float = 0.99
    """Discount gamma of the imagined returns."""
    return_lambda: float = 0.95
    """Lambda of the lambda-returns."""
    replay_capacity: int = 1_000_000
    """Frames (decisions) the replay holds; the oldest are overwritten beyond it."""
    replay_on_device: bool = False
    """Keep the replay in the agent's device memory (``agents.device_replay``): on a GPU batches
    are gathered there with no host copy; the capacity is allocated up front (1M 64x64x3 frames:
    11.5 GiB)."""
    pretrain_updates: int = 0
    """Updates of the first burst, in place of train_steps (Dreamer v1's and TIA's ``pretrain``; 0:
    train_steps as in every burst)."""
    continuation_head: bool = False
    """A Bernoulli head on the policy parts predicting that the episode goes on; imagination then
    discounts by it (off for DMC, whose episodes end by time limit only)."""
    continuation_loss_scale: float = 1.0
    """Weight of the continuation head's cross-entropy (when the head is on)."""

    def __post_init__(self) -> None:
        check_fields(self)  # types as declared, also for configs read back from a checkpoint
        device = self.device
        if not (device in ("auto", "cpu", "cuda") or (device.startswith("cuda:") and device[5:].isdigit())):
            raise ValueError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}")

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        """Fields a named preset changes relative to the dataclass defaults."""
        if name == "paper":
            return {}
        if name == "debug":
            return dict(
                encoder_channels=(8, 16, 32, 32), embedding_size=128, decoder_channels=(32, 16, 8),
                deterministic_size=32, stochastic_size=8, hidden_size=64, head_hidden_size=64,
                reward_layers=2, value_layers=2, actor_layers=2, batch_size=16, sequence_length=16,
                train_every=100, train_steps=20, prefill=500, imagination_horizon=10,
                model_lr=3e-3, actor_lr=2e-4, value_lr=5e-4, discount=0.9, free_nats=1.0,
                replay_capacity=100_000,
            )  # fmt: skip
        raise ValueError(f"unknown preset {name!r}; choose 'paper' or 'debug'")

    @classmethod
    def preset(cls: type[C], name: str) -> C:
        """The config of preset ``name`` ('paper' or 'debug')."""
        return cls(**cls.preset_overrides(name))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls: type[C], data: dict[str, Any]) -> C:
        """Inverse of ``to_dict`` (JSON lists become tuples again); unknown keys are an error."""
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(data) - set(names)
        if unknown:
            raise ValueError(f"unknown config fields {sorted(unknown)} for {cls.__name__}")
        return cls(**data)  # __post_init__ checks every field (JSON lists become tuples)

    def resolved_kl_scale(self, image_size: int) -> float:
        if self.kl_scale is not None:
            return self.kl_scale
        return 1.0 if image_size <= 64 else 2.0


@dataclass(frozen=True)
class DreamerConfig(WorldModelConfig):
    """The no-disentanglement baseline: one RSSM (Dreamer v1 sizes 200/30) and one decoder."""


@dataclass(frozen=True)
class OursConfig(WorldModelConfig):
    """The paper's agent: a state RSSM and an action-free noise RSSM, two asymmetric decoders."""

    deterministic_size: int = 120
    """Size of the GRU belief of the state RSSM (Denoised-MDP: 120)."""
    stochastic_size: int = 20
    """Size of the Gaussian state s of the state RSSM (Denoised-MDP: 20)."""
    noise_deterministic_size: int = 120
    """Size of the GRU belief of the noise RSSM."""
    noise_stochastic_size: int = 20
    """Size of the Gaussian noise state z."""
    decoder_depth: int = 8
    """Conv layers of the state decoder (paper section 4.4: 8)."""
    noise_decoder_depth: int = 4
    """Conv layers of the noise decoder (paper: 4; ignored when symmetric_decoders)."""
    noise_decoder_width: float = 0.5
    """Channels of the noise decoder as a fraction of decoder_channels (the paper gives only the
    depths; half width keeps an update of ``ours`` within 1.6x Dreamer's, docs/agents.md)."""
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

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        overrides = super().preset_overrides(name)
        if name == "debug":
            # No free nats on KL_s: the synthetic dot's state is worth far less than a nat per
            # step, so free nats would let s hold the distractors at no cost, while every nat in z
            # is paid for (measured in docs/agents.md: the state is then in s more reliably).
            overrides.update(noise_deterministic_size=32, noise_stochastic_size=8, free_nats=0.0)
        return overrides

    @property
    def resolved_noise_decoder_depth(self) -> int:
        return self.decoder_depth if self.symmetric_decoders else self.noise_decoder_depth

    @property
    def resolved_noise_decoder_channels(self) -> tuple[int, ...]:
        # The width is its own knob: the symmetric ablation changes the depth only (the paper's
        # table 2 varies decoder depth at equal width).
        return tuple(max(1, round(c * self.noise_decoder_width)) for c in self.decoder_channels)


@dataclass(frozen=True)
class DenoisedMDPConfig(WorldModelConfig):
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

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        overrides = super().preset_overrides(name)
        if name == "debug":
            overrides.update(y_deterministic_size=32, y_stochastic_size=8, z_deterministic_size=16, z_stochastic_size=4)
        return overrides


@dataclass(frozen=True)
class TIAConfig(WorldModelConfig):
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

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        overrides = super().preset_overrides(name)
        if name == "debug":
            overrides.update(
                embedding_size=128, hidden_size=32, distractor_deterministic_size=32, distractor_stochastic_size=8,
                distractor_reward_iterations=5, adversarial_reward_scale=100.0, pretrain_updates=0,
            )  # fmt: skip
        return overrides


# DreamerV3's model sizes (its paper's table of sizes): GRU belief, dense units, MLP layers, CNN
# depth. The DMC-vision setting of the paper uses size S.
DREAMERV3_SIZES: dict[str, tuple[int, int, int, int]] = {
    "xs": (256, 256, 1, 24),
    "s": (512, 512, 2, 32),
    "m": (1024, 640, 3, 48),
    "l": (2048, 768, 4, 64),
    "xl": (4096, 1024, 5, 96),
}


@dataclass(frozen=True)
class DreamerV3Config(WorldModelConfig):
    """DreamerV3 (defaults: size S with its DMC-vision settings, from its 2023 code and the
    PyTorch port). Presets: ``paper`` (size S), ``debug``, ``size-xs`` ... ``size-xl``.

    The kit's Gaussian and conv fields (encoder_channels, embedding_size, decoder_channels,
    decoder_depth, stochastic_size, min_std, actor_init_std, actor_mean_scale, kl_scale) are not
    used: the categorical state is ``stochastic_groups`` x ``stochastic_classes`` and the convs
    follow ``cnn_depth``.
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

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        if name.startswith("size-") and name[5:] in DREAMERV3_SIZES:
            deter, units, layers, depth = DREAMERV3_SIZES[name[5:]]
            return dict(
                deterministic_size=deter, hidden_size=units, head_hidden_size=units, reward_layers=layers,
                value_layers=layers, actor_layers=layers, cnn_depth=depth,
            )  # fmt: skip
        if name == "paper":
            return {}
        if name == "debug":
            return dict(
                deterministic_size=32, hidden_size=64, head_hidden_size=64, cnn_depth=8, stochastic_groups=8,
                stochastic_classes=8, batch_size=16, sequence_length=16, train_every=100, train_steps=20,
                prefill=500, pretrain_updates=0, imagination_horizon=10, model_lr=1e-3, actor_lr=3e-4,
                value_lr=3e-4, discount=0.99, replay_capacity=100_000,
            )  # fmt: skip
        sizes = ", ".join(f"size-{s}" for s in DREAMERV3_SIZES)
        raise ValueError(f"unknown preset {name!r}; choose 'paper', 'debug' or one of {sizes}")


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

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        overrides = super().preset_overrides(name)
        if name == "debug":
            overrides.update(
                other_deterministic_size=16, other_stochastic_size=4, mi_critic_hidden_size=32, mi_warmup_updates=100,
                free_nats=0.0,
            )  # fmt: skip
        return overrides
