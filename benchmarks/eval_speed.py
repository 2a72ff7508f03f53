"""One evaluation point, serial against parallel, side by side in one run.

Plays the protocol's evaluation (default: 10 episodes of 1,000 env steps on the test split of
``NoisyDMC/CheetahRun-diverse-v0``) with the serial loop and with the vector env of
``--eval-workers`` copies (default: the cores available), for the same policy (default: the
``ours`` debug agent, untrained: the cost of acting is what matters here), and prints both times,
the speed-up and its fraction of the number of workers (target >= 0.8), and whether the returns
agree.

    python benchmarks/eval_speed.py
    python benchmarks/eval_speed.py --episodes 4 --episode-steps 200 --agent random
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from agents.zoo import agent_class
from leaderboard.harness.cores import available_cores
from leaderboard.harness.evaluation import make_vector_env, run_episodes, run_episodes_parallel
from leaderboard.harness.factory import make_env
from noisy_control.conventions import action_repeat_of

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from leaderboard.cli_checks import add_env_imports_flag, check_env_imports
from noisy_control.clierrors import DEBUG_HELP, run_cli


def main(argv: list[str] | None = None) -> int:
    return run_cli("eval_speed.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    parser.add_argument("--agent", default="ours")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--episode-steps", type=int, default=None, help="env steps per episode (default: the env's)")
    parser.add_argument("--eval-workers", type=int, default=None, help="default: the cores available")
    add_results_flag(parser)
    add_env_imports_flag(parser)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    check_env_imports([args.env], args.allow_env_imports)  # a module:Name ID would run the module
    import torch

    torch.set_num_threads(1)
    workers = args.eval_workers or available_cores()
    env = make_env(args.env, "test", args.episode_steps, {})
    cls = agent_class(args.agent)
    policy = cls.build(env, cls.config_preset("debug"))
    vector_env = make_vector_env(functools.partial(make_env, args.env, "test", args.episode_steps, {}), workers)
    try:
        run_episodes_parallel(policy, vector_env, 0, 99, min(workers, args.episodes))  # warm the copies up
        start = time.perf_counter()
        serial, _ = run_episodes(policy, env, 0, 0, args.episodes)
        serial_seconds = time.perf_counter() - start
        start = time.perf_counter()
        parallel, _ = run_episodes_parallel(policy, vector_env, 0, 0, args.episodes, True, action_repeat_of(env))
        parallel_seconds = time.perf_counter() - start
    finally:
        vector_env.close()
        env.close()
    speedup = serial_seconds / parallel_seconds
    print(f"{args.env}, {args.agent} (debug preset), {args.episodes} episodes, {workers} eval workers")
    print(f"serial   {serial_seconds:7.1f} s")
    print(f"parallel {parallel_seconds:7.1f} s")
    print(f"speed-up {speedup:.2f}x = {speedup / workers:.2f} x workers (target >= 0.8)")
    agree = np.allclose(parallel, serial, rtol=1e-5)
    largest = float(np.max(np.abs(np.subtract(parallel, serial)) / np.maximum(np.abs(serial), 1e-9)))
    print(f"returns agree (rtol 1e-5): {agree}; largest relative difference {largest:.1e}")
    if args.results:
        from results import write_result

        write_result(
            args.results,
            {
                "env": args.env,
                "agent": args.agent,
                "episodes": args.episodes,
                "episode_steps": args.episode_steps,
                "eval_workers": workers,
                "serial_seconds": serial_seconds,
                "parallel_seconds": parallel_seconds,
                "speedup": speedup,
                "speedup_per_worker": speedup / workers,
                "returns_agree": bool(agree),
                "largest_relative_difference": largest,
            },
        )
    return 0 if agree else 1


if __name__ == "__main__":
    raise SystemExit(main())
