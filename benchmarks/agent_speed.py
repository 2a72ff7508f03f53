"""Updates/s of every world-model agent at the ``paper`` size, side by side, their parameter
counts, and replay memory.

    python benchmarks/agent_speed.py                     # 2 updates each, 50 x 50 at 64x64
    python benchmarks/agent_speed.py --updates 5 --batch 16 --length 50 --agents ours,dreamer,tia
    python benchmarks/agent_speed.py --reference-dir ~/src/denoised_mdp   # + the official code's two
    python benchmarks/agent_speed.py --agents ours,dreamer --also-bf16     # fp32 and bf16 side by side

One update = one world-model step + one actor-critic step in imagination (batch x length
sequences). Runs on CUDA where present (bf16 autocast, the configs' precision 'auto'), else CPU
(fp32; ``--precision bf16`` for bf16 autocast there too, which CPUs with AMX run much faster).
The projected hours per 1M env steps add the acting cost (one ``predict`` per decision) to the
update cost of the paper schedule (100 updates every 1000 env steps, action repeat 2); with a
--batch/--length override the update time is scaled linearly in batch x length to the paper size.

--reference-dir PATH (a checkout of facebookresearch/denoised_mdp, imported from PATH, never copied)
also times one training iteration of that code's Dreamer and DenoisedMDP at the same batch, length,
image size, action size, device and torch threads, interleaved with ours (reference_denoised_mdp.py
says what is timed and which configs), and prints our dreamer / its Dreamer and our ours / its
DenoisedMDP per update and, with --flops, per FLOP.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from agents.zoo import agent_class

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _fill(agent, steps: int, rng: np.random.Generator) -> None:
    obs_shape = agent.env.observation_space.shape
    for i in range(steps):
        obs = rng.integers(0, 256, obs_shape, dtype=np.uint8)
        agent.replay.add(obs, rng.uniform(-1, 1, len(agent.action_low)).astype(np.float32), 0.1, i % 500 == 0)


def _time_predict(agent, n: int = 50) -> float:
    env = agent.env
    obs, _ = env.reset(seed=0)
    state = None
    agent.predict(obs, state)
    _sync(agent.device)
    start = time.perf_counter()
    for _ in range(n):
        _, state = agent.predict(obs, state)
    _sync(agent.device)
    return (time.perf_counter() - start) / n


def call_flops(update: Callable[[], object]) -> int:
    """FLOPs of one call of ``update`` (an agent's or the reference code's: world model and
    actor-critic, forward and backward), counted by ``torch.utils.flop_counter`` (matmuls and
    convolutions; element-wise work is not counted)."""
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        update()
    return int(counter.get_total_flops())


def dense_throughput(
    device: torch.device, batch: int, seconds: float = 1.0, dtype: torch.dtype = torch.float32
) -> dict[str, float]:
    """The machine's FLOP/s on the update's kinds of work, measured now in ``dtype`` (the
    precision of the updates' matmuls and convolutions): a 1024 x 1024 matmul over ``batch`` rows
    (the decoder's linear layer, an RSSM at the paper's widths) and the encoder's first convolution
    (32 filters 4x4 stride 2 over ``batch`` 64x64x3 images)."""
    out = {}
    like = dict(device=device, dtype=dtype)
    x, w = torch.randn(batch, 1024, **like), torch.randn(1024, 1024, **like)
    images, conv = torch.randn(batch, 3, 64, 64, **like), torch.nn.Conv2d(3, 32, 4, 2).to(**like)
    work = {
        "matmul": (lambda: x @ w, 2 * batch * 1024 * 1024),
        "conv": (lambda: conv(images), 2 * batch * 32 * 31 * 31 * 3 * 16),
    }
    with torch.no_grad():
        for name, (fn, flops) in work.items():
            fn()
            _sync(device)
            count, start = 0, time.perf_counter()
            while time.perf_counter() - start < seconds:
                fn()
                count += 1
            _sync(device)
            out[name] = flops * count / (time.perf_counter() - start)
    return out


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def replay_memory(size: int, action_size: int, frames: int = 20_000) -> tuple[float, float]:
    """(bytes per step from the layout, resident bytes per step measured while filling ``frames``)."""
    from agents.kit.replay import ReplayBuffer

    before = _rss_bytes()
    buffer = ReplayBuffer(1_000_000, (size, size, 3), action_size)
    frame = np.full((size, size, 3), 7, np.uint8)
    action = np.zeros(action_size, np.float32)
    for i in range(frames):
        buffer.add(frame, action, 0.0, i % 500 == 0)
    measured = (_rss_bytes() - before) / frames
    return float(buffer.bytes_per_step()), measured


class WideAction(gym.ActionWrapper):
    """The synthetic env with a ``dims``-dimensional action (the first two move the dot; the rest
    are ignored), so the agents' heads have the action size of the paper's tasks (cheetah: 6)."""

    def __init__(self, env: gym.Env, dims: int) -> None:
        super().__init__(env)
        low, high = env.action_space.low, env.action_space.high
        pad = dims - low.shape[0]
        self.action_space = gym.spaces.Box(
            np.concatenate([low, -np.ones(pad, np.float32)]), np.concatenate([high, np.ones(pad, np.float32)])
        )
        self._used = low.shape[0]

    def action(self, action: np.ndarray) -> np.ndarray:
        return np.asarray(action)[..., : self._used]


def update_phases(agent) -> dict[str, float]:
    """Seconds of each phase of one update (``agents.kit.agent.UPDATE_PHASES``), from
    torch.profiler's ranges: host time, which on a CPU is the time (on a GPU the launches only)."""
    from torch.profiler import ProfilerActivity, profile

    from agents.kit.agent import UPDATE_PHASES

    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if agent.device.type == "cuda" else [])
    with profile(activities=activities) as prof:
        agent.update()
        _sync(agent.device)
    totals = {event.key: event.cpu_time_total / 1e6 for event in prof.key_averages()}
    return {phase.split("/", 1)[1]: totals.get(phase, 0.0) for phase in UPDATE_PHASES}


