"""The docs' tables of the DMC evidence set and the paper-objective tuning, each a pure function
of its result file's contents (``scripts/doc_tables.py`` reads the files and places the tables).
"""

from __future__ import annotations

import numpy as np
from paper_claims import CLAIMS, TARGET_TASK, claim_verdict, target_rows, verdict_at_budget, with_further_seeds
from result_numbers import count, number, optional_number, present
from table_format import code, text
from table_format import mean_std_cell as _mean_std
from table_format import measured as _measured
from table_format import rows as _rows
from table_format import seeds_label as _seeds_label

from leaderboard.evidence_checks import evidence_problem, probe_problem
from leaderboard.results_evidence import PROBE_COLUMNS

EVIDENCE_COLUMNS = PROBE_COLUMNS  # the results page's columns: one list for the docs and the page


def checked(result: dict) -> dict:
    """``result`` when it agrees with itself (``leaderboard.evidence_checks``); ValueError naming the
    key otherwise: its numbers would go into the docs as they stand."""
    if problem := evidence_problem(result):
        raise ValueError(problem)
    return result


def dmc_evidence_table(result: dict, name: str = "dmc_evidence_10k") -> str:
    """Per paper task and agent of the result file ``name``: finished seeds, final return beside
    the random policy's, the non-linear probe's R2s and the reconstruction numbers (mean ± std
    over the finished seeds), and the wall-clock and CPU minutes a run took."""
    settings = checked(result)["settings"]
    lines = [
        f"{text(settings['steps'])} env steps, {code(settings['agent_preset'], in_table=False)} preset, an evaluation "
        f"every {text(settings['eval_every'])} env steps of {text(settings['eval_episodes'])} test episodes, "
        f"{text(settings['probe_episodes'])} probe episodes; seeds {text(_seeds_label(settings['seeds']))}; – = no "
        "finished run "
        "or not drawn by the agent's model. Minutes: wall-clock of a run's training and evaluations on the "
        "machine named below, shared with one or two other runs and paused while benchmarks ran, so an "
        "upper bound on a run's cost, not a speed. CPU minutes: the CPU time of the run's own process "
        "(training and evaluations, summed over resumes), what a run costs; – for runs begun "
        'before it was counted, "n of m": over the n runs that have it.',
    ]
    for env_id, env in result["envs"].items():
        by_agent: dict[str, list[dict]] = {}
        for run in env["runs"]:
            by_agent.setdefault(run["agent"], []).append(run)
        rows = []
        for agent, runs in by_agent.items():
            done = [r for r in runs if r["state"] == "done"]
            probes = [r["probe"] for r in done if r["probe"].get("supported")]
            returns = [number(r, "final_return") for r in done]
            cells = [code(agent), f"{len(done)} of {len(runs)}", _mean_std(returns, 1)]
            for _, key, digits in EVIDENCE_COLUMNS:
                values = present(probes, key)
                # A mean over fewer runs than the row's seeds says so (as the CPU minutes do).
                fewer = f" ({len(values)} of {len(done)})" if 0 < len(values) < len(done) else ""
                cells.append(_mean_std(values, digits) + fewer)
            minutes = [seconds / 60 for seconds in present(done, "train_and_eval_seconds") if seconds]
            cells.append(_mean_std(minutes, 0))
            cpu = [seconds / 60 for seconds in present(done, "cpu_seconds")]
            counted = f" ({len(cpu)} of {len(done)})" if cpu and len(cpu) < len(done) else ""
            cells.append(_mean_std(cpu, 0) + counted)
            rows.append(cells)
        headers = ["agent", "seeds done", "final return", *(name for name, _, _ in EVIDENCE_COLUMNS), "minutes",
                   "CPU minutes"]  # fmt: skip
        lines += ["", f"{code(env_id, in_table=False)}:", "", *_rows(headers, rows)]
        if ref := env.get("pixel_reference"):
            lines += ["", f"The same probes from the observation itself ({number(ref, 'pixel_features'):.0f} "
                      f"mean-pooled pixels of one frame, {number(ref, 'episodes'):.0f} test episodes of uniformly "
                      f"random actions): state {number(ref, 'mlp_r2_state_from_pixels'):.2f}, noise "
                      f"{number(ref, 'mlp_r2_noise_from_pixels'):.2f} (linear: "
                      f"{number(ref, 'r2_state_from_pixels'):.2f}, {number(ref, 'r2_noise_from_pixels'):.2f}); "
                      f"{_best_latents(env)}."]  # fmt: skip
    done = [r for env in result["envs"].values() for r in env["runs"] if r["state"] == "done"]
    counted = present(done, "cpu_seconds")
    # What training an agent costs: the random policy's runs (evaluations only) are not in the range.
    agents = [seconds / 60 for seconds in present([r for r in done if r["agent"] != "random"], "cpu_seconds")]
    if counted:
        per_run = f", {min(agents):.0f} to {max(agents):.0f} CPU minutes an agent's run" if agents else ""
        lines += ["", f"CPU time of the {len(counted)} of {len(done)} finished runs that counted it: "
                  f"{sum(counted) / 3600:.1f} CPU-hours in all{per_run}."]  # fmt: skip
    probing = [seconds / 60 for seconds in present([r["probe"] for r in done], "probe_cpu_seconds")]
    if probing:
        lines += ["", f"The probe of a finished run ({text(settings['probe_episodes'])} episodes, the reconstruction "
                  f"numbers and the grid; {len(probing)} runs that counted it): {min(probing):.1f} to "
                  f"{max(probing):.1f} CPU minutes."]  # fmt: skip
    if counted and (estimate := set_cpu_seconds(result)):
        cores = number(result["machine"], "cores")
        lines += ["", f"The whole set at those costs (a run that did not count it at its agent's mean on the task, "
                  f"else over the tasks, else at every counted run's mean; with the probes): about "
                  f"{estimate / 3600:.0f} CPU-hours, "
                  f"{estimate / 3600 / cores:.0f} hours of the machine's {text(cores)} cores."]  # fmt: skip
    lines += ["", _measured(name, result)]
    return "\n".join(lines)


