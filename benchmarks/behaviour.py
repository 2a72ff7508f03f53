"""The zoo's behaviour as numbers: a seeded short training of every agent, recorded or compared.

A refactor that must keep behaviour records the numbers before it and compares after it:

    python benchmarks/behaviour.py record /tmp/before.json --checkpoints /tmp/before-ckpt
    ... change the code ...
    python benchmarks/behaviour.py compare /tmp/before.json --checkpoints /tmp/before-ckpt

Each agent trains on ``NoisySynthetic/Dot-diverse-v0`` (one distractor) with its ``debug`` preset
made smaller (100 prefill steps, 2 updates every 100 env steps, 400 env steps: 8 updates); the
record holds every update's metrics, a digest of each parameter tensor (SHA-256 of its bytes,
compared as a multiset so that renamed or reordered modules still match) and the returns of two
deterministic test episodes. ``compare`` exits 1 when any number differs by more than
``--rtol`` (0: bit for bit) or a metric is gone (a new one is fine) and, with ``--checkpoints``,
also loads each checkpoint saved by ``record`` into the current code (old checkpoints must keep
loading). The numbers depend on the
machine's CPU kernels and thread count: record and compare on one machine, one thread.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))  # results.py, as when run as a script
from results import add_results_flag

from noisy_control.clierrors import DEBUG_HELP, path_value, run_cli

ENV_ID, ENV_KWARGS = "NoisySynthetic/Dot-diverse-v0", {"num_distractors": 1}
OVERRIDES = (("prefill", "100"), ("train_every", "100"), ("train_steps", "2"), ("pretrain_updates", "0"))
TOTAL_STEPS, EVAL_EVERY, EVAL_EPISODES = 400, 100, 2


def zoo_agents() -> list[str]:
    from agents.zoo import AGENTS

    return [name for name in AGENTS if not name.startswith("sb3-")] + ["sb3-ppo"]


def _digests(agent: Any) -> list[str]:
    modules = [getattr(agent, name) for name in ("world_model", "actor_critic") if hasattr(agent, name)]
    if hasattr(agent, "model") and hasattr(agent.model, "policy"):  # stable-baselines3
        modules.append(agent.model.policy)
    tensors = [t for module in modules for t in module.state_dict().values()]
    return sorted(hashlib.sha256(t.detach().cpu().contiguous().numpy().tobytes()).hexdigest()[:16] for t in tensors)


def fingerprint(name: str, checkpoint: Path | None, extra: tuple[tuple[str, str], ...] = ()) -> dict[str, Any]:
    """One agent's seeded short training: metrics per evaluation point, returns, parameter digests."""
    from leaderboard.harness.evaluation import run_episodes
    from leaderboard.harness.factory import make_env, resolve_agent

    overrides = OVERRIDES if name not in ("random",) and not name.startswith("sb3-") else ()
    cls, config = resolve_agent(name, "debug", (*overrides, *extra), seed=3)
    env = make_env(ENV_ID, "train", None, ENV_KWARGS)
    test_env = make_env(ENV_ID, "test", None, ENV_KWARGS)
    torch.manual_seed(3)
    agent = cls.build(env, config)
    points: list[dict[str, Any]] = []

    def callback(env_steps: int, learner: Any) -> bool:
        returns, _ = run_episodes(learner, test_env, 3, len(points), EVAL_EPISODES)
        points.append({"env_steps": env_steps, "metrics": learner.metrics(), "returns": returns})
        return True

    agent.learn(TOTAL_STEPS, callback=callback, eval_every=EVAL_EVERY)
    if checkpoint is not None:
        agent.save(checkpoint / name)
    return {"points": points, "parameters": _digests(agent)}


def _differences(name: str, before: Any, after: Any, rtol: float, where: str = "") -> list[str]:
    if isinstance(before, dict) and isinstance(after, dict):
        # A metric the code now also records is no change of behaviour; one it lost is.
        extra_ok = where.endswith(".metrics")
        if not set(before) <= set(after) or (not extra_ok and before.keys() != after.keys()):
            return [f"{name}{where}: keys {sorted(set(before) ^ set(after))} differ"]
        return [d for key in before for d in _differences(name, before[key], after[key], rtol, f"{where}.{key}")]
    if isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            return [f"{name}{where}: {len(before)} entries before, {len(after)} after"]
        out = []
        for i, (a, b) in enumerate(zip(before, after, strict=True)):
            out += _differences(name, a, b, rtol, f"{where}[{i}]")
        return out
    if isinstance(before, float) and isinstance(after, float):
        same = before == after or (math.isnan(before) and math.isnan(after))
        if same or math.isclose(before, after, rel_tol=rtol, abs_tol=0.0):
            return []
        return [f"{name}{where}: {before!r} before, {after!r} after"]
    return [] if before == after else [f"{name}{where}: {before!r} before, {after!r} after"]


def main(argv: list[str] | None = None) -> int:
    return run_cli("behaviour.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["record", "compare"])
    parser.add_argument("file", type=path_value, help="the record (written by record, read by compare)")
    parser.add_argument("--agents", default=",".join(zoo_agents()), help="comma-separated zoo names")
    parser.add_argument("--checkpoints", type=path_value, help="record: save each agent here; compare: load them")
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance of compare (0: bit for bit)")
    add_results_flag(parser, "compare: also write benchmarks/results/NAME.json with the outcome")
    parser.add_argument("--baseline-commit", help="the commit the record was made on (stored in --results)")
    parser.add_argument(
        "--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
        help="a further config override (for paths the debug presets leave off, e.g. mi_warmup_updates=0)",
    )  # fmt: skip
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    names = args.agents.split(",")
    extra = tuple(tuple(item.split("=", 1)) for item in args.extra)
    if args.mode == "record":
        record = {name: fingerprint(name, args.checkpoints, extra) for name in names}
        args.file.write_text(json.dumps(record, indent=1))
        print(f"recorded {len(record)} agents in {args.file}")
        return 0
    before = json.loads(args.file.read_text())
    problems: list[str] = []
    outcome: dict[str, Any] = {}
    for name in names:
        after = json.loads(json.dumps(fingerprint(name, None, extra)))
        found = _differences(name, before[name], after, args.rtol)
        if args.checkpoints is not None:
            from agents.zoo import agent_class

            try:
                agent_class(name).load(args.checkpoints / name)
            except Exception as error:  # reported per agent
                found.append(f"{name}: the old checkpoint does not load: {type(error).__name__}: {error}")
        print(f"{name}: {'same' if not found else f'{len(found)} differences'}", flush=True)
        outcome[name] = {"same": not found, "differences": found[:20]}
        problems += found
    for line in problems[:50]:
        print("  " + line)
    if args.results:
        from results import write_result

        values = {
            "baseline_commit": args.baseline_commit, "overrides": [*map("=".join, OVERRIDES), *args.extra],
            "rtol": args.rtol, "checkpoints_loaded": args.checkpoints is not None, "agents": outcome,
        }  # fmt: skip
        print(f"wrote {write_result(args.results, values)}")
    return 1 if problems else 0


if __name__ == "__main__":
    np.set_printoptions(precision=17)
    sys.exit(main())
