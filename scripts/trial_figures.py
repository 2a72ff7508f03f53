"""The trials of each agent's cpu preset as one picture an agent: the test return at each
evaluation of each trial (``benchmarks/results/dmc_learning_cpu_trial_<name>.json``, the names
``learning_tables.TRIALS``) over the run they each change one thing of, of the same seed
(``learning_tables.TRIALS_BASELINE``), and DreamerV3's published noiseless curve, dashed. The numbers
are those of the docs' trials tables (``learning_tables.trial_curves``).

    python scripts/trial_figures.py              # assets/dmc_learning_trials/CheetahRun_<agent>.png
    python scripts/trial_figures.py --out /tmp/figures --seed 0

A result file that is missing, a link or not a result file stops the script with one line naming
it; the figure replaces only a regular file (never through a link).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # run or loaded alone, as doc_tables.py is
import learning_tables

from leaderboard.cli_checks import DEBUG_HELP, check_output_folder, path_value, read_result_file, run_cli
from leaderboard.run_setup import task_name
from noisy_control.fileio import NotReplaceableError, atomic_save_figure, check_replaceable

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
ENV_ID = "NoisyDMC/CheetahRun-noiseless-v0"
BASELINE = learning_tables.TRIALS_BASELINE


def read_trials(results: Path, agent: str) -> tuple[dict, dict[str, dict]]:
    """The baseline's result file and each of ``agent``'s trials', by trial name."""
    how = "write it with benchmarks/dmc_learning.py --report-only --results NAME"
    baseline = read_result_file(results / f"{BASELINE}.json", how)
    trials = {
        name: read_result_file(results / f"dmc_learning_cpu_trial_{name}.json", how)
        for name in learning_tables.TRIALS[agent]
    }
    return baseline, trials


def draw(baseline: dict, trials: dict[str, dict], agent: str, seed: str, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, curves, published = learning_tables.trial_curves(baseline, trials, ENV_ID, agent, seed)
    labels = {"baseline": baseline, **trials}
    figure, axes = plt.subplots(figsize=(7, 4.2))
    try:
        shown = [(s, p) for s, p in zip(steps, published, strict=True) if p is not None]
        if shown:
            axes.plot(*zip(*shown, strict=True), "k--", marker="x", label="DreamerV3 (published, noiseless)")
        for name, (returns, _) in curves.items():
            width, colour = (2.5, "black") if name == "baseline" else (1.5, None)
            label = learning_tables.trial_label(labels[name], None if name == "baseline" else baseline)
            label = label.replace("$", r"\$")  # text, never matplotlib's mathtext
            axes.plot(steps, returns, marker="o", linewidth=width, color=colour, label=label)
        task = task_name(ENV_ID)  # never a result file's string
        title = f"{agent} on {task} (noiseless), seed {seed}: trials of the cpu preset with debug's sizes"
        axes.set(title=title, xlabel="env steps")
        axes.set_ylabel("test return")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=7, loc="upper left")
        figure.tight_layout()
        atomic_save_figure(figure, path, dpi=100)
    finally:
        plt.close(figure)
    return path


def main(argv: list[str] | None = None) -> int:
    return run_cli("trial_figures.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_out = ROOT / "assets" / "dmc_learning_trials"
    parser.add_argument("--out", type=path_value, default=default_out, help="the PNG's folder")
    parser.add_argument("--seed", default="0", help="which seed's runs (each trial ran seed 0)")
    parser.add_argument("--results", type=path_value, default=RESULTS, help="the folder of result files")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    out = check_output_folder(args.out, "--out")
    figures = {}
    for agent in learning_tables.TRIALS:  # every file read and every path checked before one is drawn
        baseline, trials = read_trials(args.results, agent)
        path = out / f"{task_name(ENV_ID)}_{agent}.png"  # never from a result file's string
        try:
            check_replaceable(path)
        except NotReplaceableError as error:
            raise ValueError(f"--out {out}: {error}") from None
        learning_tables.trial_curves(baseline, trials, ENV_ID, agent, args.seed)  # names a file lacking what is drawn
        figures[agent] = (baseline, trials, path)
    out.mkdir(parents=True, exist_ok=True)
    for agent, (baseline, trials, path) in figures.items():
        print(f"wrote {draw(baseline, trials, agent, args.seed, path)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
