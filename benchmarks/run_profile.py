"""Where a training run's CPU time goes, phase by phase, and what it costs per env step, for every
world-model agent on NoisyDMC; with ``--baseline COMMIT``, the same runs of that commit's code side
by side in the same invocation.

    python benchmarks/run_profile.py                                  # every world-model agent, debug preset
    python benchmarks/run_profile.py --agents ours,dreamerv3 --preset cpu --steps 4000
    python benchmarks/run_profile.py --baseline 2563c8f --repeats 2 --results run_profile

Each run is ``noisy-eval`` (in a child process, one torch thread, ``--workers 1 --eval-workers 1``,
fast visuals) on ``--env``: ``--steps`` env steps, an evaluation every ``--eval-every`` of
``--eval-episodes`` test episodes, a probe on ``--probe-episodes``. The child wraps the functions
below and charges each thread's CPU time (``time.thread_time``) to the innermost phase running,
so phases never count twice:

- ``env``: the NoisyDMC env's ``step`` and ``reset`` (physics, rendering, the background) while
  training;
- ``acting``: ``predict`` while training (encoder, a filtering step and the actor on one frame);
- ``replay sampling``: ``sample_batch`` (in the prefetch thread);
- ``encoder forward``, ``RSSM filtering forward`` (``observe`` less the encoder), ``decoders
  forward`` (``decode``: the decoders and the images' composition), ``heads and losses forward``
  (the rest of the world model's ``loss``);
- ``world-model backward and step``: the backward pass of the model's losses, clipping, Adam;
- ``actor-critic``: imagination, the actor's and critic's losses, backward passes and steps;
- ``evaluation``, ``checkpoints`` (``save``), ``probe``: each whole, whatever it runs inside;
- ``other``: the process's CPU time less the phases (imports, env construction, the harness).

With ``--baseline``, a ``git worktree`` of that commit is made in a temporary folder and each
baseline run imports the packages from it (``PYTHONPATH``); runs alternate baseline, current,
baseline, ... so both see the same load on a shared machine, and the ratio is baseline CPU
seconds per env step over current. ``--results NAME`` writes ``benchmarks/results/NAME.json``.

The flags are checked before any run (``leaderboard.cli_checks``, as ``noisy-eval``): the result
name, the agents, the env ID and the baseline commit. A run whose ``noisy-eval`` fails stops the
profile with a one-line error: a failed run is no measurement.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

ROOT = Path(__file__).resolve().parents[1]

WORLD_MODEL_AGENTS = (
    "ours",
    "ours-symmetric",
    "ours-separated",
    "dreamer",
    "denoised-mdp",
    "tia",
    "dreamerv3",
    "ifactor",
)
PHASES = (
    "env", "acting", "replay sampling", "encoder forward", "RSSM filtering forward", "decoders forward",
    "heads and losses forward", "world-model backward and step", "actor-critic", "evaluation", "checkpoints",
    "probe", "other",
)  # fmt: skip
UPDATE_PHASES = PHASES[2:9]


class PhaseClock:
    """CPU seconds per phase, charged per thread to the innermost phase running."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.local = threading.local()

    def wrap(self, function: Callable[..., Any], phase: str, opaque: bool = False) -> Callable[..., Any]:
        """``function`` charging its CPU time to ``phase`` (``opaque``: nothing inside it is split off)."""
        clock = self

        @functools.wraps(function)
        def timed(*args: Any, **kwargs: Any) -> Any:
            local = clock.local
            if not hasattr(local, "stack"):
                local.stack, local.opaque, local.mark = [], 0, time.thread_time()
            if local.opaque:
                return function(*args, **kwargs)
            now = time.thread_time()
            if local.stack:
                clock.seconds[local.stack[-1]] += now - local.mark
            local.stack.append(phase)
            local.mark, local.opaque = now, int(opaque)
            try:
                return function(*args, **kwargs)
            finally:
                now = time.thread_time()
                clock.seconds[local.stack.pop()] += now - local.mark
                local.mark, local.opaque = now, 0

        return timed


def _patch_everywhere(owner: Any, name: str, clock: PhaseClock, phase: str, opaque: bool = False) -> None:
    """Wrap ``owner.name`` (a class's method or a module's function) and every module attribute
    bound to the same function (``from x import f`` copies)."""
    original = getattr(owner, name)
    timed = clock.wrap(original, phase, opaque)
    setattr(owner, name, timed)
    for module in list(sys.modules.values()):
        for attribute, value in list(vars(module).items() if module is not None else ()):
            if value is original:
                setattr(module, attribute, timed)


