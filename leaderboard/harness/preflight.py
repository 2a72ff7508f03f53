"""What a run will need, checked before any run directory exists.

A run whose buffers cannot fit in this machine's memory fails only after its directory, its
config and perhaps hours of training exist (numpy's ``MemoryError`` at the agent's construction,
or the kernel's OOM killer once the replay fills). ``check_memory`` refuses it up front, with the
memory it would need and the field to lower. ``check_builds`` builds the agent's networks on
torch's ``meta`` device (shapes only, no memory, milliseconds): a config that cannot make networks
for the env's images fails there, before any directory, and networks whose weights, gradients and
Adam moments outgrow the machine are refused. ``never_trains`` warns of a run that would make no
update (its evaluations would score an untrained agent under the agent's name).

Shapes come from the registry's keywords (no env is built); the agent says what its buffers hold
(``memory_needed``, an optional classmethod returning ``agents.base.Memory``). The machine is the
one running ``noisy-eval``: on Ray, workers elsewhere may have more or less.
"""

from __future__ import annotations

import math
import os
from typing import Any

from leaderboard.harness.protocol import Protocol

GIB = 2**30


def _gib(n: float) -> str:
    return f"{n / GIB:.1f} GiB"


def host_memory() -> tuple[int, int] | None:
    """(physical bytes, physical + swap bytes) of this machine, or None where it cannot say."""
    try:
        physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    swap = 0
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("SwapTotal:"):
                    swap = int(line.split()[1]) * 1024
    except OSError:
        pass
    return physical, physical + swap


def device_memory() -> int | None:
    """Bytes of the first CUDA device, or None without one."""
    import torch

    return torch.cuda.get_device_properties(0).total_memory if torch.cuda.is_available() else None


def run_shape(env_keywords: dict[str, Any], protocol: Protocol) -> tuple[tuple[int, int, int], int, int, int]:
    """(observation shape, training decisions, decisions per episode, episodes) of one run."""
    height, width = env_keywords["size"]
    repeat = int(env_keywords.get("action_repeat", 1))
    episode_steps = int(env_keywords.get("episode_length") or protocol.episode_steps or 1000)
    per_episode = max(1, math.ceil(episode_steps / repeat))
    episodes = math.ceil(protocol.total_steps / (per_episode * repeat))
    return (height, width, 3), math.ceil(protocol.total_steps / repeat), per_episode, episodes


def check_memory(
    agent_class: Any, config: Any, protocol: Protocol, env_keywords: dict[str, Any], concurrent: int = 1
) -> None:
    """ValueError naming the memory a run would need when this machine cannot hold it: its
    agent's buffers (``concurrent`` runs at once) and the final probe's frames."""
    shape, decisions, per_episode, episodes = run_shape(env_keywords, protocol)
    frame = math.prod(shape)
    # The probe keeps every frame of its episodes (and the layers of two of them).
    probe = (protocol.probe_episodes + 2) * (per_episode + 1) * frame
    memory_needed = getattr(agent_class, "memory_needed", None)
    memory = memory_needed(config, shape, decisions + episodes) if memory_needed else None
    field = f"--set {memory.field}=..." if memory else ""
    host = host_memory()
    device = device_memory() if memory is not None and memory.where == "device" else None
    buffers_on_host, held = 0, 0
    if memory is not None and device is None:
        capacity = getattr(config, memory.field)
        if memory.where == "device":  # no device: in host memory, zero-filled (so resident) at once
            buffers_on_host, held = memory.reserved_bytes, capacity
        else:
            buffers_on_host, held = memory.filled_bytes, min(capacity, decisions + episodes)
    if memory is not None:
        limit = (device, "the device's memory") if device is not None else (host and host[1], "memory and swap")
        if limit[0] is not None and memory.reserved_bytes > limit[0]:
            per_step = memory.reserved_bytes / max(1, getattr(config, memory.field)) / 1024
            raise ValueError(
                f"{memory.field}={getattr(config, memory.field)} reserves {_gib(memory.reserved_bytes)} at once "
                f"({per_step:.0f} KiB a step), more than this machine's {_gib(limit[0])} of {limit[1]}, so the "
                f"agent cannot be built; lower it ({field})"
            )
    if host is None:
        return
    needed = concurrent * (buffers_on_host + probe)
    if needed > host[0]:
        parts = [f"{_gib(buffers_on_host)} of replay ({held:,} steps)"] if buffers_on_host else []
        parts.append(f"{_gib(probe)} of probe frames ({protocol.probe_episodes} episodes of {per_episode:,} steps)")
        runs = f", {concurrent} runs at once" if concurrent > 1 else ""
        fixes = [field, "--total-steps", "--probe-episodes", "--workers" if concurrent > 1 else ""]
        raise ValueError(
            f"a run would hold {' + '.join(parts)}{runs}: {_gib(needed)}, more than this machine's "
            f"{_gib(host[0])} of memory; lower " + ", ".join(fix for fix in fixes if fix)
        )


