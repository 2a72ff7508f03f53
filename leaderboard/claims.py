"""The paper's claims as comparisons of per-seed quantities of the DMC evidence set, the rule that
says what the runs say of each, and the set's targets (pure functions on
``dmc_evidence_10k.json``'s ``envs``: env id -> its runs, each with agent, seed, state, final
return and probe).

The results page (``noisy-leaderboard --results``, ``leaderboard/results_evidence.py``) renders
``CLAIMS`` with ``claim_verdict``, and ``target_rows``; ``scripts/doc_tables.py`` renders the same
into docs/agents.md (through ``scripts/paper_claims.py``, which imports them from here).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np


def task_of(env_id: str) -> str:
    """``X/CheetahRun-diverse-v0`` -> ``CheetahRun``, for any ID of that shape (registered or not)."""
    return env_id.split("/")[-1].split("-")[0]


def per_seed(env: dict, *, agent: str, key: str) -> dict[int, float]:
    """Seed -> a finished run's value (``final_return`` or a probe key) for one agent."""
    values = {}
    for run in env["runs"]:
        if run["agent"] != agent or run["state"] != "done":
            continue
        value = run["final_return"] if key == "final_return" else run["probe"].get(key)
        if isinstance(value, int | float):
            values[run["seed"]] = float(value)
    return values


def per_seed_values(env: dict, *, agent: str, keys: tuple[str, ...]) -> dict[int, list[float]]:
    """Seed -> the run's values at ``keys`` (in that order), on the seeds that have them all."""
    parts = [per_seed(env, agent=agent, key=key) for key in keys]
    return {s: [part[s] for part in parts] for s in set.intersection(*(set(p) for p in parts))}


def separation(env: dict, *, agent: str) -> dict[int, float]:
    """Seed -> (state from s - state from z) + (noise from z - noise from s), non-linear probe,
    each R2 floored at 0: a negative R2 means no information, not less than none."""
    keys = ("mlp_r2_state_from_s", "mlp_r2_state_from_z", "mlp_r2_noise_from_z", "mlp_r2_noise_from_s")
    floor = {s: [max(v, 0.0) for v in values] for s, values in per_seed_values(env, agent=agent, keys=keys).items()}
    return {s: v[0] - v[1] + v[2] - v[3] for s, v in floor.items()}


def value_of(agent: str, key: str) -> Callable[[dict], dict[int, float]]:
    return functools.partial(per_seed, agent=agent, key=key)


def separation_of(agent: str) -> Callable[[dict], dict[int, float]]:
    return functools.partial(separation, agent=agent)


def lowest(env: dict, *, agent: str, keys: tuple[str, ...]) -> dict[int, float]:
    """Seed -> the lowest of the run's values at ``keys``, on the seeds that have them all."""
    return {s: min(values) for s, values in per_seed_values(env, agent=agent, keys=keys).items()}


def lowest_of(agent: str, *keys: str) -> Callable[[dict], dict[int, float]]:
    return functools.partial(lowest, agent=agent, keys=keys)


# The paper's claims as comparisons of two per-seed quantities: (claim, left, right), each side a
# function of an env's results giving seed -> value; the claim says left < right.
CLAIMS = (
    # An image holds what it draws better than the other image and than the mean over the
    # episodes' frames, which knows nothing of the step.
    ("the state image holds the agent (`ours`: agent MSE of the state image < of the noise image and of the mean "
     "render)", value_of("ours", "recon_mse_agent_from_state_image"),
     lowest_of("ours", "recon_mse_agent_from_noise_image", "recon_mse_agent_from_mean_render")),
    ("the noise image holds the video (`ours`: video MSE of the noise image < of the state image and of the mean "
     "frame)", value_of("ours", "recon_mse_video_from_noise_image"),
     lowest_of("ours", "recon_mse_video_from_state_image", "recon_mse_video_from_mean_frame")),
    ("asymmetric decoders separate better than symmetric ones (separation of `ours-symmetric` < `ours`)",
     separation_of("ours-symmetric"), separation_of("ours")),
    *((f"`ours` separates better than `{b}` (separation of `{b}` < `ours`)", separation_of(b), separation_of("ours"))
      for b in ("tia", "denoised-mdp", "ifactor")),
    *((f"`ours` returns more than `{b}` at this budget (final return of `{b}` < `ours`)",
       value_of(b, "final_return"), value_of("ours", "final_return"))
      for b in ("tia", "denoised-mdp", "ifactor", "dreamerv3")),
)  # fmt: skip
CLAIM_SEEDS, FURTHER_SEEDS = (0, 1, 2), (3, 4)
CLAIM_TASKS = ("CheetahRun", "CartpoleSwingup")  # the paper's high-SNR and low-SNR diverse tasks
TIE_RTOL = 1e-3  # values equal to about three significant digits (the tables' precision) are a tie


