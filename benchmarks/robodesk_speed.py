"""Steps per second of NoisyRoboDesk (diverse, noiseless) against robosuite's own Lift with a camera.

One env step each: ours is one decision (2 sub-steps of 20 ms, one 96x96 render); Lift's is one
control step (50 ms of simulation at its default 20 Hz) with a 96x96 camera observation: its
default ``agentview`` (which sees the table and little of the arm; rendering cost grows with the
arm's triangles in view) and ``frontview`` (the whole arm, like our camera). All run at each
render quality: "default" (as built: 4x multisampling; Lift also renders its floor reflection) and
"fast" (shadows, multisampling, reflections and skybox off, set the same way on both before their
GL context is made). Blocks of each env are interleaved over
several rounds and the median rate is reported. Two clocks: wall time, and this process's CPU time
(all threads, Mesa's render threads included), which other users of a shared machine disturb less.

    MUJOCO_GL=egl python benchmarks/robodesk_speed.py [--steps 40] [--rounds 6]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from noisy_control.clierrors import DEBUG_HELP, run_cli

_FLAG = mujoco.mjtRndFlag
FAST_FLAGS = (_FLAG.mjRND_SHADOW, _FLAG.mjRND_REFLECTION, _FLAG.mjRND_SKYBOX)


def make_ours(variant: str, quality: str) -> tuple[Callable[[], None], Callable[[], None]]:
    from noisy_control.robodesk.env import NoisyRoboDeskEnv

    env = NoisyRoboDeskEnv(variant=variant, render_quality=quality, episode_length=10**7)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step() -> None:
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))

    return step, env.close


def make_lift(quality: str, camera: str = "agentview") -> tuple[Callable[[], None], Callable[[], None]]:
    from robosuite.environments.manipulation.lift import Lift

    class _FastLift(Lift):
        """Lift with the fast visual settings applied before robosuite makes its GL context."""

        def _initialize_sim(self, xml_string: str | None = None) -> None:
            super()._initialize_sim(xml_string)
            self.sim.model._model.vis.quality.shadowsize = 0
            self.sim.model._model.vis.quality.offsamples = 0

    env = (_FastLift if quality == "fast" else Lift)(
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=True,
        use_camera_obs=True,
        camera_names=camera,
        camera_heights=96,
        camera_widths=96,
        horizon=10**7,
        ignore_done=True,
        hard_reset=False,
        renderer="mujoco",
    )
    env.reset()
    if quality == "fast":
        for flag in FAST_FLAGS:
            env.sim._render_context_offscreen.scn.flags[flag] = False
    low, high = env.action_spec
    rng = np.random.default_rng(0)

    def step() -> None:
        obs, *_ = env.step(rng.uniform(low, high))
        assert obs[f"{camera}_image"].shape == (96, 96, 3)

    return step, env.close


def rate(step: Callable[[], None], steps: int) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second of this process)."""
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)


def main(argv: list[str] | None = None) -> int:
    return run_cli("robodesk_speed.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=40, help="steps per timed block")
    parser.add_argument("--rounds", type=int, default=6, help="interleaved blocks per env")
    parser.add_argument("--qualities", nargs="+", default=["default", "fast"], choices=["default", "fast"])
    add_results_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)

    results: dict[tuple[str, str], tuple[float, float]] = {}
    for quality in args.qualities:
        envs = {
            "NoisyRoboDesk diverse": make_ours("diverse", quality),
            "NoisyRoboDesk noiseless": make_ours("noiseless", quality),
            "Lift 96x96 agentview": make_lift(quality, "agentview"),
            "Lift 96x96 frontview": make_lift(quality, "frontview"),
        }
        rates: dict[str, list[tuple[float, float]]] = {name: [] for name in envs}
        for step, _ in envs.values():
            rate(step, 10)  # warm-up: numba compiles robosuite's controller, first GL frames
        for _ in range(args.rounds):
            for name, (step, _) in envs.items():
                rates[name].append(rate(step, args.steps))
        for name, (_, close) in envs.items():
            walls, cpus = zip(*rates[name], strict=True)
            results[(quality, name)] = (statistics.median(walls), statistics.median(cpus))
            close()

    print(f"{'render quality':<15} {'env':<30} {'steps/s (wall)':>15} {'steps/CPU-s':>12}")
    for (quality, name), (wall, cpu) in results.items():
        print(f"{quality:<15} {name:<30} {wall:15.1f} {cpu:12.1f}")
    ratios = []
    for quality in args.qualities:
        for lift in ("Lift 96x96 agentview", "Lift 96x96 frontview"):
            lift_wall, lift_cpu = results[(quality, lift)]
            for name in ("NoisyRoboDesk diverse", "NoisyRoboDesk noiseless"):
                wall, cpu = results[(quality, name)]
                print(f"ratio {quality:<8} {name} / {lift}: {wall / lift_wall:.2f}x wall, {cpu / lift_cpu:.2f}x CPU")
                ratios.append(
                    {"quality": quality, "env": name, "baseline": lift, "wall": wall / lift_wall, "cpu": cpu / lift_cpu}
                )
    if args.results:
        from results import write_result

        rows = [
            {"quality": quality, "env": name, "steps_per_second": wall, "steps_per_cpu_second": cpu}
            for (quality, name), (wall, cpu) in results.items()
        ]
        write_result(args.results, {"steps": args.steps, "rounds": args.rounds, "medians": rows, "ratios": ratios})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
