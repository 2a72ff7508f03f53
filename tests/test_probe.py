"""The probe's two regressors on data whose answer is known by construction."""

from __future__ import annotations

import numpy as np

from agents.probe import probe_r2


def _data(n: int = 1200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 3))
    y = np.stack([2 * x[:, 0] + 0.5, x[:, 1] ** 2, np.full(n, 3.0)], 1)  # linear, even, constant
    return x, y


def test_linear_target_is_found_by_both_and_an_even_one_only_by_the_mlp() -> None:
    x, y = _data()
    train, test = slice(0, 900), slice(900, None)
    mean, per_dim = probe_r2(x[train], y[train], x[test], y[test], kind="linear")
    assert per_dim[0] > 0.99 and abs(per_dim[1]) < 0.05 and per_dim[2] is None  # x^2 has no linear part
    assert np.isclose(mean, np.mean(per_dim[:2]))
    _, mlp = probe_r2(x[train], y[train], x[test], y[test], kind="mlp")
    assert mlp[0] > 0.95 and mlp[1] > 0.8


def test_features_without_the_target_score_near_zero() -> None:
    x, y = _data()
    noise = np.random.default_rng(1).normal(size=x.shape)
    for kind in ("linear", "mlp"):
        mean, _ = probe_r2(noise[:900], y[:900], noise[900:], y[900:], kind=kind)
        assert mean < 0.05, (kind, mean)
