"""Do the agents learn NoisyDMC on a CPU? Learning curves of a preset against DreamerV3's published ones.

Trains agents (default ``dreamerv3`` and ``ours``, the ``cpu`` preset) on the noiseless
CheetahRun and CartpoleSwingup for 100k env steps, seeds 0-2, an evaluation of 10 test episodes
every 10k env steps, through the harness (each run leaves its run directory; a kill loses at most
the last checkpoint's worth: ``--resume`` goes on from there). Then, per task, it reads every
run's evaluations and writes each agent's curve (mean, std, min and max over seeds at each
evaluation step; a run counts only when its config records the run the flags ask for: env, agent,
preset, env keywords and budget, ``set_runs.read_recorded``, the others named in a warning)
beside DreamerV3's published mean at the same step (``leaderboard.published``:
DMC from pixels, noiseless), their ratio, and the runs' CPU cost; ``--figures DIR`` draws one
figure per task, our curves over the published one.

    python benchmarks/dmc_learning.py --out runs/dmc-learning --resume        # the set; again after a kill
    python benchmarks/dmc_learning.py --out runs/dmc-learning --report-only --results dmc_learning_cpu \
        --figures assets/dmc_learning                                          # table and figures, no training
    python benchmarks/dmc_learning.py --agents ours --seeds 1 --steps 20000 --eval-every 5000
    python benchmarks/dmc_learning.py --agents dreamerv3 --set actor_lr=1e-4 --out runs/trial   # a trial of the preset

Runs use the fast visuals (``render_quality=fast``, recorded in each run's config) and one
intra-op thread per worker process. No probe (``--probe-episodes`` to add one).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")  # inherited by the spawned workers
os.environ.setdefault("MUJOCO_GL", "egl")

from leaderboard import published
from leaderboard.cli_checks import check_env_imports, check_output_folder, path_value, run_cli
from leaderboard.harness.arguments import check_agent_configs, check_keys_once, key_value, parse_seeds
from leaderboard.harness.protocol import Protocol, check_env_id
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.metrics import seed_std
from leaderboard.records import evaluation_moments
from leaderboard.rundir import env_slug
from noisy_control.fileio import NotReplaceableError, atomic_save_figure, check_replaceable

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import add_results_flag
from set_runs import read_recorded, row_numbers

ENVS = ("NoisyDMC/CheetahRun-noiseless-v0", "NoisyDMC/CartpoleSwingup-noiseless-v0")
TARGET_FRACTION = 0.5
"""The target: at least this fraction of DreamerV3's published mean at the same step."""
SCHEDULE_FIELDS = ("train_every", "train_steps", "prefill", "batch_size", "sequence_length", "discount",
                   "imagination_horizon", "return_lambda", "model_lr", "deterministic_size", "hidden_size")  # fmt: skip