def install_phases(clock: PhaseClock) -> None:
    """Wrap the functions of the phases (see the module docstring) in this process."""
    import agents.probe
    import leaderboard.harness.evaluation
    import leaderboard.harness.workers  # its names of evaluate and the probe get wrapped too
    from agents.kit.agent import WorldModelAgent
    from agents.kit.imagination import ActorCritic
    from agents.kit.networks import ConvEncoder
    from agents.kit.world_model import WorldModel
    from agents.zoo import agent_class
    from noisy_control.dmc.env import NoisyDMCEnv

    for name in WORLD_MODEL_AGENTS:
        agent_class(name)  # imports every agent module, so their subclasses exist below
    _patch_everywhere(leaderboard.harness.evaluation, "evaluate", clock, "evaluation", opaque=True)
    _patch_everywhere(agents.probe, "probe_with_cost", clock, "probe", opaque=True)
    for method in ("step", "reset"):
        _patch_everywhere(NoisyDMCEnv, method, clock, "env")
    _patch_everywhere(WorldModelAgent, "predict", clock, "acting")
    _patch_everywhere(WorldModelAgent, "sample_batch", clock, "replay sampling")
    _patch_everywhere(WorldModelAgent, "save", clock, "checkpoints")
    _patch_everywhere(WorldModelAgent, "_step_model", clock, "world-model backward and step")
    _patch_everywhere(WorldModelAgent, "update", clock, "actor-critic")  # what an update runs beyond the rest
    encoders = [ConvEncoder, *_subclasses(ConvEncoder)]
    for encoder in encoders:
        if "forward" in vars(encoder):
            _patch_everywhere(encoder, "forward", clock, "encoder forward")
    for model in [WorldModel, *_subclasses(WorldModel)]:
        for method, phase in (("observe", "RSSM filtering forward"), ("decode", "decoders forward")):
            if method in vars(model):
                _patch_everywhere(model, method, clock, phase)
        if "loss" in vars(model):
            _patch_everywhere(model, "loss", clock, "heads and losses forward")
    for actor_critic in [ActorCritic, *_subclasses(ActorCritic)]:
        if "losses" in vars(actor_critic):
            _patch_everywhere(actor_critic, "losses", clock, "actor-critic")


def _subclasses(cls: type) -> list[type]:
    found = []
    for sub in cls.__subclasses__():
        found += [sub, *_subclasses(sub)]
    return found


CHILD_KEYS = ("agent", "env", "preset", "steps", "eval_every", "eval_episodes", "probe_episodes")


def _child_spec(parser: argparse.ArgumentParser, text: str) -> dict[str, Any]:
    """The run spec the parent passes to ``--child`` (a flag of this script's own), or a one-line
    error naming what is wrong with it."""
    try:
        spec = json.loads(text)
    except ValueError:
        spec = None
    missing = [key for key in CHILD_KEYS if key not in spec] if isinstance(spec, dict) else list(CHILD_KEYS)
    if missing:
        what = f"missing {', '.join(missing)}" if isinstance(spec, dict) else "got no JSON object"
        parser.error(
            f"--child takes the JSON run spec this script passes itself (keys {', '.join(CHILD_KEYS)}); "
            f"{what}: run it without --child"
        )
    return spec


def child(spec: dict[str, Any]) -> dict[str, Any]:
    """One profiled ``noisy-eval`` run in this process; its phases and costs."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)
    cpu_start, wall_start = time.process_time(), time.perf_counter()
    from leaderboard.harness.cli import main as noisy_eval

    clock = PhaseClock()
    install_phases(clock)
    with tempfile.TemporaryDirectory() as out:
        argv = [
            "--agent", spec["agent"], "--env", spec["env"], "--agent-preset", spec["preset"],
            "--total-steps", str(spec["steps"]), "--eval-every", str(spec["eval_every"]),
            "--eval-episodes", str(spec["eval_episodes"]), "--probe-episodes", str(spec["probe_episodes"]),
            "--env-kwarg", "render_quality=fast", "--workers", "1", "--eval-workers", "1", "--no-progress",
            "--seeds", "1", "--out", out,
        ]  # fmt: skip
        if spec.get("allow_env_imports") is True:
            argv.append("--allow-env-imports")
        code = noisy_eval(argv)
    cpu = time.process_time() - cpu_start
    phases = {phase: clock.seconds.get(phase, 0.0) for phase in PHASES[:-1]}
    phases["other"] = max(0.0, cpu - sum(phases.values()))
    return {"exit_code": code, "cpu_seconds": cpu, "wall_seconds": time.perf_counter() - wall_start, "phases": phases}


def run_child(spec: dict[str, Any], tree: Path | None) -> dict[str, Any]:
    """``child(spec)`` in a fresh process, importing the packages from ``tree`` (None: this checkout);
    RuntimeError naming the run and its error when it fails."""
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    command = [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(spec)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, cwd=tree or ROOT)
    lines = [line for line in out.stdout.splitlines() if line.startswith("{")]
    where = tree or "this checkout"
    if out.returncode != 0 or not lines:
        raise RuntimeError(
            f"a {spec['agent']} run failed ({where}, exit status {out.returncode}): {first_error(out.stderr)}"
        )
    result = json.loads(lines[-1])
    # The baseline's child must have imported the baseline's code, not this checkout's.
    if tree is not None and not result.get("agents_file", "").startswith(str(tree)):
        raise RuntimeError(f"the baseline run imported {result.get('agents_file')}, not {tree}")
    return result


def first_error(stderr: str) -> str:
    """The first ``prog: error: ...`` line of a child's stderr (noisy-eval's own, before the
    child's), else its last line: what went wrong, without the log before it."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    return next((line for line in lines if ": error: " in line), lines[-1] if lines else "no error output")