def set_cpu_seconds(result: dict) -> float:
    """The CPU seconds of every run of ``result``'s set, finished or not, and of its probe: a cost
    not counted (a run not finished, or begun before costs were counted) taken as the mean of its
    agent's counted ones on the same task, else on all tasks, else, for an agent with no finished
    run, of every counted run (0 if none)."""
    every = [r for e in result["envs"].values() for r in e["runs"]]
    finished_agents = {r["agent"] for r in every if r["state"] == "done"}

    def cost(env: dict, run: dict, read) -> float:
        if (own := read(run)) is not None:
            return own
        for runs in (env["runs"], every):
            known = [v for r in runs if r["agent"] == run["agent"] and (v := read(r)) is not None]
            if known:
                return float(np.mean(known))
        # An agent with no finished run yet: at every counted run's mean (an agent that finished
        # runs without the cost, such as the random policy's probe, costs nothing there).
        known = [v for r in every if (v := read(r)) is not None]
        return float(np.mean(known)) if known and run["agent"] not in finished_agents else 0.0

    def training(run: dict) -> float | None:
        return optional_number(run, "cpu_seconds") if run["state"] == "done" else None

    def probing(run: dict) -> float | None:
        return optional_number(run["probe"], "probe_cpu_seconds") if run["state"] == "done" else None

    runs = [(env, run) for env in result["envs"].values() for run in env["runs"]]
    return sum(cost(env, run, training) + cost(env, run, probing) for env, run in runs)


