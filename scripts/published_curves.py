"""DreamerV3's published DMC-from-pixels learning curves (and DrQ-v2's and CURL's) as a small CSV.

    python scripts/published_curves.py --scores /work/.mirror/danijar+dreamerv3/repo   # a git dir
    python scripts/published_curves.py --scores scores/ --commit <hash>                 # a folder

Source: the ``scores/dmc_vision-<method>.json.gz`` files of the dreamerv3 repository
(github.com/danijar/dreamerv3): DMC from pixels, noiseless, one record per (task, method, seed)
with ``xs`` (env steps) and ``ys`` (episode returns). ``--scores`` is a folder holding those files
or a git directory of the repository (read with ``git show HEAD:scores/...``; its commit is
recorded). Writes ``leaderboard/published/dmc_vision.csv`` with the columns
``method,task,env_step,seeds,mean,std,min_seed,max_seed`` and a ``dmc_vision.json`` sidecar naming
the source, its commit and the rule below.

Binning rule, per (method, task) and table step S (10k..100k every 10k, then 150k, 200k, 300k,
500k, 700k, 1M): each seed's value is the mean of its episode returns within 5,000 env steps of S
(``|x - S| <= 5000``; DreamerV3 evaluates 8 episodes every ~8k steps, so this is the one or two
evaluations nearest S); the row holds the mean over seeds, their population std (ddof = 0) and the
lowest and highest seed value. A step is written only when every seed of the task has an episode
in its window ("where the data reaches": DrQ-v2 and CURL log every 20k steps, so their odd 10k
steps and 150k are absent, and DreamerV3's runs stop just short of 1M). The rule reproduces an
independent reference to the printed decimal (CheetahRun at 10k: 10 seeds, 16.3 ± 5.2, 10.6-29.6).

Task names become this package's spelling: ``dmc_ball_in_cup_catch`` -> ``BallInCupCatch``.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "leaderboard" / "published" / "dmc_vision.csv"
METHODS = ("dreamerv3", "drqv2", "curl")
STEPS = (*range(10_000, 100_001, 10_000), 150_000, 200_000, 300_000, 500_000, 700_000, 1_000_000)
HALF_WINDOW = 5_000
COLUMNS = ("method", "task", "env_step", "seeds", "mean", "std", "min_seed", "max_seed")


def task_name(task: str) -> str:
    """``dmc_ball_in_cup_catch`` -> ``BallInCupCatch`` (the task part of our env IDs)."""
    return "".join(part.capitalize() for part in task.removeprefix("dmc_").split("_"))


def _is_git_dir(path: Path) -> bool:
    return (path / "HEAD").is_file() and (path / "objects").is_dir()


def read_scores(source: Path, methods: Iterable[str]) -> tuple[list[dict], str | None]:
    """Every record of ``dmc_vision-<method>.json.gz`` for ``methods``, and the git commit when
    ``source`` is a git directory (None for a plain folder)."""
    records: list[dict] = []
    if _is_git_dir(source):
        commit = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        for method in methods:
            blob = subprocess.run(
                ["git", "-C", str(source), "show", f"{commit}:scores/dmc_vision-{method}.json.gz"],
                capture_output=True,
                check=True,
            ).stdout
            records += json.loads(gzip.decompress(blob))
        return records, commit
    folder = source / "scores" if (source / "scores").is_dir() else source
    for method in methods:
        with gzip.open(folder / f"dmc_vision-{method}.json.gz", "rt", encoding="utf-8") as handle:
            records += json.load(handle)
    return records, None


def seed_value(xs: np.ndarray, ys: np.ndarray, step: int) -> float | None:
    """Mean return of one seed's episodes within HALF_WINDOW env steps of ``step`` (None: none)."""
    inside = np.abs(xs - step) <= HALF_WINDOW
    return float(ys[inside].mean()) if inside.any() else None


def bin_records(records: list[dict], steps: Iterable[int] = STEPS) -> list[dict]:
    """The CSV's rows: one per (method, task, step) that every seed of the task reaches."""
    seeds: dict[tuple[str, str], dict[int, tuple[list[float], list[float]]]] = {}
    for record in records:
        key = (str(record["method"]), task_name(str(record["task"])))
        xs, ys = seeds.setdefault(key, {}).setdefault(int(record["seed"]), ([], []))
        xs += map(float, record["xs"])  # a seed split over records is one seed
        ys += map(float, record["ys"])
    rows = []
    for (method, task), by_seed in sorted(seeds.items()):
        runs = [(np.asarray(xs), np.asarray(ys)) for xs, ys in by_seed.values()]
        for step in steps:
            values = [seed_value(xs, ys, step) for xs, ys in runs]
            if any(v is None for v in values):
                continue
            v = np.asarray(values)
            row = {"method": method, "task": task, "env_step": step, "seeds": len(v)}
            stats = {"mean": v.mean(), "std": v.std(ddof=0), "min_seed": v.min(), "max_seed": v.max()}
            rows.append(row | {k: f"{x:.2f}" for k, x in stats.items()})
    return rows


def write(rows: list[dict], out: Path, commit: str | None, methods: Iterable[str]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    sidecar = {
        "source": "the dreamerv3 repository's scores/ data (github.com/danijar/dreamerv3, scores/dmc_vision-*.json.gz)",
        "commit": commit or "unknown",
        "setting": "DMC from pixels, noiseless",
        "methods": list(methods),
        "rule": f"per seed: mean episode return within {HALF_WINDOW} env steps of the step; across seeds: "
        "mean, population std (ddof=0), min, max; a step only where every seed of the task has an episode",
        "generated_by": "scripts/published_curves.py",
    }
    out.with_suffix(".json").write_text(json.dumps(sidecar, indent=1) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    return run_cli("published_curves.py", _main, argv)


def _main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scores", required=True, type=path_value, help="folder of dmc_vision-*.json.gz, or a git dir")
    p.add_argument("--out", type=path_value, default=OUT, help=f"the CSV to write (default {OUT.relative_to(ROOT)})")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods to read")
    p.add_argument("--commit", help="the source's commit, for a plain folder (a git dir records its own)")
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = p.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    records, commit = read_scores(args.scores, methods)
    rows = bin_records(records)
    write(rows, args.out, args.commit or commit, methods)
    print(f"wrote {len(rows)} rows to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
