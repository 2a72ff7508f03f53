"""Running one (env, agent, seed) end to end, and sending many runs to processes or Ray.

``execute_run`` is the unit of work: it never raises (a failure becomes a RunResult with the log
path), so one broken run cannot stop the others, whatever the backend.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import logging
import math
import shutil
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from leaderboard.harness.cores import available_cores, share_cores
from leaderboard.harness.evaluation import evaluate, make_vector_env
from leaderboard.harness.factory import (
    ProgressWrapper,
    load_policy,
    make_env,
    resolve_agent,
    resolved_config,
)
from leaderboard.harness.progress import RunProgress, Scalars
from leaderboard.harness.protocol import Protocol
from leaderboard.run_records import budget_off_schedule, longer_budget
from leaderboard.rundir import AGENT, RunDir, RunExistsError, config_difference
from leaderboard.runlock import RunLock, RunLockedError
from noisy_control.clierrors import one_line
from noisy_control.fileio import unshare


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to run one (env, agent, seed); picklable for processes and Ray."""

    env_id: str
    agent: str
    seed: int
    protocol: Protocol
    run_dir: str
    agent_preset: str | None = None
    overrides: tuple[tuple[str, str], ...] = ()
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    resume: bool = False
    force: bool = False
    tensorboard: bool = False
    progress: bool = True
    position: int = 0
    eval_only: bool = False
    checkpoint: str | None = None
    sb3_zip: str | None = None
    sb3_algo: str = "ppo"
    policy: str | None = None
    probe_checkpoints: bool = False
    eval_workers: int = 1
    """Processes playing an evaluation's episodes side by side (1: one after another in this one)."""
    checkpoint_minutes: float = 10.0
    """Also checkpoint at the first training episode end this many minutes after the last
    checkpoint (agents whose learn takes ``on_episode_end``); 0: only at evaluations."""


def _eval_vector_env(spec: RunSpec) -> Any:
    """The vector env of the run's evaluations (None: serial), copies of its test env."""
    protocol = spec.protocol
    workers = min(spec.eval_workers, protocol.eval_episodes)
    if workers <= 1:
        return None
    factory = functools.partial(
        make_env, spec.env_id, protocol.test_split, protocol.episode_steps, dict(spec.env_kwargs)
    )
    return make_vector_env(factory, workers)


@dataclass
class RunResult:
    """What came of one run (printed in the summary table and listed on failure)."""

    env_id: str
    agent: str
    seed: int
    run_dir: str
    state: str  # done | failed | refused
    env_steps: int = 0
    final_mean: float | None = None
    seconds: float = 0.0
    error: str | None = None
    log_path: str | None = None
    problems: list[str] = field(default_factory=list)
    claimed: bool = False
    """This process wrote the folder's config (``RunDir.prepare``): only then may a failure mark its
    status, never a finished run of the same folder that an error before the claim left as it was."""
    was_done: bool = False
    """The folder's status said done before this process claimed it (a resume to add a probe): a
    failure then leaves it done, as its rows still are (a finished run's resume drops none)."""


def _logger(run: RunDir) -> logging.Logger:
    run.root.mkdir(parents=True, exist_ok=True)
    logger = logging.getLogger(f"noisy_eval.{run.root}")
    logger.setLevel(logging.INFO)
    logger.propagate = False
    if not logger.handlers:
        # The handler appends: a log.txt hard-linked elsewhere (a ``cp -al`` snapshot of the run)
        # gets an inode of its own first, so the other copy keeps its lines.
        unshare(run.log_path)
        handler = logging.FileHandler(run.log_path, encoding="utf-8")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        logger.addHandler(handler)
    return logger