def _best_latents(env: dict) -> str:
    """The highest mean non-linear R2 of the state and of the noise over the agents and latents of
    one env's finished runs, with the agent and latent it is from: each mean over the seeds every
    compared latent has (so a seed one agent lacks cannot decide), or over each one's own seeds
    when they share none; the seeds named when the agents' differ."""
    best = []
    for target in ("state", "noise"):
        by_latent: dict[tuple[str, str], dict] = {}
        for agent in dict.fromkeys(run["agent"] for run in env["runs"]):
            runs = [r for r in env["runs"] if r["agent"] == agent and r["state"] == "done"]
            for part in ("s", "z"):
                key = f"mlp_r2_{target}_from_{part}"
                values = {r["seed"]: value for r in runs if (value := optional_number(r["probe"], key)) is not None}
                if values:
                    by_latent[(agent, part)] = values
        if not by_latent:
            continue
        shared = set.intersection(*(set(values) for values in by_latent.values()))
        means = {latent: float(np.mean([v for seed, v in values.items() if seed in shared or not shared]))
                 for latent, values in by_latent.items()}  # fmt: skip
        (agent, part), value = max(means.items(), key=lambda item: item[1])
        note = ""
        if len({frozenset(values) for values in by_latent.values()}) > 1:
            seeds = shared or set(by_latent[(agent, part)])
            listed = ", ".join(text(seed) for seed in sorted(seeds))
            why = "the ones every agent has" if shared else "its own: the agents share none"
            note = f"; seed{'s' if len(seeds) > 1 else ''} {listed}, {why}"
        best.append(f"{target} {value:.2f} ({code(agent, in_table=False)}, {part}{note})")
    if not best:  # no agent's run of this env is probed yet
        return "no agent's latent is probed yet"
    return "the highest of an agent's latent above (mean over its seeds): " + ", ".join(best)


