"""``noisy-eval``: train and evaluate agents under the paper's protocol (or a smaller preset).

Examples::

    noisy-eval --protocol smoke                                  # CPU quick start (minutes)
    noisy-eval --agent ours --seeds 3                            # table 1: six diverse DMC tasks
    noisy-eval --agent dreamer --env NoisyDMC/CheetahRun-diverse-v0 --seeds 3 --workers 3
    noisy-eval --agent ours --suite paper-diverse --backend ray --ray-address auto
    noisy-eval --agent sb3-ppo --eval-only --sb3-zip model.zip --trust-sb3-zip --env NoisyDMC/WalkerRun-diverse-v0
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from leaderboard.cli_checks import MAX_SEED, MAX_SEED_COUNT
from leaderboard.harness import preflight
from leaderboard.harness.factory import (
    apply_overrides,
    check_env_kwargs,
    check_env_steps,
    check_policy_decisions,
    parse_value,
    resolve_sb3_algo,
)
from leaderboard.harness.progress import summary_table
from leaderboard.harness.protocol import PROTOCOLS, Protocol, check_env_id, get_protocol, get_suite, suites
from leaderboard.harness.workers import RunSpec, available_cores, run_all
from leaderboard.outputs import check_outside_runs
from leaderboard.rundir import RunDir, check_agent_name
from noisy_control.clierrors import DEBUG_HELP, one_line, run_cli
from noisy_control.fileio import read_json


def _key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    return key.strip(), value


def parse_seeds(text: str) -> list[int]:
    """``3`` -> seeds 0, 1, 2; ``0,4,7`` -> exactly those (each once, none negative); a count at
    most ``MAX_SEED_COUNT`` (a larger one would build its list of seeds before saying it is too
    many runs)."""
    try:
        if "," in text:
            seeds = [int(s) for s in text.split(",") if s.strip()]
        else:
            count = int(text)
            if count < 1:
                raise argparse.ArgumentTypeError(f"--seeds takes a count >= 1, got {text!r}")
            if count > MAX_SEED_COUNT:
                raise argparse.ArgumentTypeError(
                    f"--seeds takes a count of at most {MAX_SEED_COUNT} (each seed is a run of every agent), got "
                    f"{text!r}; a list (0,4,7) names seeds up to {MAX_SEED}"
                )
            seeds = list(range(count))
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"--seeds takes a count (3) or a list (0,4,7), got {text!r}") from error
    repeated = sorted(seed for seed, n in collections.Counter(seeds).items() if n > 1)
    if repeated:
        raise argparse.ArgumentTypeError(f"--seeds lists seed(s) {', '.join(map(str, repeated))} more than once")
    if not seeds or min(seeds) < 0 or max(seeds) > MAX_SEED:
        raise argparse.ArgumentTypeError(f"--seeds must be integers in [0, {MAX_SEED}], got {text!r}")
    return seeds


MAX_EVAL_EPISODES = 10_000  # the paper's protocol plays 10


def check_arguments(args: argparse.Namespace) -> None:
    """ValueError naming the flag for combinations argparse cannot see, before anything runs."""
    for flag in ("--agent", "--agent-preset", "--out", "--checkpoint", "--sb3-zip", "--policy"):
        given = getattr(args, flag[2:].replace("-", "_"), None)
        if given is not None and not given.strip():  # '' reads as not given: the default, or the cwd
            raise ValueError(f"{flag} takes a value, got an empty one (leave the flag out for its default)")
    if args.workers < 1:
        raise ValueError(f"--workers takes a count >= 1, got {args.workers}")
    if args.eval_workers is not None and args.eval_workers < 1:
        raise ValueError(f"--eval-workers takes a count >= 1 (1: serial), got {args.eval_workers}")
    if not math.isfinite(args.checkpoint_minutes) or args.checkpoint_minutes < 0:
        minutes = args.checkpoint_minutes
        raise ValueError(f"--checkpoint-minutes takes minutes >= 0 (0: only at evaluations), got {minutes}")
    if args.eval_episodes is not None and args.eval_episodes > MAX_EVAL_EPISODES:
        raise ValueError(f"--eval-episodes takes at most {MAX_EVAL_EPISODES} (the paper: 10), got {args.eval_episodes}")
    if args.env and not any(e.strip() for item in args.env for e in item.split(",")):
        raise ValueError("--env names no env ID")
    if args.checkpoint and not args.eval_only:
        raise ValueError("--checkpoint is read only with --eval-only (to continue a run, use --resume)")
    sources = [flag for flag in EVAL_SOURCES if getattr(args, flag[2:].replace("-", "_"), None)]
    if len(sources) > 1:
        raise ValueError(
            f"{' and '.join(sources)} each give a policy to evaluate (one would be ignored); give one of "
            f"{', '.join(EVAL_SOURCES)} per noisy-eval call"
        )
    for flag, value in (("--sb3-zip", args.sb3_zip), ("--policy", args.policy)):
        if value and not args.eval_only:
            raise ValueError(f"{flag} gives a policy to evaluate: add --eval-only (training it is not supported)")
    if args.eval_only and args.overrides:
        raise ValueError(
            "--set changes a config to train; an --eval-only run uses the saved agent's own config "
            "(or the policy's): leave --set out"
        )
    if args.eval_only and args.agent_preset is not None:
        raise ValueError(
            "--agent-preset picks a config to train; an --eval-only run uses the saved agent's own config "
            "(or the policy's): leave --agent-preset out"
        )
    if args.probe_checkpoints and args.probe_episodes == 0:
        raise ValueError("--probe-checkpoints needs probe episodes; --probe-episodes 0 turns the probe off")
    if args.checkpoint:
        saved = Path(args.checkpoint)
        one_file = saved.is_file()  # the random agent's save is one JSON file
        if not (saved / "agent_config.json").is_file() and not Path(str(saved) + ".json").is_file() and not one_file:
            raise ValueError(
                f"--checkpoint {saved}: not a saved agent (an agent's save() folder, such as a run's "
                "checkpoints/step_N/agent)"
            )
        if one_file and (args.agent or "ours") != "random":
            raise ValueError(
                f"--checkpoint {saved} is one file, as the random agent saves itself; pass --agent random, or give "
                "a world-model agent's save() folder (it holds agent_config.json)"
            )
        if (saved / "agent_config.json").is_file():
            from agents.zoo import agent_class

            saved_name = read_json(saved / "agent_config.json").get("agent_name")
            wanted = getattr(agent_class(args.agent or "ours"), "agent_name", None)
            if isinstance(saved_name, str) and isinstance(wanted, str) and saved_name != wanted:
                raise ValueError(f"--checkpoint {saved} is a saved {saved_name!r} agent; pass --agent {saved_name}")
        check_saved_env_steps(saved, one_file)
    if args.policy:
        module_name, sep, attr = args.policy.partition(":")
        if not (sep and module_name and attr):
            raise ValueError(f"--policy takes MODULE:ATTR (an object with predict, or a factory), got {args.policy!r}")
        check_policy_source(args.policy, module_name, attr)


EVAL_SOURCES = ("--policy", "--sb3-zip", "--checkpoint")
"""The flags that each name the policy of an ``--eval-only`` run: one per call."""


def check_policy_source(given: str, module_name: str, attr: str) -> int | None:
    """``--policy MODULE:ATTR`` imports and names a policy (an object with ``predict``, whose
    ``env_steps`` are checked here) or a callable factory of one (its policy is checked once the
    run builds it); else a one-line ValueError naming ``--policy`` and what went wrong. Returns
    the policy's env steps (None for a factory)."""
    import importlib

    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is not None and (module_name == error.name or module_name.startswith(error.name + ".")):
            raise ValueError(f"--policy {given}: cannot import {module_name!r} ({error})") from None
        raise ValueError(f"--policy {given}: importing {module_name} raised {one_line(error)}") from None
    except Exception as error:  # the module's own code ran: whatever it raises is the user's to see
        raise ValueError(f"--policy {given}: importing {module_name} raised {one_line(error)}") from None
    try:
        target = getattr(module, attr)
    except AttributeError:
        raise ValueError(f"--policy {given}: module {module_name!r} has no {attr!r}") from None
    if not hasattr(target, "predict"):
        if not callable(target):
            raise ValueError(
                f"--policy {given} is neither a policy (has predict) nor a factory of one "
                f"(it is a {type(target).__name__}); name an object with predict, or a function returning one"
            )
        return None  # a factory's policy is checked once the run builds it
    try:
        steps = getattr(target, "env_steps", 0)
    except Exception as error:  # a property of the user's policy
        raise ValueError(f"--policy {given}: reading its env_steps raised {one_line(error)}") from None
    return check_env_steps(steps, f"--policy {given}")


