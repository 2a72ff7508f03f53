"""The docs' tables of a run's cost and of learning on DMC, pure functions of their result files.

- ``run_profile_table``: ``benchmarks/run_profile.py``'s file: CPU milliseconds per env step of
  every world-model agent's training run, beside the baseline commit's measured in the same
  invocation, their ratio, the updates' share of the run and its largest phases.
- ``dmc_learning_table``: ``benchmarks/dmc_learning.py``'s file: each agent's return at each
  evaluation step (mean ± std over the seeds that reached it) beside DreamerV3's published mean
  at that step, their ratio against the target fraction, and the runs' CPU cost so far.
- ``trials_table``: trials of an agent's preset (one ``--set`` each, ``TRIALS``) side by side
  with one seed of the preset's own runs: the return at each evaluation step, and what a run cost.

``scripts/doc_tables.py`` places them in the docs; ``tests/test_doc_tables.py`` checks them.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # run or loaded alone, as doc_tables.py is
from result_numbers import at_least, count, derived, number, numbers, optional_number
from table_format import code, measured, rows, text

TRIALS_BASELINE = "dmc_learning_cpu_trial_debug_sizes"
"""The runs the trials change one thing of: the ``cpu`` preset with ``debug``'s sizes, as the preset
was when they ran (``--set deterministic_size=32 hidden_size=64``)."""
TRIALS = {
    "dreamerv3": ("actor_lr", "entropy", "windows", "reinforce", "sizes"),
    "ours": ("ours_sizes",),
}
"""The trials of each agent's cpu preset, each ``dmc_learning_cpu_trial_<name>.json``."""

TOP_PHASES = 3
"""Phases named beside each agent's share of updates (the largest first)."""


def run_profile_table(name: str, result: dict[str, Any]) -> str:
    setup = result["setup"]
    baseline = setup.get("baseline")
    lines = [
        f"{code(setup['env'])} (fast visuals), {code(setup['preset'])} preset, {count(setup, 'steps')} env steps a "
        f"run, an evaluation of {count(setup, 'eval_episodes', 0)} episodes every {count(setup, 'eval_every')}, one "
        f"torch thread; median of {count(setup, 'repeats')} run(s) each"
        + (f", interleaved with the same runs of {text(str(baseline)[:7])}'s code." if baseline else "."),
        "",
    ]
    headers = ["agent", "CPU ms per env step"]
    if baseline:
        headers += [f"at {text(str(baseline)[:7])}", "speed-up"]
    headers += ["updates' share", "largest phases"]
    body = []
    for agent, entry in result["agents"].items():
        current = entry["current"]
        row = [code(agent), f"{at_least(current, 'cpu_seconds_per_env_step', 0, strictly=True) * 1e3:.1f}"]
        if baseline:
            at_baseline = number(entry["baseline"], "cpu_seconds_per_env_step")
            row += [f"{at_baseline * 1e3:.1f}", f"{number(entry, 'speedup'):.2f}x"]
        phases = current["phase_shares"]
        shares = sorted(((phase, number(phases, phase)) for phase in phases), key=lambda item: -item[1])[:TOP_PHASES]
        row += [
            f"{_share(current, 'update_share'):.0%}",
            ", ".join(f"{text(phase)} {share:.0%}" for phase, share in shares),
        ]
        body.append(row)
    return "\n".join([*lines, *rows(headers, body), "", measured(name, result)])


def _share(container: Any, key: str) -> float:
    """A fraction of a whole, in [0, 1]; ValueError naming the key otherwise."""
    value = at_least(container, key, 0)
    if value > 1:
        raise ValueError(f"{key} is {value}, a share above 1")
    return value


def _check_curve(env_id: str, agent: str, data: dict[str, Any]) -> None:
    """A curve made from its runs: at each step the mean, min, max and count of the returns of the
    runs that reached it, no return above what an episode pays (``leaderboard.metrics.max_return``);
    ValueError naming the key otherwise (a hand edit, or another set's curve)."""
    from leaderboard.metrics import max_return

    curve, runs, where = data["curve"], data["runs"], f"envs.{env_id}.agents.{agent}"
    top = max_return(env_id)
    for i in range(len(curve["env_steps"])):
        step = count(curve["env_steps"], i)
        values = [numbers(run, "returns")[run["env_steps"].index(step)] for run in runs.values()
                  if step in run["env_steps"]]  # fmt: skip
        if not values:
            raise ValueError(f"{where}.curve.env_steps[{i}] is {step}, a step no run of the file reached")
        if top is not None and max(values) > top:
            raise ValueError(f"{where}.runs: a return of {max(values)} at {step}, above the episode's {top:g}")
        derived(curve["mean"], i, sum(values) / len(values), "the mean of its runs' returns there")
        derived(curve["min"], i, min(values), "the least of its runs' returns there")
        derived(curve["max"], i, max(values), "the largest of its runs' returns there")
        if "seeds_at_step" in curve and count(curve["seeds_at_step"], i) != len(values):
            raise ValueError(f"{where}.curve.seeds_at_step[{i}] is not the {len(values)} runs that reached {step}")


