"""The docs' tables that repeat the code or a committed result, generated.

    python scripts/doc_tables.py          # rewrite every generated table in place
    python scripts/doc_tables.py --check  # exit 1 when a table is not the generated one

Each table sits between ``<!-- generated: NAME ... -->`` and ``<!-- end: NAME -->`` in its file:
the README's task table from the registry (``noisy_control.registry.TABLE``), the harness's
protocol presets, and each benchmark's table from its file in ``benchmarks/results/`` (behaviour
checks, env, RoboDesk, evaluation and agent speed, cold starts, parameter counts), each with the
commit, date and machine it was measured on.
``tests/test_doc_tables.py`` fails when a table differs from what this script writes.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from noisy_control import registry

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper_claims import CLAIMS, TARGET_TASK, claim_verdict, target_rows, with_further_seeds

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _camera(entries: list[registry.TaskEntry]) -> str:
    """The domain's default camera, and the tasks that use another one."""
    cameras = {entry.kwargs["task"]: entry.kwargs["camera_id"] for entry in entries}
    common = collections.Counter(cameras.values()).most_common(1)[0][0]
    others = [f"{task}: {camera}" for task, camera in cameras.items() if camera != common]
    return f"{common} ({', '.join(others)})" if others else str(common)


def task_table() -> str:
    """The Markdown table of every registered task: DMC by domain, then the other suites."""
    by_domain: dict[str, list[registry.TaskEntry]] = {}
    for entry in registry.entries("dmc"):
        by_domain.setdefault(entry.kwargs["domain"], []).append(entry)
    variants = ", ".join(f"`{v}`" for v in registry.VARIANTS)
    lines = [
        f"IDs are `{{namespace}}/{{Task}}-{{variant}}-v{registry.VERSION}`, variants {variants}; "
        "**bold**: the paper's six tasks (tag `paper`), also registered as "
        f"{', '.join(f'`{v}`' for v in registry.DISTRACTING_VARIANTS)} (every noise axis at the level, "
        "[docs/noisydmc.md](docs/noisydmc.md#noise-beyond-the-background-camera-colour-jitter-sensor)); "
        "each task links a picture (noiseless, diverse, the background rule's classes).",
        "",
        "| namespace | domain | camera | tasks |",
        "|---|---|---|---|",
    ]
    for domain, entries in by_domain.items():
        tasks = []
        for entry in entries:
            link = f"[{entry.name}](assets/tasks/{entry.name}.png)"
            tasks.append(f"**{link}**" if "paper" in entry.tags else link)
        lines.append(f"| NoisyDMC | `{domain}` | {_camera(entries)} | {', '.join(tasks)} |")
    for entry in registry.TABLE:
        if "dmc" not in entry.tags:
            size = entry.kwargs["size"]
            lines.append(f"| {entry.namespace} | | | `{entry.name}` ({size}x{size}x3): {entry.description} |")
    return "\n".join(lines)


def behaviour_table() -> str:
    """One row per behaviour check in ``benchmarks/results/behaviour_*.json``."""
    lines = [
        "| check | agents | overrides | tolerance | same | baseline commit | measured on |",
        "|---|---|---|---|---|---|---|",
    ]
    for path in sorted(RESULTS.glob("behaviour_*.json")):
        result = json.loads(path.read_text(encoding="utf-8"))
        agents = result["agents"]
        same = sum(1 for outcome in agents.values() if outcome["same"])
        tolerance = "bit for bit" if result["rtol"] == 0 else f"rtol {result['rtol']:g}"
        lines.append(
            f"| [{path.stem}](../benchmarks/results/{path.name}) | {', '.join(agents)} | "
            f"{' '.join(result['overrides'])} | {tolerance} | {same} of {len(agents)} | "
            f"{(result.get('baseline_commit') or '?')[:7]} | {result['commit'][:7]}, {result['date'][:10]} |"
        )
    return "\n".join(lines)