def check_saved_env_steps(saved: Path, one_file: bool) -> None:
    """The env steps a saved agent records, checked before any folder is made where they can be
    read as plain JSON (the random agent's one file; a world-model save's ``state.json``): a
    ValueError naming ``--checkpoint`` and the file when they are no whole number >= 0. A file
    that does not read so is left to the agent's own load."""
    path = saved if one_file else saved / "state.json" if saved.is_dir() else Path(str(saved) + ".json")
    try:
        state = read_json(path)
    except (OSError, ValueError):
        return
    if isinstance(state, dict) and "env_steps" in state:
        check_env_steps(state["env_steps"], f"--checkpoint {saved} ({path.name})")


def check_sb3_source(args: argparse.Namespace) -> str:
    """The ``--sb3-algo`` of an ``--sb3-zip`` (``resolve_sb3_algo``: given, else the zip's own,
    else ppo, and never another than the zip's), and an ``--agent`` checked to name that model:
    ``sb3-zip`` (the default, no zoo agent's column) or ``sb3-<its algorithm>`` (``sb3-ppo`` and
    ``sb3-sac`` are the zoo's adapters, whose runs save such zips)."""
    algo, saved = resolve_sb3_algo(args.sb3_zip, args.sb3_algo)
    names = ("sb3-zip", *(f"sb3-{a}" for a in (saved or (algo,))))
    if args.agent is not None and args.agent not in names:
        model = " or ".join(a.upper() for a in (saved or (algo,)))
        raise ValueError(
            f"--agent {args.agent} with --sb3-zip: the zip holds an SB3 {model} model, filed as "
            f"{' or '.join(names)}; leave --agent out (sb3-zip) or pass --agent {names[1]}"
        )
    return algo


