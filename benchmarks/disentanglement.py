"""Does each world-model agent put the state in s and the noise in z? One table, seeds side by side.

Trains every world-model agent of the zoo (``--preset``, default ``debug``) on an env for a fixed budget and a
few seeds, through the harness (so each run leaves its run directory and ``probe.json``), then
prints agent x {state from s, state from z, noise from s, noise from z} as mean +- std over seeds,
for the linear (ridge) and the non-linear (MLP) probe, on held-out test-split episodes. Agents
with one latent (``dreamer``) have only the ``from s`` columns: their one latent holds both.
It also trains the random agent on the same seeds and prints every agent's final return beside
the random policy's (the learning check of each agent). Each mean names its number of seeds (n),
and the ratio to the random policy is taken on the seeds both finished (named when either side
has others).

    python benchmarks/disentanglement.py                       # the whole zoo: over an hour on 2 cores
    python benchmarks/disentanglement.py --seeds 1 --steps 3000 --agents ours
    python benchmarks/disentanglement.py --seeds 3,4 --agents ours   # further seeds only
    python benchmarks/disentanglement.py --json --out runs/disentanglement
    python benchmarks/disentanglement.py --agents ours --set kl_noise_weight=0.5 --env-kwarg num_distractors=4
    python benchmarks/disentanglement.py --env NoisyDMC/CheetahRun-diverse-v0,NoisyDMC/CartpoleSwingup-diverse-v0 \
        --steps 10000 --eval-every 2500 --out runs/dmc --resume   # again after a kill: finished runs stay
    python benchmarks/disentanglement.py ... --results NAME --figures assets/dmc   # + result file, table-5 figures

Each env family gets its defaults unless ``--env-kwarg`` sets them: the synthetic env 2
distractors, NoisyDMC the fast visuals (``render_quality=fast``, recorded in each run's config).
With ``--resume`` every run continues from its last checkpoint (one per evaluation, so
``--eval-every`` below ``--steps`` is what makes a long set resumable in pieces) and finished runs
are only read back. The report counts a run only when its config records the flags' run (env
keywords, budget, preset) and it finished at their budget (``set_runs``): a run of another setup
in ``--out`` is left out with a warning naming it and the difference, never reported under the
flags' label; probe values that are no numbers, and a probe fitted on other episodes than
``--probe-episodes`` (``--probe-missing`` fits it again), are left out the same way.

Each worker uses one intra-op thread (two threads per process thrash on a shared 2-core machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")  # inherited by the spawned workers
os.environ.setdefault("MUJOCO_GL", "egl")

from leaderboard.cli_checks import (
    DEBUG_HELP,
    check_env_imports,
    check_output_folder,
    integer,
    path_value,
    run_cli,
    seeds,
)
from leaderboard.harness.against_random import overrides_for, specs_against_random
from leaderboard.harness.arguments import check_agent_configs, check_env_setups, check_keys_once
from leaderboard.harness.factory import parse_value
from leaderboard.harness.protocol import Protocol, check_env_id
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.rundir import RunDir, env_slug
from noisy_control.fileio import NotReplaceableError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import add_results_flag
from set_probes import read_back
from set_runs import FinishedRun, read_finished
from set_tables import (
    final_returns,
    render,
    render_returns,
    returns_by_seed,
    summarise,
)

# Each env family's defaults (``--env-kwarg`` overrides them).
FAMILY_KWARGS: dict[str, dict[str, str]] = {
    "NoisySynthetic": {"num_distractors": "2"},
    "NoisyDMC": {"render_quality": "fast"},
}
REFIT = "the same flags with --probe-missing fit it again from the run's checkpoint; --resume does not"
"""How a probe fitted on other episodes than ``--probe-episodes`` is fitted again (``set_runs``)."""


def _key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    return key, value


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", default=None, help="comma-separated zoo names (default: every world-model agent)")
    p.add_argument("--env", default="NoisySynthetic/Dot-diverse-v0", help="an env ID, or several comma-separated")
    p.add_argument("--seeds", type=seeds, default="3", help="a count (3: seeds 0, 1, 2) or a comma list (3,4: those)")
    p.add_argument("--steps", type=integer("--steps", 1), default=6000, help="env steps of training per run")
    p.add_argument("--preset", default="debug", help="agent config preset of every agent (debug, cpu, paper)")
    p.add_argument(
        "--probe-episodes",
        type=integer("--probe-episodes", 2, why="the probe fits on some episodes and scores on others"),
        default=30,
        help="test-split episodes of the probe (2 at least)",
    )
    p.add_argument(
        "--eval-episodes", type=integer("--eval-episodes", 1), default=10, help="test-split episodes of each evaluation"
    )
    p.add_argument(
        "--eval-every",
        type=integer("--eval-every", 1),
        default=None,
        help="env steps between evaluations (default: --steps)",
    )
    # One mode of the runs under --out: --reprobe and --probe-missing train nothing, --resume trains.
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true", help="continue the runs under --out instead of restarting them")
    p.add_argument("--workers", type=integer("--workers", 1), default=2)
    p.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)",
    )
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        type=_key_value,
        default=[],
        metavar="[AGENT:]KEY=VALUE",
        help="an agent-config field over the preset, for every agent but random, or for AGENT only (after the others)",
    )
    p.add_argument("--env-kwarg", action="append", type=_key_value, default=[], metavar="KEY=VALUE")
    p.add_argument("--out", type=path_value, default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    add_results_flag(p, "also write benchmarks/results/NAME.json (per-run values)")
    p.add_argument(
        "--figures",
        type=path_value,
        metavar="DIR",
        help="also draw the paper's table 5 per env from seed 0's finished runs into DIR (scripts/table5_figures.py)",
    )
    mode.add_argument(
        "--reprobe",
        action="store_true",
        help="train nothing: probe the finished runs under --out again (the current probe) and report",
    )
    mode.add_argument(
        "--probe-missing",
        action="store_true",
        help="train nothing: probe only the finished runs whose probe.json is of another step or another "
        "--probe-episodes (and add to the others only the reconstruction numbers they lack)",
    )
    p.add_argument(
        "--without-random", action="store_true", help="no random-policy runs beside the agents (no learning check)"
    )
    p.add_argument(
        "--diagnose", action="store_true", help="also: KL per part, and where each decoder branch draws (mask)"
    )
    return p.parse_args(argv)


def diagnose(run: RunDir) -> dict[str, float]:
    """KL per part and reconstruction from the run's last metrics row, and the mask's mean weight
    on the state branch over the synthetic env's pixel kinds (dot, target, distractors, empty)."""
    import torch

    from agents import probe
    from agents.zoo import agent_class
    from leaderboard.harness.factory import make_env
    from noisy_control.fileio import read_jsonl

    config, pointer = run.read_config() or {}, run.read_checkpoint()
    metrics = read_jsonl(run.metrics_path)[0][-1]
    out = {
        k: float(metrics[k]) for k in ("kl_0", "kl_1", "reconstruction", "noise_only_reconstruction") if k in metrics
    }
    env = make_env(config["env_id"], "test", None, dict(config.get("env_kwargs") or {}))
    agent = agent_class(config["agent"]).load(run.agent_path(pointer), env=env)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        data = probe.collect_episodes(agent, env, 2, seed=777)
        images = probe.decoded_images(agent, data)
    if "mask" not in images:
        return out
    obs = data["obs"][0].astype(int)
    mask = images["mask"][..., 0] / 255.0  # weight of the state decoder's image
    red, green, blue = obs[..., 0], obs[..., 1], obs[..., 2]
    kinds = {
        "dot": (red > 200) & (green < 120),
        "target": (green > 200) & (red < 100),
        "distractors": (blue > 100) & (red < 220) & ~((green > 200) & (red < 100)),
        "empty": obs.sum(-1) == 0,
    }
    out.update({f"mask_on_{kind}": float(mask[where].mean()) for kind, where in kinds.items() if where.any()})
    return out


