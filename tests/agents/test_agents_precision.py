"""The mixed-precision path (bf16 autocast, what CUDA runs use) also runs on the CPU, and its
losses are fp32's within bf16's rounding.

Sized for a CPU without native bf16 (no AVX512-BF16 or AMX), where oneDNN emulates bf16 and a
``debug`` update of ``ours`` is about 6x slower than in fp32 (1.1 s against 0.18 s, measured on a
2-core AVX2 EPYC): a handful of updates, not a training run. CI runs this file again with
``ONEDNN_MAX_CPU_ISA=AVX2`` so that the emulated path is tested on every machine.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from agents.zoo import agent_class

# Every loss and metric of the first update from the same weights and batch, bf16 against fp32.
# bf16 keeps 8 significant bits (a relative rounding of 2^-9, 0.2 %, per operation); autocast
# accumulates matmuls and reductions in fp32, so the error does not grow with the sum. Measured
# on the debug presets: at most 0.19 % (ours, KL of z) and 0.11 % (dreamer, value loss). The
# bound is 5x that; 1e-3 absolute for metrics near zero (actor losses of a fresh critic).
RELATIVE_BOUND, ABSOLUTE_BOUND = 1e-2, 1e-3


def _agent(name: str, precision: str, env: gym.Env):
    cls = agent_class(name)
    config = dataclasses.replace(
        cls.config_preset("debug"), precision=precision, device="cpu", prefill=100, train_every=50, train_steps=2
    )
    return cls.build(env, config)


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.parametrize("name", ["ours", "dreamer"])
def test_bf16_update_equals_fp32_within_bf16_rounding(name: str) -> None:
    env = gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1)
    results = {}
    for precision in ("fp32", "bf16"):
        agent = _agent(name, precision, env)
        assert agent.use_bf16 == (precision == "bf16")
        agent.learn(60)  # random prefill into the replay (the same draws for both), no update yet
        torch.manual_seed(1)
        batch = agent.sample_batch()
        torch.manual_seed(1)
        results[precision] = {key: float(value) for key, value in agent.update(batch).items()}
    assert results["bf16"].keys() == results["fp32"].keys()
    for key, value in results["fp32"].items():
        assert results["bf16"][key] == pytest.approx(value, rel=RELATIVE_BOUND, abs=ABSOLUTE_BOUND), key


@pytest.mark.parametrize("name", ["ours", "dreamer"])
def test_bf16_training_gives_finite_losses_and_valid_actions(name: str) -> None:
    env = gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1)
    agent = _agent(name, "bf16", env)
    agent.learn(250)  # 100 random prefill steps, then 3 bursts of 2 updates under autocast
    assert agent.updates == 8
    assert all(np.isfinite(value) for value in agent.metrics().values())
    action, _ = agent.predict(env.reset(seed=0)[0], deterministic=True)
    assert action.dtype == np.float32 and np.all(np.abs(action) <= 1)