def _cost_hours(runs: dict[str, Any]) -> tuple[float | None, int]:
    """The largest CPU-hours of a run so far, and the env steps it had then."""
    best: tuple[float | None, int] = (None, 0)
    for run in runs.values():
        seconds = optional_number(run, "cpu_seconds")
        if seconds is not None:
            at_least(run, "cpu_seconds", 0)  # a negative time is no measurement
        if seconds is not None and (best[0] is None or seconds / 3600 > best[0]):
            best = (seconds / 3600, int(numbers(run, "env_steps")[-1]))
    return best


def dmc_learning_table(name: str, result: dict[str, Any]) -> str:
    settings = result["settings"]
    fraction = settings["target_fraction"]
    overrides = overrides_of(settings)
    trial = f" with {code('--set ' + ' '.join(overrides))}" if overrides else ""
    lines = [
        f"{code(settings['preset'])} preset{trial}, fast visuals, an evaluation of {count(settings, 'eval_episodes')} "
        f"test episodes every {count(settings, 'eval_every')} env steps, up to {count(settings, 'steps')} env steps; "
        "mean ± std over the "
        f"seeds that reached the step (of {len(settings['seeds'])}). Published: DreamerV3's mean over its seeds "
        f"at the same step (noiseless DMC from pixels, the dreamerv3 repository's scores); target: at least "
        f"{fraction:g}x it.",
        "",
    ]
    body = []
    for env_id, entry in result["envs"].items():
        for agent, data in entry["agents"].items():
            _check_curve(env_id, agent, data)
            curve = data["curve"]
            hours, at = _cost_hours(data["runs"])
            cost = "–" if hours is None else f"{hours:.2f} at {at // 1000}k"
            means, stds = numbers(curve, "mean"), numbers(curve, "std")
            for i in range(len(curve["env_steps"])):
                step = count(curve["env_steps"], i)
                published = optional_number(curve["published_mean"], i)
                ratio = optional_number(curve["fraction_of_published"], i)
                met = "–" if ratio is None else ("met" if ratio >= fraction else "not met")
                body.append([
                    code(entry["task"]), code(agent), f"{step // 1000}k",
                    f"{means[i]:.1f} ± {stds[i]:.1f} ({seeds_at(curve, i)})",
                    "–" if published is None else f"{published:.1f}", "–" if ratio is None else f"{ratio:.2f}x", met,
                    cost if i == len(curve["env_steps"]) - 1 else "",
                ])  # fmt: skip
    headers = ["task", "agent", "env step", "return (seeds)", "published", "fraction", "target", "CPU-hours of a run"]
    return "\n".join([*lines, *rows(headers, body), "", *schedules(result), measured(name, result)])


def seeds_at(curve: dict[str, Any], index: int) -> int:
    """The seeds behind a curve's ``index``-th step: ``seeds_at_step``, or in files written before
    it was recorded (their curves stop where every seed has been), all of them."""
    return count(curve["seeds_at_step"], index) if "seeds_at_step" in curve else len(curve["seeds"])


def schedules(result: dict[str, Any]) -> list[str]:
    """One line per agent and distinct schedule its runs recorded (the preset's name alone can
    change meaning between trials)."""
    seen: dict[tuple[str, str], None] = {}
    for entry in result["envs"].values():
        for agent, data in entry["agents"].items():
            for run in data["runs"].values():
                config = run.get("config")
                if config:
                    line = (
                        f"{count(config, 'train_steps')} updates of {count(config, 'batch_size')} x "
                        f"{count(config, 'sequence_length')} every {count(config, 'train_every')} env steps after "
                        f"{count(config, 'prefill', 0)} random steps, gamma {number(config, 'discount'):g}, horizon "
                        f"{count(config, 'imagination_horizon')}"
                    )
                    if config.get("deterministic_size") is not None:  # files before sizes were recorded lack it
                        line += f", a belief of {count(config, 'deterministic_size')}"
                        if config.get("hidden_size") is not None:
                            line += f" and hidden layers of {count(config, 'hidden_size')}"
                    seen[(agent, line)] = None
    return [f"- {code(agent)}: {line}." for agent, line in seen] + ([""] if seen else [])


def trial_label(result: dict[str, Any], baseline: dict[str, Any] | None = None) -> str:
    """A trial's name in tables and figures: its ``--set`` overrides but those it shares with
    ``baseline``'s (what the trial changes), or the preset's own name."""
    shared = set(overrides_of(baseline["settings"])) if baseline is not None else set()
    overrides = [item for item in overrides_of(result["settings"]) if item not in shared]
    return f"--set {' '.join(overrides)}" if overrides else f"{result['settings']['preset']} preset"


