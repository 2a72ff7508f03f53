"""Each baseline learns: its final return beats uniformly random actions' return over three seeds (slow).

Runs the disentanglement benchmark's own measurement (``benchmarks/disentanglement.py``: the
harness trains the agent and the random agent on seeds 0-2 of the synthetic env for the agent's
budget of env steps and evaluates each on 10 test-split episodes), so the test and the docs'
numbers are one measurement. About 10-75 minutes per agent on one core.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.benchmarks import load_benchmark

MIN_RATIO = 1.1  # the margin over uniformly random actions (mean final return over seeds 0-2)
# Measured (docs/agents.md, the learning check), mean over seeds against random actions' at the
# same budget: denoised-mdp 1.16x at 6000 env steps (126.1 / 131.6 / 144.6); tia 1.00x at 6000,
# 1.40x at 12000 (196.0 / 112.9 / 176.6); ifactor 1.35x at 12000 (164.0 / 152.9 / 151.7);
# dreamerv3 0.97x at 6000, 1.50x at 12000 (170.5 / 184.0 / 181.2).
AGENTS = [("denoised-mdp", 6000), ("tia", 12000), ("ifactor", 12000), ("dreamerv3", 12000)]


@pytest.mark.slow
@pytest.mark.timeout(7200)
@pytest.mark.parametrize(("agent", "steps"), AGENTS)
def test_baseline_beats_random_over_seeds(
    agent: str, steps: int, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    argv = ["--agents", agent, "--seeds", "3", "--steps", str(steps), "--workers", "1", "--json"]
    code = load_benchmark("disentanglement").main([*argv, "--out", str(tmp_path)])
    assert code == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    returns = {name: np.array(values) for name, values in report["returns"].items()}
    assert len(returns[agent]) == len(returns["random"]) == 3
    ratio = returns[agent].mean() / returns["random"].mean()
    print(agent, "final returns", returns[agent], "random", returns["random"], f"ratio {ratio:.2f}")
    assert ratio > MIN_RATIO
