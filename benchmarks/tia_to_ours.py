"""From TIA to ``ours``, one difference at a time: which change breaks learning under the video?

Trains ``tia`` and every link of ``agents.tia_to_ours.chain`` (``ours`` with TIA's features, one
taken off per link, the last ``ours`` itself) on one env through the harness, then reports per
link the final return (mean and std over seeds, each seed's), the probe (state and noise from s
and z, linear and non-linear), the reconstruction numbers and the CPU cost, and names the break:
the link whose seed-mean final return falls furthest below the link before it (none where no
link's return falls: a rise breaks nothing).

    python benchmarks/tia_to_ours.py --out benchmarks/run_sets/tia-to-ours-debug-10k --resume   # again after a kill
    python benchmarks/tia_to_ours.py --out benchmarks/run_sets/tia-to-ours-debug-10k --report-only \
        --results tia_to_ours_debug_10k
    python benchmarks/tia_to_ours.py --links no-adversarial,ours --steps 50000 --out runs/chain-50k

Defaults: ``NoisyDMC/CheetahRun-diverse-v0`` (its family's env keywords as in
``benchmarks/disentanglement.py``: NoisyDMC's fast visuals), the ``debug`` preset (the DMC evidence set's, where the gap
between TIA and ``ours`` was measured), 10k env steps,
seeds 0-2, an evaluation of 10 test episodes every 5k env steps, probes on 30 test episodes. A
finished run is only read back (also without its checkpoints: a set kept in git). The report counts
a run only when its config records these flags' run and it finished at their budget (``set_runs``):
others are left out with a warning naming the file and why, and so is a probe fitted on other
episodes than ``--probe-episodes`` (``noisy-probe RUN --episodes N`` fits it again).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")  # inherited by the spawned workers
os.environ.setdefault("MUJOCO_GL", "egl")

from agents.tia_to_ours import Link, chain
from leaderboard.cli_checks import check_env_imports, check_output_folder, integer, path_value, run_cli, seeds
from leaderboard.harness.factory import parse_value
from leaderboard.harness.protocol import Protocol, check_env_id
from leaderboard.harness.workers import RunResult, RunSpec, run_all
from leaderboard.metrics import seed_std
from leaderboard.rundir import RunDir, env_slug

sys.path.insert(0, str(Path(__file__).resolve().parent))
from disentanglement import FAMILY_KWARGS
from results import add_results_flag
from set_runs import FinishedRun, read_finished
from set_tables import COLUMNS, PROBES

TIA = Link("tia", "TIA itself (its own agent)", {})
RECONSTRUCTION = ("recon_mse_observation", "recon_mask_iou", "recon_mse_agent_from_state_image",
                  "recon_mse_video_from_noise_image")  # fmt: skip
"""The probe's reconstruction numbers the table shows (``agents.probe``)."""


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    p.add_argument("--links", default=None, help="comma-separated link names (default: tia and the whole chain)")
    p.add_argument("--preset", default="debug", help="agent config preset of every link")
    p.add_argument("--seeds", type=seeds, default="3", help="a count (3: seeds 0-2) or a comma list")
    p.add_argument("--steps", type=integer("--steps", 1), default=10_000)
    p.add_argument("--eval-every", type=integer("--eval-every", 1), default=5_000)
    p.add_argument("--eval-episodes", type=integer("--eval-episodes", 1), default=10)
    p.add_argument("--probe-episodes", type=integer("--probe-episodes", 2), default=30)
    p.add_argument("--workers", type=integer("--workers", 1), default=2)
    p.add_argument("--out", type=path_value, required=True, help="where the runs go")
    p.add_argument("--resume", action="store_true", help="continue the runs under --out")
    p.add_argument("--report-only", action="store_true", help="train nothing: report the finished runs")
    add_results_flag(p)
    p.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)",
    )
    return p.parse_args(argv)


def select_links(names: str | None, preset: str) -> list[Link]:
    every = [TIA, *chain(preset)]
    if names is None:
        return every
    by_name = {link.name: link for link in every}
    wanted = [name.strip() for name in names.split(",") if name.strip()]
    unknown = [name for name in wanted if name not in by_name]
    if unknown or not wanted:
        raise ValueError(f"--links {names!r}: unknown link(s) {unknown}; choose from {', '.join(by_name)}")
    return [by_name[name] for name in dict.fromkeys(wanted)]


