"""The DMC evidence set's result files (``benchmarks/disentanglement.py --results``) as a
leaderboard: per task a table of agents (final return, mean ± std over the finished seeds, beside
the random policy's on the same seeds; seeds done; cost) and one of their probes and
reconstruction numbers, the rliable aggregates over the tasks, the paper's claims with what the
runs say of each (``leaderboard.claims``, a further-seeds file's runs included) and the targets.
Also the paper-objective trials (``benchmarks/tune_paper_objective.py``).

Every number is computed here from the file: nothing is typed in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from leaderboard import aggregates, claims, metrics, plots
from leaderboard.results_compact import column, compact_table, settings
from leaderboard.web import aggregates_html, escape, text_table

PROBE_COLUMNS = (
    ("state from s", "mlp_r2_state_from_s", 2), ("state from z", "mlp_r2_state_from_z", 2),
    ("noise from s", "mlp_r2_noise_from_s", 2), ("noise from z", "mlp_r2_noise_from_z", 2),
    ("agent MSE, state image", "recon_mse_agent_from_state_image", 3),
    ("agent MSE, noise image", "recon_mse_agent_from_noise_image", 3),
    ("agent MSE, mean render", "recon_mse_agent_from_mean_render", 3),
    ("video MSE, state image", "recon_mse_video_from_state_image", 3),
    ("video MSE, noise image", "recon_mse_video_from_noise_image", 3),
    ("video MSE, mean frame", "recon_mse_video_from_mean_frame", 3),
    ("mask IoU", "recon_mask_iou", 2), ("mask mean", "recon_mask_mean", 2),
    ("image MSE", "recon_mse_observation", 3),
)  # fmt: skip
"""(header, probe key, digits): the non-linear probe's R2s, then the reconstruction numbers."""
PIXEL_COLUMNS = (
    ("state", "mlp_r2_state_from_pixels"), ("noise", "mlp_r2_noise_from_pixels"),
    ("state, linear", "r2_state_from_pixels"), ("noise, linear", "r2_noise_from_pixels"),
)  # fmt: skip
MIN_SEEDS = 3
"""Finished seeds an agent needs on every task to enter the aggregates: a bootstrap over fewer
runs per task is no interval."""
EVIDENCE_SETTINGS = settings(
    column("env steps", "settings", "steps"), column("preset", "settings", "agent_preset"),
    column("an evaluation every (env steps)", "settings", "eval_every"),
    column("test episodes per evaluation", "settings", "eval_episodes"),
    column("probe episodes", "settings", "probe_episodes"), column("seeds", "settings", "seeds"),
)  # fmt: skip


def is_evidence(result: dict[str, Any]) -> bool:
    """Whether ``result`` has the evidence set's shape: env id -> runs of agents and seeds."""
    envs = result.get("envs")
    return isinstance(envs, dict) and bool(envs) and all(
        isinstance(env, dict) and isinstance(env.get("runs"), list)
        and all(isinstance(run, dict) and {"agent", "seed", "state"} <= set(run) for run in env["runs"])
        for env in envs.values()
    )  # fmt: skip


def is_tuning(result: dict[str, Any]) -> bool:
    return isinstance(result.get("trials"), dict) and isinstance(result.get("targets"), dict)


def mean_std_text(values: list[float], digits: int) -> str:
    """Mean ± sample std over seeds (``metrics.mean_std``); one seed: the value alone; none: –."""
    if not values:
        return "–"
    mean, std = metrics.mean_std(np.asarray(values, dtype=np.float64))
    return f"{mean:.{digits}f} ± {std:.{digits}f}" if len(values) > 1 else f"{mean:.{digits}f}"


