"""``noisy-probe PATH``: the disentanglement probe of a saved run, written where the harness writes it.

PATH is a run directory of ``noisy-eval`` (the newest checkpoint is probed on the run's test split
and ``probe.json`` plus ``reconstruction.png`` are written into it, exactly as at the end of a run),
or a directory an agent's ``save`` wrote (the numbers are printed; nothing is written unless
``--grid`` is given).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from leaderboard.cli_checks import MAX_SEED, check_no_dangling_parent, integer
from leaderboard.harness.factory import make_env
from leaderboard.harness.protocol import Protocol
from leaderboard.outputs import check_outside_runs
from leaderboard.rundir import RunDir
from leaderboard.runlock import RunLock
from noisy_control.clierrors import DEBUG_HELP, home_text, path_value, run_cli
from noisy_control.fileio import check_replaceable
from noisy_control.registry import lookup

MAX_PROBE_EPISODES = 1_000  # the probe keeps every frame: about 12 MB an episode of 1000 steps at 64x64


def load_run_agent(run: RunDir) -> tuple[Any, Any, Protocol, dict[str, Any]]:
    """A harness run's newest checkpoint as (agent, its test env, protocol, checkpoint pointer);
    the class comes from the zoo's table and the env must be one of this package's IDs."""
    from agents import probe
    from agents.zoo import agent_class

    config = run.read_config() or {}
    if "protocol" not in config:
        raise ValueError(f"{run.config_path} is not a noisy-eval run's config")
    name = config.get("agent")
    cls = agent_class(name) if isinstance(name, str) else None  # the zoo's table, never a module path
    if not probe.supports_class(cls):
        raise ValueError(f"{run.config_path}: agent {name!r} has no world model to probe")
    env_id = config.get("env_id")
    if not isinstance(env_id, str):
        raise ValueError(f"{run.config_path}: env_id {str(env_id)[:60]!r} is not an env ID")
    try:
        lookup(env_id)  # only this package's IDs: a "module:Name" ID would import that module
    except ValueError as error:
        raise ValueError(f"{run.config_path}: {error}") from None
    pointer = run.read_checkpoint()
    if pointer is None:
        raise ValueError(f"{run.root} has no complete checkpoint to probe yet")
    if not isinstance(config["protocol"], dict):
        raise ValueError(f"{run.config_path}: protocol is a {type(config['protocol']).__name__}, not an object")
    try:
        protocol = Protocol.from_dict(config["protocol"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{run.config_path}: protocol unreadable ({error})") from None
    env_kwargs = config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{run.config_path}: env_kwargs is a {type(env_kwargs).__name__}, not an object")
    env = make_env(env_id, protocol.test_split, protocol.episode_steps, dict(env_kwargs))
    try:
        return cls.load(run.agent_path(pointer), env=env), env, protocol, pointer
    except Exception:
        env.close()
        raise


def probe_run_dir(run: RunDir, episodes: int, seed: int | None = None, grid: Path | None = None) -> dict[str, Any]:
    """Probe a harness run's newest checkpoint (first episode's seed: ``agents.probe.PROBE_SEED``
    unless given); writes probe.json (and the grid, into the run's own unless given) into the run."""
    from agents import probe

    with RunLock(run.lock_path):  # a live noisy-eval's run is its own: its final probe would be lost
        agent, env, protocol, pointer = load_run_agent(run)
        try:
            numbers = probe.probe_with_cost(
                agent, env, episodes, probe.PROBE_SEED if seed is None else seed, grid or run.grid_path
            )
        finally:
            env.close()
        row = {"env_step": int(pointer["env_step"]), "split": protocol.test_split, "supported": True, **numbers}
        run.write_probe(row)
    return row


def add_reconstruction_numbers(run: RunDir) -> dict[str, Any]:
    """Add to a probed run's probe.json the reconstruction numbers it lacks (numbers added to the
    probe after the run finished), computed on the same seeded episodes as at the end of a run;
    every number already there stands, and the probe is not refitted."""
    with RunLock(run.lock_path):  # as probe_run_dir: never into a run a live noisy-eval writes
        return _add_reconstruction_numbers(run)


def _add_reconstruction_numbers(run: RunDir) -> dict[str, Any]:
    from agents import probe

    row = run.read_probe()
    if row is None:
        raise ValueError(f"{run.root} has no probe.json to add to; probe it first")
    pointer = run.read_checkpoint()
    if pointer is None or row.get("env_step") != int(pointer["env_step"]):
        step = None if pointer is None else pointer["env_step"]
        raise ValueError(
            f"{run.root}: probe.json is of step {row.get('env_step')}, the newest checkpoint of {step}; "
            "probe it again (noisy-probe RUN_DIR)"
        )
    agent, env, _, _ = load_run_agent(run)
    try:
        numbers = probe.reconstruction_numbers(agent, env)
    finally:
        env.close()
    row = {**row, **{key: value for key, value in numbers.items() if key not in row}}
    run.write_probe(row)
    return row


def probe_saved_agent(path: Path, episodes: int, seed: int, grid: Path | None) -> dict[str, Any]:
    """Probe what ``Agent.save(path)`` wrote, on the env it was built for (rebuilt from its ID)."""
    from agents import probe

    agent = probe.load_saved_agent(path)
    try:
        numbers = probe.probe_agent(agent, agent.env, episodes=episodes, seed=seed)
        numbers.update(probe.reconstruction_numbers(agent, agent.env))
        if grid is not None:
            probe.reconstruction_grid(agent, agent.env, grid, seed=seed)
    finally:
        agent.env.close()
    return numbers


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("noisy-probe", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="noisy-probe", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "path",
        metavar="PATH",
        type=home_text,
        help="a noisy-eval run directory, or a directory an agent's save() wrote",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument(
        "--episodes",
        type=integer(
            "--episodes", 2, MAX_PROBE_EPISODES, "the probe fits on some and scores on others; it keeps every frame"
        ),
        default=20,
        help="episodes to collect (70%% fit, 30%% test; 2 at least)",
    )
    parser.add_argument(
        "--seed", type=integer("--seed", 0, MAX_SEED), default=12345, help="reset seed of the first probe episode"
    )
    parser.add_argument("--grid", type=path_value, default=None, help="write the reconstruction grid PNG here")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    path = Path(args.path)
    # Said first and plainly: both would otherwise read as a folder that "holds no agent_config.json".
    way_out = "pass a noisy-eval run directory or a folder an agent's save() wrote"
    if not path.exists():
        raise ValueError(f"PATH {path} does not exist; {way_out}")
    if not path.is_dir():
        raise ValueError(f"PATH {path} is a file, not a run folder; {way_out}")
    run = RunDir(path)
    # What the probe writes is checked before minutes of probing: a link found only at the end
    # left a new grid beside the old probe.json.
    if args.grid is not None:
        check_no_dangling_parent(str(args.grid), "--grid")
        check_replaceable(args.grid)
        own = run.grid_path.resolve() if run.config_path.exists() else None
        if own is None or args.grid.resolve() != own:  # a run's own grid is what it already writes
            check_outside_runs(str(args.grid), "--grid")
    if run.config_path.exists():
        problem = run.entry_problem()
        if problem:
            raise ValueError(f"{problem}; the probe writes there: remove it, or probe a copy of the run")
        result = probe_run_dir(run, args.episodes, args.seed, args.grid)
    else:
        result = probe_saved_agent(path, args.episodes, args.seed, args.grid)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            if key.startswith("dims_"):
                continue  # per-dim R2: in --json and probe.json
            print(f"{key:>24s}: {value:.3f}" if isinstance(value, float) else f"{key:>24s}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