def overrides_of(settings: dict[str, Any]) -> list[str]:
    """A result's ``settings.overrides``: a list of ``KEY=VALUE`` strings (absent or null: none);
    ValueError naming the key for anything else (a string would be spelled out letter by letter)."""
    overrides = settings.get("overrides") or []
    if not isinstance(overrides, list) or not all(isinstance(item, str) for item in overrides):
        raise ValueError(f"settings.overrides is {str(overrides)[:40]!r}, not a list of KEY=VALUE strings")
    return overrides


def trial_curves(
    baseline: dict[str, Any],
    trials: dict[str, dict[str, Any]],
    env_id: str,
    agent: str,
    seed: str,
    baseline_name: str = TRIALS_BASELINE,
) -> tuple[list[int], dict[str, tuple[list[float], float | None]], list[float | None]]:
    """The evaluation steps the trials share (up to the shortest trial's budget), each file's
    returns of ``agent``'s run of ``seed`` on ``env_id`` at those steps with its CPU-hours there
    (None when unknown), by its name, baseline first; and the published means at those steps.
    A file that lacks what is read, or a trial with other evaluation steps than the baseline's,
    is a ValueError naming the file."""
    results = {"baseline": baseline, **trials}
    files = {name: f"{baseline_name}.json" if name == "baseline" else f"dmc_learning_cpu_trial_{name}.json"
             for name in results}  # fmt: skip
    name = "baseline"
    try:
        budgets = {}
        for name, result in results.items():
            budgets[name] = count(result["settings"], "steps")
        budget = min(budgets.values())
        curves: dict[str, tuple[list[float], float | None]] = {}
        steps: list[int] = []
        published: list[float | None] = []
        for name, result in results.items():
            data = result["envs"].get(env_id, {}).get("agents", {}).get(agent)
            if data is None or seed not in data["runs"]:
                held = ", ".join(sorted(data["runs"])) if data else "none"
                raise ValueError(f"no run of {agent} seed {seed} on {env_id} (its seeds: {held})")
            run = data["runs"][seed]
            run_steps = [int(step) for step in run["env_steps"] if int(step) <= budget]
            every_return = numbers(run, "returns")
            if len(every_return) != len(run["env_steps"]):
                raise ValueError(f"{len(every_return)} returns for {len(run['env_steps'])} evaluations of seed {seed}")
            returns = every_return[: len(run_steps)]
            if name == "baseline":
                steps = run_steps
                curve_steps = [int(step) for step in data["curve"]["env_steps"]]
                missing = [s for s in steps if s not in curve_steps]
                if missing:
                    raise ValueError(f"its curve of {agent} has no env step {missing[0]}, where its run has one")
                published = [optional_number(data["curve"]["published_mean"], curve_steps.index(s)) for s in steps]
            elif run_steps != steps:
                raise ValueError(f"evaluations at {run_steps} where the preset's run has them at {steps}")
            seconds = optional_number(run, "cpu_seconds")
            if seconds is not None:
                at_least(run, "cpu_seconds", 0)  # a negative time is no measurement
            hours = seconds / 3600 if seconds is not None and name != "baseline" else None  # the baseline's
            curves[name] = (returns, hours)  # file holds its cost at its own budget, not the trials'
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as error:
        what = f"{type(error).__name__}: {error}" if not isinstance(error, ValueError) else str(error)
        raise ValueError(f"{files[name]}: {what}") from None
    return steps, curves, published


def trials_table(
    baseline_name: str, baseline: dict[str, Any], trials: dict[str, dict[str, Any]], env_id: str, agent: str, seed: str
) -> str:
    steps, curves, published = trial_curves(baseline, trials, env_id, agent, seed, baseline_name)
    task = baseline["envs"][env_id]["task"]
    lines = [
        f"{code(agent)} on {code(task)}, seed {text(seed)}: the return of "
        f"{count(baseline['settings'], 'eval_episodes')} test episodes at each evaluation, the run of "
        f"{code(baseline['settings']['preset'])} preset {code(trial_label(baseline))} (from "
        f"{code(baseline_name + '.json')}) beside each trial's, which changes what its row names; published: "
        "DreamerV3's mean at the same step (noiseless).",
        "",
    ]
    body = [["published (DreamerV3)", *("–" if p is None else f"{p:.1f}" for p in published), ""]]
    results = {"baseline": baseline, **trials}
    for name, (returns, hours) in curves.items():
        cost = "" if hours is None else f"{hours:.2f}"
        label = trial_label(results[name], None if name == "baseline" else baseline)
        body.append([code(label), *(f"{r:.1f}" for r in returns), cost])
    headers = ["run", *(f"{step // 1000}k" for step in steps), f"CPU-hours at {steps[-1] // 1000}k"]
    provenance = [f"- {measured(f'dmc_learning_cpu_trial_{name}', result)}" for name, result in trials.items()]
    schedule = [line for line in schedules(baseline) if line.startswith(f"- {code(agent)}:")]
    return "\n".join([*lines, *rows(headers, body), "", *schedule, *provenance])