def compare(low: float, high: float) -> str:
    """``holds`` (low < high), ``opposite`` (low > high) or ``tie`` (equal to ``TIE_RTOL``: two
    R2s floored at 0 on both sides, two constant-push policies' returns)."""
    if abs(high - low) <= TIE_RTOL * max(abs(low), abs(high)):
        return "tie"
    return "holds" if low < high else "opposite"


def _pairs(lows: dict[int, float], highs: dict[int, float], seeds: list[int]) -> str:
    return ", ".join(f"seed {s}: {lows[s]:.3g} vs {highs[s]:.3g}" for s in seeds)


def claim_verdict(envs: dict[str, dict], left: Callable, right: Callable, tasks: tuple[str, ...] = CLAIM_TASKS) -> str:
    """What the runs say of ``left < right``, by the rule of the DMC evidence: supported only if
    it holds on the mean of seeds 0-2 of every task of ``tasks`` and on each of seeds 3 and 4
    there; contradicted if, seeds 0-2 complete on every task, the opposite holds on each; cannot
    tell at this budget if, seeds 0-2 complete, it does not hold on some task (a tie, or the
    opposite on another), or it fails on seed 3 or 4; else what is missing (with the values that
    are in)."""
    by_task = {task_of(env_id): env for env_id, env in envs.items()}
    said, missing, failed, outcomes = [], [], [], []
    for task in tasks:
        if task not in by_task:
            missing.append(f"{task}: no runs")
            continue
        lows, highs = left(by_task[task]), right(by_task[task])
        seeds = [s for s in CLAIM_SEEDS if s in lows and s in highs]
        if len(seeds) < len(CLAIM_SEEDS):
            shown = _pairs(lows, highs, seeds)
            missing.append(f"{task}: {len(seeds)} of {len(CLAIM_SEEDS)} seeds" + (f" ({shown})" if shown else ""))
            continue
        low, high = np.mean([lows[s] for s in seeds]), np.mean([highs[s] for s in seeds])
        outcome = compare(low, high)
        outcomes.append(outcome)
        words = {"holds": "holds on", "opposite": "opposite on", "tie": "equal on"}[outcome]
        further = [s for s in FURTHER_SEEDS if s in lows and s in highs]
        shown = f" ({_pairs(lows, highs, further)})" if further and outcome == "holds" else ""
        said.append(f"{words} {task}: {low:.3g} vs {high:.3g}" + shown)
        if outcome != "holds":  # the further seeds matter only where the claim holds
            continue
        # One further seed where it fails is final: the seeds not run yet cannot make it hold.
        fails = [str(s) for s in further if compare(lows[s], highs[s]) != "holds"]
        absent = [str(s) for s in FURTHER_SEEDS if s not in further]
        if fails:
            failed.append(f"{task}: not on seed{'s' if len(fails) > 1 else ''} {', '.join(fails)}")
        elif absent:
            missing.append(f"{task}: seed{'s' if len(absent) > 1 else ''} {', '.join(absent)} not run")
    complete = len(outcomes) == len(tasks)
    if complete and all(o == "opposite" for o in outcomes):
        return "contradicted (" + "; ".join(said) + ")"
    if complete and (failed or any(o != "holds" for o in outcomes)):  # no further seed can make it hold
        return "cannot tell at this budget (" + "; ".join([*said, *failed]) + ")"
    if complete and not missing:
        return "supported (" + "; ".join(s.removeprefix("holds on ") for s in said) + ")"
    return "cannot tell yet (" + "; ".join([*said, *missing]) + ")"


def claim_agents(left: Callable, right: Callable) -> list[str]:
    """The agents a claim's two sides read (each side is a ``functools.partial`` of this module
    with its ``agent``), in order and once each."""
    return list(dict.fromkeys(side.keywords["agent"] for side in (left, right)))


def verdict_at_budget(envs: dict[str, dict], left: Callable, right: Callable) -> str:
    """``claim_verdict``, or "not run at this budget" naming the claim's agents that no env of
    ``envs`` has a run of, finished or not (a set that trains only some agents, as the 50k set
    trains the four the claims need first): a verdict on runs never asked for would read as
    "cannot tell yet", as if they were coming."""
    asked = {run["agent"] for env in envs.values() for run in env["runs"]}
    absent = [agent for agent in claim_agents(left, right) if agent not in asked]
    if absent:
        return f"not run at this budget ({', '.join(absent)} not in the set)"
    return claim_verdict(envs, left, right)