def check_commit(commit: str) -> str:
    """``commit`` resolved by git (ValueError naming ``--baseline`` when git cannot resolve it)."""
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet", "--end-of-options",
                          f"{commit}^{{commit}}"], capture_output=True, text=True)  # fmt: skip
    if out.returncode != 0 or not out.stdout.strip():
        raise ValueError(f"--baseline {commit!r}: git cannot resolve it to a commit of {ROOT}")
    return out.stdout.strip()


def baseline_tree(commit: str, into: Path) -> Path:
    """A detached ``git worktree`` of ``commit`` under ``into``."""
    tree = into / "baseline"
    out = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), commit],
                         capture_output=True, text=True)  # fmt: skip
    if out.returncode != 0:
        raise RuntimeError(f"--baseline {commit}: git worktree add failed: {first_error(out.stderr)}")
    return tree


def summarise(runs: list[dict[str, Any]], steps: int) -> dict[str, Any]:
    """Median CPU seconds per env step over repeats, and the phases' shares of the first run."""
    import numpy as np

    per_step = [run["cpu_seconds"] / steps for run in runs]
    phases = {phase: float(np.mean([run["phases"][phase] for run in runs])) for phase in PHASES}
    total = sum(phases.values())
    return {
        "cpu_seconds_per_env_step": float(np.median(per_step)),
        "cpu_seconds_per_env_step_runs": per_step,
        "phase_cpu_seconds": phases,
        "phase_shares": {phase: seconds / total for phase, seconds in phases.items()},
        "update_share": sum(phases[p] for p in UPDATE_PHASES) / total,
    }


def parse_args(argv: list[str]) -> argparse.Namespace:
    from leaderboard.cli_checks import integer

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    parser.add_argument("--agents", default=",".join(WORLD_MODEL_AGENTS))
    parser.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    parser.add_argument("--preset", default="debug")
    parser.add_argument("--steps", type=integer("--steps", 1), default=3000, help="env steps of each run")
    parser.add_argument("--eval-every", type=integer("--eval-every", 1), default=1500)
    parser.add_argument("--eval-episodes", type=integer("--eval-episodes", 1), default=2)
    parser.add_argument("--probe-episodes", type=integer("--probe-episodes", 0), default=0, help="0: no probe")
    parser.add_argument(
        "--repeats", type=integer("--repeats", 1), default=1, help="runs of each agent (and of the baseline)"
    )
    parser.add_argument("--baseline", metavar="COMMIT", help="also run this commit's code, interleaved")
    add_results_flag(parser)
    parser.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first (as noisy-eval)",
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if _child_flag(argv) is not None:  # '' too: a spec to check, never "no --child"
        return run_as_child(argv)
    from leaderboard.cli_checks import run_cli

    return run_cli("run_profile.py", _main, argv)


def _child_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="run_profile.py", allow_abbrev=False, description="one profiled run")
    parser.add_argument("--child", required=True, help="the JSON run spec this script passes itself")
    return parser