def probe_episodes_table(result: dict) -> str:
    """Per task and number of episodes of ``probe_episodes.json``: the probe's R2s from the
    observation's own pixels (``benchmarks/probe_episodes.py``)."""
    lines = ["| task | probe episodes (fitted on) | noise | noise, linear | state | state, linear |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for env_id, env in result["envs"].items():
        for n, fit in env["fits"].items():
            if problem := probe_problem(fit, f"envs.{env_id}.fits.{n}"):
                raise ValueError(problem)  # an R2 above 1, or more episodes fitted than held, is no fit
            lines.append(
                f"| {code(env_id)} | {text(n)} ({number(fit, 'fit_episodes'):.0f}) | "
                f"{number(fit, 'mlp_r2_noise_from_pixels'):.2f} | {number(fit, 'r2_noise_from_pixels'):.2f} | "
                f"{number(fit, 'mlp_r2_state_from_pixels'):.2f} | {number(fit, 'r2_state_from_pixels'):.2f} |"
            )
    lines += ["", _measured("probe_episodes", result)]
    return "\n".join(lines)


def dmc_visibility_table(result: dict) -> str:
    """Per paper task and world-model agent of ``dmc_evidence_10k.json``: how much of the frame the
    agent's own policy leaves in view on the reconstruction episodes (non-background pixels, mean
    ± std over the finished seeds), beside the same episodes' first frames, before any action, and
    how long the policy's action components stay at one bound there."""
    checked(result)
    keys = ("recon_foreground_share", "recon_foreground_share_at_reset", "recon_actions_at_one_bound")
    lines = ["Shares in percent: of the frame's pixels that are not background (the agent and the scene's "
             "structure), and of the steps an action component spends at the bound it visits more (100: a "
             "constant push):"]  # fmt: skip
    for env_id, env in result["envs"].items():
        by_agent: dict[str, list[dict]] = {}
        for run in env["runs"]:
            if run["state"] == "done" and all(key in run["probe"] for key in keys):
                by_agent.setdefault(run["agent"], []).append(run["probe"])
        rows = []
        for agent, probes in by_agent.items():
            shares = [[100 * number(p, key) for p in probes] for key in keys]
            ratios = [number(p, keys[0]) / number(p, keys[1]) for p in probes if number(p, keys[1])]
            cells = [_mean_std(shares[0], 2), _mean_std(shares[1], 2), _mean_std(ratios, 2), _mean_std(shares[2], 0)]
            rows.append([code(agent), str(len(probes)), *cells])
        headers = ["agent", "seeds", "in view, the policy's episodes", "in view, their first frames", "ratio",
                   "actions at one bound"]  # fmt: skip
        lines += ["", f"{code(env_id, in_table=False)}:", "", *_rows(headers, rows)]
    lines += ["", _measured("dmc_evidence_10k", result)]
    return "\n".join(lines)


def dmc_claims_table(
    result: dict, further: dict | None, later: dict | None = None, later_name: str = "dmc_evidence_50k"
) -> str:
    """The paper's claims against ``dmc_evidence_10k.json`` and, where there is one, the further
    seeds' ``dmc_evidence_10k_further.json``; with ``later`` (the file ``later_name``), a column
    of the verdicts at its budget beside. Verdicts by ``claim_verdict``; a claim whose agents the
    later set does not train says so (``verdict_at_budget``)."""
    for given in (result, further, later):
        if given is not None:
            checked(given)
    envs, sources = result["envs"], [_measured("dmc_evidence_10k", result)]
    if further is not None:
        envs = with_further_seeds(envs, further["envs"])
        sources.append(_measured("dmc_evidence_10k_further", further))
    steps = text(result["settings"]["steps"])
    headers = ["claim", f"at {steps} env steps, where learning has barely begun (mean over seeds 0-2, per task)"]
    if later is not None:
        headers.append(f"at {text(later['settings']['steps'])} env steps")
        sources.append(_measured(later_name, later))
    rows = []
    for claim, left, right in CLAIMS:
        # The claims are ours; a verdict quotes the file's task names and seeds: escaped.
        cells = [claim, text(claim_verdict(envs, left, right))]
        if later is not None:
            cells.append(text(verdict_at_budget(later["envs"], left, right)))
        rows.append(cells)
    return "\n".join([*_rows(headers, rows), "", *sources])


def dmc_targets_table(result: dict, name: str = "dmc_evidence_10k") -> str:
    """The evidence set's targets on ``TARGET_TASK`` against the result file ``name`` (``target_rows``)."""
    # The targets are ours; what was measured and the verdict come from the file: escaped.
    targets = target_rows(checked(result)["envs"])
    rows = [[target, text(measured), text(verdict)] for target, measured, verdict in targets]
    header = (
        f"{TARGET_TASK}-diverse at {text(result['settings']['steps'])} env steps, mean over seeds 0-2, non-linear "
        "probe (the R2 targets: the best separating variant, each seed's R2 floored at 0 as in the separation):"
    )
    return "\n".join([header, "", *_rows(["target", "measured", "verdict"], rows), "", _measured(name, result)])


TRIAL_COLUMNS = (
    ("state from s", "mlp_r2_state_from_s", 2), ("state from z", "mlp_r2_state_from_z", 2),
    ("noise from z", "mlp_r2_noise_from_z", 2), ("noise from s", "mlp_r2_noise_from_s", 2),
    ("mask IoU", "recon_mask_iou", 2), ("mask mean", "recon_mask_mean", 2),
    ("agent MSE, state image", "recon_mse_agent_from_state_image", 3),
    ("agent MSE, noise image", "recon_mse_agent_from_noise_image", 3),
    ("agent MSE, mean render", "recon_mse_agent_from_mean_render", 3),
)  # fmt: skip


def _number(probe: dict, key: str, digits: int) -> str:
    """A probe's number to ``digits``; – for one it lacks or could not compute (null or NaN)."""
    value = optional_number(probe, key)
    return "–" if value is None else f"{value:.{digits}f}"


def paper_objective_table(result: dict) -> str:
    """The trials of ``paper_objective_tuning.json``: the paper's knobs alone, then each borrowed
    term added alone; the targets met and the margin that ranks trials with as many (the two "at
    most" targets are met by a latent that holds nothing), ``TRIAL_COLUMNS`` and the return; then the best trial's
    runs on more seeds and the other task, where there are any."""
    settings, borrowed = result["settings"], set(result.get("borrowed", []))
    if result["best"] not in result["trials"]:
        raise ValueError(f"best is {str(result['best'])[:40]!r}, no trial of the file")
    for name, trial in result["trials"].items():
        if problem := probe_problem(trial["probe"], f"trials.{name}", count(settings, "steps")):
            raise ValueError(problem)
    lines = [
        f"{code(settings['env'], in_table=False)}, seed {text(settings['seed'])}, {count(settings, 'steps')} env "
        f"steps, `debug` preset, probes on {text(settings['probe_episodes'])} test episodes; best of the paper's "
        f"knobs alone: {code(result['best'], in_table=False)}.",
        "",
    ]
    rows = []
    for name, trial in result["trials"].items():
        probe = trial["probe"]
        knobs = ", ".join(text(f"{k}={v}") for k, v in trial["overrides"].items()) or "the paper's (alpha 1, beta 0.25)"
        rows.append([
            code(name) + (" (borrowed term)" if name in borrowed else ""), knobs,
            f"{text(trial['targets_met'])} of {len(result['targets'])}", f"{number(trial, 'margin'):.2f}",
            *(_number(probe, key, digits) for _, key, digits in TRIAL_COLUMNS),
            f"{number(trial, 'final_return'):.1f}",
        ])  # fmt: skip
    headers = ["trial", "knobs", "targets met", "margin", *(name for name, _, _ in TRIAL_COLUMNS), "final return"]
    lines += _rows(headers, rows)
    confirmation = result.get("confirmation") or {}
    if confirmation:
        picked = f"seed {text(settings['seed'])} of {code(settings['env'], in_table=False)}"
        lines += ["", f"{code(result['best'], in_table=False)} on more seeds and the other task (mean ± std over the "
                      f"seeds in; {picked} is the run it was picked on):", ""]  # fmt: skip
        rows = []
        for env_id, seeds in confirmation.items():
            trials = list(seeds.values())
            cells = [_mean_std(present([t["probe"] for t in trials], key), digits) for _, key, digits in TRIAL_COLUMNS]
            rows.append([code(env_id), ", ".join(map(text, seeds)), *cells,
                         _mean_std([number(t, "final_return") for t in trials], 1)])  # fmt: skip
        lines += _rows(["env", "seeds", *headers[4:]], rows)
    return "\n".join([*lines, "", _measured("paper_objective_tuning", result)])


CHAIN_KEYS = {"mlp_r2_state_from_s", "mlp_r2_state_from_z", "mlp_r2_noise_from_s", "mlp_r2_noise_from_z",
              "recon_mask_iou", "recon_mse_observation"}  # fmt: skip
CHAIN_COLUMNS = tuple(column for column in EVIDENCE_COLUMNS if column[1] in CHAIN_KEYS)


def tia_to_ours_table(name: str, result: dict) -> str:
    """Per link of ``benchmarks/tia_to_ours.py``'s chain: what it changes, its finished seeds, the
    final return, the non-linear probe and the reconstruction numbers (mean ± std over its seeds),
    the CPU minutes of a run; then the break the file names."""
    settings = result["settings"]
    lines = [
        f"{code(settings['env'], in_table=False)}, {code(settings['preset'], in_table=False)} preset, "
        f"{text(settings['steps'])} env steps, an evaluation every {text(settings['eval_every'])} of "
        f"{text(settings['eval_episodes'])} test episodes, probes on {text(settings['probe_episodes'])} test "
        f"episodes; seeds {text(_seeds_label(settings['seeds']))}; each link changes one thing against the row "
        "above it.",
        "",
    ]
    body = []
    for index, (link, entry) in enumerate(result["links"].items()):
        runs = list(entry["seeds"].values())
        probes = [run["probe"] for run in runs]
        cells = [text(index), code(link), text(entry["change"]), text(len(runs)),
                 _mean_std([number(run, "final_return") for run in runs], 1)]  # fmt: skip
        for _, key, digits in CHAIN_COLUMNS:
            cells.append(_mean_std(present(probes, key), digits))
        cpu = [seconds / 60 for seconds in present(runs, "cpu_seconds")]
        cells.append(_mean_std(cpu, 0))
        body.append(cells)
    headers = ["", "link", "change", "seeds", "final return", *[c[0] for c in CHAIN_COLUMNS], "CPU minutes"]
    found = result.get("break")
    finished = [link for link in result["links"].values() if link.get("seeds")]
    seeds = found.get("seeds") if found is not None else None
    compared = f" (seeds {', '.join(text(seed) for seed in seeds)})" if isinstance(seeds, list) and seeds else ""
    verdict = (
        (
            "No two links have finished seeds yet."
            if len(finished) < 2
            else "No link's mean return falls below the link before it, on the seeds both have finished."
        )
        if found is None
        else "The largest fall of the mean return between neighbours, on the seeds both have finished: "
        f"{code(found['link'], in_table=False)} ({text(found['change'])}), {number(found, 'drop'):.1f} below "
        f"{code(found['after'], in_table=False)}{compared}."
    )
    return "\n".join([*lines, *_rows(headers, body), "", verdict, "", _measured(name, result)])