def by_agent(env: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Agent -> its runs, in the file's order."""
    found: dict[str, list[dict[str, Any]]] = {}
    for run in env["runs"]:
        found.setdefault(str(run["agent"]), []).append(run)
    return found


def _done(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in runs if r["state"] == "done" and isinstance(r.get("final_return"), int | float)]


def seed_curve(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean, min and max over the finished runs' curves at each env step every one of them has."""
    curves = [dict(map(tuple, run["curve"])) for run in _done(runs) if isinstance(run.get("curve"), list)]
    steps = sorted(set.intersection(*(set(curve) for curve in curves))) if curves else []
    table = np.array([[curve[step] for step in steps] for curve in curves], dtype=float)
    seeds = [run["seed"] for run in _done(runs) if isinstance(run.get("curve"), list)]
    return {
        "env_steps": steps,
        "mean": table.mean(0).tolist() if steps else [],
        "min": table.min(0).tolist() if steps else [],
        "max": table.max(0).tolist() if steps else [],
        "seeds": seeds,
    }


def returns_table(env_id: str, env: dict[str, Any]) -> str:
    """A row per agent: seeds done, final return, the random policy's on the same seeds, minutes."""
    agents = by_agent(env)
    random = {r["seed"]: r["final_return"] for r in _done(agents.get("random", []))}
    rows = []
    for agent, runs in agents.items():
        done = _done(runs)
        same = [random[r["seed"]] for r in done if r["seed"] in random] if agent != "random" else []
        minutes = [r["train_and_eval_seconds"] / 60 for r in done if r.get("train_and_eval_seconds")]
        cpu = [r["cpu_seconds"] / 60 for r in done if isinstance(r.get("cpu_seconds"), int | float)]
        counted = f" ({len(cpu)} of {len(done)})" if cpu and len(cpu) < len(done) else ""
        rows.append([
            (agent, {"data-agent": agent}), f"{len(done)} of {len(runs)}",
            mean_std_text([r["final_return"] for r in done], 1), mean_std_text(same, 1),
            mean_std_text(minutes, 0), mean_std_text(cpu, 0) + counted,
        ])  # fmt: skip
    headers = ["agent", "seeds done", "final return", "random policy, same seeds", "minutes", "CPU minutes"]
    return text_table(headers, rows, {"class": "returns", "data-env": env_id})


def probe_table(env_id: str, env: dict[str, Any]) -> str:
    """Two tables of a row per agent over its finished seeds: the probe's R2s, then the
    reconstruction numbers; then the same probes from the frame's own pixels, where the file has them."""
    r2 = [column for column in PROBE_COLUMNS if column[1].startswith("mlp_r2")]
    html = ""
    for kind, columns, first in (("probes", r2, "seeds probed"), ("reconstruction", PROBE_COLUMNS[len(r2) :], "")):
        rows = []
        for agent, runs in by_agent(env).items():
            done = _done(runs)
            probes = [r["probe"] for r in done if isinstance(r.get("probe"), dict) and r["probe"].get("supported")]
            cells = [
                mean_std_text([p[k] for p in probes if isinstance(p.get(k), int | float)], d) for _, k, d in columns
            ]
            rows.append([(agent, {"data-agent": agent}), *([str(len(probes))] if first else []), *cells])
        headers = ["agent", *([first] if first else []), *(name for name, _, _ in columns)]
        html += text_table(headers, rows, {"class": kind, "data-env": env_id})
    if isinstance(ref := env.get("pixel_reference"), dict):
        cells = [f"{ref[key]:.2f}" if isinstance(ref.get(key), int | float) else "–" for _, key in PIXEL_COLUMNS]
        episodes = f"{ref['episodes']:.0f}" if isinstance(ref.get("episodes"), int | float) else "–"
        headers = ["the same probes from the frame's own pixels", *(h for h, _ in PIXEL_COLUMNS), "episodes"]
        rows = [["uniformly random actions", *cells, episodes]]
        html += text_table(headers, rows, {"class": "pixels", "data-env": env_id})
    return html


def aggregates_block(envs: dict[str, Any], figure: Path, reps: int) -> str:
    """rliable's aggregates over the tasks, of the agents with ``MIN_SEEDS`` finished seeds on each."""
    scores: dict[tuple[str, str], list[float]] = {}
    tops = set()
    for env_id, env in envs.items():
        length = (env.get("env_kwargs") or {}).get("episode_length")
        top = metrics.max_return(env_id, length if isinstance(length, int) else None)
        tops.add(top)
        for agent, runs in by_agent(env).items():
            done = sorted(_done(runs), key=lambda r: r["seed"])
            scores[(agent, claims.task_of(env_id))] = [r["final_return"] / (top or 1.0) for r in done]
    few = sorted({agent for (agent, _), values in scores.items() if len(values) < MIN_SEEDS})
    kept = {key: values for key, values in scores.items() if key[0] not in few}
    notes = [f"{agent}: fewer than {MIN_SEEDS} finished seeds on some task; left out" for agent in few]
    unit = "return / 1000" if tops == {1000.0} else "return / maximum return"
    result = aggregates.from_scores(kept, unit, reps, notes, bounded=None not in tops) if kept else None
    if result is None:
        return f'<p class="note">No aggregates: no agent has {MIN_SEEDS} finished seeds on every task.</p>'
    path = plots.interval_plot(result, figure)
    return aggregates_html(result, f"assets/{path.name}")


def claims_block(envs: dict[str, Any]) -> str:
    """The paper's claims and what the runs say of each, by ``claims.claim_verdict``."""
    rows = []
    for claim, left, right in claims.CLAIMS:
        verdict, _, values = claims.claim_verdict(envs, left, right).partition(" (")
        rows.append([claim, verdict, values.removesuffix(")")])
    seeds, further = (", ".join(map(str, s)) for s in (claims.CLAIM_SEEDS, claims.FURTHER_SEEDS))
    header = f"the runs (mean over seeds {seeds} on {', '.join(claims.CLAIM_TASKS)}; then seeds {further})"
    return text_table(["claim", "verdict", header], rows, {"class": "claims"})


def targets_block(envs: dict[str, Any]) -> str:
    """The set's targets on ``claims.TARGET_TASK`` (``claims.target_rows``)."""
    if not any(claims.task_of(env_id) == claims.TARGET_TASK for env_id in envs):
        return f'<p class="note">No targets: the file has no {escape(claims.TARGET_TASK)} runs.</p>'
    rows = [list(row) for row in claims.target_rows(envs)]
    note = (
        f"<p>On {escape(claims.TARGET_TASK)}, mean over seeds {', '.join(map(str, claims.CLAIM_SEEDS))}, non-linear "
        "probe; the R2 targets are the best separating variant's, each seed's R2 floored at 0.</p>"
    )
    return note + text_table(["target", "measured", "verdict"], rows, {"class": "targets"})


def evidence_section(result: dict[str, Any], index: int, assets: Path, reps: int, joins: dict[str, Any]) -> str:
    """The whole section of one evidence file. ``joins``: how it meets the other evidence files:
    ``further`` (name -> result: files of more seeds whose runs join its claims) or ``base`` (the
    name of the file whose claims its runs join)."""
    envs = result["envs"]
    parts = [compact_table(result, EVIDENCE_SETTINGS)] if isinstance(result.get("settings"), dict) else []
    panels = {
        env_id: {agent: seed_curve(runs) for agent, runs in by_agent(env).items()} for env_id, env in envs.items()
    }
    figure = plots.seed_curves(panels, assets / f"r{index}_curves.png")
    if figure is not None:
        parts.append(f'<figure><img src="assets/{figure.name}" alt="learning curves of the finished runs"></figure>')
    for env_id, env in envs.items():
        parts += [f"<h3>{escape(env_id)}</h3>", returns_table(env_id, env), probe_table(env_id, env)]
    parts += ["<h3>Aggregates over the tasks</h3>", aggregates_block(envs, assets / f"r{index}_aggregates.png", reps)]
    if joins.get("base"):
        base = escape(joins["base"])
        parts.append(f'<p class="note">Further seeds of {base}: their runs join that section\'s claims.</p>')
        return "".join(parts)
    merged, note = envs, ""
    for name, further in joins.get("further", {}).items():
        try:
            merged = claims.with_further_seeds(merged, further["envs"])
            note += f"<p>With the runs of {escape(name)}.</p>"
        except ValueError as error:
            note += f'<p class="note">{escape(name)} not joined: {escape(error)}</p>'
    parts += ["<h3>The paper's claims</h3>", note, claims_block(merged), "<h3>Targets</h3>", targets_block(envs)]
    return "".join(parts)


TRIAL_COLUMNS = (
    ("state from s", "mlp_r2_state_from_s", 2), ("state from z", "mlp_r2_state_from_z", 2),
    ("noise from z", "mlp_r2_noise_from_z", 2), ("noise from s", "mlp_r2_noise_from_s", 2),
    ("mask IoU", "recon_mask_iou", 2), ("mask mean", "recon_mask_mean", 2),
    ("agent MSE, state image", "recon_mse_agent_from_state_image", 3),
    ("agent MSE, noise image", "recon_mse_agent_from_noise_image", 3),
    ("agent MSE, mean render", "recon_mse_agent_from_mean_render", 3),
)  # fmt: skip
TUNING_SETTINGS = settings(
    column("env", "settings", "env"), column("seed", "settings", "seed"), column("env steps", "settings", "steps"),
    column("probe episodes", "settings", "probe_episodes"), column("best of the paper's knobs alone", "best"),
)  # fmt: skip


def _number(value: Any, digits: int) -> str:
    return f"{value:.{digits}f}" if isinstance(value, int | float) else "–"


def tuning_section(result: dict[str, Any]) -> str:
    """The paper-objective trials: the targets, then a row per trial (targets met, the margin that
    ranks trials with as many, the probe's numbers and the return), then the best trial's runs on
    more seeds where there are any."""
    targets = [
        [key, "at least" if at_least else "at most", f"{threshold:g}"]
        for key, (threshold, at_least) in result["targets"].items()
    ]
    borrowed = set(result.get("borrowed") or [])
    rows = []
    for name, trial in result["trials"].items():
        probe = trial.get("probe") or {}
        knobs = ", ".join(f"{k}={v}" for k, v in (trial.get("overrides") or {}).items()) or "the paper's"
        rows.append([
            (name + (" (borrowed term)" if name in borrowed else ""), {"data-trial": name}), knobs,
            f"{trial['targets_met']} of {len(result['targets'])}", _number(trial.get("margin"), 2),
            *(_number(probe.get(key), digits) for _, key, digits in TRIAL_COLUMNS),
            _number(trial.get("final_return"), 1),
        ])  # fmt: skip
    headers = ["trial", "knobs", "targets met", "margin", *(h for h, _, _ in TRIAL_COLUMNS), "final return"]
    parts = [
        compact_table(result, TUNING_SETTINGS),
        text_table(["target (probe key)", "direction", "threshold"], targets, {"class": "tuning-targets"}),
        text_table(headers, rows, {"class": "trials"}),
    ]
    confirmation = result.get("confirmation") or {}
    if confirmation:
        rows = []
        for env_id, seeds in confirmation.items():
            trials = list(seeds.values())
            cells = [
                mean_std_text([t["probe"][k] for t in trials if isinstance(t["probe"].get(k), int | float)], d)
                for _, k, d in TRIAL_COLUMNS
            ]
            rows.append([env_id, ", ".join(seeds), *cells, mean_std_text([t["final_return"] for t in trials], 1)])
        parts += [
            f"<h3>{escape(result.get('best'))} on more seeds and the other task</h3>",
            text_table(["env", "seeds", *headers[4:]], rows, {"class": "confirmation"}),
        ]
    return "".join(parts)
