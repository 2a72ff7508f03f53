"""From TIA to ``ours``, one difference at a time: which change breaks learning under the video?

Trains ``tia`` and every link of ``agents.tia_to_ours.chain`` (``ours`` with TIA's features, one
taken off per link, the last ``ours`` itself) on one env through the harness, then reports per
link the final return (mean and std over seeds, each seed's), the probe (state and noise from s
and z, linear and non-linear), the reconstruction numbers and the CPU cost, and names the break:
the link whose seed-mean final return falls furthest below the link before it.

    python benchmarks/tia_to_ours.py --out benchmarks/run_sets/tia-to-ours-10k --resume   # again after a kill
    python benchmarks/tia_to_ours.py --out benchmarks/run_sets/tia-to-ours-10k --report-only --results tia_to_ours_10k
    python benchmarks/tia_to_ours.py --links no-adversarial,ours --steps 50000 --out runs/chain-50k

Defaults: ``NoisyDMC/CheetahRun-diverse-v0`` (its family's env keywords as in
``benchmarks/disentanglement.py``: NoisyDMC's fast visuals), the ``cpu`` preset, 10k env steps,
seeds 0-2, an evaluation of 10 test episodes every 5k env steps, probes on 30 test episodes. A
finished run is only read back (also without its checkpoints: a set kept in git).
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
from leaderboard.cli_checks import check_output_folder, integer, result_path, run_cli, seeds
from leaderboard.harness.factory import parse_value
from leaderboard.harness.protocol import Protocol, check_env_id
from leaderboard.harness.workers import RunResult, RunSpec, run_all
from leaderboard.rundir import RunDir, env_slug

sys.path.insert(0, str(Path(__file__).resolve().parent))
from disentanglement import COLUMNS, FAMILY_KWARGS, PROBES

TIA = Link("tia", "TIA itself (its own agent)", {})
RECONSTRUCTION = ("recon_mse_observation", "recon_mask_iou", "recon_mse_agent_from_state_image",
                  "recon_mse_video_from_noise_image")  # fmt: skip
"""The probe's reconstruction numbers the table shows (``agents.probe``)."""


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    p.add_argument("--links", default=None, help="comma-separated link names (default: tia and the whole chain)")
    p.add_argument("--preset", default="cpu", help="agent config preset of every link")
    p.add_argument("--seeds", type=seeds, default="3", help="a count (3: seeds 0-2) or a comma list")
    p.add_argument("--steps", type=integer("--steps", 1), default=10_000)
    p.add_argument("--eval-every", type=integer("--eval-every", 1), default=5_000)
    p.add_argument("--eval-episodes", type=integer("--eval-episodes", 1), default=10)
    p.add_argument("--probe-episodes", type=integer("--probe-episodes", 2), default=30)
    p.add_argument("--workers", type=integer("--workers", 1), default=2)
    p.add_argument("--out", type=Path, required=True, help="where the runs go")
    p.add_argument("--resume", action="store_true", help="continue the runs under --out")
    p.add_argument("--report-only", action="store_true", help="train nothing: report the finished runs")
    p.add_argument("--results", metavar="NAME", help="also write benchmarks/results/NAME.json")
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


def run_summary(run: RunDir) -> dict[str, Any] | None:
    """A finished run's final return, probe and cost (None: not finished)."""
    status = run.read_status() if run.status_path.exists() else {}
    if status.get("state") != "done":
        return None
    rows, _ = run.read_evals()
    if not rows:
        return None
    probe = run.read_probe() or {}
    return {
        "final_return": float(rows[-1]["mean"]),
        "curve": [[int(row["env_step"]), float(row["mean"])] for row in rows],
        "cpu_seconds": rows[-1].get("cpu_seconds"),
        "probe": {k: v for k, v in probe.items() if not k.startswith("dims_")},
    }


def report(args: argparse.Namespace, links: list[Link]) -> dict[str, Any]:
    """Per link: its change, each seed's summary, and means over the finished seeds; the break."""
    table: dict[str, Any] = {}
    for link in links:
        per_seed = {}
        for seed in args.seeds:
            summary = run_summary(RunDir(args.out / env_slug(args.env) / link.name / f"seed_{seed}"))
            if summary is not None:
                per_seed[str(seed)] = summary
        returns = np.array([s["final_return"] for s in per_seed.values()], dtype=float)
        means: dict[str, float] = {}
        for kind, prefix in PROBES.items():
            for column in COLUMNS:
                values = [s["probe"][prefix + column] for s in per_seed.values() if prefix + column in s["probe"]]
                if values:
                    means[f"{kind} {column}"] = float(np.mean(values))
        for key in RECONSTRUCTION:
            values = [s["probe"][key] for s in per_seed.values() if s["probe"].get(key) is not None]
            if values:
                means[key] = float(np.mean(values))
        table[link.name] = {
            "change": link.change, "overrides": link.overrides, "seeds": per_seed,
            "return_mean": float(returns.mean()) if returns.size else None,
            "return_std": float(returns.std()) if returns.size else None, "means": means,
        }  # fmt: skip
    return {"links": table, "break": find_break(table)}


def find_break(table: dict[str, Any]) -> dict[str, Any] | None:
    """The link whose seed-mean final return falls furthest below the link before it (both with
    every seed finished); None while fewer than two neighbours are complete."""
    names = list(table)
    drops = []
    for before, after in itertools.pairwise(names):
        a, b = table[before]["return_mean"], table[after]["return_mean"]
        if a is not None and b is not None:
            drops.append((a - b, before, after))
    if not drops:
        return None
    drop, before, after = max(drops)
    return {"link": after, "after": before, "drop": drop, "change": table[after]["change"]}


def _pair(means: dict[str, float], a: str, b: str) -> str:
    return " / ".join(f"{means[k]:.2f}" if k in means else "-" for k in (a, b))


def render(result: dict[str, Any]) -> str:
    lines = ["link | change | return (seeds) | state from s / z | noise from s / z | recon MSE"]
    for name, entry in result["links"].items():
        means = entry["means"]
        seeds_text = ", ".join(f"{s['final_return']:.1f}" for s in entry["seeds"].values()) or "not run"
        states = _pair(means, "linear state_from_s", "linear state_from_z")
        noises = _pair(means, "linear noise_from_s", "linear noise_from_z")
        mse = means.get("recon_mse_observation", float("nan"))
        lines.append(f"{name} | {entry['change']} | {seeds_text} | {states} | {noises} | {mse:.4f}")
    found = result["break"]
    lines.append(
        "break: none yet"
        if found is None
        else f"break: {found['link']} ({found['change']}), {found['drop']:.1f} below {found['after']}"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return run_cli("tia_to_ours.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    check_env_id(args.env)
    links = select_links(args.links, args.preset)
    check_output_folder(args.out, "--out")
    path = None
    if args.results:
        from results import RESULTS

        path = result_path(RESULTS, args.results)
    failed: list[RunResult] = []
    if not args.report_only:
        results = run_all(build_specs(args, links), workers=args.workers)
        failed = [r for r in results if r.state != "done"]
        for r in failed:
            print(f"{r.agent} seed {r.seed} ({r.run_dir}): {r.state}: {r.error}", file=sys.stderr)
    result = report(args, links)
    print(render(result))
    if path is not None:
        from results import write_result

        settings = {
            "env": args.env, "preset": args.preset, "steps": args.steps, "eval_every": args.eval_every,
            "eval_episodes": args.eval_episodes, "probe_episodes": args.probe_episodes, "seeds": args.seeds,
        }  # fmt: skip
        print(f"wrote {write_result(args.results, {'settings': settings, **result})}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