def _rows(headers: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table's lines."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _read(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text(encoding="utf-8"))


def _measured(name: str, result: dict) -> str:
    machine = result["machine"]
    return (
        f"From [`{name}.json`](../benchmarks/results/{name}.json): `{result['command']}` on "
        f"{result['commit'][:7]}{' with uncommitted changes' if result.get('dirty') else ''}, "
        f"{result['date'][:10]}, {machine['cpu']} ({machine['cores']} cores)."
    )


def env_speed_table() -> str:
    """Decisions per second of each loop of ``benchmarks/env_speed.py`` and its ratio to the naive loop."""
    result = _read("env_speed")
    lines = [
        f"`{result['task']}`, 64x64, {result['decisions']} decisions per measurement, median of "
        f"{result['repeats']} interleaved repeats.",
        "",
        "| loop | decisions/s | vs the naive loop |",
        "|---|---|---|",
    ]
    for label, speed in result["median_decisions_per_second"].items():
        lines.append(f"| {label} | {speed:.1f} | {result['ratio_to_baseline'][label]:.2f}x |")
    reset = result["reset_ms"]
    lines += ["", "| every noise axis at hard (dynamic) / diverse alone | time per decision |", "|---|---|"]
    lines += [f"| {quality} | {cost:.3f}x |" for quality, cost in result.get("axes_cost", {}).items()]
    lines += [
        "",
        f"A reset takes {reset['noiseless']:.2f} ms noiseless and {reset['diverse']:.2f} ms diverse (which switches "
        f"video). {_measured('env_speed', result)}",
    ]
    return "\n".join(lines)


def cold_start_table() -> str:
    """Mean and largest reset times of ``benchmarks/cold_start.py``."""
    result = _read("cold_start")
    labels = {
        "cold_drawn_as_shown": "cold, frames drawn as shown (`LazyClip`)",
        "cold_whole_clip": "cold, whole clip generated first",
        "warm": "warm, clip cached",
    }
    rows = [
        [labels.get(name, name), f"{result['mean_reset_ms'][name]:.1f}", f"{max(times):.1f}"]
        for name, times in result["reset_ms"].items()
    ]
    lines = [f"`{result['env']}`, {result['resets']} resets each, on an empty clip cache.", ""]
    lines += [*_rows(["reset", "mean ms", "largest ms"], rows), "", _measured("cold_start", result)]
    return "\n".join(lines)


def robodesk_speed_table() -> str:
    """Steps per second of our RoboDesk tasks and robosuite's Lift, and their ratios."""
    result = _read("robodesk_speed")
    lines = [
        f"Medians of {result['rounds']} interleaved blocks of {result['steps']} steps.",
        "",
        "| render quality | env | steps/s | steps per CPU-second |",
        "|---|---|---|---|",
    ]
    for row in result["medians"]:
        lines.append(
            f"| {row['quality']} | {row['env']} | {row['steps_per_second']:.1f} | {row['steps_per_cpu_second']:.1f} |"
        )
    lines += ["", "| render quality | ratio | wall | CPU |", "|---|---|---|---|"]
    for row in result["ratios"]:
        ratio = f"{row['env']} / {row['baseline']}"
        lines.append(f"| {row['quality']} | {ratio} | {row['wall']:.2f}x | {row['cpu']:.2f}x |")
    lines += ["", _measured("robodesk_speed", result)]
    return "\n".join(lines)


def eval_speed_table() -> str:
    """One evaluation point serial and in parallel (``benchmarks/eval_speed.py``)."""
    result = _read("eval_speed")
    steps = result["episode_steps"] or "the env's"
    agree = "yes" if result["returns_agree"] else "no"
    return "\n".join(
        [
            "| env | agent | episodes x env steps | workers | serial s | parallel s | speed-up | per worker "
            "| returns agree (largest relative difference) |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| `{result['env']}` | `{result['agent']}` | {result['episodes']} x {steps} | {result['eval_workers']} | "
            f"{result['serial_seconds']:.1f} | {result['parallel_seconds']:.1f} | {result['speedup']:.2f}x | "
            f"{result['speedup_per_worker']:.2f} | {agree} ({result['largest_relative_difference']:.1e}) |",
            "",
            _measured("eval_speed", result),
        ]
    )


def agent_speed_table() -> str:
    """Time per update of every agent and its ratio to Dreamer's (``benchmarks/agent_speed.py``)."""
    result = _read("agent_speed")
    lines = [
        f"Paper presets, batch {result['batch_size']} x length {result['sequence_length']}, "
        f"{result['image_size']}x{result['image_size']}x3, {result['action_dims']} action dims, "
        f"{result['device']} ({result['precision']}, {result['threads']} torch threads); median of "
        f"{len(next(iter(result['agents'].values()))['times'])} interleaved updates.",
        "",
    ]
    rows = [
        [f"`{name}`", f"{values['seconds']:.3f}", f"{result['ratio_to_baseline'][name]:.2f}x"]
        for name, values in result["agents"].items()
    ]
    lines += [*_rows(["agent", "s per update", "vs `dreamer`"], rows), "", _measured("agent_speed", result)]
    return "\n".join(lines)


def parameter_table() -> str:
    """Parameter counts of every agent at its paper preset, from ``benchmarks/agent_speed.py``'s file."""
    result = _read("agent_speed")
    lines = ["| agent | world model | actor + value |", "|---|---|---|"]
    for name, values in result["agents"].items():
        lines.append(f"| `{name}` | {values['params'] / 1e6:.2f}M | {values['policy_params'] / 1e6:.2f}M |")
    lines += ["", _measured("agent_speed", result)]
    return "\n".join(lines)


EVIDENCE_COLUMNS = (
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


def _mean_std(values: list[float], digits: int) -> str:
    """Mean ± sample std over seeds (``leaderboard.metrics.mean_std``); one seed: the value alone."""
    from leaderboard.metrics import mean_std

    if not values:
        return "–"
    mean, std = mean_std(np.asarray(values))
    return f"{mean:.{digits}f} ± {std:.{digits}f}" if len(values) > 1 else f"{mean:.{digits}f}"


def dmc_evidence_table() -> str:
    """Per paper task and agent of ``dmc_evidence_10k.json``: finished seeds, final return beside
    the random policy's, the non-linear probe's R2s and the reconstruction numbers (mean ± std
    over the finished seeds), and the wall-clock and CPU minutes a run took."""
    result = _read("dmc_evidence_10k")
    settings = result["settings"]
    lines = [
        f"{settings['steps']} env steps, `{settings['agent_preset']}` preset, an evaluation every "
        f"{settings['eval_every']} env steps of {settings['eval_episodes']} test episodes, "
        f"{settings['probe_episodes']} probe episodes; seeds {_seeds_label(settings['seeds'])}; – = no finished run "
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
            cells = [f"`{agent}`", f"{len(done)} of {len(runs)}", _mean_std([r["final_return"] for r in done], 1)]
            for _, key, digits in EVIDENCE_COLUMNS:
                cells.append(_mean_std([p[key] for p in probes if isinstance(p.get(key), int | float)], digits))
            minutes = [r["train_and_eval_seconds"] / 60 for r in done if r.get("train_and_eval_seconds")]
            cells.append(_mean_std(minutes, 0))
            cpu = [r["cpu_seconds"] / 60 for r in done if r.get("cpu_seconds") is not None]
            counted = f" ({len(cpu)} of {len(done)})" if cpu and len(cpu) < len(done) else ""
            cells.append(_mean_std(cpu, 0) + counted)
            rows.append(cells)
        headers = ["agent", "seeds done", "final return", *(name for name, _, _ in EVIDENCE_COLUMNS), "minutes",
                   "CPU minutes"]  # fmt: skip
        lines += ["", f"`{env_id}`:", "", *_rows(headers, rows)]
        if ref := env.get("pixel_reference"):
            lines += ["", f"The same probes from the observation itself ({ref['pixel_features']:.0f} mean-pooled "
                      f"pixels of one frame, {ref['episodes']:.0f} test episodes of uniformly random actions): "
                      f"state {ref['mlp_r2_state_from_pixels']:.2f}, noise {ref['mlp_r2_noise_from_pixels']:.2f} "
                      f"(linear: {ref['r2_state_from_pixels']:.2f}, {ref['r2_noise_from_pixels']:.2f}); "
                      f"{_best_latents(env)}."]  # fmt: skip
    counted = [r["cpu_seconds"] for env in result["envs"].values() for r in env["runs"]
               if r["state"] == "done" and r.get("cpu_seconds") is not None]  # fmt: skip
    finished = sum(r["state"] == "done" for env in result["envs"].values() for r in env["runs"])
    if counted:
        lines += ["", f"CPU time of the {len(counted)} of {finished} finished runs that counted it: "
                  f"{sum(counted) / 3600:.1f} CPU-hours in all, {min(counted) / 60:.0f} to "
                  f"{max(counted) / 60:.0f} CPU minutes a run."]  # fmt: skip
    probing = [r["probe"]["probe_cpu_seconds"] / 60 for env in result["envs"].values() for r in env["runs"]
               if r["state"] == "done" and isinstance(r["probe"].get("probe_cpu_seconds"), float)]  # fmt: skip
    if probing:
        lines += ["", f"The probe of a finished run ({settings['probe_episodes']} episodes, the reconstruction "
                  f"numbers and the grid; {len(probing)} runs that counted it): {min(probing):.1f} to "
                  f"{max(probing):.1f} CPU minutes."]  # fmt: skip
    lines += ["", _measured("dmc_evidence_10k", result)]
    return "\n".join(lines)


def _best_latents(env: dict) -> str:
    """The highest mean non-linear R2 of the state and of the noise over the agents and latents of
    one env's finished runs (mean over each agent's seeds), with the agent and latent it is from."""
    from leaderboard.metrics import mean_std

    best = []
    for target in ("state", "noise"):
        means = {}
        for agent in dict.fromkeys(run["agent"] for run in env["runs"]):
            probes = [r["probe"] for r in env["runs"] if r["agent"] == agent and r["state"] == "done"]
            for part in ("s", "z"):
                values = [p[key] for p in probes if isinstance(p.get(key := f"mlp_r2_{target}_from_{part}"), float)]
                if values:
                    means[(agent, part)] = mean_std(np.asarray(values))[0]
        if means:
            (agent, part), value = max(means.items(), key=lambda item: item[1])
            best.append(f"{target} {value:.2f} (`{agent}`, {part})")
    return "the highest of an agent's latent above (mean over its seeds): " + ", ".join(best)


def probe_episodes_table() -> str:
    """Per task and number of episodes of ``probe_episodes.json``: the probe's R2s from the
    observation's own pixels (``benchmarks/probe_episodes.py``)."""
    result = _read("probe_episodes")
    lines = ["| task | probe episodes (fitted on) | noise | noise, linear | state | state, linear |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for env_id, env in result["envs"].items():
        for n, fit in env["fits"].items():
            lines.append(
                f"| `{env_id}` | {n} ({fit['fit_episodes']:.0f}) | {fit['mlp_r2_noise_from_pixels']:.2f} | "
                f"{fit['r2_noise_from_pixels']:.2f} | {fit['mlp_r2_state_from_pixels']:.2f} | "
                f"{fit['r2_state_from_pixels']:.2f} |"
            )
    lines += ["", _measured("probe_episodes", result)]
    return "\n".join(lines)


def dmc_visibility_table() -> str:
    """Per paper task and world-model agent of ``dmc_evidence_10k.json``: how much of the frame the
    agent's own policy leaves in view on the reconstruction episodes (non-background pixels, mean
    ± std over the finished seeds), beside the same episodes' first frames, before any action, and
    how long the policy's action components stay at one bound there."""
    result = _read("dmc_evidence_10k")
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
            shares = [[100 * p[key] for p in probes] for key in keys]
            ratios = [p[keys[0]] / p[keys[1]] for p in probes if p[keys[1]]]
            cells = [_mean_std(shares[0], 2), _mean_std(shares[1], 2), _mean_std(ratios, 2), _mean_std(shares[2], 0)]
            rows.append([f"`{agent}`", str(len(probes)), *cells])
        headers = ["agent", "seeds", "in view, the policy's episodes", "in view, their first frames", "ratio",
                   "actions at one bound"]  # fmt: skip
        lines += ["", f"`{env_id}`:", "", *_rows(headers, rows)]
    lines += ["", _measured("dmc_evidence_10k", result)]
    return "\n".join(lines)


# The claims' further seeds (3 and 4) of the agents concerned, a run of the same benchmark of its own.
FURTHER = "dmc_evidence_10k_further"


def _seeds_label(seeds: int | list[int]) -> str:
    """A result's ``settings.seeds``, a count (seeds 0 to count - 1) or the list itself."""
    seeds = list(range(seeds)) if isinstance(seeds, int) else seeds
    consecutive = len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1))
    return f"{seeds[0]}-{seeds[-1]}" if consecutive else ", ".join(map(str, seeds))


def dmc_claims_table() -> str:
    """The paper's claims against ``dmc_evidence_10k.json`` and, where it exists, the further
    seeds' ``dmc_evidence_10k_further.json``; verdicts by ``claim_verdict``."""
    result = _read("dmc_evidence_10k")
    envs, sources = result["envs"], [_measured("dmc_evidence_10k", result)]
    if (RESULTS / f"{FURTHER}.json").exists():
        further = _read(FURTHER)
        envs = with_further_seeds(envs, further["envs"])
        sources.append(_measured(FURTHER, further))
    rows = [[claim, claim_verdict(envs, left, right)] for claim, left, right in CLAIMS]
    return "\n".join([*_rows(["claim", "what the runs say (mean over seeds 0-2, per task)"], rows), "",
                      *sources])  # fmt: skip


def dmc_targets_table() -> str:
    """The evidence set's targets on ``TARGET_TASK`` against ``dmc_evidence_10k.json`` (``target_rows``)."""
    result = _read("dmc_evidence_10k")
    rows = [list(row) for row in target_rows(result["envs"])]
    header = (
        f"{TARGET_TASK}-diverse, mean over seeds 0-2, non-linear probe (the R2 targets: the best separating "
        "variant, each seed's R2 floored at 0 as in the separation):"
    )
    return "\n".join([header, "", *_rows(["target", "measured", "verdict"], rows), "",
                      _measured("dmc_evidence_10k", result)])  # fmt: skip


TRIAL_COLUMNS = (
    ("state from s", "mlp_r2_state_from_s", 2), ("state from z", "mlp_r2_state_from_z", 2),
    ("noise from z", "mlp_r2_noise_from_z", 2), ("noise from s", "mlp_r2_noise_from_s", 2),
    ("mask IoU", "recon_mask_iou", 2), ("mask mean", "recon_mask_mean", 2),
    ("agent MSE, state image", "recon_mse_agent_from_state_image", 3),
    ("agent MSE, noise image", "recon_mse_agent_from_noise_image", 3),
    ("agent MSE, mean render", "recon_mse_agent_from_mean_render", 3),
)  # fmt: skip


def _number(value: object, digits: int) -> str:
    """A probe's number to ``digits``; – for one it lacks or could not compute (None)."""
    return f"{value:.{digits}f}" if isinstance(value, int | float) else "–"


def paper_objective_table() -> str:
    """The trials of ``paper_objective_tuning.json``: the paper's knobs alone, then each borrowed
    term added alone; the targets met, ``TRIAL_COLUMNS`` and the return; then the best trial's
    runs on more seeds and the other task, where there are any."""
    result = _read("paper_objective_tuning")
    settings, borrowed = result["settings"], set(result.get("borrowed", []))
    lines = [
        f"`{settings['env']}`, seed {settings['seed']}, {settings['steps']} env steps, `debug` preset, probes on "
        f"{settings['probe_episodes']} test episodes; best of the paper's knobs alone: `{result['best']}`.",
        "",
    ]
    rows = []
    for name, trial in result["trials"].items():
        probe = trial["probe"]
        knobs = ", ".join(f"{k}={v}" for k, v in trial["overrides"].items()) or "the paper's (alpha 1, beta 0.25)"
        rows.append([
            f"`{name}`" + (" (borrowed term)" if name in borrowed else ""), knobs,
            f"{trial['targets_met']} of {len(result['targets'])}",
            *(_number(probe.get(key), digits) for _, key, digits in TRIAL_COLUMNS),
            f"{trial['final_return']:.1f}",
        ])  # fmt: skip
    headers = ["trial", "knobs", "targets met", *(name for name, _, _ in TRIAL_COLUMNS), "final return"]
    lines += _rows(headers, rows)
    confirmation = result.get("confirmation") or {}
    if confirmation:
        lines += ["", f"`{result['best']}` on more seeds and the other task (mean ± std over the seeds in; seed "
                      f"{settings['seed']} of `{settings['env']}` is the run it was picked on):", ""]  # fmt: skip
        rows = []
        for env_id, seeds in confirmation.items():
            trials = list(seeds.values())
            cells = [
                _mean_std([t["probe"][key] for t in trials if isinstance(t["probe"].get(key), int | float)], digits)
                for _, key, digits in TRIAL_COLUMNS
            ]
            rows.append([f"`{env_id}`", ", ".join(seeds), *cells, _mean_std([t["final_return"] for t in trials], 1)])
        lines += _rows(["env", "seeds", *headers[3:]], rows)
    return "\n".join([*lines, "", _measured("paper_objective_tuning", result)])


def protocol_table() -> str:
    """The harness's protocol presets (``leaderboard.harness.protocol.PROTOCOLS``)."""
    from leaderboard.harness.protocol import PROTOCOLS

    def short(n: int) -> str:
        return f"{n // 1_000_000}M" if n >= 1_000_000 else f"{n // 1_000}k" if n >= 1_000 else str(n)

    lines = [
        "| preset | env steps | eval every | episodes x env steps | seeds | agent preset | probe episodes "
        "| default envs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in PROTOCOLS.items():
        envs = ", ".join(f"`{e}`" for e in p.default_envs) or "suite `paper-diverse`"
        label = f"`{name}`" + (" (default)" if name == "paper" else "")
        lines.append(
            f"| {label} | {short(p.total_steps)} | {short(p.eval_every)} | {p.eval_episodes} x {p.episode_steps} | "
            f"{p.seeds} | {p.agent_preset} | {p.probe_episodes} | {envs} |"
        )
    return "\n".join(lines)


# (file, table name) -> the generator of its table
TABLES: dict[tuple[str, str], Callable[[], str]] = {
    ("README.md", "task table"): task_table,
    ("docs/development.md", "behaviour checks"): behaviour_table,
    ("docs/harness.md", "protocol presets"): protocol_table,
    ("docs/harness.md", "evaluation speed"): eval_speed_table,
    ("docs/noisydmc.md", "env speed"): env_speed_table,
    ("docs/noisydmc.md", "cold start"): cold_start_table,
    ("docs/robodesk.md", "robodesk speed"): robodesk_speed_table,
    ("docs/agents.md", "parameter counts"): parameter_table,
    ("docs/agents.md", "agent speed"): agent_speed_table,
    ("docs/agents.md", "dmc evidence"): dmc_evidence_table,
    ("docs/agents.md", "dmc visibility"): dmc_visibility_table,
    ("docs/agents.md", "probe episodes"): probe_episodes_table,
    ("docs/agents.md", "dmc claims"): dmc_claims_table,
    ("docs/agents.md", "dmc targets"): dmc_targets_table,
    ("docs/agents.md", "paper objective"): paper_objective_table,
}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- generated: {name} (scripts/doc_tables.py) -->", f"<!-- end: {name} -->"


def current_table(text: str, name: str) -> str | None:
    """The table ``name`` as it stands in a file's text (None without its markers)."""
    begin, end = markers(name)
    if begin not in text or end not in text:
        return None
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check (exit 1 when a table is stale)")
    args = parser.parse_args(argv)
    stale = []
    for (file, name), generate in TABLES.items():
        path = ROOT / file
        text = path.read_text(encoding="utf-8")
        current, table = current_table(text, name), generate()
        begin, end = markers(name)
        if current is None:
            print(f"{file} has no markers for {name!r} ({begin} ... {end})", file=sys.stderr)
            return 1
        if current == table:
            continue
        stale.append(f"{file}: {name}")
        if not args.check:
            before, rest = text.split(begin, 1)
            path.write_text(f"{before}{begin}\n{table}\n{end}{rest.split(end, 1)[1]}", encoding="utf-8")
    if stale and args.check:
        print(f"stale tables ({', '.join(stale)}): run python scripts/doc_tables.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
