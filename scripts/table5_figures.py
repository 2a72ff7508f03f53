"""The paper's table 5 as a picture per task: a row per agent of a set of runs, columns
observation | reconstruction | state image | noise image | mask, at a few time steps of one
test-split episode (the same episode, by seed, for every agent).

    python scripts/table5_figures.py runs/dmc-10k --out assets/dmc_evidence     # seed 0 of each agent
    python scripts/table5_figures.py runs/dmc-10k --seed 1 --steps 3

Each agent is its finished run's newest checkpoint (``noisy-probe``'s loading: zoo classes only, this
package's env IDs only). An agent with one image (``dreamer``, ``dreamerv3``, ``denoised-mdp``,
``ifactor``) has its state, noise and mask cells blank. Writes ``OUT/table5_<Task>.png`` per task.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from leaderboard.cli_checks import DEBUG_HELP, MAX_SEED, check_output_folder, integer, run_cli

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


def write_figures(runs: Path, out: Path, seed: int = 0, steps: int = 2, episode_seed: int = 12345) -> list[Path]:
    """``out/table5_<Task>.png`` for every task with a finished run of ``seed`` under ``runs``."""
    from agents.zoo import AGENTS
    from leaderboard.records import task_name
    from leaderboard.rundir import RunDir

    if not runs.is_dir():
        raise ValueError(f"{runs}: no such folder of runs; give the --out folder of noisy-eval (or of a benchmark)")
    if not 1 <= steps <= MAX_STEPS:
        raise ValueError(f"--steps takes 1 to {MAX_STEPS} time steps, got {steps}")
    check_output_folder(out, "--out")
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
        candidates.append((run, config))
    if not candidates:
        found = ", ".join(map(str, sorted(s for s in seeds_found if isinstance(s, int)))) or "none"
        why = f"{len(unfinished)} of seed {seed} not finished" if unfinished else f"runs of seeds {found}"
        raise ValueError(f"{runs}: no finished run of seed {seed} to draw ({why}); nothing written (choose --seed)")
    paths = {}
    for _, config in candidates:  # every figure's path checked before anything is drawn or written
        path = out / f"table5_{task_name(str(config.get('env_id')))}.png"
        if path.is_symlink() or (path.exists() and not path.is_file()):
            raise ValueError(f"--out {out}: {path} is a link or not a regular file; not replaced (remove it first)")
        paths[str(config.get("env_id"))] = path
    by_env: dict[str, list[tuple[str, list[np.ndarray]]]] = {}
    for run, _ in candidates:
        try:
            env_id, agent, cells = agent_row(run.root, steps, episode_seed)
        except StepsError:
            raise
        except ValueError as error:  # an agent without a world model (random, SB3): no row
            print(f"skipped {run.root}: {error}", file=sys.stderr)
            continue
        by_env.setdefault(env_id, []).append((agent, cells))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for env_id, rows in by_env.items():
        rows.sort(key=lambda row: order[row[0]])
        path = paths.get(env_id, out / f"table5_{task_name(env_id)}.png")
        ok, encoded = cv2.imencode(".png", cv2.cvtColor(figure(rows), cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError("OpenCV could not encode the figure")
        path.write_bytes(encoded.tobytes())
        print(f"wrote {path} ({len(rows)} agents)", file=sys.stderr)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    return run_cli("table5_figures.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="a folder of noisy-eval run directories")
    parser.add_argument("--out", type=Path, default=Path("assets/dmc_evidence"), help="the folder the PNGs go to")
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
