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
import sys
from collections.abc import Sequence
from pathlib import Path

from leaderboard.cli_checks import home_text
from leaderboard.harness import preflight
from leaderboard.harness.arguments import (
    check_arguments,
    check_policy_source,
    check_protocol_kwargs,
    check_sb3_source,
    check_sb3_zip_file,
    check_whole_decisions,
    first_missing,
    key_value,
    output_root,
    parse_seeds,
    remove_if_empty,
)
from leaderboard.harness.cores import available_cores
from leaderboard.harness.factory import (
    apply_overrides,
    check_env_kwargs,
    check_policy_decisions,
    parse_value,
)
from leaderboard.harness.progress import summary_table
from leaderboard.harness.protocol import PROTOCOLS, check_env_id, get_protocol, get_suite, suites
from leaderboard.harness.workers import RunSpec, run_all
from leaderboard.outputs import check_outside_runs
from leaderboard.rundir import RunDir, check_agent_name
from noisy_control.clierrors import DEBUG_HELP, run_cli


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
        type=key_value,
        default=[],
        metavar="KEY=VALUE",
        help="override an agent config field (repeatable)",
    )
    proto.add_argument(
        "--env-kwarg",
        action="append",
        type=key_value,
        default=[],
        metavar="KEY=VALUE",
        help="extra gymnasium.make kwarg, e.g. video_dir=/data/kinetics (repeatable)",
    )
    out = p.add_argument_group("where and how")
    out.add_argument("--out", default="runs", type=home_text, help="root of the run directories (default: runs/)")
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
    ev.add_argument("--checkpoint", type=home_text, help="path an agent's save() wrote (with --agent)")
    ev.add_argument("--sb3-zip", type=home_text, help="a stable-baselines3 model zip (needs --trust-sb3-zip)")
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
    if args.sb3_zip:
        check_sb3_zip_file(args.sb3_zip)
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
    if args.probe_checkpoints:
        from agents.zoo import AGENTS, world_model_agents

        # An unknown name is agent_class's to refuse below, naming the agents there are.
        if args.eval_only or (agent in AGENTS and agent not in world_model_agents()):
            what = "an --eval-only run has no checkpoints" if args.eval_only else f"--agent {agent} has no latent"
            raise ValueError(
                f"--probe-checkpoints probes a training world-model agent's latents at its checkpoints, and {what}; "
                "leave --probe-checkpoints out"
            )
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
    check_protocol_kwargs(key for key, _ in args.env_kwarg)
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
    out = output_root(args.out)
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
    made = first_missing(Path(args.out))  # None when --out exists
    specs = make_specs(args)
    protocol = specs[0].protocol
    print(
        f"noisy-eval: {len(specs)} run(s), protocol {protocol.name} ({protocol.label}), "
        f"backend {args.backend}, workers {args.workers}, out {Path(specs[0].run_dir).parents[2]}",
        file=sys.stderr,
    )
    try:
        results = run_all(specs, backend=args.backend, workers=args.workers, ray_address=args.ray_address)
    except BaseException:  # e.g. no Ray cluster at --ray-address: no run started, no empty --out left
        remove_if_empty(made)
        raise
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