def execute_run(spec: RunSpec) -> RunResult:
    """Train + evaluate (or only evaluate) one run; never raises.

    The run directory's lock is taken before anything is written there: a second writer is
    refused (nothing of its own is written), a dead writer's lock is taken over with a warning.
    """
    run = RunDir(spec.run_dir)
    result = RunResult(spec.env_id, spec.agent, spec.seed, str(run.root), "failed", log_path=str(run.log_path))
    start = time.perf_counter()
    unsafe = run.folder_problem()
    if unsafe:  # before the lock: taking it would create a file through the link
        result.state, result.error = "refused", f"{unsafe}; nothing was written: remove it or use another --out"
        return result
    lock = RunLock(run.lock_path, forced=spec.force)
    try:
        warning = lock.acquire()
    except (RunLockedError, OSError) as error:
        result.state, result.error = "refused", str(error)
        return result
    except Exception as error:  # a lock file no check foresaw: this run is refused, the others go on
        way_out = "if no noisy-eval is writing this run, delete it"
        result.state, result.error = "refused", f"{run.lock_path}: {type(error).__name__}: {error}; {way_out}"
        return result
    unsafe = run.entry_problem()
    if unsafe:  # before the log is opened: a linked log.txt would be written through, a FIFO block
        lock.release()
        result.state, result.error = "refused", f"{unsafe}; nothing was written: remove it or use another --out"
        return result
    logger = _logger(run)
    if warning:
        logger.warning(warning)
        result.problems.append(warning)
    try:
        if spec.eval_only:
            _evaluate_only(spec, run, result, logger)
        else:
            _train(spec, run, result, logger)
    except RunExistsError as error:
        result.state, result.error = "refused", str(error)
        logger.error("refused: %s", error)
    except Exception as error:
        result.state, result.error = "failed", one_line(error)  # the traceback is in the log
        logger.error("run failed:\n%s", traceback.format_exc())
        if result.claimed and not result.was_done:
            try:
                run.write_status("failed", error=result.error)
            except (OSError, ValueError) as status_error:  # this run's record only: the others go on
                result.problems.append(f"status not written: {status_error}")
    finally:
        result.seconds = time.perf_counter() - start
        for handler in list(logger.handlers):
            handler.close()
            logger.removeHandler(handler)
        lock.release()
    return result


def _check_same_checkpoint(agent: Any, config: Any, path: Path, env_step: int) -> None:
    """A resumed agent is at the step its pointer names and goes on with the config ``config.json``
    records, or the resume is refused (nothing changed yet)."""
    if int(agent.env_steps) != env_step:
        raise RunExistsError(
            f"the checkpoint {path} is at env step {int(agent.env_steps)} where its pointer says {env_step}; "
            "nothing was deleted: restore the checkpoint or pass --force to restart the run"
        )
    loaded = getattr(agent, "config", None)
    if not (dataclasses.is_dataclass(loaded) and dataclasses.is_dataclass(config)):
        return
    diff = config_difference(dataclasses.asdict(config), dataclasses.asdict(loaded))
    if diff:
        raise RunExistsError(
            f"the checkpoint {path} holds another agent config than config.json ({diff}); "
            "nothing was changed: --force restarts the run with config.json's"
        )


