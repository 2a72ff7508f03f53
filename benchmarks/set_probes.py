"""A finished set's runs read back for ``disentanglement.py --reprobe`` / ``--probe-missing``:
each run probed again where asked and its checkpoint allows, a run of another config left out.
"""

from __future__ import annotations

import argparse
import sys

from set_runs import recorded_config_problem

from leaderboard.harness.workers import RunResult, RunSpec
from leaderboard.rundir import RunDir


def read_back(args: argparse.Namespace, specs: list[RunSpec]) -> list[RunResult]:
    """``--reprobe`` / ``--probe-missing``: each finished run of ``specs`` (probed again where
    asked); a run of another config than the flags ask is left out, never probed or counted."""
    from agents.probe import lacks_reconstruction_numbers, probe_episode_count
    from leaderboard.probe_cli import add_reconstruction_numbers, probe_run_dir

    results = []
    for spec in specs:
        run = RunDir(spec.run_dir)
        other = recorded_config_problem(run, spec)
        if other:
            results.append(RunResult(spec.env_id, spec.agent, spec.seed, spec.run_dir, "left out", error=other))
            continue
        pointer = run.read_checkpoint() if run.config_path.exists() else None
        # A finished run kept without its checkpoints (a committed set) is reported as it is.
        checkpointed = pointer is not None and int(pointer["env_step"]) >= args.steps
        done = checkpointed or run.finished(None, args.steps, 0)
        try:
            probe = run.read_probe() if done else None
        except (OSError, ValueError) as error:  # one damaged probe.json leaves that probe out, not the report
            print(f"warning: {run.probe_path}: unreadable ({error}); probe left out", file=sys.stderr)
            probe = None
        wanted = args.reprobe or stale_probe(probe, args.steps, args.probe_episodes)
        if done and not checkpointed and wanted and spec.agent != "random":
            print(
                f"warning: {run.root}: no checkpoint to probe (a set kept in git keeps none), so its probe.json "
                "stands as it is; train the run again (--resume) to fit a new one",
                file=sys.stderr,
            )
        if checkpointed and (args.reprobe or stale_probe(probe, int(pointer["env_step"]), args.probe_episodes)):
            probe_run_dir(run, probe_episode_count(args.probe_episodes))
        elif checkpointed and lacks_reconstruction_numbers(probe):
            add_reconstruction_numbers(run)  # numbers added since: the probe itself stands
        why = None if done else "no finished run at this budget in --out (train it with --resume)"
        results.append(
            RunResult(spec.env_id, spec.agent, spec.seed, spec.run_dir, "done" if done else "missing", error=why)
        )
    return results


def stale_probe(probe: dict | None, env_step: int, episodes: int) -> bool:
    """Whether a finished run's ``probe.json`` must be fitted again for ``--probe-missing``: none
    yet, of an older checkpoint, or on another number of episodes than asked (the probe's R2s
    depend on it: fewer episodes, fewer videos to fit on). Reconstruction numbers it lacks are
    added without a refit. Runs without a world model (``supported: false``) have nothing to fit."""
    from agents.probe import probed_on

    if probe is None:
        return True
    if not probe.get("supported"):
        return False
    return probe.get("env_step") != env_step or not probed_on(probe, episodes)