"""The agent-config fields the result file records per agent (a preset's name can change meaning)."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", default="dreamerv3,ours", help="comma-separated zoo names")
    p.add_argument("--env", default=",".join(ENVS), help="comma-separated NoisyDMC IDs")
    p.add_argument("--seeds", type=parse_seeds, default="3", help="a count (3: seeds 0-2) or a comma list")
    p.add_argument("--preset", default="cpu", help="agent config preset")
    p.add_argument(
        "--set", dest="overrides", action="append", type=key_value, default=[], metavar="KEY=VALUE",
        help="an agent-config field over the preset, for every agent (a trial of the preset; recorded in each run)",
    )  # fmt: skip
    p.add_argument("--steps", type=int, default=100_000, help="env steps of training per run")
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--probe-episodes", type=int, default=0)
    p.add_argument("--workers", type=int, default=2, help="runs side by side (processes)")
    p.add_argument("--out", type=path_value, default=Path("runs/dmc-learning"), help="where the runs go")
    p.add_argument("--resume", action="store_true", help="continue the runs under --out")
    p.add_argument("--report-only", action="store_true", help="train nothing: report the runs under --out")
    add_results_flag(p)
    p.add_argument("--figures", type=path_value, metavar="DIR", help="also draw one figure per task into DIR")
    p.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)",
    )
    args = p.parse_args(argv)
    for name in ("steps", "eval_every", "eval_episodes", "workers"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1 (got {getattr(args, name)})")
    return args


def build_specs(args: argparse.Namespace) -> list[RunSpec]:
    protocol = Protocol(
        name="dmc-learning", total_steps=args.steps, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
        episode_steps=None, seeds=len(args.seeds), agent_preset=args.preset, probe_episodes=args.probe_episodes,
    )  # fmt: skip
    specs = []
    for seed in args.seeds:  # seed by seed: an interrupted set has every agent of the first seeds
        for env_id in args.envs:
            for agent in args.agent_list:
                run_dir = args.out / env_slug(env_id) / agent / f"seed_{seed}"
                specs.append(
                    RunSpec(env_id, agent, seed, protocol, str(run_dir), agent_preset=args.preset,
                            overrides=tuple(args.overrides), env_kwargs=(("render_quality", "fast"),),
                            resume=args.resume, progress=False)
                )  # fmt: skip
    return specs


def run_curve(spec: RunSpec) -> tuple[dict[str, Any] | None, list[str], str | None]:
    """One run's evaluations (env step -> mean return) and cost, or None before its first one or
    when its ``config.json`` records another run than ``spec`` (another env, agent, preset, env
    keywords or budget: ``set_runs.read_recorded``); the problems met, each naming its file; and its
    evaluation moments (``records.evaluation_moments``), by which ``report`` tells a copy under another seed."""
    run, problems = read_recorded(spec)
    if run is None:
        return None, problems, None
    if run.state == "failed":  # its rows stand up to the failure; the table must not read as a clean run
        problems.append(f"{run.run_dir.status_path}: the run failed; its curve is its rows before the failure")
    elif run.state != "done" or len(run.steps) == 0 or int(max(run.steps)) < spec.protocol.total_steps:
        reached = int(max(run.steps, default=0))
        problems.append(f"{run.run_dir.status_path}: the run is {run.state} at {reached} of "
                        f"{spec.protocol.total_steps} env steps; its curve is its rows so far")  # fmt: skip
    points = [(int(step), float(mean)) for step, mean in zip(run.steps, run.means, strict=True)]
    finite = [(step, mean) for step, mean in points if math.isfinite(mean)]
    if len(finite) < len(points):
        problems.append(f"{run.run_dir.evals_path}: {len(points) - len(finite)} mean(s) not finite; left out of "
                        "the curve")  # fmt: skip
    if not finite:
        return None, [*problems, f"{run.run_dir.evals_path}: no finite mean; run left out"], None
    last, _ = row_numbers(run, finite[-1][0], ("cpu_seconds", "elapsed_seconds"), problems)
    agent_config = run.config.get("agent_config")
    agent_config = agent_config if isinstance(agent_config, dict) else {}
    curve = {
        "env_steps": [step for step, _ in finite],
        "returns": [mean for _, mean in finite],
        "cpu_seconds": last["cpu_seconds"],
        "elapsed_seconds": last["elapsed_seconds"],
        "config": {field: agent_config.get(field) for field in SCHEDULE_FIELDS},
    }
    return curve, problems, evaluation_moments(run)


def agent_curve(runs: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """Mean, std, min and max at each env step any seed has reached, over the seeds that reached
    it (``seeds_at_step`` counts them): a seed still running leaves the others' later steps in."""
    steps = sorted(set.union(*(set(run["env_steps"]) for run in runs.values())))
    columns = [
        np.array([run["returns"][run["env_steps"].index(step)] for run in runs.values() if step in run["env_steps"]])
        for step in steps
    ]
    return {
        "env_steps": steps,
        "mean": [float(column.mean()) for column in columns],
        "std": [float(seed_std(column)) for column in columns],
        "min": [float(column.min()) for column in columns],
        "max": [float(column.max()) for column in columns],
        "seeds": sorted(runs),
        "seeds_at_step": [len(column) for column in columns],
    }


def published_entry(task: str | None) -> dict[str, Any] | None:
    """DreamerV3's published curve of ``task`` as the result file and ``draw`` hold it (None: none)."""
    curve = published.published_curve(task) if task else None
    if curve is None:
        return None
    return {
        "label": published.LABEL,
        "env_steps": curve.env_step.tolist(), "mean": curve.mean.tolist(),
        "min": curve.min.tolist(), "max": curve.max.tolist(), "seeds": curve.seeds.tolist(),
    }  # fmt: skip


