"""benchmarks/tune_paper_objective.py hands the disentanglement benchmark exactly the seeds it means."""

from __future__ import annotations

from pathlib import Path

from support.benchmarks import load_benchmark


def test_a_trial_trains_its_one_seed_and_the_confirmation_seeds_0_to_n() -> None:
    tune, benchmark = load_benchmark("tune_paper_objective"), load_benchmark("disentanglement")
    args = tune.parse_args(["--seed", "5", "--out", "runs"])
    trial = tune.benchmark_argv(args, [args.env], [args.seed], Path("runs"), {"free_nats": "1"}, resume=False)
    confirmation = tune.benchmark_argv(args, [args.env], range(3), Path("runs"), {}, resume=True)
    assert benchmark.parse_args(trial).seeds == [5]
    assert benchmark.parse_args(confirmation).seeds == [0, 1, 2]