def check_arguments(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(agents, env IDs) from the flags; ValueError naming the flag, before anything is imported
    from an env ID, trained or written (the checks of ``noisy-eval``; ``--results`` is checked as
    it is parsed, ``add_results_flag``)."""
    from agents.zoo import AGENTS, world_model_agents

    envs = list(dict.fromkeys(e.strip() for e in args.env.split(",") if e.strip()))  # an env named twice: once
    if not envs:
        raise ValueError("--env names no env ID")
    check_env_imports(envs, args.allow_env_imports)  # before check_env_id, which would import the module
    for env_id in envs:
        check_env_id(env_id)
    agents = [a.strip() for a in args.agents.split(",") if a.strip()] if args.agents else world_model_agents()
    if not agents:
        raise ValueError(f"--agents names no agent; choose from {', '.join(AGENTS)}")
    unknown = [agent for agent in agents if agent not in AGENTS]
    if unknown:
        raise ValueError(f"--agents {args.agents!r}: unknown agent(s) {unknown}; choose from {', '.join(AGENTS)}")
    twice = sorted({agent for agent in agents if agents.count(agent) > 1})
    if twice:
        raise ValueError(f"--agents names {', '.join(twice)} more than once")
    for flag, pairs in (("--set", args.overrides), ("--env-kwarg", args.env_kwarg)):
        check_keys_once(flag, pairs)  # a dict of them keeps the last: the header would name two values, one ran
    from agents.zoo import agent_class

    for agent in agents:  # a preset an agent lacks would fail its every run, one by one
        if agent != "random":
            try:
                agent_class(agent).config_preset(args.preset)
            except ValueError as error:
                raise ValueError(f"--preset {args.preset!r}: {error}") from None
    if any(key.rpartition(":")[2] == "seed" for key, _ in args.overrides):
        raise ValueError("--set seed=...: a run's seed is its --seeds entry (each run's own); leave it out")
    if any(key.partition(":")[0] == "random" for key, _ in args.overrides if ":" in key):
        raise ValueError("--set random:KEY=VALUE: the random policy takes no --set (its actions are uniform)")
    scoped = sorted({key.partition(":")[0] for key, _ in args.overrides if ":" in key} - set(agents) - {""})
    if scoped or any(key.startswith(":") for key, _ in args.overrides):
        raise ValueError(f"--set {scoped[0] if scoped else ''}:KEY=VALUE names no agent of --agents; give one of "
                         f"{', '.join(agents)} before the colon, or KEY=VALUE for every agent")  # fmt: skip
    for agent in agents:
        if agent != "random":
            check_agent_configs([agent], args.preset, overrides_for(agent, tuple(args.overrides)))
    for env_id in envs:  # each env's keywords as its runs get them (the family's defaults, then --env-kwarg)
        check_env_setups([env_id], dict(env_setup(args, env_id)))
    if "random" in agents and args.without_random:
        raise ValueError("--agents random with --without-random: drop one of them")
    for flag in ("--resume", "--reprobe", "--probe-missing"):
        if getattr(args, flag[2:].replace("-", "_")) and args.out is None:
            raise ValueError(f"{flag} needs --out, the folder of the earlier runs")
    for flag in ("--reprobe", "--probe-missing"):  # they train nothing: a folder without runs is a mistake
        if getattr(args, flag[2:].replace("-", "_")) and not args.out.is_dir():
            raise ValueError(f"{flag} --out {args.out}: no such folder; give the folder of the earlier runs")
    if args.out is not None:
        check_output_folder(args.out, "--out")
    if args.figures is not None:
        check_output_folder(args.figures, "--figures")
        from dmc_learning import check_figure_paths, figure_path

        # Each learning curve's file, before any training: a link there is refused, not written through.
        check_figure_paths(args.figures, [figure_path(args.figures, env_id, learning_task(env_id), "learning_")
                                          for env_id in envs])  # fmt: skip
    return agents, envs


def main(argv: list[str] | None = None) -> int:
    return run_cli("disentanglement.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    agents, envs = check_arguments(args)
    # The random policy runs beside the agents on their seeds (the learning check): named in
    # --agents, it is that run, not a second one.
    trained = [agent for agent in agents if agent != "random"]
    out = args.out or Path(tempfile.mkdtemp(prefix="disentanglement-"))
    specs = build_specs(args, envs, trained, out)
    results = read_back(args, specs) if args.reprobe or args.probe_missing else run_all(specs, workers=args.workers)
    failed = [r for r in results if r.state != "done"]
    for r in failed:
        log = f" (log {r.log_path})" if r.log_path else ""
        print(f"{r.env_id} {r.agent} seed {r.seed}: {r.state}: {r.error}{log}", file=sys.stderr)
    reports = {}
    for env_id in envs:
        pairs = [(spec, result) for spec, result in zip(specs, results, strict=True) if spec.env_id == env_id]
        reports[env_id] = report_env(args, env_id, trained, pairs, out)
    if args.results:
        from results import write_result

        settings = {"steps": args.steps, "eval_every": specs[0].protocol.eval_every,
                    "eval_episodes": args.eval_episodes, "probe_episodes": args.probe_episodes, "seeds": args.seeds,
                    "agent_preset": args.preset, "overrides": [f"{k}={v}" for k, v in args.overrides]}  # fmt: skip
        print(f"wrote {write_result(args.results, {'settings': settings, 'envs': reports})}", file=sys.stderr)
    if args.figures:
        for path in draw_learning_curves(reports, args.figures):
            print(f"wrote {path}", file=sys.stderr)
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
        from table5_figures import write_figures

        try:
            write_figures(out, args.figures, flag="--figures")
        except NotReplaceableError:  # a link where a figure goes: an error, as for the curves
            raise
        except ValueError as error:  # nothing to draw yet: the report above still stands
            print(f"no table-5 figures: {error}", file=sys.stderr)
    if args.json:
        print(json.dumps(reports if len(envs) > 1 else reports[envs[0]]))
    else:
        for report in reports.values():
            print(render(report["summary"], report["title"], report["probe_seeds"]))
            print("\n".join(render_returns(report["returns"], report["return_seeds"])))
            for name, values in report["diagnostics"].items():
                print(f"diagnostics {name}: " + ", ".join(f"{k} {v:.3f}" for k, v in values.items()))
    return 1 if failed else 0


def env_setup(args: argparse.Namespace, env_id: str) -> tuple[tuple[str, object], ...]:
    """The env keywords of ``env_id``'s runs: its family's defaults, then ``--env-kwarg``."""
    given = {**FAMILY_KWARGS.get(env_id.split("/")[0], {}), **dict(args.env_kwarg)}
    return tuple((k, parse_value(v)) for k, v in given.items())


def build_specs(args: argparse.Namespace, envs: list[str], trained: list[str], out: Path) -> list[RunSpec]:
    """Every run of the set: each env's agents beside the random policy, seed by seed."""
    protocol = Protocol(
        name="disentanglement",
        total_steps=args.steps,
        eval_every=args.eval_every or args.steps,
        eval_episodes=args.eval_episodes,
        episode_steps=None,
        seeds=len(args.seeds),
        agent_preset=args.preset,
        probe_episodes=args.probe_episodes,
    )
    specs = []
    for env_id in envs:
        env_kwargs = env_setup(args, env_id)
        # Beside the random policy on the same episodes: the learning check.
        specs += specs_against_random(env_id, trained, args.seeds, protocol, out, tuple(args.overrides), env_kwargs)
    if args.without_random:
        specs = [spec for spec in specs if spec.agent != "random"]
    if args.resume:
        specs = [dataclasses.replace(spec, resume=True, force=False) for spec in specs]
    # Seed by seed: an interrupted set has every agent of the first seeds, not all seeds of a few.
    return sorted(specs, key=lambda spec: spec.seed)


def draw_learning_curves(reports: dict[str, Any], folder: Path) -> list[Path]:
    """``learning_<Task>.png`` per env: each agent's return against env steps over its finished
    seeds (mean, band from min to max) beside DreamerV3's published noiseless curve, dashed."""
    from dmc_learning import agent_curve, draw, published_entry

    from leaderboard import published

    envs: dict[str, Any] = {}
    for env_id, report in reports.items():
        task = published.task_key(env_id)
        by_agent: dict[str, dict[int, dict[str, list]]] = {}
        for run in report["runs"]:
            if run["state"] == "done" and run.get("curve"):
                steps, means = zip(*run["curve"], strict=True)
                by_agent.setdefault(run["agent"], {})[run["seed"]] = {"env_steps": list(steps), "returns": list(means)}
        agents = {agent: {"curve": agent_curve(runs)} for agent, runs in by_agent.items()}
        entry: dict[str, Any] = {"task": learning_task(env_id), "agents": agents}
        reference = published_entry(task)
        if reference is not None:
            entry["published"] = reference
        envs[env_id] = entry
    return draw(envs, folder, prefix="learning_")


def learning_task(env_id: str) -> str:
    """The name of ``env_id``'s learning-curve figure, ``learning_<this>.png``."""
    from leaderboard import published

    return published.task_key(env_id) or env_id.split("/")[-1]


def pixel_reference(out: Path, env_id: str, env_kwargs: dict, episodes: int) -> dict[str, float]:
    """The probe from the observation's own pixels (``agents.pixel_probe.probe_pixels``) on the set's
    test episodes, kept in ``<out>/<env>/pixel_reference.json`` (measured once per episode count)."""
    from agents.pixel_probe import probe_pixels
    from agents.probe import probe_episode_count, probed_on
    from leaderboard.harness.factory import make_env
    from noisy_control.fileio import atomic_write_json, read_json

    path = out / env_slug(env_id) / "pixel_reference.json"
    if path.exists() and probed_on(kept := read_json(path), episodes):
        return kept
    env = make_env(env_id, "test", None, env_kwargs)
    try:
        reference = probe_pixels(env, episodes=probe_episode_count(episodes))
    finally:
        env.close()
    atomic_write_json(path, reference)
    return reference


def read_finished_runs(pairs: list) -> dict[str, FinishedRun]:
    """run_dir -> each done run of ``pairs`` read back through the checks of ``set_runs`` (a
    damaged one is left out, each problem printed as a warning naming its file)."""
    finished = {}
    for spec, result in pairs:
        if result.state != "done":
            continue
        run, problems = read_finished(spec, numbers=("elapsed_seconds", "cpu_seconds"), need_done=False, refit=REFIT)
        for problem in problems:
            print(f"warning: {problem}", file=sys.stderr)
        if run is not None:
            finished[spec.run_dir] = run
    return finished


def run_entry(spec: RunSpec, state: str, finished: FinishedRun | None) -> dict[str, Any]:
    """What the result file records of one run (a done run left out by the checks: "left out")."""
    if finished is None:
        state = "left out" if state == "done" else state
        return {"agent": spec.agent, "seed": spec.seed, "state": state, "final_return": None, "curve": [],
                "returns": None, "train_and_eval_seconds": None, "cpu_seconds": None, "probe": {}}  # fmt: skip
    return {
        "agent": spec.agent, "seed": spec.seed, "state": state, "final_return": finished.final,
        "curve": finished.curve, "returns": finished.returns,
        "train_and_eval_seconds": finished.numbers["elapsed_seconds"], "cpu_seconds": finished.numbers["cpu_seconds"],
        "probe": {k: v for k, v in (finished.probe or {}).items() if not k.startswith("dims_")},
    }  # fmt: skip


def report_env(args: argparse.Namespace, env_id: str, agents: list[str], pairs: list, out: Path) -> dict:
    """One env's table: the probes and final returns of its finished runs, and the diagnostics."""
    finished = read_finished_runs(pairs)
    probes: dict[str, list[dict]] = {agent: [] for agent in agents}
    probe_seeds: dict[str, list[int]] = {agent: [] for agent in agents}  # the seed of each of ``probes``
    for spec, _ in pairs:
        probe = finished[spec.run_dir].probe if spec.run_dir in finished else None
        if spec.agent in probes and probe and probe.get("supported") is True:
            probes[spec.agent].append(probe)
            probe_seeds[spec.agent].append(spec.seed)
    diagnostics = {}
    if args.diagnose:
        for spec, _ in pairs:
            if spec.run_dir in finished and spec.agent.startswith("ours"):
                diagnostics[f"{spec.agent} seed {spec.seed}"] = diagnose(RunDir(spec.run_dir))
    # Every run counted records these keywords and this budget (set_runs): the label is theirs.
    env_kwargs = dict(pairs[0][0].env_kwargs) if pairs else {}
    kwargs = ", ".join(f"{k}={v}" for k, v in env_kwargs.items())
    title = (
        f"{env_id} ({kwargs}), {args.steps} env steps, seeds {', '.join(map(str, args.seeds))}, {args.preset} preset"
        + (f", --set {' '.join(f'{k}={v}' for k, v in args.overrides)}" if args.overrides else "")
        + f"; runs in {out}"
    )
    return {
        "title": title,
        "env_kwargs": env_kwargs,
        "runs": [run_entry(spec, result.state, finished.get(spec.run_dir)) for spec, result in pairs],
        "summary": summarise(probes),
        "per_seed": probes,
        "probe_seeds": probe_seeds,
        "returns": final_returns(pairs, finished),
        # The seed of each of "returns" (files written before lack it): the ratio to random and any
        # comparison between agents are taken on the seeds both finished.
        "return_seeds": {agent: list(by_seed) for agent, by_seed in returns_by_seed(pairs, finished).items()},
        "diagnostics": diagnostics,
        # Once a run is in: the fits from the frame itself, beside the latents' (what they could reach).
        "pixel_reference": pixel_reference(out, env_id, env_kwargs, args.probe_episodes) if finished else {},
    }


if __name__ == "__main__":
    sys.exit(main())