def _train(spec: RunSpec, run: RunDir, result: RunResult, logger: logging.Logger) -> None:
    # The envs' build and, on resume, the checkpoint's load are part of what a run costs.
    started, cpu_clock = time.perf_counter(), time.process_time()
    protocol = spec.protocol
    agent_cls, config = resolve_agent(spec.agent, spec.agent_preset or protocol.agent_preset, spec.overrides, spec.seed)
    env_kwargs = dict(spec.env_kwargs)
    train_env = make_env(spec.env_id, protocol.train_split, protocol.episode_steps, env_kwargs)
    test_env = make_env(spec.env_id, protocol.test_split, protocol.episode_steps, env_kwargs)
    vector_env = None  # made just before training starts, closed with the other envs
    config_json = resolved_config(spec, protocol, config, train_env, test_env)
    if spec.resume and (disagreement := run.done_status_problem()):
        # The tables skip such a run: reading it back as done would be a verdict they do not share.
        raise RunExistsError(
            f"{run.status_path} {disagreement}; nothing was changed: restore the run's files, or --force reruns it"
        )
    if spec.resume and run.finished(config_json, protocol.total_steps, protocol.probe_episodes):
        train_env.close()
        test_env.close()
        rows, problems = run.read_evals()
        final = max(rows, key=lambda row: row["env_step"])  # the budget's row, wherever its line is
        result.state, result.env_steps, result.final_mean = "done", int(final["env_step"]), float(final["mean"])
        result.problems += [str(p) for p in problems]
        logger.info("finished at env step %d: read back, nothing trained", result.env_steps)
        return
    try:
        result.was_done = not spec.force and run.read_status().get("state") == "done"
        recorded = run.read_config()
        extension = isinstance(recorded, dict) and longer_budget(recorded, config_json)
        if spec.resume and extension and not budget_off_schedule(recorded):
            # A finished run given more env steps: from here on it is a run in progress like any other.
            result.was_done = False
            logger.info("extending the run from %s to %d env steps", recorded["protocol"]["total_steps"],
                        protocol.total_steps)  # fmt: skip
    except (OSError, ValueError, AttributeError):
        result.was_done = False
    resuming = run.prepare(config_json, resume=spec.resume, force=spec.force)
    result.claimed = True
    eval_index, elapsed, since_eval = 0, 0.0, 0.0
    cpu_before: float | None = 0.0  # CPU seconds of the run before this process took it over
    wrapped = ProgressWrapper(train_env)
    if resuming:
        pointer = run.read_checkpoint() or {}
        # The checkpoint is loaded and checked before any row is dropped: a refusal changes nothing.
        agent = agent_cls.load(run.agent_path(pointer), env=wrapped)
        _check_same_checkpoint(agent, config, run.agent_path(pointer), int(pointer["env_step"]))
        dropped = run.rollback_to(int(pointer["env_step"]))
        logger.info("resuming from env step %s (%d later records dropped)", pointer["env_step"], dropped)
        eval_index, elapsed = int(pointer["eval_index"]) + 1, float(pointer.get("elapsed_seconds", 0.0))
        since_eval = float(pointer.get("seconds_since_eval", 0.0))
        cpu_before = pointer.get("cpu_seconds")  # None: checkpointed before CPU time was counted
    else:
        run.clear_results()
        # The agent resets its env with seeds derived from config.seed (agents.base's rule).
        agent = agent_cls.build(wrapped, config)
    run.write_status("running", env_step=int(agent.env_steps))
    logger.info("agent %s preset %s, protocol %s", spec.agent, config_json["agent_preset"], protocol.label)

    desc = f"{spec.env_id.split('/')[-1]} {spec.agent} s{spec.seed}"
    progress = RunProgress(desc, protocol.total_steps, int(agent.env_steps), spec.position, spec.progress)
    scalars = Scalars(run.tensorboard_dir if spec.tensorboard else None)
    wrapped.attach(progress, int(agent.env_steps))
    rows, _ = run.read_evals()
    last_step = max((int(r["env_step"]) for r in rows), default=-1)
    if rows:
        progress.update(int(agent.env_steps), float(rows[-1]["mean"]))
    elapsed += time.perf_counter() - started  # counted in the run's wall, not in an interval's training
    clock = time.perf_counter() - since_eval  # training seconds since the last evaluation carry over
    saved_step, saved_clock = int(agent.env_steps), time.perf_counter()

    def cpu_so_far() -> float | None:
        return None if cpu_before is None else float(cpu_before) + time.process_time() - cpu_clock

    def callback(env_steps: int, learner: Any) -> bool:
        nonlocal eval_index, elapsed, clock, last_step, saved_step, saved_clock
        env_steps = int(env_steps)
        if env_steps <= last_step:  # an agent calling twice at one step must not repeat a point
            return True
        train_seconds = time.perf_counter() - clock
        record = evaluate(
            learner,
            test_env,
            env_steps,
            spec.seed,
            eval_index,
            protocol.eval_episodes,
            elapsed + train_seconds,
            protocol.deterministic,
            vector_env,
        )
        evaluated = time.perf_counter()
        record = dataclasses.replace(record, cpu_seconds=cpu_so_far())
        run.append_eval(record.to_row())
        metrics = {"env_step": env_steps, "train_seconds": train_seconds, **learner.metrics()}
        run.append_metrics(metrics)
        broken = [f"{k}={v}" for k, v in metrics.items() if "loss" in k and not math.isfinite(float(v))]
        if broken:  # a diverged run must not end "done" with its last numbers in the tables
            raise FloatingPointError(f"non-finite training loss at env step {env_steps}: {', '.join(broken)}")
        # Records first, checkpoint pointer last: a kill in between leaves records ahead of the
        # checkpoint, which resume truncates; the other order would lose this point.
        _save_agent(run, learner, env_steps)
        if spec.probe_checkpoints:
            run.write_probe(_probe(learner, test_env, protocol, env_steps, logger), final=False)
        # Wall and CPU seconds after the save: a run resumed from here counts it as one never
        # stopped does, in its next evaluation row.
        elapsed = record.elapsed_seconds + time.perf_counter() - evaluated
        run.commit_checkpoint(env_steps, eval_index, {"elapsed_seconds": elapsed, "cpu_seconds": cpu_so_far()})
        saved_step, saved_clock = env_steps, time.perf_counter()
        logger.info("eval %d at %d env steps: mean %.3f (%s)", eval_index, env_steps, record.mean, record.returns)
        progress.update(env_steps, record.mean)
        scalars.add(
            {
                "eval/mean_return": record.mean,
                "eval/std_return": record.std,
                **{f"train/{k}": v for k, v in metrics.items() if k != "env_step"},
            },
            env_steps,
        )
        eval_index, last_step = eval_index + 1, env_steps
        result.final_mean, result.env_steps = record.mean, env_steps
        clock = time.perf_counter()
        return True

    def between_evaluations(env_steps: int, learner: Any) -> bool:
        """A checkpoint at an episode end once ``checkpoint_minutes`` have passed since the last
        one, so a kill loses minutes, not an evaluation interval. The pointer's ``eval_index`` is
        the last evaluation's (-1: none yet); the seconds trained since it carry over on resume.
        None at the budget's last step: the final evaluation follows and checkpoints there, and
        its save must not replace the folder a live pointer names."""
        nonlocal saved_step, saved_clock
        due = time.perf_counter() - saved_clock >= spec.checkpoint_minutes * 60
        if not due or int(env_steps) <= saved_step or int(env_steps) >= protocol.total_steps:
            return True
        _save_agent(run, learner, int(env_steps))
        extra = {
            "elapsed_seconds": elapsed,
            "seconds_since_eval": time.perf_counter() - clock,
            "cpu_seconds": cpu_so_far(),
        }
        run.commit_checkpoint(int(env_steps), eval_index - 1, extra)
        logger.info("checkpoint at %d env steps (between evaluations)", env_steps)
        saved_step, saved_clock = int(env_steps), time.perf_counter()
        return True

    try:
        vector_env = _eval_vector_env(spec)
        if int(agent.env_steps) < protocol.total_steps:
            takes_hook = "on_episode_end" in inspect.signature(agent.learn).parameters
            hook = {"on_episode_end": between_evaluations} if takes_hook and spec.checkpoint_minutes > 0 else {}
            agent.learn(protocol.total_steps, callback=callback, eval_every=protocol.eval_every, **hook)
        if last_step < int(agent.env_steps):  # budget not a multiple of eval_every: a final point
            callback(int(agent.env_steps), agent)
        # A corrupt probe.json, or one of an earlier step, counts as missing, as ``finished`` counts
        # it: refitted, not kept.
        if protocol.probe_episodes and not run.probe_readable(int(agent.env_steps)):
            run.write_probe(_probe(agent, test_env, protocol, int(agent.env_steps), logger, grid=run.grid_path))
    finally:
        progress.close()
        scalars.close()
        train_env.close()
        test_env.close()
        if vector_env is not None:
            vector_env.close()
    rows, problems = run.read_evals()
    result.problems += [str(p) for p in problems]
    result.env_steps = int(agent.env_steps)
    result.final_mean = float(rows[-1]["mean"]) if rows else None
    result.state = "done"
    run.write_status("done", env_step=result.env_steps, final_mean=result.final_mean)