def build_specs(args: argparse.Namespace, links: list[Link]) -> list[RunSpec]:
    protocol = Protocol(
        name="tia-to-ours", total_steps=args.steps, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
        episode_steps=None, seeds=len(args.seeds), agent_preset=args.preset, probe_episodes=args.probe_episodes,
    )  # fmt: skip
    family = FAMILY_KWARGS.get(args.env.split("/")[0], {})
    env_kwargs = tuple((key, parse_value(value)) for key, value in family.items())
    return [
        RunSpec(
            env_id=args.env,
            agent="tia" if link is TIA else "ours",
            seed=seed,
            protocol=protocol,
            run_dir=str(args.out / env_slug(args.env) / link.name / f"seed_{seed}"),
            overrides=link.set_strings(),
            env_kwargs=env_kwargs,
            resume=args.resume,
            force=not args.resume,
            progress=False,
        )
        for seed in args.seeds  # seed by seed: an interrupted set has every link of the first seeds
        for link in links
    ]


def specs_by_run(args: argparse.Namespace, links: list[Link]) -> dict[tuple[str, int], RunSpec]:
    """(link name, seed) -> the spec of that run (``build_specs``' runs, keyed)."""
    keys = [(link.name, seed) for seed in args.seeds for link in links]  # build_specs' order
    return dict(zip(keys, build_specs(args, links), strict=True))


def run_summary(finished: FinishedRun) -> dict[str, Any]:
    """A finished run's final return, curve, probe and cost, as the result file records them."""
    return {
        "final_return": finished.final,
        "curve": finished.curve,
        "cpu_seconds": finished.numbers.get("cpu_seconds"),
        "probe": {k: v for k, v in (finished.probe or {}).items() if not k.startswith("dims_")},
    }


def finished_seeds(specs: dict[tuple[str, int], RunSpec], link: Link, seeds: list[int]) -> dict[str, Any]:
    """seed -> summary of each of ``link``'s runs finished at the budget; the others' problems
    printed as warnings."""
    per_seed = {}
    for seed in seeds:
        spec = specs[link.name, seed]
        finished, problems = read_finished(spec, numbers=("cpu_seconds",))
        for problem in problems:
            print(f"warning: {problem}", file=sys.stderr)
        run_dir = RunDir(spec.run_dir)
        if finished is None and not problems and run_dir.config_path.is_file():  # begun, not finished: said
            print(f"warning: {run_dir.root}: not finished (status.json: {_state(run_dir)}); left out", file=sys.stderr)
        if finished is not None:
            per_seed[str(seed)] = run_summary(finished)
    return per_seed


def _state(run_dir: RunDir) -> str:
    try:
        return str(run_dir.read_status().get("state"))[:40]
    except (OSError, ValueError, AttributeError):
        return "unreadable"


def probe_means(per_seed: dict[str, Any]) -> dict[str, float]:
    """Each probe column and reconstruction number averaged over the seeds that have it."""
    means: dict[str, float] = {}
    keys = {f"{kind} {column}": prefix + column for kind, prefix in PROBES.items() for column in COLUMNS}
    for name, key in {**keys, **{key: key for key in RECONSTRUCTION}}.items():
        values = [s["probe"][key] for s in per_seed.values() if s["probe"].get(key) is not None]
        if values:
            means[name] = float(np.mean(values))
    return means


def report(args: argparse.Namespace, links: list[Link]) -> dict[str, Any]:
    """Per link: its change, each seed's summary, and means over the finished seeds; the break."""
    specs = specs_by_run(args, links)
    table: dict[str, Any] = {}
    for link in links:
        per_seed = finished_seeds(specs, link, args.seeds)
        returns = np.array([s["final_return"] for s in per_seed.values()], dtype=float)
        table[link.name] = {
            "change": link.change, "overrides": link.overrides, "seeds": per_seed,
            "return_mean": float(returns.mean()) if returns.size else None,
            "return_std": float(seed_std(returns)) if returns.size else None, "means": probe_means(per_seed),
        }  # fmt: skip
    return {"links": table, "break": find_break(table)}


def neighbour_falls(table: dict[str, Any]) -> list[tuple[float, str, str, list[str]]]:
    """(how far the mean final return falls, link before, link after, the seeds compared) for each
    pair of neighbouring links, over the seeds both have finished (a rise falls by a negative
    amount): a link's seed 0 against its neighbour's three seeds would compare seeds, not links."""
    falls = []
    for before, after in itertools.pairwise(table):
        a, b = _final_returns(table[before]), _final_returns(table[after])
        common = sorted(set(a) & set(b), key=int)
        if common:
            falls.append(
                (float(np.mean([a[s] for s in common]) - np.mean([b[s] for s in common])), before, after, common)
            )
    return falls