def check_device(config: Any) -> None:
    """ValueError when the config asks for a device this torch cannot use (CUDA without CUDA)."""
    import torch

    device = getattr(config, "device", None)
    if not isinstance(device, str) or device == "auto":
        return
    try:
        parsed = torch.device(device)
    except RuntimeError:
        raise ValueError(f"--set device={device}: not a torch device; use auto, cpu or cuda") from None
    if parsed.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--set device={device}: this torch sees no CUDA device; use device=auto (a GPU when present)")
    if parsed.type not in ("cpu", "cuda"):
        raise ValueError(f"--set device={device}: only cpu and cuda are supported; use auto, cpu or cuda")


def check_builds(agent_class: Any, config: Any, env_keywords: dict[str, Any]) -> None:
    """Build the agent's world model and actor-critic on the ``meta`` device for the env's images:
    ValueError naming the image size when the config cannot make them, or naming the parameter
    count when their training state could not fit in this machine's memory."""
    build = getattr(agent_class, "build_world_model", None)
    if build is None:
        return
    import torch

    from agents.kit.networks import check_image_size

    height, width = env_keywords["size"]
    if height != width:
        raise ValueError(f"world-model agents need square images; the env makes {height}x{width} (--env-kwarg size)")
    try:
        check_image_size(height)
        with torch.device("meta"):
            world_model = build(height, 1, config)
            actor_critic = agent_class.build_actor_critic(world_model.policy_feature_size, 1, config)
    except (ValueError, RuntimeError, TypeError) as error:
        raise ValueError(f"{agent_class.agent_name} cannot be built for {height}-px images: {error}") from None
    parameters = sum(p.numel() for module in (world_model, actor_critic) for p in module.parameters())
    # Weights, their gradients and Adam's two moments, float32 each.
    training_bytes = 16 * parameters
    host = host_memory()
    if host is not None and training_bytes > host[0]:
        raise ValueError(
            f"{agent_class.agent_name}'s networks have {parameters / 1e6:,.0f}M parameters: {_gib(training_bytes)} "
            f"with gradients and Adam's moments, more than this machine's {_gib(host[0])}; lower the widths, "
            "layer counts or channels (--set)"
        )
    update = update_lower_bound(world_model, config, height)
    if host is not None and update is not None and training_bytes + update > host[0]:
        frames = config.batch_size * config.sequence_length
        raise ValueError(
            f"one update holds at least {_gib(update)} ({frames:,} frames of batch_size x sequence_length, as "
            f"float32 images and the encoder's activations kept for the backward pass), more than this machine's "
            f"{_gib(host[0])}; lower --set batch_size or sequence_length"
        )


def update_lower_bound(world_model: Any, config: Any, side: int) -> int | None:
    """Bytes one update certainly holds: the batch's frames as float32 and the encoder's
    activations of each, kept for the backward pass (decoders, RSSM and imagination come on top)."""
    import torch

    encoder = getattr(world_model, "encoder", None)
    batch, length = getattr(config, "batch_size", None), getattr(config, "sequence_length", None)
    if encoder is None or not isinstance(batch, int) or not isinstance(length, int):
        return None
    floats = [3 * side * side]

    def count(_module: Any, _inputs: Any, output: Any) -> None:
        if isinstance(output, torch.Tensor):
            floats.append(output.numel())

    leaves = [m for m in encoder.modules() if not list(m.children())]
    hooks = [m.register_forward_hook(count) for m in leaves]
    try:
        encoder(torch.empty(1, 3, side, side, device="meta"))
    except (RuntimeError, ValueError, TypeError):
        return None
    finally:
        for hook in hooks:
            hook.remove()
    return 4 * batch * length * sum(floats)


def never_trains(config: Any, protocol: Protocol, env_keywords: dict[str, Any]) -> str | None:
    """A warning when the run's whole budget is random prefill (``prefill`` in env steps, SB3's
    ``learning_starts`` in decisions): its evaluations would score an untrained agent."""
    _, decisions, _, _ = run_shape(env_keywords, protocol)
    budgets = (
        ("prefill", protocol.total_steps, "env steps"),
        ("learning_starts", decisions, "decisions"),
        ("n_steps", decisions, "decisions"),  # PPO's rollout: no update before one is full
        ("sequence_length", decisions, "decisions"),  # no replay window before one fits
    )
    for field, budget, unit in budgets:
        value = getattr(config, field, None)
        if isinstance(value, int) and value >= budget:
            return (
                f"{field}={value} is not below the run's {budget} {unit}: the agent never trains, so its "
                "evaluations score an untrained agent under its name"
            )
    if getattr(config, "train_steps", None) == 0 and getattr(config, "pretrain_updates", 0) == 0:
        return "train_steps=0 (and no pretrain_updates): the agent never trains"
    return None
