"""The finished runs of a benchmark's set, read back with the leaderboard's checks (for
``disentanglement.py`` and ``tia_to_ours.py``).

A run on disk counts under the label its flags print only when it is the run they ask for and it
has finished at their budget:

- its ``config.json`` records the flags' env ID, agent, seed, preset, env keywords, protocol and
  agent config (every field it records, the flags' overrides applied: ``config_problem``): a run of
  other keywords, another budget, another seed's copy or another link's config is left out, not
  reported under the flags' label;
- its ``evals.jsonl``, read through ``leaderboard.records.read_run`` (an env step a whole number,
  a mean a real number, no step twice), holds a finite mean at the budget's env step: the final
  return, whatever order the rows were written in;
- its probe was fitted on the episodes the flags' ``--probe-episodes`` asks for
  (``agents.probe.probed_on``: ``probe.json`` records its ``episodes``), else the probe is left
  out, named with the way to fit it again; its probe numbers are finite real numbers
  (``real_number``); the others are left out.

A run whose folder, agent folder or env folder is a link is left out, as ``noisy-leaderboard``
leaves it. ``read_recorded`` is the first two checks without the budget: a run still training, read with the
leaderboard's checks if its config records the flags' run (``dmc_learning.py``'s curves).

Everything left out is named with its file in the warnings returned, for the caller to print.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from leaderboard.harness.protocol import Protocol
from leaderboard.harness.workers import RunSpec
from leaderboard.records import Run, read_run
from leaderboard.row_checks import PROBE_NUMBER_PREFIXES, real_number
from leaderboard.rundir import RunDir, config_difference

MISSING = "<missing>"
"""How ``config_difference`` shows a key a config lacks."""
READ_ERRORS = (OSError, ValueError, TypeError, KeyError, AttributeError, RecursionError, OverflowError)
"""What a damaged run folder raises while read (as ``leaderboard.records.load_runs`` catches)."""


@dataclass
class FinishedRun:
    """One run of a set, finished at the budget its spec asks for."""

    run: Run
    final: float
    """Mean return of the evaluation at the budget's env step."""
    curve: list[list[float]]
    """[env_step, mean] of each evaluation up to the budget, in step order."""
    numbers: dict[str, float | None] = field(default_factory=dict)
    """The budget row's numbers asked for (None: absent or no number)."""
    returns: list[float] | None = None
    """The budget row's episode returns (None: absent or not a list of numbers)."""
    probe: dict[str, Any] | None = None
    """``probe.json`` with only finite numbers under its number keys (None: no probe to report)."""


def expected_config(spec: RunSpec) -> dict[str, Any]:
    """What the harness writes to ``config.json`` for ``spec`` and the flags decide: env, agent,
    preset, env keywords, protocol, and the agent-config fields the spec overrides."""
    from leaderboard.harness.factory import resolve_agent

    preset = spec.agent_preset or spec.protocol.agent_preset
    expected = {"env_id": spec.env_id, "agent": spec.agent, "seed": spec.seed, "agent_preset": preset,
                "env_kwargs": dict(spec.env_kwargs), "protocol": spec.protocol.to_dict()}  # fmt: skip
    config = resolve_agent(spec.agent, preset, spec.overrides, spec.seed)[1]
    if dataclasses.is_dataclass(config):
        expected["agent_config"] = dataclasses.asdict(config)
    return expected


def config_problem(config: Mapping[str, Any], spec: RunSpec) -> str:
    """What in a run's ``config`` differs from ``expected_config(spec)`` ('' when nothing does).
    The protocol is compared as ``Protocol`` reads it, so a field added since defaults alike."""
    try:
        protocol = Protocol.from_dict(config.get("protocol") or {}).to_dict()
    except (TypeError, ValueError, AttributeError) as error:
        return f"protocol unreadable ({error})"
    expected = expected_config(spec)
    recorded = {key: config[key] for key in ("env_id", "agent", "seed", "agent_preset", "env_kwargs") if key in config}
    recorded["protocol"] = protocol
    if "agent_config" in expected:
        # Every field the run recorded: a copy of another link's run in this link's folder has the
        # other's config, and the last link overrides nothing. A field added to the class since the
        # run was written is not in its record: its default keeps the older runs' behaviour.
        agent_config = config.get("agent_config")
        agent_config = agent_config if isinstance(agent_config, dict) else {}
        overridden = {key for key, _ in spec.overrides}
        wanted = {key for key in expected["agent_config"] if key in agent_config or key in overridden}
        expected["agent_config"] = {key: expected["agent_config"][key] for key in wanted}
        recorded["agent_config"] = {key: agent_config[key] for key in wanted if key in agent_config}
    return "; ".join(_differences(recorded, expected))