def _save_agent(run: RunDir, learner: Any, env_steps: int) -> None:
    """``learner.save`` into the checkpoint folder of ``env_steps`` (its pointer is committed after)."""
    folder = run.checkpoint_dir(env_steps)
    shutil.rmtree(folder, ignore_errors=True)  # leftovers of a save killed midway
    folder.mkdir(parents=True)
    learner.save(folder / AGENT)


def _evaluate_only(spec: RunSpec, run: RunDir, result: RunResult, logger: logging.Logger) -> None:
    protocol = spec.protocol
    test_env = make_env(spec.env_id, protocol.test_split, protocol.episode_steps, dict(spec.env_kwargs))
    vector_env = None
    try:
        vector_env = _eval_vector_env(spec)
        policy, env_steps, source = load_policy(spec, test_env)
        config_json = resolved_config(spec, protocol, None, None, test_env)
        config_json["eval_only"] = source
        # One evaluation, never continued: --resume would meet the same refusal.
        run.prepare(config_json, resume=False, force=spec.force, again="an --eval-only run is not continued")
        result.claimed = True
        run.clear_results()
        record = evaluate(
            policy,
            test_env,
            env_steps,
            spec.seed,
            0,
            protocol.eval_episodes,
            deterministic=protocol.deterministic,
            vector_env=vector_env,
        )
        run.append_eval(record.to_row())
    finally:
        test_env.close()
        if vector_env is not None:
            vector_env.close()
    logger.info("evaluated %s: mean %.3f %s", source, record.mean, record.returns)
    result.state, result.env_steps, result.final_mean = "done", env_steps, record.mean
    run.write_status("done", env_step=env_steps, final_mean=record.mean, eval_only=True)


