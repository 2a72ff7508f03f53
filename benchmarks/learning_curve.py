"""Does an agent learn a real task on a CPU budget? Its evaluation curve beside the random agent's.

Trains the agent (a preset, ``debug`` by default) and the random agent through the harness on one
env for a fixed budget, evaluates on test-split episodes every ``--eval-every`` env steps, and
prints both curves, the final ratio, and (``--png``) a plot. The default is DreamerV3's check on
noiseless cartpole balance with MuJoCo's fast visuals:

    python benchmarks/learning_curve.py                               # dreamerv3, 10k env steps
    python benchmarks/learning_curve.py --agent dreamer --steps 20000 --png curve.png
    python benchmarks/learning_curve.py --env NoisyDMC/WalkerStand-noiseless-v0 --seeds 2

One intra-op thread per worker (two per process thrash on a shared 2-core machine).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

from leaderboard.cli_checks import DEBUG_HELP, check_env_imports, check_output_folder, path_value, run_cli
from leaderboard.harness.against_random import specs_against_random
from leaderboard.harness.arguments import check_agent_configs, check_env_setups, check_keys_once, key_value
from leaderboard.harness.factory import parse_value
from leaderboard.harness.protocol import Protocol, check_env_id
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.metrics import seed_std
from leaderboard.rundir import RunDir, check_agent_name
from noisy_control.fileio import NotReplaceableError, atomic_save_figure, check_replaceable

DEFAULT_ENV = "NoisyDMC/CartpoleBalance-noiseless-v0"
DEFAULT_ENV_KWARGS = ["render_quality=fast"]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agent", default="dreamerv3")
    p.add_argument("--preset", default="debug", help="the agent's config preset")
    p.add_argument("--env", default=DEFAULT_ENV)
    p.add_argument(
        "--env-kwarg",
        action="append",
        type=key_value,
        default=None,
        metavar="KEY=VALUE",
        help=f"the env's keyword arguments (default: {' '.join(DEFAULT_ENV_KWARGS)} for {DEFAULT_ENV}, none else)",
    )
    p.add_argument("--steps", type=int, default=10_000, help="env steps of training")
    p.add_argument("--eval-every", type=int, default=2_000)
    p.add_argument("--eval-episodes", type=int, default=3)
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--set", dest="overrides", action="append", type=key_value, default=[], metavar="KEY=VALUE")
    p.add_argument("--out", type=path_value, default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--png", type=path_value, default=None, help="also draw the curves")
    p.add_argument("--json", action="store_true")
    p.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)",
    )
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = p.parse_args(argv)
    for name in ("steps", "eval_every", "eval_episodes", "seeds", "workers"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1 (got {getattr(args, name)})")
    if args.env_kwarg is None:  # the default env's fast visuals; other envs may not take them
        args.env_kwarg = [key_value(pair) for pair in DEFAULT_ENV_KWARGS] if args.env == DEFAULT_ENV else []
    return args


def check_arguments(args: argparse.Namespace) -> None:
    """The flags' checks of ``noisy-eval``, before any run folder exists: ValueError naming the flag."""
    if check_agent_name(args.agent) == "random":
        raise ValueError("--agent random: the random agent is the curve every agent is drawn beside; pick another")
    for flag, pairs in (("--set", args.overrides), ("--env-kwarg", args.env_kwarg)):
        check_keys_once(flag, pairs)
    check_agent_configs([args.agent], args.preset, tuple(args.overrides), "--agent")
    check_env_imports([args.env], args.allow_env_imports)
    check_env_id(args.env)
    check_env_setups([args.env], {k: parse_value(v) for k, v in args.env_kwarg})
    if args.out is not None:
        check_output_folder(args.out, "--out")
    if args.png is not None:
        if args.png.is_dir():
            raise ValueError(f"--png {args.png} is a folder; give the PNG's file name")
        check_output_folder(args.png.parent, "--png")  # a folder it can write, before any training
        try:
            check_replaceable(args.png)
        except NotReplaceableError as error:
            raise ValueError(f"--png {args.png}: {error}") from None


def curves(specs: list[RunSpec]) -> dict[str, dict[int, list[float]]]:
    """agent -> env step -> the mean evaluation return of each seed."""
    out: dict[str, dict[int, list[float]]] = {}
    for spec in specs:
        for row in RunDir(spec.run_dir).read_evals()[0]:
            out.setdefault(spec.agent, {}).setdefault(int(row["env_step"]), []).append(float(row["mean"]))
    return out


def draw(curve: dict[str, dict[int, list[float]]], title: str, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 3.5))
    for agent, points in curve.items():
        steps = sorted(points)
        means = np.array([np.mean(points[s]) for s in steps])
        stds = np.array([seed_std(points[s]) for s in steps])
        axis.plot(steps, means, marker="o", label=agent)
        axis.fill_between(steps, means - stds, means + stds, alpha=0.2)
    axis.set_xlabel("env steps")
    axis.set_ylabel("evaluation return")
    axis.set_title(title, fontsize=8)
    axis.legend()
    figure.tight_layout()
    atomic_save_figure(figure, png, dpi=120)


def main(argv: list[str] | None = None) -> int:
    return run_cli("learning_curve.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    check_arguments(args)
    out = args.out or Path(tempfile.mkdtemp(prefix="learning-"))
    protocol = Protocol(
        name="learning-curve", total_steps=args.steps, eval_every=args.eval_every,
        eval_episodes=args.eval_episodes, episode_steps=None, seeds=args.seeds, agent_preset=args.preset,
        probe_episodes=0,
    )  # fmt: skip
    env_kwargs = tuple((k, parse_value(v)) for k, v in args.env_kwarg)
    specs = specs_against_random(
        args.env, [args.agent], range(args.seeds), protocol, out, tuple(args.overrides), env_kwargs
    )
    start = time.perf_counter()
    results = run_all(specs, workers=args.workers)
    minutes = (time.perf_counter() - start) / 60
    failed = [r for r in results if r.state != "done"]
    for r in failed:
        print(f"{r.agent} seed {r.seed}: {r.state}: {r.error} (log {r.log_path})", file=sys.stderr)
    curve = curves(specs)
    if args.agent not in curve or "random" not in curve:
        print(f"no curve to print: {len(failed)} of {len(results)} runs failed (see above)", file=sys.stderr)
        return 1
    title = (
        f"{args.env} ({', '.join(f'{k}={v}' for k, v in env_kwargs)}), {args.agent} {args.preset} preset, "
        f"seeds 0-{args.seeds - 1}, {args.eval_episodes} test episodes per point; {minutes:.1f} min"
    )
    finals = {agent: points[max(points)] for agent, points in curve.items()}
    ratio = float(np.mean(finals[args.agent]) / np.mean(finals["random"]))
    if args.json:
        print(json.dumps({"title": title, "curves": curve, "final_ratio": ratio}))
    else:
        print(title)
        print("| env steps | " + " | ".join(curve) + " |")
        print("|---" * (len(curve) + 1) + "|")
        for step in sorted({s for points in curve.values() for s in points}):
            cells = [f"{np.mean(p[step]):.1f} ± {seed_std(p[step]):.1f}" if step in p else "–" for p in curve.values()]
            print(f"| {step} | " + " | ".join(cells) + " |")
        print(f"final return / random's: {ratio:.2f}x")
    if args.png:
        draw(curve, title, args.png)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
