"""The checks ``records.read_run`` applies to each piece of a run directory, as plain functions.

Each takes what JSON gave (a row of ``evals.jsonl``, a ``probe.json``, a config's ``eval_only``)
and says what is wrong with it, or returns the numbers it holds; none reads a file. A row or probe
number that fails is never read as a number: a bool, a string or a fraction where a count belongs
is refused, and a value no episode can pay is named.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from leaderboard.harness.protocol import Protocol
from noisy_control.registry import REWARD_PER_STEP

# No episode return comes near this (1e7 env steps of reward 1e5 each); a mean beyond it is no
# evaluation's, and printed it would fill a cell with hundreds of digits.
MAX_ABS_MEAN = 1e12


def real_number(value: Any) -> float | None:
    """``value`` as a float when JSON gave a real number (not a bool, a string or an integer too
    large for a float); None otherwise."""
    if not isinstance(value, int | float) or isinstance(value, bool):
        return None
    try:
        return float(value)
    except OverflowError:  # an integer of hundreds of digits
        return None


PROBE_NUMBER_PREFIXES = ("r2_", "mlp_r2_", "recon_")
"""Keys of ``probe.json`` whose values the tables print as numbers."""
R2_PREFIXES = ("r2_", "mlp_r2_")


def checked_probe(path: object, probe: dict[str, Any]) -> tuple[dict[str, Any] | None, list[str]]:
    """The probe without the numbers that are none (each named in the problems); None when its
    ``supported`` is not true or false (the string "false" would read as true)."""
    supported = probe.get("supported", True)
    if not isinstance(supported, bool):
        return None, [f"{path}: supported {str(supported)[:40]!r} is neither true nor false; probe ignored"]

    def unshowable(value: Any) -> bool:  # no R2 or reconstruction error comes near the bound of a mean
        number = real_number(value)
        return number is None or (math.isfinite(number) and abs(number) > MAX_ABS_MEAN)

    bad = [k for k, v in probe.items() if str(k).startswith(PROBE_NUMBER_PREFIXES) and unshowable(v)]
    problems = [
        f"{path}: {k} {str(probe[k])[:40]!r} is not a number (or beyond |{MAX_ABS_MEAN:.0e}|); left out" for k in bad
    ]
    # A held-out R2 is 1 at best (a fit can be worse than the mean, never better than exact).
    above = [
        k for k, v in probe.items() if str(k).startswith(R2_PREFIXES) and k not in bad and real_number(v) > 1 + 1e-9
    ]
    problems += [f"{path}: {k} {probe[k]!r} is above 1, which no R2 is; left out" for k in above]
    return {k: v for k, v in probe.items() if k not in bad and k not in above}, problems


def row_numbers(row: dict[str, Any]) -> tuple[int, int | float]:
    """An evaluation row's env_step (a whole number) and mean (a real number): a bool, a string or
    a fraction is refused, never read as a number. ValueError naming which is not."""
    if "env_step" not in row or "mean" not in row:
        raise ValueError("row lacks env_step/mean")
    step, mean = row["env_step"], row["mean"]
    if not isinstance(step, int) or isinstance(step, bool):
        raise ValueError(f"env_step {str(step)[:40]!r} is not a whole number")
    if not isinstance(mean, int | float) or isinstance(mean, bool):
        raise ValueError(f"mean {str(mean)[:40]!r} is not a number")
    return step, mean


def row_returns(row: dict[str, Any]) -> list[float] | None:
    """A row's ``returns`` as floats (None when it has none or they are not a list of numbers)."""
    returns = row.get("returns")
    numbers = [real_number(r) for r in returns] if isinstance(returns, list) else []
    return numbers if numbers and all(r is not None for r in numbers) else None


def returns_disagree(numbers: list[float], mean: int | float) -> str:
    """Why a row's returns contradict its ``mean`` ('' when they agree): the harness writes both,
    so a row whose two differ says two things and neither is ours to pick. ``mean`` is within
    float range (``beyond_any_return`` skipped the rest)."""
    with np.errstate(all="ignore"):  # the harness's own mean: inf or NaN where a return is
        expected = float(np.mean(np.array(numbers, dtype=np.float64)))
    shown = float(mean)
    if (math.isnan(expected) and math.isnan(shown)) or math.isclose(shown, expected, rel_tol=1e-9, abs_tol=1e-9):
        return ""
    return f"mean {shown:.6g} is not the mean of its returns ({expected:.6g})"


def beyond_an_episode(returns: list[float] | list[int | float], bound: float) -> str:
    """Why a row's returns are no episode's ('' when each is in [0, bound])."""
    finite = [float(r) for r in returns if math.isfinite(float(r))]
    low, high = REWARD_PER_STEP[0] * bound, bound
    outside = [r for r in finite if not low - 1e-6 <= r <= high + 1e-6]
    if not outside:
        return ""
    return (
        f"return {outside[0]:.12g} is outside what an episode can pay ({low:g} to {high:g}: a reward in "
        f"[{REWARD_PER_STEP[0]:g}, {REWARD_PER_STEP[1]:g}] per env step over {high:g} env steps)"
    )


def beyond_own_episodes(returns: list[float], row: dict[str, Any]) -> str:
    """Why a row's returns exceed what its own ``episode_lengths`` (one per return, as the harness
    writes them) can pay ('' when they do not, or the row has no such lengths)."""
    lengths = row.get("episode_lengths")
    if not isinstance(lengths, list) or len(lengths) != len(returns):
        return ""
    for value, length in zip(returns, lengths, strict=True):
        whole = isinstance(length, int) and not isinstance(length, bool)
        if whole and math.isfinite(value) and value > REWARD_PER_STEP[1] * length + 1e-6:
            return f"return {value:.12g} is more than an episode of {length} env steps can pay (its episode_lengths)"
    return ""


def beyond_any_return(mean: int | float) -> bool:
    """NaN and inf floats are not: the tables flag them. An integer is compared exactly (one of
    hundreds of digits has no float)."""
    if isinstance(mean, int):
        return abs(mean) > MAX_ABS_MEAN
    return math.isfinite(mean) and abs(mean) > MAX_ABS_MEAN


POLICY_SOURCES = ("checkpoint", "sb3_zip", "policy")
"""The keys of the one policy source an --eval-only run's config.json records."""


def policy_source(value: Any) -> bool:
    """Whether ``value`` is what noisy-eval records for an --eval-only run: one source, a non-empty string."""
    return (
        isinstance(value, dict)
        and len(value) == 1
        and next(iter(value)) in POLICY_SOURCES
        and isinstance(next(iter(value.values())), str)
        and bool(next(iter(value.values())))
    )


def off_cadence(step: int, protocol: Protocol) -> str:
    """Why a training run's row at ``step`` is none the harness writes ('' when it is): agents call
    back when their env steps reach a multiple of ``eval_every`` (none at step 0), and the harness
    adds one at the budget when it is no multiple (``harness.workers._train``). A row between would
    be an evaluation of another protocol, or one the run's config does not record."""
    if step == protocol.total_steps or (step > 0 and step % protocol.eval_every == 0):
        return ""
    return (
        f"env_step {step} is off the protocol's evaluations (every {protocol.eval_every} env steps, "
        f"and at {protocol.total_steps})"
    )


def skip(where: object, why: str) -> tuple[None, list[str]]:
    """A run that cannot be tabled as it is: listed under the skipped run directories."""
    return None, [f"{where}: unreadable ({why}); run skipped"]
