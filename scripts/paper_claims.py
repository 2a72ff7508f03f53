"""The paper's claims as comparisons of per-seed quantities of the DMC evidence set, and the rule
that says what the runs say of each (pure functions on ``dmc_evidence_10k.json``'s ``envs``: env
id -> its runs, each with agent, seed, state, final return and probe).

``scripts/doc_tables.py`` renders ``CLAIMS`` with ``claim_verdict`` into docs/agents.md.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np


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


def separation(env: dict, *, agent: str) -> dict[int, float]:
    """Seed -> (state from s - state from z) + (noise from z - noise from s), non-linear probe,
    each R2 floored at 0: a negative R2 means no information, not less than none."""
    keys = ("mlp_r2_state_from_s", "mlp_r2_state_from_z", "mlp_r2_noise_from_z", "mlp_r2_noise_from_s")
    parts = [per_seed(env, agent=agent, key=key) for key in keys]
    seeds = set.intersection(*(set(p) for p in parts))
    floor = {s: [max(part[s], 0.0) for part in parts] for s in seeds}
    return {s: v[0] - v[1] + v[2] - v[3] for s, v in floor.items()}


def value_of(agent: str, key: str) -> Callable[[dict], dict[int, float]]:
    return functools.partial(per_seed, agent=agent, key=key)


def separation_of(agent: str) -> Callable[[dict], dict[int, float]]:
    return functools.partial(separation, agent=agent)


# The paper's claims as comparisons of two per-seed quantities: (claim, left, right), each side a
# function of an env's results giving seed -> value; the claim says left < right.
CLAIMS = (
    ("the state image holds the agent (`ours`: agent MSE of the state image < of the noise image)",
     value_of("ours", "recon_mse_agent_from_state_image"), value_of("ours", "recon_mse_agent_from_noise_image")),
    ("the noise image holds the video (`ours`: video MSE of the noise image < of the state image)",
     value_of("ours", "recon_mse_video_from_noise_image"), value_of("ours", "recon_mse_video_from_state_image")),
    ("asymmetric decoders separate better than symmetric ones (separation of `ours-symmetric` < `ours`)",
     separation_of("ours-symmetric"), separation_of("ours")),
    *((f"`ours` separates better than `{b}` (separation of `{b}` < `ours`)", separation_of(b), separation_of("ours"))
      for b in ("tia", "denoised-mdp", "ifactor")),
    *((f"`ours` returns more than `{b}` at this budget (final return of `{b}` < `ours`)",
       value_of(b, "final_return"), value_of("ours", "final_return"))
      for b in ("tia", "denoised-mdp", "ifactor", "dreamerv3")),
)  # fmt: skip
CLAIM_SEEDS, FURTHER_SEEDS = (0, 1, 2), (3, 4)


def claim_verdict(envs: dict[str, dict], left: Callable, right: Callable) -> str:
    """What the runs say of ``left < right``, by the rule of the DMC evidence: supported only if
    it holds on the mean of seeds 0-2 of every task and on seeds 3 and 4; contradicted if the
    opposite holds on every task with seeds 0-2 complete; else what is missing (with the seeds
    that are in)."""
    holds, opposite, missing = [], [], []
    complete = True
    for env_id, env in envs.items():
        task = env_id.split("/")[-1].split("-")[0]
        lows, highs = left(env), right(env)
        seeds = [s for s in CLAIM_SEEDS if s in lows and s in highs]
        if len(seeds) < len(CLAIM_SEEDS):
            complete = False
            shown = ", ".join(f"seed {s}: {lows[s]:.3g} vs {highs[s]:.3g}" for s in seeds)
            missing.append(f"{task}: {len(seeds)} of {len(CLAIM_SEEDS)} seeds" + (f" ({shown})" if shown else ""))
            continue
        low, high = np.mean([lows[s] for s in seeds]), np.mean([highs[s] for s in seeds])
        (holds if low < high else opposite).append(f"{task}: {low:.3g} vs {high:.3g}")
        further = [s for s in FURTHER_SEEDS if s in lows and s in highs]
        if len(further) < len(FURTHER_SEEDS):
            missing.append(f"{task}: seeds 3-4 not run")
        elif not all(lows[s] < highs[s] for s in further):
            missing.append(f"{task}: not on seeds 3-4")
    if opposite and not holds and complete:
        return "contradicted (" + "; ".join(opposite) + ")"
    if holds and not opposite and not missing:
        return "supported (" + "; ".join(holds) + ")"
    said = [f"holds on {h}" for h in holds] + [f"opposite on {o}" for o in opposite]
    return "cannot tell yet (" + "; ".join([*said, *missing]) + ")"
