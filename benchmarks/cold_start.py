"""A fresh machine's first resets: how long a reset that meets a never-seen procedural clip takes.

Side by side in one run, on an empty clip cache: resets that draw only the frames they show (what
the envs do: ``LazyClip``), the same resets forced to generate the whole clip first (what a cold
reset cost before clips were drawn lazily), and warm resets whose clip is already cached.

    python benchmarks/cold_start.py                     # NoisyDMC/CheetahRun-diverse-v0, 20 resets
    python benchmarks/cold_start.py --env NoisyDMC/WalkerWalk-diverse-v0 --env-kwarg render_quality=fast
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from leaderboard.cli_checks import add_env_imports_flag, check_env_imports
from noisy_control.clierrors import DEBUG_HELP, run_cli

os.environ.setdefault("MUJOCO_GL", "egl")


def _resets(env_id: str, kwargs: dict, seeds: range, force_whole_clip: bool) -> list[float]:
    import gymnasium as gym

    env = gym.make(env_id, **kwargs)
    env.reset(seed=10_000)  # the first MuJoCo context and the pool: not what is measured
    seen, times = set(), []
    for seed in seeds:
        start = time.perf_counter()
        env.reset(seed=seed)
        if force_whole_clip:
            np.asarray(env.unwrapped.background._clip)
        times.append(time.perf_counter() - start)
        seen.add(env.unwrapped.background.clip_index)
    env.close()
    if len(seen) < len(seeds):
        print(f"  note: {len(seeds) - len(seen)} of the clips repeated (a larger --pool avoids it)")
    return times


def main(argv: list[str] | None = None) -> int:
    return run_cli("cold_start.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    parser.add_argument("--resets", type=int, default=20)
    parser.add_argument("--pool", type=int, default=100_000, help="procedural clips in the pool (fresh ones per reset)")
    parser.add_argument("--env-kwarg", action="append", default=[], metavar="KEY=VALUE")
    add_results_flag(parser)
    add_env_imports_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    check_env_imports([args.env], args.allow_env_imports)  # a module:Name ID would run the module
    kwargs: dict = {"procedural_videos": args.pool, "split": "train"}
    for item in args.env_kwarg:
        key, _, value = item.partition("=")
        kwargs[key] = value
    with tempfile.TemporaryDirectory() as cache:
        os.environ["NOISY_CONTROL_CACHE_DIR"] = cache
        lazy = _resets(args.env, kwargs, range(args.resets), force_whole_clip=False)
        eager = _resets(args.env, kwargs, range(args.resets, 2 * args.resets), force_whole_clip=True)
        warm = _resets(args.env, kwargs, range(args.resets, 2 * args.resets), force_whole_clip=False)
    lazy_ms, eager_ms, warm_ms = (1e3 * float(np.mean(t)) for t in (lazy, eager, warm))
    print(f"{args.env} {kwargs}, {args.resets} resets each, empty clip cache at the start")
    print(f"cold reset, frames drawn as shown:   {lazy_ms:7.1f} ms (max {1e3 * max(lazy):.1f}; target < 60 ms)")
    print(f"cold reset, whole clip generated:    {eager_ms:7.1f} ms")
    print(f"warm reset, clip cached:             {warm_ms:7.1f} ms")
    print(f"whole clip / drawn as shown: {eager_ms / lazy_ms:.1f}x;  drawn as shown / warm: {lazy_ms / warm_ms:.2f}x")
    if args.results:
        from results import write_result

        ms = {"cold_drawn_as_shown": lazy, "cold_whole_clip": eager, "warm": warm}
        write_result(
            args.results,
            {
                "env": args.env,
                "kwargs": kwargs,
                "resets": args.resets,
                "reset_ms": {name: [1e3 * t for t in times] for name, times in ms.items()},
                "mean_reset_ms": {name: 1e3 * float(np.mean(times)) for name, times in ms.items()},
            },
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
