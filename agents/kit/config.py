"""The config layers of the world-model agents: the training loop, the kit's Gaussian model, presets.

- ``Config``: frozen, every field type-checked (``check_fields``), JSON round trip, named
  presets. A class's ``PRESETS`` maps a preset name to the fields it changes; a preset applies
  the ``PRESETS`` of every class on the way from ``Config`` to the class itself, base first.
- ``TrainingConfig``: what the agent loop reads (device, replay, update schedule, optimisers,
  imagination, the reward/value/actor heads' sizes and the loss scales of the heads).
- ``WorldModelConfig``: the kit's conv encoder and decoder, Gaussian RSSM and Dreamer v1's actor,
  shared by the agents built on them (``dreamer``, ``ours``, ``denoised-mdp``, ``tia``,
  ``ifactor``); each agent's module declares its own config beside its model.
- ``ScaledKL``: the global KL scale alpha of Denoised-MDP, for the agents that read it.

Every field has a docstring (the string under it). Override with ``dataclasses.replace`` (or the
harness's ``--set``, which refuses a field the agent's config does not have); the resolved config
is written as JSON beside every checkpoint (``agent_config.json``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, TypeVar

from agents.kit.fields import check_fields

C = TypeVar("C", bound="Config")


@dataclass(frozen=True)
class Config:
    """Checks, presets and JSON for every agent config."""

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {}
    PRESET_BASES: ClassVar[dict[str, str]] = {"cpu": "debug"}
    """Presets built on another: its overrides (of every class) first, then their own."""
    RETIRED_FIELDS: ClassVar[frozenset[str]] = frozenset()
    """Fields an older version of the class had and never read: dropped when a saved config is
    read back, so old checkpoints keep loading."""

    def __post_init__(self) -> None:
        check_fields(self)  # types as declared, also for configs read back from a checkpoint

    @classmethod
    def preset_names(cls) -> list[str]:
        return list(dict.fromkeys(name for klass in reversed(cls.__mro__) for name in vars(klass).get("PRESETS", {})))

    @classmethod
    def preset_overrides(cls, name: str) -> dict[str, Any]:
        """Fields preset ``name`` changes relative to the dataclass defaults (base classes first)."""
        if name not in cls.preset_names():
            raise ValueError(f"unknown preset {name!r} for {cls.__name__}; choose from {', '.join(cls.preset_names())}")
        base = cls.PRESET_BASES.get(name)
        overrides: dict[str, Any] = cls.preset_overrides(base) if base is not None else {}
        for klass in reversed(cls.__mro__):
            overrides.update(vars(klass).get("PRESETS", {}).get(name, {}))
        return overrides

    @classmethod
    def preset(cls: type[C], name: str) -> C:
        """The config of preset ``name``."""
        return cls(**cls.preset_overrides(name))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls: type[C], data: dict[str, Any]) -> C:
        """Inverse of ``to_dict`` (JSON lists become tuples again); unknown keys are an error,
        except ``RETIRED_FIELDS``, which are dropped."""
        data = {key: value for key, value in data.items() if key not in cls.RETIRED_FIELDS}
        unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"unknown config fields {sorted(unknown)} for {cls.__name__}")
        return cls(**data)  # __post_init__ checks every field (JSON lists become tuples)


@dataclass(frozen=True)
class TrainingConfig(Config):
    """The agent loop's fields, shared by every world-model agent (defaults: Denoised-MDP's
    PyTorch code)."""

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
    head_hidden_size: int = 400
    """Width of the reward, value and actor MLPs (ELU)."""
    reward_layers: int = 2
    """Hidden layers of the reward head."""
    value_layers: int = 3
    """Hidden layers of the value head."""
    actor_layers: int = 4
    """Hidden layers of the actor."""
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
    """Keep the replay in the agent's device memory (``agents.kit.device_replay``): on a GPU batches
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

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(
            head_hidden_size=64, reward_layers=2, value_layers=2, actor_layers=2, batch_size=16, sequence_length=16,
            train_every=100, train_steps=20, prefill=500, imagination_horizon=10, model_lr=3e-3, actor_lr=2e-4,
            value_lr=5e-4, discount=0.9, replay_capacity=100_000,
        ),
        # ``debug``'s learning rates, batches and 500 random steps (its sizes, but for the state part
        # the model configs enlarge), with the learning settings of the agents' papers on DMC
        # (discount, imagination horizon, lambda) and 15 updates every 100 env steps. A first trial
        # with 10 updates after 5000 random steps learned far slower; what a run costs and how far
        # it learns: docs/agents.md, Learning DMC on a CPU.
        "cpu": dict(discount=0.99, imagination_horizon=15, return_lambda=0.95, train_steps=15),
    }  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        device = self.device
        if not (device in ("auto", "cpu", "cuda") or (device.startswith("cuda:") and device[5:].isdigit())):
            raise ValueError(f"device must be 'auto', 'cpu', 'cuda' or 'cuda:N', got {device!r}")
        if self.replay_capacity < self.sequence_length:  # no window could ever be sampled: no update
            raise ValueError(
                f"replay_capacity ({self.replay_capacity}) must hold one sequence_length ({self.sequence_length}) "
                "window, or the agent never trains"
            )


@dataclass(frozen=True)
class WorldModelConfig(TrainingConfig):
    """The kit's model: conv encoder and decoder, Gaussian RSSM parts, Dreamer v1's actor."""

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
    min_std: float = 0.1
    """Floor on the RSSM Gaussians' std (std = softplus(raw) + min_std)."""
    free_nats: float = 3.0
    """Free nats of the state KL, clamped per time step and batch element before the mean."""
    actor_init_std: float = 5.0
    """Initial std of the actor's pre-tanh Normal."""
    actor_mean_scale: float = 5.0
    """The actor's pre-tanh mean is mean_scale * tanh(raw / mean_scale)."""

    PRESETS: ClassVar[dict[str, dict[str, Any]]] = {
        "paper": {},
        "debug": dict(
            encoder_channels=(8, 16, 32, 32), embedding_size=128, decoder_channels=(32, 16, 8), deterministic_size=32,
            stochastic_size=8, free_nats=1.0,
        ),
        # The state part's belief four times debug's (the noise parts of the agents that have them
        # keep debug's sizes): chosen by the sizes trial, docs/agents.md, Learning DMC on a CPU.
        "cpu": dict(deterministic_size=128),
    }  # fmt: skip


@dataclass(frozen=True)
class ScaledKL:
    """Denoised-MDP's global KL scale, for the agents whose KL weights it multiplies."""

    kl_scale: float | None = None
    """Global KL scale alpha; None picks Denoised-MDP's: 1 for images up to 64 px, 2 above."""

    def resolved_kl_scale(self, image_size: int) -> float:
        if self.kl_scale is not None:
            return self.kl_scale
        return 1.0 if image_size <= 64 else 2.0