def _reference_module():
    """benchmarks/reference_denoised_mdp.py, run as a script (benchmarks/ on sys.path) or as a module."""
    try:
        import reference_denoised_mdp
    except ImportError:
        from benchmarks import reference_denoised_mdp
    return reference_denoised_mdp


def _build_references(reference, path: str, dreamer, size: int) -> dict:
    """The official code's updates, labelled ``ref:<name>``, at our dreamer's batch, length, image
    size, action size, device and precision (the torch threads are the process's)."""
    cfg = dreamer.config
    built = reference.build_reference_updates(
        path, cfg.batch_size, cfg.sequence_length, size, len(dreamer.action_low), dreamer.device, dreamer.use_bf16
    )
    return {f"ref:{name}": update for name, update in built.items()}


BF16 = "@bf16"  # the label suffix of --also-bf16's agents
# (our agent, the official model it is held against, the target of their time ratio)
REFERENCE_PAIRS = (("dreamer", "ref:dreamer", " (target <= 0.9x)"), ("ours", "ref:denoised_mdp", ""))


def main(argv: list[str] | None = None) -> int:
    return run_cli("agent_speed.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--updates", type=int, default=2, help="timed updates per agent (after 1 warm-up)")
    parser.add_argument("--batch", type=int, default=None, help="override the batch size (paper: 50)")
    parser.add_argument("--length", type=int, default=None, help="override the sequence length (paper: 50)")
    parser.add_argument("--size", type=int, default=64, choices=(32, 64, 96), help="image side")
    parser.add_argument("--noise-width", type=float, default=None, help="ours' noise decoder width (default 0.5)")
    parser.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    parser.add_argument("--agents", default=None, help="comma-separated zoo names (default: every world-model agent)")
    parser.add_argument(
        "--flops", action="store_true", help="also count each update's FLOPs and the share of the dense throughput"
    )
    parser.add_argument("--action-dims", type=int, default=6, help="action size of the agents (cheetah: 6)")
    parser.add_argument("--phases", action="store_true", help="also time the phases of one update (torch.profiler)")
    parser.add_argument(
        "--precision",
        default="auto",
        choices=("auto", "fp32", "bf16"),
        help="the agents' precision (auto: bf16 autocast on CUDA, fp32 on a CPU); the reference code gets the same",
    )
    parser.add_argument(
        "--also-bf16",
        action="store_true",
        help="also time each agent under bf16 autocast (labelled NAME@bf16) beside its --precision self",
    )
    parser.add_argument(
        "--reference-dir",
        type=path_value,
        default=None,
        metavar="PATH",
        help="a checkout of facebookresearch/denoised_mdp: also time its Dreamer and DenoisedMDP",
    )
    add_results_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    if args.also_bf16 and args.precision == "bf16":
        parser.error("--also-bf16 adds bf16 agents beside fp32 ones; leave it out with --precision bf16")
    from agents.zoo import world_model_agents

    reference = _reference_module() if args.reference_dir else None
    if reference is not None:  # fail before the minutes of building ours
        try:
            reference.check_reference(args.reference_dir, args.size)
        except (reference.ReferenceImportError, ValueError) as error:
            parser.error(str(error))

    names = [a.strip() for a in args.agents.split(",") if a.strip()] if args.agents else world_model_agents()
    names = [*names, *(["dreamer"] if "dreamer" not in names else [])]  # the reference of the ratios
    if args.threads:
        torch.set_num_threads(args.threads)

    env_kwargs = dict(size=args.size, action_repeat=2, episode_length=1000)
    results = {}
    agents = {}
    builds = [(name, name, args.precision) for name in names]
    builds += [(f"{name}{BF16}", name, "bf16") for name in names if args.also_bf16]
    for label, name, precision in builds:
        env = WideAction(gym.make("NoisySynthetic/Dot-diverse-v0", **env_kwargs), args.action_dims)
        cls = agent_class(name)
        cfg = cls.config_preset("paper")
        overrides = {k: v for k, v in (("batch_size", args.batch), ("sequence_length", args.length)) if v}
        overrides["precision"] = precision
        if name == "ours" and args.noise_width:
            overrides["noise_decoder_width"] = args.noise_width
        cfg = dataclasses.replace(cfg, **overrides)
        agent = cls.build(env, cfg)
        _fill(agent, max(2 * cfg.sequence_length, 600), np.random.default_rng(0))
        agent.update()  # warm-up (allocations, cuDNN autotune)
        agents[label] = agent
        results[label] = {
            "params": sum(p.numel() for p in agent.world_model.parameters()),
            "policy_params": sum(p.numel() for p in agent.actor_critic.parameters()),
            "times": [],
        }
    references = _build_references(reference, args.reference_dir, agents["dreamer"], args.size) if reference else {}
    for label, ref in references.items():
        results[label] = {"params": ref.params, "policy_params": ref.policy_params, "times": []}
    timed = [(name, agent.update, agent.device) for name, agent in agents.items()]
    timed += [(label, ref.update, agents["dreamer"].device) for label, ref in references.items()]
    # Interleave the timed updates so all agents (and the reference code's) see the same machine load.
    for _ in range(args.updates):
        for name, update, device in timed:
            _sync(device)
            start = time.perf_counter()
            update()
            _sync(device)
            results[name]["times"].append(time.perf_counter() - start)

    any_agent = agents["dreamer"]
    cfg = any_agent.config
    paper = agent_class("dreamer").config_preset("paper")
    scale = (paper.batch_size * paper.sequence_length) / (cfg.batch_size * cfg.sequence_length)
    decisions = 1_000_000 / 2
    updates_per_million = 1_000_000 / paper.train_every * paper.train_steps
    precision = "bf16 autocast" if any_agent.use_bf16 else "fp32"
    wrapped = " (the same autocast wrapped around its update)" if any_agent.use_bf16 else ""
    ref_precision = f", reference code {precision}{wrapped}" if references else ""
    print(f"device: {any_agent.device} ({precision}{ref_precision}), torch threads {torch.get_num_threads()}")
    if "ours" in agents:
        ours = agents["ours"].config
        channels, depth = ours.resolved_noise_decoder_channels, ours.resolved_noise_decoder_depth
        print(f"ours noise decoder channels {channels}, depth {depth}")
    print(f"batch {cfg.batch_size} x length {cfg.sequence_length}, image {args.size}x{args.size}, "
          f"action dims {len(any_agent.action_low)}, {args.updates} timed updates")  # fmt: skip
    for name, agent in agents.items():
        seconds = float(np.median(results[name]["times"]))
        results[name]["seconds"] = seconds
        act = _time_predict(agent)
        hours = (updates_per_million * seconds * scale + decisions * act) / 3600
        print(f"{name:16s} model {results[name]['params'] / 1e6:6.2f}M  actor-critic "
              f"{results[name]['policy_params'] / 1e6:5.2f}M  {1 / seconds:8.3f} updates/s "
              f"({seconds:7.3f} s/update)  predict {act * 1e3:6.2f} ms  "
              f"projected {hours:7.1f} h per 1M env steps (paper schedule)")  # fmt: skip
    for label, ref in references.items():
        seconds = results[label]["seconds"] = float(np.median(results[label]["times"]))
        print(f"{label:16s} model {ref.params / 1e6:6.2f}M  actor-critic {ref.policy_params / 1e6:5.2f}M  "
              f"{1 / seconds:8.3f} updates/s ({seconds:7.3f} s/update)  its code: {ref.description}")  # fmt: skip
    for name in names:
        if name != "dreamer":
            ratio = results[name]["seconds"] / results["dreamer"]["seconds"]
            target = " (target <= 1.6x)" if name == "ours" else ""
            print(f"{name} / dreamer time per update: {ratio:.2f}x{target}")
    for name, label, target in REFERENCE_PAIRS:
        if name in results and label in results:
            ratio = results[name]["seconds"] / results[label]["seconds"]
            print(f"{name} / {label} time per update: {ratio:.2f}x{target}")
    for name in names if args.also_bf16 else ():
        ratio = results[f"{name}{BF16}"]["seconds"] / results[name]["seconds"]
        print(f"{name}{BF16} / {name} ({precision}) time per update: {ratio:.2f}x")
    if args.phases:
        for name, agent in agents.items():
            phases = update_phases(agent)
            total = sum(phases.values())
            print(f"{name:16s} phases of one update: " + ", ".join(
                f"{phase} {seconds:.3f} s ({seconds / total:.0%})" for phase, seconds in phases.items()
            ))  # fmt: skip
    if args.flops:
        dtype = torch.bfloat16 if any_agent.use_bf16 else torch.float32
        dense = dense_throughput(any_agent.device, cfg.batch_size * cfg.sequence_length, dtype=dtype)
        best = max(dense.values())
        print("dense throughput now: " + ", ".join(f"{k} {v / 1e9:.1f} GFLOP/s" for k, v in dense.items()))
        counted = [(name, agents[name].update) for name in names]  # in the dtype of the dense kernels
        counted += [(label, ref.update) for label, ref in references.items()]
        for name, update in counted:
            flops = results[name]["flops"] = call_flops(update)
            achieved = flops / results[name]["seconds"]
            print(f"{name:16s} {flops / 1e9:8.1f} GFLOP per update, {achieved / 1e9:6.1f} GFLOP/s achieved = "
                  f"{achieved / best:.0%} of the best dense kernel (target >= 50 %)")  # fmt: skip
        for name, label, _ in REFERENCE_PAIRS[1:]:  # ours against its DenoisedMDP
            if name in results and label in results:
                per_flop = (results[name]["seconds"] / results[name]["flops"]) / (
                    results[label]["seconds"] / results[label]["flops"]
                )
                print(f"{name} / {label} time per FLOP: {per_flop:.2f}x")
    layout, measured = replay_memory(args.size, len(any_agent.action_low))
    raw = args.size * args.size * 3
    print(f"replay: {layout * 1e6 / 2**30:.2f} GiB per 1M frames by layout ({layout / raw:.4f}x raw frames), "
          f"{measured * 1e6 / 2**30:.2f} GiB measured resident ({measured / raw:.3f}x)")  # fmt: skip
    if args.results:
        from results import write_result

        write_result(
            args.results,
            {
                "device": str(any_agent.device),
                "precision": precision,
                "threads": torch.get_num_threads(),
                "batch_size": cfg.batch_size,
                "sequence_length": cfg.sequence_length,
                "image_size": args.size,
                "action_dims": len(any_agent.action_low),
                "baseline": "dreamer",
                "agents": results,
                "ratio_to_baseline": {
                    name: results[name]["seconds"] / results["dreamer"]["seconds"] for name in results
                },
                "replay_bytes_per_frame": {"layout": layout, "measured": measured, "raw": raw},
            },
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