def report(args: argparse.Namespace) -> dict[str, Any]:
    """env -> agent -> per-seed runs, the curve over seeds, the published means and their ratio.
    A run counts only when its config records the run the flags ask for (``run_curve``); the
    others are named in warnings on stderr, with the difference."""
    specs = {(spec.env_id, spec.agent, spec.seed): spec for spec in build_specs(args)}
    envs: dict[str, Any] = {}
    for env_id in args.envs:
        task = published.task_key(env_id)
        entry: dict[str, Any] = {"task": task, "agents": {}}
        reference = published_entry(task)
        if reference is not None:
            entry["published"] = reference
        for agent in args.agent_list:
            runs, seen = {}, {}
            for seed in args.seeds:
                found, problems, moments = run_curve(specs[env_id, agent, seed])
                for problem in problems:
                    print(f"warning: {problem}", file=sys.stderr)
                if found is None:
                    continue
                if moments is not None and moments in seen:  # the same rows at the same moments: one run
                    print(f"warning: {specs[env_id, agent, seed].run_dir}: a copy of seed {seen[moments]}'s run "
                          "(the same returns written at the same moments); counted once", file=sys.stderr)  # fmt: skip
                    continue
                seen.setdefault(moments, seed)
                runs[seed] = found
            if not runs:
                continue
            summary = agent_curve(runs)
            means = [published.published_mean_at(task, step) if task else None for step in summary["env_steps"]]
            summary["published_mean"] = means
            summary["fraction_of_published"] = [
                None if p is None or p <= 0 else m / p for m, p in zip(summary["mean"], means, strict=True)
            ]
            entry["agents"][agent] = {"runs": {str(seed): run for seed, run in runs.items()}, "curve": summary}
        envs[env_id] = entry
    return envs


def draw(envs: dict[str, Any], folder: Path, prefix: str = "") -> list[Path]:
    """One PNG per task, ``<prefix><Task>.png``: each agent's mean return (band: min to max over
    seeds) over the published curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for env_id, entry in envs.items():
        if not entry["agents"]:  # no run has evaluated yet: nothing of ours to draw
            continue
        figure, axes = plt.subplots(figsize=(6, 4))
        top = max([max(a["curve"]["env_steps"], default=0) for a in entry["agents"].values()], default=0)
        reference = entry.get("published")
        if reference is not None and top:
            steps = np.array(reference["env_steps"])
            keep = steps <= max(top, steps[0])
            axes.plot(steps[keep], np.array(reference["mean"])[keep], "k--", marker="x", label=reference["label"])
            axes.fill_between(steps[keep], np.array(reference["min"])[keep], np.array(reference["max"])[keep],
                              color="k", alpha=0.1)  # fmt: skip
        for agent, data in entry["agents"].items():
            curve = data["curve"]
            line = axes.plot(curve["env_steps"], curve["mean"], marker="o", label=curve_label(agent, curve))
            axes.fill_between(curve["env_steps"], curve["min"], curve["max"], color=line[0].get_color(), alpha=0.2)
        axes.set_xlabel("env steps")
        axes.set_ylabel("test return (10 episodes)")
        axes.set_title(env_id)
        axes.legend(fontsize=8)
        figure.tight_layout()
        path = figure_path(folder, env_id, entry["task"], prefix)
        try:
            atomic_save_figure(figure, path, dpi=100)
        except NotReplaceableError as error:  # a link or other node put there since the check
            raise ValueError(f"--figures {folder}: {error}") from None
        finally:
            plt.close(figure)
        written.append(path)
    return written


def curve_label(agent: str, curve: dict[str, Any]) -> str:
    """A curve's legend: its agent and seeds, and how many reach its last step when fewer do (a
    seed still running: the line's end is fewer seeds' mean)."""
    count = len(curve["seeds"])
    label = f"{agent} ({count} seed{'s' if count > 1 else ''}"
    at_last = (curve.get("seeds_at_step") or [count])[-1]
    if at_last < count and curve["env_steps"]:
        label += f", {at_last} at {curve['env_steps'][-1] // 1000}k"
    return label + ")"


def figure_path(folder: Path, env_id: str, task: str | None, prefix: str = "") -> Path:
    """Where ``draw`` puts ``env_id``'s figure: ``<folder>/<prefix><Task>.png``."""
    return folder / f"{prefix}{task or env_slug(env_id)}.png"


