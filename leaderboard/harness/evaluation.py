"""Evaluating any Policy on the test split, and the long-form record each evaluation leaves.

One evaluation = ``episodes`` full episodes with the deterministic policy. Episode ``k`` of
evaluation ``i`` in the run of seed ``s`` resets with a seed derived from (s, i, k), so an
evaluation is reproducible on its own: a resumed run, another worker or a Ray node draws the same
videos and initial states. The episodes run one after another on one env (``run_episodes``) or
side by side in a Gymnasium async vector env, one process per env, with one batched ``predict``
per step (``run_episodes_parallel``): the same seeds, so the same episodes.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from noisy_control.conventions import action_repeat_of

# Mixed into every derived seed so evaluation streams never coincide with training ones
# (training uses reset(seed=run_seed)).
_EVAL_STREAM = 0x5EED_E7A1


def episode_seed(run_seed: int, eval_index: int, episode: int) -> int:
    """The reset seed of one evaluation episode: a pure function of its coordinates."""
    sequence = np.random.SeedSequence([_EVAL_STREAM, int(run_seed), int(eval_index), int(episode)])
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class EvalRecord:
    """One row of ``evals.jsonl``: one evaluation point of one run."""

    env_step: int
    """Environment steps trained when this evaluation ran (decisions x action repeat)."""
    eval_index: int
    """0, 1, 2...: position of this evaluation in the run (seeds its episodes)."""
    returns: list[float]
    """Undiscounted return of each evaluation episode, in episode order."""
    mean: float
    """Mean of ``returns`` (the number the paper reports)."""
    std: float
    """Population standard deviation of ``returns`` across episodes."""
    episode_lengths: list[int]
    """Env steps (decisions x action repeat) of each episode."""
    eval_seconds: float
    """Wall time this evaluation took."""
    elapsed_seconds: float
    """Wall time of the run so far (env build, checkpoint load, training, evaluations and the
    checkpoint saves before this evaluation, summed over resumes)."""
    wall_time: float
    """Unix time when the row was written."""
    cpu_seconds: float | None = None
    """CPU time of the run's own process so far (the same parts as ``elapsed_seconds``, summed over
    resumes; the copies of a parallel evaluation not counted): what the run costs, unlike ``elapsed_seconds``
    on a shared or paused machine. None when unknown (a run begun before it was counted)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Anything else (e.g. mean success of RoboDesk)."""

    def to_row(self) -> dict[str, Any]:
        return asdict(self)


def _fit_action(action: Any, space: Any) -> np.ndarray:
    """A policy may answer with a batch of one (N=1); Gymnasium wants the bare action."""
    action = np.asarray(action)
    shape = getattr(space, "shape", None)
    if shape is not None and action.shape != shape and action.size == int(np.prod(shape or (1,))):
        action = action.reshape(shape)
    return action


def run_episodes(
    policy: Any,
    env: Any,
    run_seed: int,
    eval_index: int,
    episodes: int,
    deterministic: bool = True,
) -> tuple[list[float], list[int]]:
    """Play ``episodes`` episodes of ``policy`` (anything with SB3's ``predict``) on ``env``.

    Returns (returns, lengths in env steps). The recurrent state is threaded through ``predict``
    and reset with ``episode_start`` at each episode's first step, as stable-baselines3 does.
    """
    repeat = action_repeat_of(env)
    returns: list[float] = []
    lengths: list[int] = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode_seed(run_seed, eval_index, episode))
        state: Any = None
        start = np.ones((1,), dtype=bool)
        total, steps, done = 0.0, 0, False
        while not done:
            action, state = policy.predict(obs, state=state, episode_start=start, deterministic=deterministic)
            obs, reward, terminated, truncated, _ = env.step(_fit_action(action, env.action_space))
            total += float(reward)
            steps += 1
            start = np.zeros((1,), dtype=bool)
            done = bool(terminated or truncated)
        returns.append(total)
        lengths.append(steps * repeat)
    return returns, lengths


def make_vector_env(factory: Callable[[], Any], workers: int) -> Any:
    """``workers`` copies of the env from ``factory``, each in its own spawned process (never
    forked: MuJoCo's GL contexts and torch's threads must not be copied), autoreset off."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    return gym.vector.AsyncVectorEnv([factory] * workers, context="spawn", autoreset_mode=AutoresetMode.DISABLED)


def worker_timeout() -> float:
    """Seconds to wait for the evaluation copies' answer to one reset or step (the first reset
    includes each spawned process's start-up): ``NOISY_EVAL_WORKER_TIMEOUT``, default 900. A
    copy that hangs then fails the evaluation with a message instead of blocking the run."""
    return float(os.environ.get("NOISY_EVAL_WORKER_TIMEOUT", "900"))


def _call_copies(vector_env: Any, method: str, *args: Any, **kwargs: Any) -> Any:
    """``vector_env.reset`` or ``.step`` with a bounded wait on an async vector env; other
    vector envs are called directly."""
    if not hasattr(vector_env, f"{method}_wait"):
        return getattr(vector_env, method)(*args, **kwargs)
    getattr(vector_env, f"{method}_async")(*args, **kwargs)
    timeout = worker_timeout()
    try:
        return getattr(vector_env, f"{method}_wait")(timeout=timeout)
    except multiprocessing.TimeoutError:
        raise TimeoutError(
            f"the {vector_env.num_envs} evaluation processes did not answer {method} within {timeout:g} s "
            "(an overloaded machine starts and steps them slowly: raise NOISY_EVAL_WORKER_TIMEOUT)"
        ) from None


def run_episodes_parallel(
    policy: Any,
    vector_env: Any,
    run_seed: int,
    eval_index: int,
    episodes: int,
    deterministic: bool = True,
    action_repeat: int = 1,
) -> tuple[list[float], list[int]]:
    """``run_episodes`` on a vector env of N copies: each copy plays episodes k, k + N, ... with
    their own seeds, every step one batched ``predict`` (its ``episode_start`` marks the copies
    that just began an episode). Copies with no episode left play a spare one that is discarded."""
    n = vector_env.num_envs
    queue = list(range(episodes))
    current = [queue.pop(0) if queue else -1 for _ in range(n)]

    def seed_of(episode: int) -> int:
        return episode_seed(run_seed, eval_index, episode if episode >= 0 else episodes + 10**6)

    obs, _ = _call_copies(vector_env, "reset", seed=[seed_of(e) for e in current])
    returns, lengths = [0.0] * episodes, [0] * episodes
    totals, steps = np.zeros(n), np.zeros(n, dtype=np.int64)
    starts, state = np.ones(n, dtype=bool), None
    shape = vector_env.single_action_space.shape
    while any(e >= 0 for e in current):
        action, state = policy.predict(obs, state=state, episode_start=starts, deterministic=deterministic)
        obs, reward, terminated, truncated, _ = _call_copies(vector_env, "step", np.asarray(action).reshape(n, *shape))
        totals += reward
        steps += 1
        starts = np.zeros(n, dtype=bool)
        done = np.asarray(terminated) | np.asarray(truncated)
        if not done.any():
            continue
        for i in np.flatnonzero(done):
            if current[i] >= 0:
                returns[current[i]], lengths[current[i]] = float(totals[i]), int(steps[i]) * action_repeat
            current[i] = queue.pop(0) if queue else -1
        if not any(e >= 0 for e in current):
            break
        fresh, _ = _call_copies(vector_env, "reset", seed=[seed_of(e) for e in current], options={"reset_mask": done})
        obs = np.where(done.reshape(n, *[1] * (np.ndim(obs) - 1)), fresh, obs)
        totals[done], steps[done], starts = 0.0, 0, done
    return returns, lengths


def evaluate(
    policy: Any,
    env: Any,
    env_step: int,
    run_seed: int,
    eval_index: int,
    episodes: int,
    elapsed_before: float = 0.0,
    deterministic: bool = True,
    vector_env: Any = None,
) -> EvalRecord:
    """One evaluation point: ``episodes`` test episodes summarised as an EvalRecord (side by side
    on ``vector_env`` when given, copies of ``env``)."""
    start = time.perf_counter()
    if vector_env is not None:
        returns, lengths = run_episodes_parallel(
            policy, vector_env, run_seed, eval_index, episodes, deterministic, action_repeat_of(env)
        )
    else:
        returns, lengths = run_episodes(policy, env, run_seed, eval_index, episodes, deterministic)
    seconds = time.perf_counter() - start
    values = np.asarray(returns, dtype=np.float64)
    return EvalRecord(
        env_step=int(env_step),
        eval_index=int(eval_index),
        returns=[float(r) for r in returns],
        mean=float(values.mean()),
        std=float(values.std()),
        episode_lengths=lengths,
        eval_seconds=seconds,
        elapsed_seconds=elapsed_before + seconds,
        wall_time=time.time(),
    )