def _output_root(text: str) -> Path:
    """``--out``: a folder that exists or can be made, and that this user can write."""
    out = Path(text).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"--out {out} cannot be created ({error.strerror or error})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"--out {out} is not writable by this user")
    return out


# Env keywords the run's record fixes: set there, they would put a run under the wrong label.
PROTOCOL_KWARGS = {
    "split": "the protocol fixes (training on the train split, evaluation on the test split)",
    "variant": "the env ID names (choose another ID)",
    "domain": "the env ID names (choose another ID)",
    "task": "the env ID names (choose another ID)",
    "episode_length": "the protocol fixes (use --episode-steps)",
}


def check_whole_decisions(
    env_id: str, keywords: dict, protocol: Protocol, args: argparse.Namespace, training: bool
) -> None:
    """The env steps a run counts are whole decisions of the env's action repeat: an episode
    length, and when training, the budget and the evaluation interval that are not a multiple of
    it are refused (an agent stops at the next whole decision, past the budget the tables read
    the run by). ValueError naming the flag and the nearest values that are."""
    repeat = keywords.get("action_repeat")
    if not isinstance(repeat, int) or isinstance(repeat, bool) or repeat <= 1:
        return
    checks = [("--episode-steps", "episode_steps", keywords.get("episode_length"), "an episode is whole decisions")]
    if training:
        checks += [
            ("--total-steps", "total_steps", protocol.total_steps, "training stops at a whole decision, past it"),
            ("--eval-every", "eval_every", protocol.eval_every, "evaluations fall on whole decisions"),
        ]
    for flag, field_name, value, why in checks:
        if not isinstance(value, int) or value % repeat == 0:
            continue
        low = value // repeat * repeat
        nearest = f"{low} or {low + repeat}" if low else str(low + repeat)
        if getattr(args, field_name, None) is None:
            given = (
                f" (the {protocol.name} protocol's)"
                if field_name != "episode_steps" or protocol.episode_steps
                else f" ({env_id}'s registered episode_length)"
            )
        else:
            given = ""
        other = ", or another --env-kwarg action_repeat" if any(k == "action_repeat" for k, _ in args.env_kwarg) else ""
        raise ValueError(
            f"{flag} {value}{given} is not a multiple of {env_id}'s action_repeat {repeat} ({why}); "
            f"give {flag} {nearest}{other}"
        )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="noisy-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    what = p.add_argument_group("what to run")
    what.add_argument(
        "--agent",
        default=None,
        help="agent name (see --list); default: ours (with --sb3-zip or --policy: that policy)",
    )
    what.add_argument("--env", action="append", default=[], help="Gymnasium ID, repeatable or comma-separated")
    what.add_argument("--suite", action="append", default=[], help="named suite: " + ", ".join(suites()))
    what.add_argument(
        "--seeds", type=parse_seeds, default=None, help="count (0..N-1) or comma list; default: protocol's"
    )
    what.add_argument("--list", action="store_true", help="list agents, suites and protocols, then exit")
    proto = p.add_argument_group("protocol (defaults: section 4.1 of the paper)")
    proto.add_argument("--protocol", default="paper", help="preset: " + ", ".join(PROTOCOLS))
    proto.add_argument("--total-steps", type=int, help="env steps of training")
    proto.add_argument("--eval-every", type=int, help="env steps between evaluations")
    proto.add_argument("--eval-episodes", type=int, help="episodes per evaluation")
    proto.add_argument("--episode-steps", type=int, help="env steps per episode (env kwarg episode_length)")
    proto.add_argument("--agent-preset", help="agent config preset (paper, debug, cpu); default: protocol's")
    proto.add_argument(
        "--set",
        dest="overrides",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="override an agent config field (repeatable)",
    )
    proto.add_argument(
        "--env-kwarg",
        action="append",
        type=_key_value,
        default=[],
        metavar="KEY=VALUE",
        help="extra gymnasium.make kwarg, e.g. video_dir=/data/kinetics (repeatable)",
    )
    out = p.add_argument_group("where and how")
    out.add_argument("--out", default="runs", help="root of the run directories (default: runs/)")
    out.add_argument("--resume", action="store_true", help="continue runs from their last checkpoint")
    out.add_argument(
        "--checkpoint-minutes",
        type=float,
        default=10.0,
        help="also checkpoint at a training episode's end this many minutes after the last checkpoint, so a "
        "killed run loses at most about that much (world-model agents; 0: only at evaluations; default 10)",
    )
    out.add_argument("--force", action="store_true", help="wipe run directories holding another config")
    out.add_argument("--workers", type=int, default=1, help="parallel runs (processes or Ray tasks)")
    out.add_argument(
        "--eval-workers",
        type=int,
        default=None,
        help="processes playing an evaluation's episodes side by side (default: the cores available; 1: serial)",
    )
    out.add_argument("--backend", choices=("local", "ray"), default="local")
    out.add_argument("--ray-address", default=None, help="Ray cluster address (e.g. auto); default: a local Ray")
    out.add_argument("--tensorboard", action="store_true", help="write TensorBoard scalars per run")
    out.add_argument("--no-progress", action="store_true", help="no progress bars")
    out.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    out.add_argument(
        "--probe-checkpoints",
        action="store_true",
        help="also probe the agent at every checkpoint (rows of probes.jsonl); the final probe always runs",
    )
    proto.add_argument("--probe-episodes", type=int, help="episodes of the final probe (0: no probe)")
    p.add_argument(
        "--allow-env-imports",
        action="store_true",
        help="accept env IDs of Gymnasium's module:Name form, which import (run) the module first",
    )
    ev = p.add_argument_group("evaluate a given policy (no training)")
    ev.add_argument("--eval-only", action="store_true", help="one evaluation of a saved policy")
    ev.add_argument("--checkpoint", help="path an agent's save() wrote (with --agent)")
    ev.add_argument("--sb3-zip", help="a stable-baselines3 model zip (needs --trust-sb3-zip)")
    ev.add_argument(
        "--trust-sb3-zip",
        action="store_true",
        help="load --sb3-zip with stable-baselines3's load, which unpickles objects from the zip and "
        "so can run code from it: only for zips you trust",
    )
    ev.add_argument(
        "--sb3-algo",
        default=None,
        help="its algorithm class (ppo, sac, a2c, td3, ...); default: the one its data entry names, else ppo",
    )
    ev.add_argument("--policy", help="MODULE:ATTR: an object with predict, or a factory of one")
    return p