def _differences(recorded: Mapping[str, Any], expected: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Every key whose value differs (``config_difference`` names the first only: a run's
    keywords and its budget may both differ, and the warning should say so)."""
    found = []
    for key in sorted(set(recorded) | set(expected)):
        old, new = recorded.get(key, MISSING), expected.get(key, MISSING)
        if isinstance(old, dict) and isinstance(new, dict):
            found += _differences(old, new, f"{prefix}{key}.")
            continue
        # Its JSON round trip (tuples as lists) and volatile keys (the seed count) apply.
        difference = config_difference({key: old}, {key: new}, prefix)
        if difference:
            found.append(difference)
    return found


def recorded_config_problem(run_dir: RunDir, spec: RunSpec) -> str:
    """``config_problem`` of the ``config.json`` in ``run_dir``, naming the file ('' when there is
    none yet or it records ``spec``'s run)."""
    try:
        config = run_dir.read_config()
    except READ_ERRORS as error:
        return f"{run_dir.config_path}: unreadable ({error})"
    difference = config_problem(config, spec) if config is not None else ""
    return f"{run_dir.config_path} records another run than the flags ask ({difference})" if difference else ""


def status_problem(run_dir: RunDir, total_steps: int) -> tuple[bool, str]:
    """(whether ``status.json`` says done at ``total_steps`` or more, what is wrong with it: ''
    for a run that is just not done yet)."""
    try:
        status = run_dir.read_status()
    except READ_ERRORS as error:
        return False, f"{run_dir.status_path}: unreadable ({error})"
    if not isinstance(status, dict):
        return False, f"{run_dir.status_path}: a {type(status).__name__}, not a JSON object"
    if status.get("state") != "done":
        return False, ""
    step = status.get("env_step")
    whole = isinstance(step, int) and not isinstance(step, bool)
    if not whole or step < total_steps:
        shown = step if whole else repr(str(step)[:40])
        return False, f"{run_dir.status_path}: done at env step {shown}, not at the budget's {total_steps}"
    return True, ""


def read_recorded(spec: RunSpec) -> tuple[Run | None, list[str]]:
    """``spec``'s run as ``leaderboard.records.read_run`` reads it (rows checked, each problem
    naming its file and line) when its ``config.json`` records the run ``spec`` asks for
    (``config_problem``); None otherwise, the problem naming the file and what differs. A run with
    no folder yet is None with no problem."""
    run_dir = RunDir(spec.run_dir)
    if not run_dir.config_path.exists() and not run_dir.config_path.is_symlink():
        return None, []
    linked = _link_problem(run_dir)
    if linked:
        return None, [linked]
    try:  # another run's config first: its rows may break this run's protocol only for being another's
        config = run_dir.read_config()
        difference = config_problem(config, spec) if isinstance(config, dict) else ""
    except READ_ERRORS:
        difference = ""  # read_run names what is wrong with it
    if difference:
        return None, [f"{run_dir.config_path} records another run than the flags ask ({difference}); left out"]
    try:
        run, problems = read_run(run_dir)
    except READ_ERRORS as error:
        return None, [f"{run_dir.root}: unreadable ({type(error).__name__}: {error}); run left out"]
    return run, problems


def _link_problem(run_dir: RunDir) -> str:
    """Why the run is not read ('' when it is): its folder, its agent's or its env's is a link,
    which ``noisy-leaderboard`` does not follow either (a run read through a link is not the
    set's own)."""
    problem = run_dir.folder_problem()
    return f"{problem}, not followed (give its target instead); run left out" if problem else ""


def read_finished(
    spec: RunSpec, numbers: tuple[str, ...] = (), need_done: bool = True, refit: str = ""
) -> tuple[FinishedRun | None, list[str]]:
    """``spec``'s run if it finished at its budget, and the problems met (each naming its file).

    ``numbers``: keys of the budget's evaluation row to read as numbers. ``need_done``: also
    status.json must say done (a run still probing is not finished); a run not done, or with no
    folder yet, is None with no problem. ``refit``: how the caller's flags fit a probe again, named
    where one was fitted on other episodes than ``spec`` asks (default: ``noisy-probe``)."""
    run_dir = RunDir(spec.run_dir)
    if not run_dir.config_path.exists() and not run_dir.config_path.is_symlink():
        return None, []
    linked = _link_problem(run_dir)
    if linked:
        return None, [linked]
    total = spec.protocol.total_steps
    if need_done:
        done, problem = status_problem(run_dir, total)
        if not done:
            return None, [f"{problem}; run left out"] if problem else []
    run, problems = read_recorded(spec)
    if run is None:
        return None, problems
    finished, more = _at_budget(run, total)
    problems += more
    if finished is not None:
        _read_row(finished, numbers, problems)
        probe = _finite_probe(run_dir.probe_path, run.probe, problems)
        finished.probe = _probe_as_asked(run_dir, probe, spec.protocol.probe_episodes, refit, problems)
    return finished, problems


def _at_budget(run: Run, total: int) -> tuple[FinishedRun | None, list[str]]:
    """The run's final (its mean at env step ``total``) and curve up to it; None naming why not."""
    where = run.run_dir.evals_path
    at = [i for i, step in enumerate(run.steps) if int(step) == total]
    if not at:
        return None, [f"{where}: no evaluation at the budget's env step {total} (last at {int(run.steps[-1])}); "
                      "run left out"]  # fmt: skip
    final = float(run.means[at[0]])
    if not math.isfinite(final):
        return None, [f"{where}: the mean at env step {total} is {final}; run left out"]
    problems = []
    points = [(int(step), float(mean)) for step, mean in zip(run.steps, run.means, strict=True) if step <= total]
    curve = [[step, mean] for step, mean in points if math.isfinite(mean)]
    if len(curve) < len(points):
        problems.append(f"{where}: {len(points) - len(curve)} mean(s) not finite; left out of the curve")
    past = int((run.steps > total).sum())
    if past:
        problems.append(f"{where}: {past} row(s) past the budget's env step {total}; not part of the run")
    return FinishedRun(run=run, final=final, curve=curve), problems


def _read_row(finished: FinishedRun, keys: tuple[str, ...], problems: list[str]) -> None:
    """The budget row's ``keys`` and episode returns into ``finished`` (a value that is no
    number: None, named in ``problems``)."""
    finished.numbers, finished.returns = row_numbers(finished.run, finished.run.total_steps, keys, problems)


def row_numbers(
    run: Run, step: int, keys: tuple[str, ...], problems: list[str]
) -> tuple[dict[str, float | None], list[float] | None]:
    """The ``keys`` of ``run``'s evaluation row at env step ``step`` as finite numbers (a value that
    is none: None, named with its file and line in ``problems``), and its episode returns (None:
    absent or not a list of finite numbers)."""
    run_dir = run.run_dir
    numbered, _ = run_dir.read_eval_lines()
    # read_run found this row; it is missing only if the file was replaced since (then no numbers)
    line, row = next(((n, r) for n, r in numbered if type(r.get("env_step")) is int and r["env_step"] == step),
                     (0, {}))  # fmt: skip
    where = f"{run_dir.evals_path}:{line}"
    found: dict[str, float | None] = {}
    for key in keys:
        value = row.get(key)
        number = real_number(value)
        if value is not None and not _finite(number):
            problems.append(f"{where}: {key} {str(value)[:40]!r} is not a finite number; recorded as none")
            number = None
        elif number is not None and key.endswith("seconds") and number < 0:  # no clock runs backwards
            problems.append(f"{where}: {key} {number:g} is negative, which no time is; recorded as none")
            number = None
        found[key] = number
    returns = row.get("returns")
    if returns is None:
        return found, None
    values = [real_number(value) for value in returns] if isinstance(returns, list) else [None]
    if not all(_finite(value) for value in values):
        problems.append(f"{where}: returns {str(returns)[:40]!r} is not a list of finite numbers; recorded as none")
        return found, None
    return found, [value for value in values if value is not None]


def _finite_probe(path: Path, probe: dict[str, Any] | None, problems: list[str]) -> dict[str, Any] | None:
    """``probe`` (already without the numbers that are none: ``read_run``) without NaN or inf
    either; None when its ``supported`` is no true/false (a string "false" would read as true)."""
    if probe is None:
        return None
    supported = probe.get("supported")
    if supported is not None and not isinstance(supported, bool):
        problems.append(f"{path}: supported {str(supported)[:40]!r} is neither true nor false; probe left out")
        return None
    bad = [key for key, value in probe.items() if str(key).startswith(PROBE_NUMBER_PREFIXES)
           and not _finite(real_number(value))]  # fmt: skip
    problems += [f"{path}: {key} {str(probe[key])[:40]} is not a finite number; left out" for key in bad]
    return {key: value for key, value in probe.items() if key not in bad}


def _probe_as_asked(
    run_dir: RunDir, probe: dict[str, Any] | None, episodes: int, refit: str, problems: list[str]
) -> dict[str, Any] | None:
    """``probe`` if it was fitted on the episodes a probe of ``episodes`` (the flags'
    ``--probe-episodes``) runs on, or has nothing to fit (``supported: false``, or no probe asked
    for); None otherwise, named in ``problems`` with ``refit``, the way to fit it again. Its R2s
    depend on the episodes (fewer episodes, fewer videos to fit on): a result file saying 30 must
    not hold a probe of 6."""
    from agents.probe import probe_episode_count, probed_on

    if probe is None or not episodes or probe.get("supported") is False or probed_on(probe, episodes):
        return probe
    wanted = probe_episode_count(episodes)
    fitted = probe.get("episodes", MISSING)
    shown = f"{fitted:g}" if real_number(fitted) is not None else repr(str(fitted)[:40])
    way = refit or f"noisy-probe {run_dir.root} --episodes {wanted} fits it again from the run's checkpoint"
    problems.append(f"{run_dir.probe_path}: fitted on {shown} episodes, not the {wanted} that --probe-episodes "
                    f"{episodes} asks; probe not counted ({way})")  # fmt: skip
    return None


def _finite(number: float | None) -> bool:
    return number is not None and math.isfinite(number)
