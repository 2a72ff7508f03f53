"""The paper's objective alone, tuned within its own knobs: which setting separates best?

``ours`` trains on the paper's loss (Eq. 4-5: reconstruction + alpha KL_s + beta KL_z - log p(r|s))
with no term borrowed from TIA. This script trains one run per trial setting of the paper's knobs
only (alpha = ``kl_state_weight``, beta = ``kl_noise_weight``, the free nats of each part, the
decoders' depths) through ``benchmarks/disentanglement.py`` (the same budget, env and probe as the
evidence set), then ranks the trials by the issue's targets on the non-linear probe:

    state from s >= 0.6, state from z <= 0.2, noise from z >= 0.6, noise from s <= 0.2, mask IoU >= 0.7

first by how many targets a trial meets, then by its margin (state from s - state from z + noise
from z - noise from s + IoU, each R2 floored at 0). The baseline row is ``ours`` itself (the paper's alpha 1 and beta
0.25), read from the evidence set's run of the same seed when ``--baseline-runs`` names it.
Beside them, one row per term ``ours-separated`` borrows from TIA (its noise-only reconstruction
and its adversarial reward on z), each added alone to the paper's knobs of ``ours-separated``:
what each term adds (they are not candidates for the best setting).

    python benchmarks/tune_paper_objective.py --out runs/tune --resume \\
        --baseline-runs runs/dmc-10k --results paper_objective_tuning

One trial is about as costly as one ``ours`` run of the evidence set. ``--confirm`` then trains the
best paper-knob trial on seeds 0-2 of the evidence set's tasks (``--confirm-envs``), so that its
result stands on more than the one seed it was picked on; the finished ones of those runs are
reported with or without it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import disentanglement  # the benchmark beside this file
from results import add_results_flag

from agents.probe import lacks_reconstruction_numbers, probe_episode_count, probed_on
from leaderboard.probe_cli import add_reconstruction_numbers, probe_run_dir
from leaderboard.rundir import RunDir
from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli

# name -> the paper's knobs it sets on top of ``ours``'s debug preset (alpha weight 1, beta 0.25,
# no free nats). Only knobs of the paper's objective: no TIA term is ever switched on here.
PAPER_TRIALS: dict[str, dict[str, str]] = {
    "free-nats-1": {"free_nats": "1"},
    "free-nats-3": {"free_nats": "3"},
    "equal-prices": {"kl_noise_weight": "1", "free_nats": "1", "free_nats_noise": "1"},
    "dear-noise": {"kl_noise_weight": "4", "free_nats": "1"},
    # The prices reversed: s cheap, z dear (does the price, not the posterior's inputs, decide?).
    "cheap-state": {"kl_state_weight": "0.25", "kl_noise_weight": "1", "free_nats": "1"},
    # The paper's correlation-coefficient objective between s and z (its abstract), at the weight
    # tried on the synthetic env: the term is a mean squared correlation, at most 1, beside a
    # reconstruction of tens of nats.
    "independence": {"free_nats": "1", "independence_weight": "100"},
    # The decoders' asymmetry made stronger: the paper's depths (8 and 4) and a noise decoder of a
    # quarter of the state decoder's channels instead of half (the paper gives no widths), so
    # that drawing the agent costs z more than it costs s.
    "weaker-noise-decoder": {"free_nats": "1", "noise_decoder_width": "0.25"},
}
# What each term borrowed from TIA adds: ``equal-prices`` (the paper's knobs of ``ours-separated``)
# with one term at ``ours-separated``'s weight; both terms together are ``ours-separated`` itself.
BORROWED_TRIALS: dict[str, dict[str, str]] = {
    "equal-prices+noise-only-reconstruction": {**PAPER_TRIALS["equal-prices"], "noise_reconstruction_weight": "1"},
    "equal-prices+adversarial-reward": {**PAPER_TRIALS["equal-prices"], "adversarial_reward_weight": "10"},
}
TRIALS = {**PAPER_TRIALS, **BORROWED_TRIALS}
TARGETS = {  # column -> (threshold, at least?)
    "mlp_r2_state_from_s": (0.6, True),
    "mlp_r2_state_from_z": (0.2, False),
    "mlp_r2_noise_from_z": (0.6, True),
    "mlp_r2_noise_from_s": (0.2, False),
    "recon_mask_iou": (0.7, True),
}


def score(probe: dict) -> tuple[int, float]:
    """(targets met, margin) of one probe.json; the higher the better."""
    met = sum(
        int(probe[key] >= bound if at_least else probe[key] <= bound)
        for key, (bound, at_least) in TARGETS.items()
        if key in probe
    )
    # Each R2 floored at 0: a negative R2 says the latent holds none of it, not less than none.
    r2 = {key: max(0.0, probe[key]) for key in TARGETS if key.startswith("mlp_r2_")}
    margin = (
        r2["mlp_r2_state_from_s"] - r2["mlp_r2_state_from_z"]
        + r2["mlp_r2_noise_from_z"] - r2["mlp_r2_noise_from_s"]
        + probe.get("recon_mask_iou", 0.0)
    )  # fmt: skip
    return met, float(margin)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="NoisyDMC/CheetahRun-diverse-v0")
    p.add_argument("--seed", type=int, default=0, help="the one seed every trial trains")
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--eval-every", type=int, default=5_000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--probe-episodes", type=int, default=30, help="every row's probe is on this many (refitted)")
    p.add_argument("--trials", default=",".join(TRIALS), help="comma-separated trial names")
    p.add_argument("--out", type=path_value, required=True, help="one folder per trial goes here")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--baseline-runs", type=path_value, help="the evidence set's --out, for the `ours` row")
    add_results_flag(p)
    p.add_argument(
        "--confirm",
        action="store_true",
        help="then train the best paper-knob trial on seeds 0 to --confirm-seeds - 1 of --confirm-envs (in the "
        "best trial's folder; its tuning run is reused); without it, those of its runs that are finished are "
        "reported all the same",
    )
    p.add_argument("--confirm-envs", default="NoisyDMC/CheetahRun-diverse-v0,NoisyDMC/CartpoleSwingup-diverse-v0")
    p.add_argument("--confirm-seeds", type=int, default=3)
    p.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = p.parse_args(argv)
    # Refused here, before any trial: its runs go through disentanglement.py, which refuses them one by one.
    confirm = [e.strip() for e in args.confirm_envs.split(",") if e.strip()]
    for env_id in (args.env, *confirm):
        if ":" in env_id:
            raise ValueError(f"env ID {env_id!r}: the module:Name form imports (runs) the module; this benchmark "
                             "takes registered IDs only (noisy-control list)")  # fmt: skip
    return args


def finished_row(root: Path, env_id: str, seed: int, overrides: dict[str, str], episodes: int) -> dict | None:
    """The row of ``ours``'s finished run of ``seed`` under ``root``: its knobs, final return and
    probe (per-dimension R2s left out), the probe fitted again first where it was fitted on another
    number of episodes than ``episodes`` (trials compare on one probe); None while the run has no
    final evaluation and probe."""
    run = RunDir.for_run(root, env_id, "ours", seed)
    evals, probe = run.read_evals()[0], run.read_probe()
    if not evals or not probe:
        return None
    if probe.get("supported") and not probed_on(probe, episodes):
        probe = probe_run_dir(run, probe_episode_count(episodes))
    if lacks_reconstruction_numbers(probe):
        probe = add_reconstruction_numbers(run)  # numbers added to the probe since the run finished
    probe = {k: v for k, v in probe.items() if not k.startswith("dims_")}
    return {"overrides": overrides, "final_return": float(evals[-1]["mean"]), "probe": probe}


def benchmark_argv(
    args: argparse.Namespace,
    envs: list[str],
    seeds: Sequence[int],
    out: Path,
    overrides: dict[str, str],
    resume: bool,
) -> list[str]:
    """The disentanglement benchmark's arguments for ``ours`` at ``overrides`` on ``seeds`` of
    ``envs``, at this script's budget, without random-policy runs."""
    listed = ",".join(map(str, seeds)) + ","  # the trailing comma: one seed is a list, not a count
    return [
        "--env", ",".join(envs), "--agents", "ours", "--seeds", listed, "--steps", str(args.steps),
        "--eval-every", str(args.eval_every), "--eval-episodes", str(args.eval_episodes),
        "--probe-episodes", str(args.probe_episodes), "--workers", "1", "--without-random", "--out", str(out),
        *(["--resume"] if resume else []),
        *[item for key, value in overrides.items() for item in ("--set", f"{key}={value}")],
    ]  # fmt: skip


