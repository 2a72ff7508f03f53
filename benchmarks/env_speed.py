"""NoisyDMC stepping speed against the naive dm_control pixel loop, measured side by side.

    python benchmarks/env_speed.py [--task cheetah/run] [--steps 200] [--repeats 3] [--results env_speed]

The naive loop is what most pixel-DMC code does: ``suite.load`` then, per decision, two
``step`` calls and ``physics.render(64, 64)`` (a new camera per frame). Each measurement is
repeated and interleaved with the others, and the median is kept, because this machine is shared.
Targets: diverse at default visuals >= 0.95x naive; diverse at fast visuals >= 5x naive;
a reset that switches video adds < 5 ms; every noise axis at ``hard`` (camera, colour, jitter,
sensor; dynamic, the costlier mode) costs <= 1.15x the time per decision of diverse alone at the
same visuals.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np

from noisy_control.registry import NOISE_AXES

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from noisy_control.clierrors import DEBUG_HELP, run_cli

# Every axis of noisy_control.dmc.axes at hard, walking per step.
HARD = {
    **{f"{axis}_noise": "hard" for axis in NOISE_AXES},
    **{f"{axis}_mode": "dynamic" for axis in NOISE_AXES},
}


def naive_loop(domain: str, task: str, steps: int) -> float:
    from dm_control import suite

    env = suite.load(domain, task, task_kwargs={"random": 0})
    env.reset()
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    env.physics.render(64, 64)  # GL context warm-up, excluded like our first reset
    start = time.perf_counter()
    for _ in range(steps):
        action = rng.uniform(spec.minimum, spec.maximum)
        env.step(action)
        env.step(action)
        env.physics.render(64, 64)
    return steps / (time.perf_counter() - start)


def our_loop(env_id: str, steps: int, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def reset_cost(env_id: str, resets: int) -> float:
    """Median seconds of reset(seed) over warm-cache clips."""
    env = gym.make(env_id, procedural_videos=4, render_quality="default")
    for seed in range(8):  # warm every clip of the small pool
        env.reset(seed=seed)
    times = []
    for seed in range(resets):
        start = time.perf_counter()
        env.reset(seed=100 + seed)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    return run_cli("env_speed.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="cheetah/run")
    parser.add_argument("--steps", type=int, default=200, help="decisions per measurement")
    parser.add_argument("--repeats", type=int, default=3)
    add_results_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    domain, task = args.task.split("/")
    from noisy_control.registry import camel_case

    name = camel_case(domain) + camel_case(task)
    loops = {
        "naive loop (suite.load + 2 step + physics.render)": lambda: naive_loop(domain, task, args.steps),
        "noiseless, default visuals": lambda: our_loop(f"NoisyDMC/{name}-noiseless-v0", args.steps),
        "diverse, default visuals": lambda: our_loop(f"NoisyDMC/{name}-diverse-v0", args.steps),
        "noiseless, render_quality=fast": lambda: our_loop(
            f"NoisyDMC/{name}-noiseless-v0", args.steps, render_quality="fast"
        ),
        "diverse, render_quality=fast": lambda: our_loop(
            f"NoisyDMC/{name}-diverse-v0", args.steps, render_quality="fast"
        ),
        "diverse + every axis hard, default visuals": lambda: our_loop(
            f"NoisyDMC/{name}-diverse-v0", args.steps, **HARD
        ),
        "diverse + every axis hard, render_quality=fast": lambda: our_loop(
            f"NoisyDMC/{name}-diverse-v0", args.steps, render_quality="fast", **HARD
        ),
    }
    # Time per decision of every axis at hard over diverse alone, at the same visuals.
    axis_pairs = {
        "default visuals": ("diverse + every axis hard, default visuals", "diverse, default visuals"),
        "render_quality=fast": ("diverse + every axis hard, render_quality=fast", "diverse, render_quality=fast"),
    }
    our_loop(f"NoisyDMC/{name}-diverse-v0", 2)  # build the clips the diverse runs will draw
    samples: dict[str, list[float]] = {label: [] for label in loops}
    for _ in range(args.repeats):  # interleaved, so load changes hit every loop alike
        for label, loop in loops.items():
            samples[label].append(loop())
    speeds = {label: statistics.median(values) for label, values in samples.items()}
    naive = next(iter(speeds.values()))
    print(f"{args.task}, 64x64, action repeat 2, {args.steps} decisions x {args.repeats} repeats (median)")
    print(f"{'loop':<52} {'decisions/s':>12} {'vs naive':>9}")
    for label, speed in speeds.items():
        print(f"{label:<52} {speed:>12.1f} {speed / naive:>8.2f}x")
    axis_cost = {quality: speeds[base] / speeds[hard] for quality, (hard, base) in axis_pairs.items()}
    for quality, cost in axis_cost.items():
        print(f"every axis hard / diverse alone, {quality}: {cost:.3f}x time per decision (target <= 1.15x)")
    noiseless_reset = reset_cost(f"NoisyDMC/{name}-noiseless-v0", 20)
    diverse_reset = reset_cost(f"NoisyDMC/{name}-diverse-v0", 20)
    print(
        f"reset, noiseless: {noiseless_reset * 1e3:.2f} ms; diverse (switches video): {diverse_reset * 1e3:.2f} ms;"
        f" switching video adds {(diverse_reset - noiseless_reset) * 1e3:.2f} ms (target < 5 ms)"
    )
    if args.results:
        from results import write_result

        write_result(
            args.results,
            {
                "task": args.task,
                "decisions": args.steps,
                "repeats": args.repeats,
                "baseline": next(iter(loops)),
                "decisions_per_second": samples,
                "median_decisions_per_second": speeds,
                "ratio_to_baseline": {label: speed / naive for label, speed in speeds.items()},
                "axes_cost": axis_cost,
                "reset_ms": {"noiseless": noiseless_reset * 1e3, "diverse": diverse_reset * 1e3},
            },
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
