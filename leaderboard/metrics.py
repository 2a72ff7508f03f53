"""Aggregate metrics as pure functions on arrays (rliable conventions).

Score matrices are (n_runs, n_tasks): entry [i, j] is run i's final score on task j, returns
divided by the episode's maximum return (``score_scale``: 1000 for DMC at the paper's episodes).
Interquartile mean and probability of improvement come from ``rliable.metrics``; confidence
intervals from rliable's stratified bootstrap (``rliable.library.get_interval_estimates``) when it
imports, else from the same percentile stratified bootstrap written here (rliable.library needs
``arch``, which breaks on pandas 3).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping

import numpy as np
from rliable import metrics as rly_metrics

from noisy_control.registry import max_episode_return


def mean_std(values: np.ndarray, ddof: int = 1) -> tuple[float, float]:
    """Mean and standard deviation over seeds (sample std, ddof=1; 0 for a single seed)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return float("nan"), float("nan")
    std = float(values.std(ddof=ddof)) if values.size > ddof else 0.0
    return float(values.mean()), std


def seed_std(values: np.ndarray, axis: int = 0) -> np.ndarray:
    """The spread over seeds along ``axis`` as every table and figure of the project prints it:
    the sample std (ddof=1), 0 where there is a single seed."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape[axis] < 2:
        return np.zeros(np.delete(values.shape, axis))
    return values.std(axis=axis, ddof=1)


def best_mask(means: np.ndarray, atol: float = 1e-9) -> np.ndarray:
    """True where a row's value is the (tied) maximum; NaN is never best. ``means``: (n,) or (r, n)."""
    means = np.asarray(means, dtype=np.float64)
    if np.all(np.isnan(means)):
        return np.zeros(means.shape, dtype=bool)
    top = np.nanmax(means, axis=-1, keepdims=True)
    return np.isfinite(means) & (means >= top - atol)


def max_return(env_id: str, episode_length: int | None = None) -> float | None:
    """The highest return an episode of ``env_id`` can have, None for an ID outside this package:
    every env here pays at most 1 per env step (``noisy_control.registry.REWARD_PER_STEP``), so it
    is the episode's length in env steps, the run's ``episode_length``, else the registered one
    (1000 for NoisyDMC and NoisyRoboDesk, the paper's /1000; 200 for NoisySynthetic)."""
    return max_episode_return(env_id, episode_length)


def score_scale(env_id: str, episode_length: int | None = None) -> float:
    """Divisor that maps returns to [0, 1]: ``max_return``; 1 (raw returns) where it is unknown."""
    return max_return(env_id, episode_length) or 1.0


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean over all runs x tasks (rliable.metrics.aggregate_iqm)."""
    return float(rly_metrics.aggregate_iqm(np.asarray(scores, dtype=np.float64)))


def mean_score(scores: np.ndarray) -> float:
    """Mean over all runs x tasks of the per-task means (rliable.metrics.aggregate_mean)."""
    return float(rly_metrics.aggregate_mean(np.asarray(scores, dtype=np.float64)))


def optimality_gap(scores: np.ndarray, gamma: float = 1.0) -> float:
    """Mean shortfall of the scores below ``gamma`` (rliable.metrics.aggregate_optimality_gap)."""
    return float(rly_metrics.aggregate_optimality_gap(np.asarray(scores, dtype=np.float64), gamma))


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) averaged over tasks (Mann-Whitney U / (n_x n_y), ties count 1/2)."""
    return float(rly_metrics.probability_of_improvement(np.asarray(scores_x, float), np.asarray(scores_y, float)))