def _final_returns(entry: dict[str, Any]) -> dict[str, float]:
    return {str(seed): summary["final_return"] for seed, summary in entry.get("seeds", {}).items()}


def find_break(table: dict[str, Any]) -> dict[str, Any] | None:
    """The link whose mean final return falls furthest below the link before it, over the seeds
    both have finished; None while no two neighbours share a finished seed, and None where no link
    falls below its predecessor (a rise breaks nothing)."""
    falls = [fall for fall in neighbour_falls(table) if fall[0] > 0]
    if not falls:
        return None
    drop, before, after, seeds = max(falls, key=lambda fall: fall[0])
    return {"link": after, "after": before, "drop": drop, "change": table[after]["change"], "seeds": seeds}


def verdict(result: dict[str, Any]) -> str:
    """The report's last line: the break, that no link falls, or that nothing compares yet."""
    found = result["break"]
    if found is not None:
        seeds = ", ".join(found["seeds"])
        return f"break: {found['link']} ({found['change']}), {found['drop']:.1f} below {found['after']} (seeds {seeds})"
    if neighbour_falls(result["links"]):
        return "break: none: no link's mean final return falls below the link before it (on the seeds both finished)"
    return "break: none yet"


def _pair(means: dict[str, float], a: str, b: str) -> str:
    return " / ".join(f"{means[k]:.2f}" if k in means else "-" for k in (a, b))


def render(result: dict[str, Any]) -> str:
    lines = ["link | change | return of each seed | state from s / z | noise from s / z | recon MSE (seed means)"]
    for name, entry in result["links"].items():
        means = entry["means"]
        # Each value with its seed: two links' lists need not hold the same seeds.
        seeds_text = ", ".join(f"s{seed} {s['final_return']:.1f}" for seed, s in entry["seeds"].items()) or "not run"
        states = _pair(means, "linear state_from_s", "linear state_from_z")
        noises = _pair(means, "linear noise_from_s", "linear noise_from_z")
        mse = means.get("recon_mse_observation")
        mse_text = "-" if mse is None else f"{mse:.4f}"  # as the probe pairs show a missing mean
        lines.append(f"{name} | {entry['change']} | {seeds_text} | {states} | {noises} | {mse_text}")
    lines.append(verdict(result))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return run_cli("tia_to_ours.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    check_env_imports([args.env], args.allow_env_imports)  # before check_env_id, which would import the module
    check_env_id(args.env)
    links = select_links(args.links, args.preset)
    check_output_folder(args.out, "--out")
    failed: list[RunResult] = []
    if args.report_only:
        check_runs_exist(args, links)
    else:
        results = run_all(build_specs(args, links), workers=args.workers)
        failed = [r for r in results if r.state != "done"]
        for r in failed:
            print(f"{r.agent} seed {r.seed} ({r.run_dir}): {r.state}: {r.error}", file=sys.stderr)
    result = report(args, links)
    print(render(result))
    if args.results is not None:
        write(args, result)
    return 1 if failed else 0


def check_runs_exist(args: argparse.Namespace, links: list[Link]) -> None:
    """ValueError unless ``--out`` holds a run folder of the chain (a mistyped folder would
    report every link as not run, and ``--results`` write that)."""
    specs = specs_by_run(args, links).values()
    if not any(Path(spec.run_dir, "config.json").exists() for spec in specs):
        where = args.out / env_slug(args.env)
        raise ValueError(
            f"--out {args.out} holds no runs of the chain: no {where}/LINK/seed_N/config.json for links "
            f"{', '.join(link.name for link in links)}, seeds {', '.join(map(str, args.seeds))}; nothing to report"
        )


def write(args: argparse.Namespace, result: dict[str, Any]) -> None:
    """``--results``: the report's file, refused while no link has a finished run (it would
    replace a file of results with one of none)."""
    from results import write_result

    if not any(entry["seeds"] for entry in result["links"].values()):
        raise ValueError(f"no link has a run finished at {args.steps} env steps under {args.out}; nothing written")
    settings = {
        "env": args.env, "preset": args.preset, "steps": args.steps, "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes, "probe_episodes": args.probe_episodes, "seeds": args.seeds,
    }  # fmt: skip
    print(f"wrote {write_result(args.results, {'settings': settings, **result})}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