def run_trial(args: argparse.Namespace, name: str, overrides: dict[str, str]) -> dict:
    """One trial through the disentanglement benchmark (which prints its own table); its row."""
    argv = benchmark_argv(args, [args.env], [args.seed], args.out / name, overrides, args.resume)
    code = disentanglement.main(argv)
    row = finished_row(args.out / name, args.env, args.seed, overrides, args.probe_episodes)
    if code or row is None:
        raise SystemExit(f"trial {name} did not finish (see {args.out / name})")
    return row


def confirm_best(args: argparse.Namespace, name: str) -> dict[str, dict[str, dict]]:
    """The best trial's knobs on every seed of every ``--confirm-envs`` env, trained first with
    ``--confirm``: env -> seed -> row of the finished runs ({} when the best is ``ours`` itself,
    whose seeds are the evidence set's)."""
    if name not in TRIALS:
        print(f"the best is {name}: its other seeds and tasks are the evidence set's runs", file=sys.stderr)
        return {}
    envs = [e.strip() for e in args.confirm_envs.split(",") if e.strip()]
    argv = benchmark_argv(args, envs, range(args.confirm_seeds), args.out / name, TRIALS[name], resume=True)
    if args.confirm and disentanglement.main(argv):
        raise SystemExit(f"the confirmation of {name} did not finish (see {args.out / name})")
    rows: dict[str, dict[str, dict]] = {}
    for env_id in envs:
        for seed in range(args.confirm_seeds):
            row = finished_row(args.out / name, env_id, seed, TRIALS[name], args.probe_episodes)
            if row is not None:
                rows.setdefault(env_id, {})[str(seed)] = row
    return rows


