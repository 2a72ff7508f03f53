"""How many episodes the probe needs: its fits from the observation itself, on growing numbers of
episodes.

On the diverse tasks every test episode shows a video of its own, so a probe fitted on a few
episodes has few videos to learn the background from and is scored on others. This collects
``--episodes`` (default 30) test episodes of uniformly random actions per task once and fits
``agents.pixel_probe.fit_pixels`` (the probe's linear and non-linear fits, from one frame's pooled
pixels) on the first n of them for each n of ``--counts``: what a latent that keeps the frame as
it is would give at each probe size. The DMC evidence set's ``--probe-episodes`` is chosen from it.

    python benchmarks/probe_episodes.py --results probe_episodes
    python benchmarks/probe_episodes.py --env NoisyDMC/CheetahRun-diverse-v0 --counts 4,10 --episodes 10
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from agents.pixel_probe import collect_pixel_episodes, fit_pixels
from leaderboard.harness.factory import make_env

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from leaderboard.cli_checks import add_env_imports_flag, check_env_imports
from noisy_control.clierrors import DEBUG_HELP, run_cli

ENVS = "NoisyDMC/CheetahRun-diverse-v0,NoisyDMC/CartpoleSwingup-diverse-v0"


def main(argv: list[str] | None = None) -> int:
    return run_cli("probe_episodes.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default=ENVS, help="comma-separated env IDs")
    parser.add_argument("--episodes", type=int, default=30, help="test episodes collected per env")
    parser.add_argument("--counts", default="10,20,30", help="the numbers of episodes the probe is fitted on")
    parser.add_argument("--render-quality", default="fast", help="NoisyDMC's render_quality (the evidence set's)")
    add_results_flag(parser)
    add_env_imports_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    check_env_imports(
        [e.strip() for e in args.env.split(",") if e.strip()], args.allow_env_imports
    )  # a module:Name ID would run the module
    counts = [int(c) for c in args.counts.split(",")]
    if max(counts) > args.episodes or min(counts) < 2:
        raise SystemExit(f"--counts must lie in [2, --episodes={args.episodes}], got {args.counts}")
    envs: dict[str, dict] = {}
    for env_id in [e.strip() for e in args.env.split(",") if e.strip()]:
        kwargs = {"render_quality": args.render_quality} if env_id.startswith("NoisyDMC/") else {}
        env = make_env(env_id, "test", None, kwargs)
        start = time.perf_counter()
        try:
            data = collect_pixel_episodes(env, args.episodes)
        finally:
            env.close()
        collect_seconds = time.perf_counter() - start
        fits = {str(n): fit_pixels({key: value[:n] for key, value in data.items()}) for n in counts}
        envs[env_id] = {"env_kwargs": kwargs, "collect_seconds": collect_seconds, "fits": fits}
        for n, fit in fits.items():
            print(
                f"{env_id} {n:>3} episodes: noise {fit['mlp_r2_noise_from_pixels']:.2f} "
                f"(linear {fit['r2_noise_from_pixels']:.2f}), state {fit['mlp_r2_state_from_pixels']:.2f} "
                f"(linear {fit['r2_state_from_pixels']:.2f})"
            )
    if args.results:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from results import write_result

        write_result(args.results, {"episodes": args.episodes, "counts": counts, "envs": envs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