def check_figure_paths(folder: Path, paths: list[Path]) -> None:
    """ValueError naming ``--figures`` unless every one of ``paths`` may be replaced (absent or a
    regular file, never a link: ``check_replaceable``), before anything is trained or written."""
    for path in paths:
        try:
            check_replaceable(path)
        except NotReplaceableError as error:
            raise ValueError(f"--figures {folder}: {error}") from None


def render(envs: dict[str, Any]) -> str:
    lines = []
    for env_id, entry in envs.items():
        lines += [
            f"{env_id}",
            "",
            "| agent | env step | return (mean ± std, seeds) | published (noiseless) | fraction |",
        ]
        lines.append("|---|---|---|---|---|")
        for agent, data in entry["agents"].items():
            curve = data["curve"]
            for i, step in enumerate(curve["env_steps"]):
                p, f = curve["published_mean"][i], curve["fraction_of_published"][i]
                lines.append(
                    f"| {agent} | {step} | {curve['mean'][i]:.1f} ± {curve['std'][i]:.1f} "
                    f"({curve['seeds_at_step'][i]}) | "
                    f"{'–' if p is None else f'{p:.1f}'} | {'–' if f is None else f'{f:.2f}x'} |"
                )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return run_cli("dmc_learning.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    args.agent_list = [a.strip() for a in args.agents.split(",") if a.strip()]
    args.envs = [e.strip() for e in args.env.split(",") if e.strip()]
    check_keys_once("--set", args.overrides)
    if args.probe_episodes < 0 or args.probe_episodes == 1:  # the flag named, not the protocol's field
        raise ValueError(
            "--probe-episodes takes 0 (no probe) or 2 at least (the probe holds episodes out), "
            f"got {args.probe_episodes}"
        )
    check_agent_configs(args.agent_list, args.preset, tuple(args.overrides))
    check_env_imports(args.envs, args.allow_env_imports)  # before check_env_id, which would import the module
    for env_id in args.envs:
        check_env_id(env_id)
    # Where the outputs go, before any run or report (nothing computed is then lost).
    check_output_folder(args.out, "--out")
    if args.figures is not None:
        check_output_folder(args.figures, "--figures")
        paths = [figure_path(args.figures, env_id, published.task_key(env_id)) for env_id in args.envs]
        check_figure_paths(args.figures, paths)
    failed = []
    if not args.report_only:
        specs = build_specs(args)
        results = run_all(specs, workers=args.workers)
        failed = [r for r in results if r.state != "done"]
        for r in failed:
            print(f"{r.env_id} {r.agent} seed {r.seed}: {r.state}: {r.error} (log {r.log_path})", file=sys.stderr)
    envs = report(args)
    if args.report_only and not any(entry["agents"] for entry in envs.values()):
        # A mistyped --out would report every run as missing, and --results replace a file of results by one of none.
        raise ValueError(
            f"--out {args.out} holds no run these flags ask for that can be read (agents {', '.join(args.agent_list)}, "
            f"envs {', '.join(args.envs)}, seeds {', '.join(map(str, args.seeds))}; the warnings above name any run "
            "skipped); nothing to report, nothing written"
        )
    print(render(envs))
    if args.results is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from results import write_result

        settings = {"agents": args.agent_list, "preset": args.preset, "steps": args.steps,
                    "eval_every": args.eval_every, "eval_episodes": args.eval_episodes, "seeds": args.seeds,
                    "render_quality": "fast", "target_fraction": TARGET_FRACTION,
                    "overrides": [f"{key}={value}" for key, value in args.overrides]}  # fmt: skip
        print(f"wrote {write_result(args.results, {'settings': settings, 'envs': envs})}", file=sys.stderr)
    if args.figures:
        for path in draw(envs, args.figures):
            print(f"wrote {path}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