def main(argv: list[str] | None = None) -> int:
    return run_cli("tune_paper_objective.py", _main, argv)


def _main(argv: list[str]) -> int:
    args = parse_args(argv)
    names = [n.strip() for n in args.trials.split(",") if n.strip()]
    unknown = sorted(set(names) - set(TRIALS))
    if unknown:
        raise SystemExit(f"unknown trial(s) {', '.join(unknown)}; choose from {', '.join(TRIALS)}")
    rows = {}
    baseline = (
        finished_row(args.baseline_runs, args.env, args.seed, {}, args.probe_episodes) if args.baseline_runs else None
    )
    if baseline is not None:
        run_dir = RunDir.for_run(args.baseline_runs, args.env, "ours", args.seed).root
        rows["ours (paper: alpha 1, beta 0.25)"] = {**baseline, "run_dir": str(run_dir)}
    for name in names:
        rows[name] = run_trial(args, name, TRIALS[name])
    for row in rows.values():
        row["targets_met"], row["margin"] = score(row["probe"])
    # The best of the paper's objective alone: the borrowed terms are rows beside it, not candidates.
    paper_rows = [name for name in rows if name not in BORROWED_TRIALS]
    best = max(paper_rows, key=lambda name: (rows[name]["targets_met"], rows[name]["margin"]))
    print(f"{'trial':42} {'met':>3} {'margin':>7} {'return':>7}  state s/z  noise z/s  IoU")
    for name, row in rows.items():
        p = row["probe"]
        print(
            f"{name:42} {row['targets_met']:>3} {row['margin']:>7.3f} {row['final_return']:>7.1f}  "
            f"{p['mlp_r2_state_from_s']:.2f}/{p['mlp_r2_state_from_z']:.2f}  "
            f"{p['mlp_r2_noise_from_z']:.2f}/{p['mlp_r2_noise_from_s']:.2f}  "
            f"{p.get('recon_mask_iou', float('nan')):.2f}"
        )
    print(f"best: {best}")
    confirmation = confirm_best(args, best)
    if args.results:
        from results import write_result

        settings = {key: getattr(args, key) for key in ("env", "seed", "steps", "eval_every", "eval_episodes",
                                                          "probe_episodes")}  # fmt: skip
        payload = {"settings": settings, "targets": TARGETS, "trials": rows, "borrowed": list(BORROWED_TRIALS),
                   "best": best, "confirmation": confirmation}  # fmt: skip
        print(f"wrote {write_result(args.results, payload)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
