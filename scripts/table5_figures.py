"""The paper's table 5 as a picture per task: a row per agent of a set of runs, columns
observation | reconstruction | state image | noise image | mask, at a few time steps of one
test-split episode (the same episode, by seed, for every agent).

    python scripts/table5_figures.py runs/dmc-10k --out assets/dmc_evidence     # seed 0 of each agent
    python scripts/table5_figures.py runs/dmc-10k --seed 1 --steps 3

Each agent is its finished run's newest checkpoint (``noisy-probe``'s loading: zoo classes only, this
package's env IDs only). An agent with one image (``dreamer``, ``dreamerv3``, ``denoised-mdp``,
``ifactor``) has its state, noise and mask cells blank. Writes ``OUT/table5_<Task>.png`` per task
of the paper's variant (``diverse``) and ``OUT/table5_<Task>-<variant>.png`` per other variant
(``table5_Dot-noiseless.png``); where runs of one task and variant differ in their env keywords,
each figure's name adds its own (``table5_Dot_num_distractors=0.png``). Two runs of one agent in one
figure are refused (both rows would read the agent's name).
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from leaderboard.cli_checks import DEBUG_HELP, MAX_SEED, check_output_folder, integer, path_value, run_cli
from noisy_control.fileio import NotReplaceableError, atomic_write, check_replaceable

COLUMNS = ("observation", "reconstruction", "state", "noise", "mask")
LABEL_WIDTH, SCALE, BLANK = 110, 2, 40  # pixels; cells are scaled 2x; grey level of a blank cell
# A time step adds 2 x (side + 2) pixels to each of the five columns: at 64 px, 50 steps make a
# figure 33,000 px wide (100 MB of RGB for eight agents, before encoding); the paper shows two.
MAX_STEPS = 50


def agent_row(run_dir: Path, steps: int, episode_seed: int) -> tuple[str, str, list[np.ndarray]]:
    """(env id, agent name, cells): each column's image at ``steps`` evenly spaced time steps."""
    import torch

    from agents import probe
    from leaderboard.probe_cli import load_run_agent
    from leaderboard.rundir import RunDir

    run = RunDir(run_dir)
    config = run.read_config() or {}
    agent, env, _, _ = load_run_agent(run)
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(episode_seed)
            data = probe.collect_episodes(agent, env, 1, episode_seed)
            images = probe.decoded_images(agent, data)
    finally:
        env.close()
    frames = data["obs"].shape[1]
    if steps > frames - 2:  # the first and last frames are not shown: each column shows distinct inner frames
        raise StepsError(
            f"--steps {steps}: the episode of {run_dir} has {frames} frames, so at most {max(frames - 2, 0)} "
            "time steps between its first and last; choose fewer"
        )
    times = np.linspace(0, frames - 1, steps + 2).astype(int)[1:-1]
    size = data["obs"].shape[2:4]
    cells = []
    for column in COLUMNS:
        frames = images.get(column)
        strip = [frames[t] if frames is not None else np.full((*size, 3), BLANK, np.uint8) for t in times]
        cells.append(np.concatenate([np.pad(f, ((1, 1), (1, 1), (0, 0))) for f in strip], 1))
    return str(config["env_id"]), str(config["agent"]), cells


class StepsError(ValueError):
    """More time steps asked for than an episode has frames (the whole figure is refused)."""