def _probe(
    agent: Any, env: Any, protocol: Protocol, env_step: int, logger: logging.Logger, grid: Path | None = None
) -> dict[str, Any]:
    """The probe's row for the run directory (``supported: false`` for agents without a world model)."""
    from agents import probe

    row: dict[str, Any] = {"env_step": env_step, "split": protocol.test_split}
    if not probe.supports_probe(agent):
        return {**row, "supported": False, "reason": f"{type(agent).__name__} has no world model to probe"}
    try:
        numbers = probe.probe_with_cost(agent, env, probe.probe_episode_count(protocol.probe_episodes), grid=grid)
    except Exception as error:  # the run's results stand; noisy-probe RUN_DIR can try again
        logger.error("probe failed:\n%s", traceback.format_exc())
        return {**row, "supported": True, "error": f"{type(error).__name__}: {error}"}
    logger.info("probe at %d env steps (%.1f s): %s", env_step, numbers["probe_seconds"], numbers)
    return {**row, "supported": True, **numbers}


def run_all(
    specs: Sequence[RunSpec], backend: str = "local", workers: int = 1, ray_address: str | None = None
) -> list[RunResult]:
    """Run every spec on the chosen backend; results come back in the order of ``specs``."""
    specs = [dataclasses.replace(s, position=i % max(workers, 1)) for i, s in enumerate(specs)]
    if backend == "local":
        return _run_local(specs, workers)
    if backend == "ray":
        return _run_ray(specs, workers, ray_address)
    raise ValueError(f"unknown backend {backend!r}; choose from local, ray")


def _crashed(spec: RunSpec, error: BaseException) -> RunResult:
    """A result for a worker that died without returning (segfault, OOM kill)."""
    log = str(Path(spec.run_dir) / "log.txt")
    return RunResult(
        spec.env_id,
        spec.agent,
        spec.seed,
        spec.run_dir,
        "failed",
        error=f"worker died: {one_line(error)}",
        log_path=log,
    )


def _run_local(specs: Sequence[RunSpec], workers: int) -> list[RunResult]:
    if workers <= 1:
        return [execute_run(s) for s in specs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn, not fork: torch/MuJoCo/EGL state must not be copied into the children.
    context = multiprocessing.get_context("spawn")
    threads = max(1, available_cores() // workers)
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=share_cores, initargs=(threads,)
    ) as pool:
        futures = [pool.submit(execute_run, s) for s in specs]
        results = []
        for spec, future in zip(specs, futures, strict=True):
            try:
                results.append(future.result())
            except Exception as error:  # BrokenProcessPool and friends
                results.append(_crashed(spec, error))
    return results


def _run_ray(specs: Sequence[RunSpec], workers: int, address: str | None) -> list[RunResult]:
    import ray  # heavy (about 2 s and many threads): only on this backend

    if not ray.is_initialized():
        if address:
            try:
                ray.init(address=address)
            except Exception as error:  # any of Ray's: its messages name its own --address and RAY_ADDRESS
                raise ValueError(
                    f"--ray-address {address}: {one_line(error)} Start one with `ray start --head`, or leave "
                    "--ray-address out for a local Ray"
                ) from None
        else:
            ray.init(num_cpus=max(workers, 1), include_dashboard=False)
    remote = ray.remote(num_cpus=1, max_retries=0)(execute_run)
    refs = [remote.remote(s) for s in specs]
    results = []
    for spec, ref in zip(specs, refs, strict=True):
        try:
            results.append(ray.get(ref))
        except Exception as error:  # the worker process died (RayTaskError / WorkerCrashedError)
            results.append(_crashed(spec, error))
    return results