def _list_everything() -> str:
    from agents.zoo import AGENTS

    lines = ["agents:  " + ", ".join(sorted(AGENTS)), "suites:"]
    lines += [f"  {s.name:16s} {s.description} ({len(s.env_ids)} envs)" for s in suites().values()]
    lines.append("protocols:")
    lines += [f"  {name:8s} {proto.label}; agent preset {proto.agent_preset}" for name, proto in PROTOCOLS.items()]
    return "\n".join(lines)


def make_specs(args: argparse.Namespace) -> list[RunSpec]:
    """One RunSpec per (env, seed) from the parsed arguments; ValueError on bad input."""
    from agents.zoo import agent_class

    check_arguments(args)

    protocol = get_protocol(
        args.protocol,
        total_steps=args.total_steps,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        episode_steps=args.episode_steps,
        probe_episodes=args.probe_episodes,
    )
    if any(key == "seed" for key, _ in args.overrides):
        raise ValueError(
            "--set seed=...: a run's seed is its --seeds entry (the harness writes it into the config); "
            "use --seeds N or --seeds 0,4,7"
        )
    if args.sb3_zip and not args.trust_sb3_zip:
        raise ValueError(
            "--sb3-zip loads the zip with stable-baselines3's load, which unpickles objects from it and can "
            "run code; add --trust-sb3-zip if the file comes from someone you trust"
        )
    if args.sb3_zip and not Path(args.sb3_zip).is_file():
        raise ValueError(f"--sb3-zip {args.sb3_zip}: no such file")
    sb3_algo = check_sb3_source(args) if args.sb3_zip else (args.sb3_algo or "ppo")
    eval_source = args.sb3_zip or args.policy
    if args.policy and args.agent is not None:
        from agents.zoo import AGENTS

        if args.agent in AGENTS or args.agent == "sb3-zip":
            raise ValueError(
                f"--agent {args.agent} with --policy: {args.agent!r} is the column of "
                f"{'a zoo agent' if args.agent in AGENTS else 'SB3 zips'}, and a --policy is not it; leave --agent "
                "out (filed as policy) or give a name of your own"
            )
    agent = check_agent_name(args.agent or ("sb3-zip" if args.sb3_zip else "policy" if args.policy else "ours"))
    cls = config = None
    if not (args.eval_only and eval_source):
        # Unknown agent, preset or --set field, or a value of the wrong type: refused here,
        # before any run directory exists (the workers resolve the same config again).
        cls = agent_class(agent)
        config = apply_overrides(cls.config_preset(args.agent_preset or protocol.agent_preset), tuple(args.overrides))
    env_ids = [e.strip() for item in args.env for e in item.split(",") if e.strip()]
    for name in args.suite:
        env_ids += get_suite(name).env_ids
    if not env_ids:
        env_ids = list(protocol.default_envs or get_suite("paper-diverse").env_ids)
    for env_id in env_ids:
        if ":" in env_id and not args.allow_env_imports:
            module = env_id.split(":", 1)[0]
            raise ValueError(
                f"env ID {env_id!r} imports the module {module!r} first (Gymnasium's module:Name form), which "
                "runs its code; add --allow-env-imports to allow it, or use a registered ID (noisy-control list)"
            )
        check_env_id(env_id)
    if args.eval_only and not (args.checkpoint or eval_source):
        raise ValueError("--eval-only needs --checkpoint PATH, --sb3-zip PATH or --policy MODULE:ATTR")
    seeds = args.seeds if args.seeds is not None else list(range(protocol.seeds))
    for key, _ in args.env_kwarg:
        if key in PROTOCOL_KWARGS:
            raise ValueError(f"--env-kwarg {key}=...: {key} is what {PROTOCOL_KWARGS[key]}")
    env_kwargs = tuple((k, parse_value(v)) for k, v in args.env_kwarg)
    training = config is not None and not args.eval_only
    if training:
        preflight.check_device(config)
    concurrent = max(1, min(args.workers, len(seeds) * len(set(env_ids))))
    built_sizes = set()
    for env_id in dict.fromkeys(env_ids):
        for split in (protocol.train_split, protocol.test_split):
            keywords = check_env_kwargs(env_id, split, protocol.episode_steps, dict(env_kwargs))
        if keywords is not None:
            check_whole_decisions(env_id, keywords, protocol, args, training)
            if args.eval_only and args.policy:  # imported by check_arguments: cached
                module_name, _, attr = args.policy.partition(":")
                steps = check_policy_source(args.policy, module_name, attr)
                if steps is not None:
                    check_policy_decisions(steps, keywords.get("action_repeat"), f"--policy {args.policy}", env_id)
        if keywords is not None and training:
            # Networks it cannot build and memory it could never have, refused before its directory exists.
            if keywords["size"] not in built_sizes:  # the networks depend on the image size alone
                preflight.check_builds(cls, config, keywords)
                built_sizes.add(keywords["size"])
            preflight.check_memory(cls, config, protocol, keywords, concurrent)
            warning = preflight.never_trains(config, protocol, keywords)
            if warning:
                print(f"noisy-eval: warning: {env_id}: {warning}", file=sys.stderr)
    check_outside_runs(args.out, "--out")  # a resume of the run around it would delete this one
    out = _output_root(args.out)
    # An evaluation of a saved policy never shares a directory with the training run it came from.
    folder = f"{agent}-eval-only" if args.eval_only else agent
    specs = []
    for env_id in dict.fromkeys(env_ids):  # keep order, drop repeats
        for seed in seeds:
            specs.append(
                RunSpec(
                    env_id=env_id,
                    agent=agent,
                    seed=seed,
                    protocol=protocol,
                    run_dir=str(RunDir.for_run(out, env_id, folder, seed).root),
                    agent_preset=args.agent_preset,
                    overrides=tuple(args.overrides),
                    env_kwargs=env_kwargs,
                    resume=args.resume,
                    force=args.force,
                    tensorboard=args.tensorboard,
                    progress=not args.no_progress,
                    eval_only=args.eval_only,
                    checkpoint=args.checkpoint,
                    sb3_zip=args.sb3_zip,
                    sb3_algo=sb3_algo,
                    policy=args.policy,
                    probe_checkpoints=args.probe_checkpoints,
                    eval_workers=args.eval_workers if args.eval_workers is not None else available_cores(),
                    checkpoint_minutes=args.checkpoint_minutes,
                )
            )
    return specs


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("noisy-eval", _main, argv)


def _main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list_everything())
        return 0
    specs = make_specs(args)
    protocol = specs[0].protocol
    print(
        f"noisy-eval: {len(specs)} run(s), protocol {protocol.name} ({protocol.label}), "
        f"backend {args.backend}, workers {args.workers}, out {Path(specs[0].run_dir).parents[2]}",
        file=sys.stderr,
    )
    results = run_all(specs, backend=args.backend, workers=args.workers, ray_address=args.ray_address)
    print(summary_table(results))
    bad = [r for r in results if r.state != "done"]
    for r in results:
        for problem in r.problems:
            print(f"warning: {problem}", file=sys.stderr)
    if bad:
        print(f"\n{len(bad)} run(s) did not finish:", file=sys.stderr)
        for r in bad:
            print(
                f"  {r.env_id} {r.agent} seed {r.seed}: {r.state}: {r.error}\n    log: {r.log_path}",
                file=sys.stderr,
            )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