def stratified_resample(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One stratified bootstrap sample: runs are redrawn with replacement within each task."""
    n_runs, n_tasks = scores.shape
    rows = rng.integers(0, n_runs, size=(n_runs, n_tasks))
    return scores[rows, np.arange(n_tasks)]


def _bootstrap_ci(
    arrays: tuple[np.ndarray, ...], func: Callable[..., float], reps: int, seed: int, size: float
) -> tuple[float, float]:
    rng = np.random.default_rng(seed)
    stats = np.array([func(*(stratified_resample(a, rng) for a in arrays)) for _ in range(reps)])
    tail = (1.0 - size) / 2 * 100
    low, high = np.percentile(stats, [tail, 100 - tail])
    return float(low), float(high)


def _rliable_ci(
    arrays: tuple[np.ndarray, ...], func: Callable[..., float], reps: int, seed: int, size: float
) -> tuple[float, float] | None:
    try:
        from rliable import library
    except Exception:  # rliable.library imports arch, broken with pandas >= 3: use ours
        return None
    data = arrays[0] if len(arrays) == 1 else list(arrays)
    with warnings.catch_warnings():  # arch deprecates the RandomState that rliable hands it
        warnings.simplefilter("ignore", FutureWarning)
        _, intervals = library.get_interval_estimates(
            {"x": data},
            lambda *a: np.array([func(*a)]),
            reps=reps,
            confidence_interval_size=size,
            random_state=np.random.RandomState(seed),
        )
    return float(intervals["x"][0, 0]), float(intervals["x"][1, 0])


def interval(
    arrays: tuple[np.ndarray, ...],
    func: Callable[..., float],
    reps: int = 2000,
    seed: int = 0,
    size: float = 0.95,
) -> tuple[float, float]:
    """A ``size`` stratified-bootstrap percentile interval of ``func(*arrays)``."""
    arrays = tuple(np.asarray(a, dtype=np.float64) for a in arrays)
    return _rliable_ci(arrays, func, reps, seed, size) or _bootstrap_ci(arrays, func, reps, seed, size)


def aggregate_iqm(
    score_dict: Mapping[str, np.ndarray], reps: int = 2000, seed: int = 0
) -> dict[str, tuple[float, float, float]]:
    """Per method: (IQM, 95 % CI low, high) of its (n_runs, n_tasks) score matrix."""
    return aggregate(score_dict, iqm, reps, seed)


# The aggregates every leaderboard reports, by name (rliable's recommended set).
AGGREGATES: dict[str, Callable[[np.ndarray], float]] = {
    "IQM": iqm,
    "mean": mean_score,
    "optimality gap": optimality_gap,
}


def aggregate(
    score_dict: Mapping[str, np.ndarray], func: Callable[[np.ndarray], float], reps: int = 2000, seed: int = 0
) -> dict[str, tuple[float, float, float]]:
    """Per method: (func(scores), 95 % CI low, high) of its (n_runs, n_tasks) score matrix."""
    return {name: (func(s), *interval((s,), func, reps, seed)) for name, s in score_dict.items()}


def improvement_over(
    score_dict: Mapping[str, np.ndarray], ours: str = "ours", reps: int = 2000, seed: int = 0
) -> dict[str, tuple[float, float, float]]:
    """Per baseline: (P(ours > baseline), 95 % CI low, high); empty without ``ours``."""
    if ours not in score_dict:
        return {}
    x = score_dict[ours]
    return {
        name: (probability_of_improvement(x, y), *interval((x, y), probability_of_improvement, reps, seed))
        for name, y in score_dict.items()
        if name != ours
    }


def score_matrices(
    finals: Mapping[tuple[str, str], list[float]], methods: list[str], tasks: list[str]
) -> tuple[dict[str, np.ndarray], list[str]]:
    """(n_runs, n_tasks) matrices from final scores keyed by (method, task), and notes.

    rliable needs as many runs per task: a method missing a task is left out; extra seeds of
    a task are cut to the smallest count (noted).
    """
    matrices: dict[str, np.ndarray] = {}
    notes: list[str] = []
    for method in methods:
        columns = [finals.get((method, task), []) for task in tasks]
        if not all(columns):
            notes.append(f"{method}: not run on every task; left out of the aggregates")
            continue
        n = min(len(c) for c in columns)
        if any(len(c) != n for c in columns):
            notes.append(f"{method}: unequal seeds per task; first {n} used in the aggregates")
        matrices[method] = np.array([c[:n] for c in columns], dtype=np.float64).T
    return matrices, notes