def with_further_seeds(envs: dict[str, dict], further: dict[str, dict]) -> dict[str, dict]:
    """``envs`` with the runs of ``further`` (the further seeds' result file, same shape) added to
    each env's; a seed of an agent that is in both is refused (one run per agent and seed)."""
    merged = {env_id: {**env, "runs": list(env["runs"])} for env_id, env in envs.items()}
    for env_id, env in further.items():
        runs = merged.setdefault(env_id, {"runs": []})["runs"]
        taken = {(run["agent"], run["seed"]) for run in runs}
        twice = sorted(
            f"{run['agent']} seed {run['seed']}" for run in env["runs"] if (run["agent"], run["seed"]) in taken
        )
        if twice:
            raise ValueError(f"{env_id}: {', '.join(twice)} in both result files")
        runs += env["runs"]
    return merged


# The set's targets on one task (mean over seeds 0-2, non-linear probe) for the best separating
# variant of the paper's agent in the zoo: (what, probe key, direction, threshold).
TARGET_TASK = "CheetahRun"
PAPER_VARIANTS = ("ours", "ours-symmetric", "ours-separated")
PROBE_TARGETS = (
    ("state from s", "mlp_r2_state_from_s", ">=", 0.6),
    ("state from z", "mlp_r2_state_from_z", "<=", 0.2),
    ("noise from z", "mlp_r2_noise_from_z", ">=", 0.6),
    ("noise from s", "mlp_r2_noise_from_s", "<=", 0.2),
    ("mask IoU with the true agent mask", "recon_mask_iou", ">=", 0.7),
)


def _claim_seeds_mean(values: dict[int, float]) -> tuple[float, list[int]] | None:
    seeds = [s for s in CLAIM_SEEDS if s in values]
    return (float(np.mean([values[s] for s in seeds])), seeds) if seeds else None


def _so_far(met: bool, seeds: list[int]) -> str:
    verdict = "met" if met else "not met"
    return verdict if len(seeds) == len(CLAIM_SEEDS) else f"{verdict} so far ({len(seeds)} of {len(CLAIM_SEEDS)} seeds)"


def best_separating_variant(env: dict) -> str | None:
    """The variant of ``PAPER_VARIANTS`` with the highest mean separation over the seeds of 0-2
    that every variant with a run has (so a seed one variant lacks cannot decide), or over each
    one's own seeds when they share none (None before any run)."""
    by_variant = {}
    for agent in PAPER_VARIANTS:
        values = {seed: value for seed, value in separation(env, agent=agent).items() if seed in CLAIM_SEEDS}
        if values:
            by_variant[agent] = values
    if not by_variant:
        return None
    shared = set.intersection(*(set(values) for values in by_variant.values()))
    means = {
        agent: float(np.mean([v for seed, v in values.items() if seed in shared or not shared]))
        for agent, values in by_variant.items()
    }
    return max(means, key=means.get)


def target_rows(envs: dict[str, dict]) -> list[tuple[str, str, str]]:
    """(target, measured, verdict) per target on ``TARGET_TASK``: the probe targets of its best
    separating variant, then each agent's final return against the random policy's on the same
    seeds. Each seed's R2 is floored at 0 before the mean, as in the separation: one seed's
    large negative R2 (no information) must not hide what the others hold. A verdict on fewer
    than seeds 0-2 says "so far"."""
    env = next((e for env_id, e in envs.items() if task_of(env_id) == TARGET_TASK), {"runs": []})
    rows = []
    variant = best_separating_variant(env)
    for what, key, direction, threshold in PROBE_TARGETS:
        target = f"{what} {'≥' if direction == '>=' else '≤'} {threshold:g}"
        values = per_seed(env, agent=variant, key=key) if variant else {}
        if "r2" in key:
            values = {seed: max(value, 0.0) for seed, value in values.items()}
        found = _claim_seeds_mean(values)
        if found is None:
            rows.append((target, "–", "no run yet"))
            continue
        mean, seeds = found
        met = mean >= threshold if direction == ">=" else mean <= threshold
        rows.append((f"{target} (`{variant}`)", f"{mean:.2f}", _so_far(met, seeds)))
    random = per_seed(env, agent="random", key="final_return")
    agents = dict.fromkeys(run["agent"] for run in env["runs"] if run["agent"] != "random")
    for agent in agents:
        returns = per_seed(env, agent=agent, key="final_return")
        seeds = [s for s in CLAIM_SEEDS if s in returns and s in random]
        target = f"`{agent}`: final return above uniformly random actions"
        if not seeds:
            rows.append((target, "–", "no run yet"))
            continue
        mean, chance = (float(np.mean([values[s] for s in seeds])) for values in (returns, random))
        rows.append((target, f"{mean:.1f} vs {chance:.1f}", _so_far(mean > chance, seeds)))
    return rows
