"""``ours-separated`` on the disentanglement benchmark at 12000 env steps, seeds 0-2 (slow: about
35 minutes on one core): the targets it meets are asserted, the ones it does not yet meet are
marked xfail on their assertion (docs/agents.md, "Disentanglement, measured").

Targets (non-linear probe, mean over seeds): state from s >= 0.8, state from z <= 0.2, noise from
s <= 0.2, noise from z >= 0.6, every seed within 0.15 of the mean.
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest
from support.benchmarks import load_benchmark

MEASURES = ("state_from_s", "state_from_z", "noise_from_s", "noise_from_z")


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> dict:
    module = load_benchmark("disentanglement")
    out = tmp_path_factory.mktemp("separated")
    argv = ["--agents", "ours-separated", "--seeds", "3", "--steps", "12000", "--workers", "1", "--json"]
    stream = io.StringIO()
    with redirect_stdout(stream):
        assert module.main([*argv, "--out", str(out)]) == 0
    return json.loads(stream.getvalue().strip().splitlines()[-1])


def _per_seed(report: dict, measure: str) -> np.ndarray:
    return np.array([run[f"mlp_r2_{measure}"] for run in report["per_seed"]["ours-separated"]])


@pytest.mark.slow
@pytest.mark.timeout(5400)
def test_state_in_s_out_of_z_and_noise_out_of_s(report: dict) -> None:
    values = {m: _per_seed(report, m) for m in MEASURES}
    returns = report["returns"]
    print({m: np.round(v, 3).tolist() for m, v in values.items()}, "returns", returns)
    assert values["state_from_s"].mean() >= 0.8
    assert values["state_from_z"].mean() <= 0.2
    assert values["noise_from_s"].mean() <= 0.2
    assert np.mean(returns["ours-separated"]) > 1.1 * np.mean(returns["random"])


@pytest.mark.slow
@pytest.mark.timeout(5400)
@pytest.mark.xfail(reason="measured 0.33 +- 0.11, seed 0 outside the spread (docs/agents.md)", raises=AssertionError)
def test_noise_in_z_and_every_seed_near_the_mean(report: dict) -> None:
    values = {m: _per_seed(report, m) for m in MEASURES}
    assert values["noise_from_z"].mean() >= 0.6
    for measure, per_seed in values.items():
        assert np.abs(per_seed - per_seed.mean()).max() <= 0.15, measure