def _label(text: str, height: int, width: int) -> np.ndarray:
    image = np.zeros((height, width, 3), np.uint8)
    cv2.putText(image, text, (3, height // 2 + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
    return image


def figure(rows: list[tuple[str, list[np.ndarray]]]) -> np.ndarray:
    """The grid: a header row of column names, then a labelled row per agent."""
    scaled = [(name, [cv2.resize(c, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST) for c in cells])
              for name, cells in rows]  # fmt: skip
    widths = [cell.shape[1] for cell in scaled[0][1]]
    header = np.concatenate(
        [_label("", 20, LABEL_WIDTH), *(_label(c, 20, w) for c, w in zip(COLUMNS, widths, strict=True))], 1
    )
    body = [np.concatenate([_label(name, cells[0].shape[0], LABEL_WIDTH), *cells], 1) for name, cells in scaled]
    return np.concatenate([header, *body], 0)


PAPER_VARIANT = "diverse"
"""The variant of the paper's table 5 (diverse videos): its figures keep the plain
``table5_<Task>.png`` that docs/agents.md links; every other variant's name carries it."""


def figure_name(env_id: str, setup: str = "") -> str:
    """``table5_<Task>[-<variant>][_<setup>].png``: the task and, unless it is the paper's
    ``diverse``, the variant (``Dot-diverse`` -> ``table5_Dot.png``, ``Dot-noiseless`` ->
    ``table5_Dot-noiseless.png``), then ``setup`` (env keywords, ``key=value, ...``) as a file
    name's characters. An ID outside this package's registry is named by its slug."""
    from leaderboard.run_setup import env_variant, task_name
    from leaderboard.rundir import env_slug

    variant = env_variant(env_id)
    name = f"{task_name(env_id)}-{variant}" if variant else env_slug(env_id)
    if variant == PAPER_VARIANT:
        name = task_name(env_id)
    if setup:
        slug = re.sub(r"[^A-Za-z0-9._=-]+", "-", setup).strip("-.")
        if len(slug) > 80:  # a long list of keywords: its start and a digest of all of it
            slug = f"{slug[:60]}-{hashlib.sha1(setup.encode()).hexdigest()[:10]}"
        name += f"_{slug}"
    return f"table5_{name}.png"


def _setup(config: dict[str, Any]) -> str:
    """The run's env keywords that differ from its ID's (``leaderboard.run_setup.setup_label``)."""
    from leaderboard.harness.protocol import Protocol
    from leaderboard.run_setup import setup_label

    protocol = Protocol.from_dict(config["protocol"])
    return setup_label(str(config.get("env_id")), config.get("env_kwargs") or {}, protocol)


def figure_paths(out: Path, keys: list[tuple[str, str]]) -> dict[tuple[str, str], Path]:
    """(env ID, setup) -> its figure's path in ``out``. The setup is in the name only where runs of
    one task and variant differ in it (so the paper's set, one setup per task, keeps
    ``table5_<Task>.png``); ValueError where two figures would still share a file."""
    by_env: dict[str, set[str]] = {}
    for env_id, setup in keys:
        by_env.setdefault(env_id, set()).add(setup)
    paths = {(env_id, setup): out / figure_name(env_id, setup if len(by_env[env_id]) > 1 else "")
             for env_id, setup in keys}  # fmt: skip
    seen: dict[Path, tuple[str, str]] = {}
    for key, path in paths.items():
        if path in seen:
            raise ValueError(
                f"--out {out}: {_shown(seen[path])} and {_shown(key)} would both be drawn to {path.name}; "
                "draw them from separate folders of runs"
            )
        seen[path] = key
    return paths


def _shown(key: tuple[str, str]) -> str:
    env_id, setup = key
    return env_id + (f" [{setup}]" if setup else "")


def write_figures(
    runs: Path, out: Path, seed: int = 0, steps: int = 2, episode_seed: int = 12345, flag: str = "--out"
) -> list[Path]:
    """``out/table5_<Task>[-<variant>][_<setup>].png`` (``figure_paths``) for every task, variant
    and setup with a finished run of ``seed`` under ``runs``, a row per agent. Two runs of one
    agent in one figure (copies, other budgets or agent settings) are refused: both rows would read
    the agent's name. ``flag``: the option that gave ``out``, as errors name it."""
    from agents.zoo import AGENTS
    from leaderboard.outputs import check_outside_runs
    from leaderboard.rundir import RunDir

    if not runs.is_dir():
        raise ValueError(f"{runs}: no such folder of runs; give the --out folder of noisy-eval (or of a benchmark)")
    if not 1 <= steps <= MAX_STEPS:
        raise ValueError(f"--steps takes 1 to {MAX_STEPS} time steps, got {steps}")
    check_output_folder(out, flag)
    check_outside_runs(str(out), flag)  # a figure in a run folder it reads would be that run's
    order = {name: i for i, name in enumerate(AGENTS)}
    candidates, seeds_found, unfinished = [], set(), []
    for run in RunDir.find(runs):
        try:
            config = run.read_config() or {}
            state = (run.read_status() or {}).get("state")
        except ValueError as error:  # an unreadable run is named and passed over, never fatal
            print(f"skipped {run.root}: {error}", file=sys.stderr)
            continue
        if config.get("agent") not in order:
            continue
        seeds_found.add(config.get("seed"))
        if config.get("seed") != seed:
            continue
        if state != "done":  # a live run's checkpoint is no result
            unfinished.append(run.root)
            print(f"skipped {run.root}: not finished (state {state!r}); draw it once it is done", file=sys.stderr)
            continue
        try:
            setup = _setup(config)
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            print(f"skipped {run.config_path}: env keywords or protocol unreadable ({error})", file=sys.stderr)
            continue
        candidates.append((run, (str(config.get("env_id")), setup), str(config["agent"])))
    if not candidates:
        found = ", ".join(map(str, sorted(s for s in seeds_found if isinstance(s, int)))) or "none"
        why = f"{len(unfinished)} of seed {seed} not finished" if unfinished else f"runs of seeds {found}"
        raise ValueError(f"{runs}: no finished run of seed {seed} to draw ({why}); nothing written (choose --seed)")
    # Every figure's rows and path checked before anything is drawn or written.
    first: dict[tuple[tuple[str, str], str], Path] = {}
    for run, key, agent in candidates:
        if (key, agent) in first:
            raise ValueError(
                f"{runs}: {first[key, agent]} and {run.root} are both {agent} seed {seed} on {_shown(key)}; a "
                "figure has one row per agent: give a folder that holds one of them"
            )
        first[key, agent] = run.root
    paths = figure_paths(out, list(dict.fromkeys(key for _, key, _ in candidates)))
    for path in paths.values():
        try:
            check_replaceable(path)
        except NotReplaceableError as error:
            raise NotReplaceableError(f"{flag} {out}: {error}") from None
    by_figure: dict[tuple[str, str], list[tuple[str, list[np.ndarray]]]] = {}
    for run, key, _ in candidates:
        try:
            _, agent, cells = agent_row(run.root, steps, episode_seed)
        except StepsError:
            raise
        except ValueError as error:  # an agent without a world model (random, SB3): no row
            print(f"skipped {run.root}: {error}", file=sys.stderr)
            continue
        by_figure.setdefault(key, []).append((agent, cells))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for key, rows in by_figure.items():
        rows.sort(key=lambda row: order[row[0]])
        path = paths[key]
        ok, encoded = cv2.imencode(".png", cv2.cvtColor(figure(rows), cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError("OpenCV could not encode the figure")
        try:
            atomic_write(path, encoded.tofile)  # never through a link
        except NotReplaceableError as error:  # put there since the check
            raise NotReplaceableError(f"{flag} {out}: {error}") from None
        print(f"wrote {path} ({_shown(key)}, {len(rows)} agents)", file=sys.stderr)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    return run_cli("table5_figures.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=path_value, help="a folder of noisy-eval run directories")
    parser.add_argument("--out", type=path_value, default=Path("assets/dmc_evidence"), help="the folder the PNGs go to")
    parser.add_argument("--seed", type=integer("--seed", 0, MAX_SEED), default=0, help="which seed's run of each agent")
    parser.add_argument(
        "--steps",
        type=integer("--steps", 1, MAX_STEPS, "each adds a frame to every column; the episode bounds it too"),
        default=2,
        help="time steps shown per column",
    )
    parser.add_argument("--episode-seed", type=integer("--episode-seed", 0, MAX_SEED), default=12345)
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    if not write_figures(args.runs, args.out, args.seed, args.steps, args.episode_seed):
        raise ValueError(f"{args.runs}: no run of seed {args.seed} has a world model to draw; nothing written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