def _child_flag(argv: list[str]) -> str | None:
    """The ``--child`` spec if ``argv`` gives one (None: this is the parent)."""
    detector = argparse.ArgumentParser(prog="run_profile.py", add_help=False, allow_abbrev=False)
    detector.add_argument("--child")
    return detector.parse_known_args(argv)[0].child


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    agents = check_agents(args.agents)
    check_env(args.env, args.allow_env_imports)
    if args.probe_episodes == 1:
        raise ValueError("--probe-episodes takes 0 (no probe) or 2 at least (the probe holds episodes out)")
    commit = check_commit(args.baseline) if args.baseline else None
    base = dict(env=args.env, preset=args.preset, steps=args.steps, eval_every=args.eval_every,
                eval_episodes=args.eval_episodes, probe_episodes=args.probe_episodes,
                allow_env_imports=args.allow_env_imports)  # fmt: skip
    results = profile(agents, base, args.repeats, commit)
    if args.results is not None:
        from results import write_result

        setup = dict(base, repeats=args.repeats, baseline=args.baseline, torch_threads=1)
        setup.pop("allow_env_imports")
        write_result(args.results, {"setup": setup, "agents": results})
    return 0


def run_as_child(argv: list[str]) -> int:
    """``--child``: one profiled run; its JSON on stdout, or exit status 1 when its noisy-eval
    failed (the parent then stops: a failed run is no measurement). It imports nothing of
    ``leaderboard`` but the harness: a baseline commit's packages, first on its path, may predate
    ``leaderboard.cli_checks``."""
    parser = _child_parser()
    result = child(_child_spec(parser, parser.parse_args(argv).child))
    if result["exit_code"] != 0:
        print(f"run_profile.py: error: noisy-eval exited with status {result['exit_code']}", file=sys.stderr)
        return 1
    import agents

    result["agents_file"] = str(Path(agents.__file__).resolve())
    print(json.dumps(result))
    return 0


def check_agents(text: str) -> list[str]:
    """``--agents`` as names of world-model agents, at least one (ValueError naming the flag)."""
    agents = list(dict.fromkeys(name.strip() for name in text.split(",") if name.strip()))
    if not agents:
        raise ValueError(f"--agents names no agent; choose from {', '.join(WORLD_MODEL_AGENTS)}")
    unknown = sorted(set(agents) - set(WORLD_MODEL_AGENTS))
    if unknown:
        raise ValueError(
            f"--agents: {', '.join(unknown)} not among the world-model agents {', '.join(WORLD_MODEL_AGENTS)}"
        )
    return agents


def check_env(env_id: str, allow_imports: bool) -> None:
    """``--env`` as ``noisy-eval`` checks it, before any run (a module:Name ID only when allowed)."""
    from leaderboard.cli_checks import check_env_imports
    from leaderboard.harness.factory import check_env_kwargs
    from leaderboard.harness.protocol import check_env_id

    check_env_imports([env_id], allow_imports)  # before check_env_id, which would import the module
    check_env_id(env_id)
    try:  # each run passes NoisyDMC's fast visuals: an env without them fails every run
        check_env_kwargs(env_id, "train", None, {"render_quality": "fast"})
    except ValueError as error:
        raise ValueError(f"--env {env_id}: the profile renders NoisyDMC's fast visuals (render_quality=fast), "
                         f"which this env lacks ({error})") from None  # fmt: skip


def profile(agents: list[str], base: dict[str, Any], repeats: int, commit: str | None) -> dict[str, Any]:
    """Each agent's runs (interleaved with the baseline commit's, if any), summarised and printed."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as scratch:
        tree = baseline_tree(commit, Path(scratch)) if commit else None
        try:
            for name in agents:
                results[name] = profile_agent(dict(base, agent=name), repeats, tree)
        finally:
            if tree is not None:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                               capture_output=True)  # fmt: skip
    return results


def profile_agent(spec: dict[str, Any], repeats: int, tree: Path | None) -> dict[str, Any]:
    """One agent's entry: its runs' summary (and the baseline's, and the speedup), printed."""
    current, baseline = [], []
    for _ in range(repeats):
        if tree is not None:
            baseline.append(run_child(spec, tree))
        current.append(run_child(spec, None))
    entry = {"current": summarise(current, spec["steps"])}
    line = f"{spec['agent']:15s} {entry['current']['cpu_seconds_per_env_step'] * 1e3:8.1f} CPU ms/env step"
    line += f"  updates {entry['current']['update_share']:.0%}"
    if baseline:
        entry["baseline"] = summarise(baseline, spec["steps"])
        entry["speedup"] = entry["baseline"]["cpu_seconds_per_env_step"] / entry["current"]["cpu_seconds_per_env_step"]
        line += f"  baseline {entry['baseline']['cpu_seconds_per_env_step'] * 1e3:8.1f}"
        line += f"  speedup {entry['speedup']:.2f}x"
    print(line, flush=True)
    shares = entry["current"]["phase_shares"]
    print("    " + ", ".join(f"{phase} {shares[phase]:.0%}" for phase in PHASES), flush=True)
    return entry


if __name__ == "__main__":
    raise SystemExit(main())
