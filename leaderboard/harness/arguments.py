"""``noisy-eval``'s flag checks: each value, and each combination of flags, checked before any run
folder is made, with a one-line ValueError naming the flag and the way out.

``leaderboard.harness.cli`` parses the flags and calls these; the benchmarks reuse
``parse_seeds``, ``check_keys_once``, ``check_agent_configs`` and ``check_env_setups``.
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import socket
import zipfile
from collections.abc import Iterable
from pathlib import Path

from leaderboard.cli_checks import MAX_SEED, MAX_SEED_COUNT, check_no_dangling_parent
from leaderboard.harness.factory import (
    check_env_kwargs,
    check_env_steps,
    resolve_agent,
    resolve_sb3_algo,
)
from leaderboard.harness.protocol import Protocol
from noisy_control.clierrors import one_line
from noisy_control.fileio import read_json


def key_value(text: str) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected key=value, got {text!r}")
    return key.strip(), value


def parse_seeds(text: str) -> list[int]:
    """``3`` -> seeds 0, 1, 2; ``0,4,7`` -> exactly those (each once, none negative); ``5,`` -> seed
    5 alone (one trailing comma is allowed; an empty entry elsewhere, as in ``0,,1`` or ``,3``, is
    refused: a seed was likely left out); a count at most ``MAX_SEED_COUNT`` (a larger one would
    build its list of seeds before saying it is too many runs)."""
    try:
        if "," in text:
            entries = text.split(",")
            if len(entries) > 1 and not entries[-1].strip():
                entries.pop()  # one trailing comma ends the list: '5,' is seed 5 alone ('5' is a count)
            if any(not entry.strip() for entry in entries):
                # '0,,1' or ',3' is a typo more likely than a wish to skip it: a seed was left out.
                raise argparse.ArgumentTypeError(
                    f"--seeds {text}: an empty entry in the list (a seed left out?); list each seed once "
                    "(0,4,7; 5, for seed 5 alone) or give a count (3)"
                )
            seeds = [int(s) for s in entries]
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


def check_keys_once(flag: str, pairs: list[tuple[str, str]]) -> None:
    """ValueError for a key that a repeatable KEY=VALUE ``flag`` gives twice: a dict of them would
    keep the last value silently, so a typo or a pasted line would run another config than the one
    read in the command (the run-folder reader refuses a duplicated JSON key for the same reason)."""
    seen: dict[str, str] = {}
    for key, value in pairs:
        if key in seen:
            raise ValueError(
                f"{flag} {key}={value}: {key} is already given as {key}={seen[key]} (one would be ignored); "
                f"give each key once"
            )
        seen[key] = value


MAX_EVAL_EPISODES = 10_000  # the paper's protocol plays 10


def check_arguments(args: argparse.Namespace) -> None:
    """ValueError naming the flag for combinations argparse cannot see, before anything runs."""
    for flag in ("--agent", "--agent-preset", "--out", "--checkpoint", "--sb3-zip", "--policy"):
        given = getattr(args, flag[2:].replace("-", "_"), None)
        if given is not None and not given.strip():  # '' reads as not given: the default, or the cwd
            raise ValueError(f"{flag} takes a value, got an empty one (leave the flag out for its default)")
    for flag, pairs in (("--set", args.overrides), ("--env-kwarg", args.env_kwarg)):
        check_keys_once(flag, pairs)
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
    for flag, given in (("--trust-sb3-zip", args.trust_sb3_zip), ("--sb3-algo", args.sb3_algo)):
        if given and not args.sb3_zip:
            raise ValueError(f"{flag} is read only with --sb3-zip (the model it loads); leave {flag} out")
    if args.ray_address is not None and not args.ray_address.strip():
        raise ValueError("--ray-address takes a value, got an empty one (leave the flag out for a local Ray)")
    if args.ray_address is not None and args.backend != "ray":
        raise ValueError(
            f"--ray-address {args.ray_address} names the cluster of --backend ray; add --backend ray, or leave "
            "--ray-address out to run here"
        )
    if args.backend == "ray" and args.ray_address is not None:
        check_ray_address(args.ray_address)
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


def check_agent_configs(
    agents: list[str], preset: str, overrides: tuple[tuple[str, str], ...], flag: str = "--agents"
) -> None:
    """Each agent's config resolves (its preset, then every ``--set``), as each run will resolve it:
    a field an agent lacks, or a value of the wrong type, is one error before any run starts, not
    a failure of each run after the others trained."""
    for agent in agents:
        try:
            resolve_agent(agent, preset, overrides, 0)
        except (ValueError, TypeError) as error:
            raise ValueError(f"{flag} {agent} with --preset {preset} and --set: {error}") from None


def check_env_setups(env_ids: list[str], env_kwargs: dict[str, object], episode_steps: int | None = None) -> None:
    """Each env's keyword checks on its training and test splits (``factory.check_env_kwargs``),
    before any run starts; a keyword the protocol or the ID fixes (``PROTOCOL_KWARGS``) is refused:
    ``split=test`` would train on the test split."""
    check_protocol_kwargs(env_kwargs)
    for env_id in env_ids:
        for split in ("train", "test"):
            check_env_kwargs(env_id, split, episode_steps, env_kwargs)


RAY_CONNECT_SECONDS = 5.0
"""How long ``check_ray_address`` waits for a cluster's port to answer (Ray itself retries for minutes)."""


def check_ray_address(address: str) -> None:
    """A ``--ray-address`` of the HOST:PORT form (``ray://`` too) must answer on its port before
    Ray is asked to join it; ``auto``, ``local`` and other schemes' addresses (``anyscale://...``)
    are Ray's to resolve (``workers._run_ray``)."""
    address = address.strip()
    scheme, sep, _ = address.partition("://")
    if address in ("auto", "local") or (sep and scheme != "ray"):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--ray-address {address}: expected auto, local or HOST:PORT (e.g. 10.0.0.5:6379)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_SECONDS).close()
    except socket.gaierror as error:
        raise ValueError(f"--ray-address {address}: host {host!r} not found ({error.strerror})") from None
    except OSError as error:
        raise ValueError(
            f"--ray-address {address}: no Ray cluster answered within {RAY_CONNECT_SECONDS:g} s ({error}); start "
            "one with `ray start --head` and give the address it prints, or leave --ray-address out"
        ) from None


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


def check_sb3_zip_file(given: str) -> None:
    """``--sb3-zip``: a regular file that is a zip archive (what an SB3 model's ``save`` writes);
    else a one-line ValueError saying which it is not, before any run folder is made (a text file
    failed at the run's start with the advice to pass another --sb3-algo, and a FIFO or folder
    read as "no such file")."""
    path = Path(given)
    if not path.exists():
        raise ValueError(f"--sb3-zip {given}: no such file")
    if not path.is_file():
        raise ValueError(f"--sb3-zip {given} is not a regular file (a folder, FIFO or device); give a model's zip")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"--sb3-zip {given} is not a zip file; give the zip an SB3 model's save wrote")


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


def output_root(text: str) -> Path:
    """``--out``: a folder that exists or can be made, and that this user can write, and that is
    no link: runs written through one land where it leads, and the leaderboard, given the link's
    target, reads them under paths the run folders do not name. A folder above it may be a link
    (``/tmp`` is one on some systems), if it leads somewhere."""
    given = Path(text).expanduser()
    if given.is_symlink():
        raise ValueError(f"--out {text} is a link; give the folder itself ({given.resolve()}) or another")
    check_no_dangling_parent(text, "--out", "folder")  # making it would create the link's target
    out = given.resolve()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"--out {out} cannot be created ({error.strerror or error})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"--out {out} is not writable by this user")
    return out


def first_missing(path: Path) -> Path | None:
    """The outermost folder of ``path`` that does not exist yet (what making it creates), or None."""
    path = path.expanduser().absolute()
    missing = None
    for folder in (path, *path.parents):
        if folder.exists() or folder.is_symlink():
            break
        missing = folder
    return missing


def remove_if_empty(folder: Path | None) -> None:
    """Remove ``folder`` and the folders under it when none holds a file (the folders an invocation
    made for runs that never started); a folder with anything in it is kept, as is every link."""
    if folder is None or folder.is_symlink() or not folder.is_dir():
        return
    for root, dirs, files in os.walk(folder):
        if files or any(Path(root, name).is_symlink() for name in dirs):
            return
    for root, _, _ in sorted(os.walk(folder), key=lambda entry: -len(Path(entry[0]).parts)):
        Path(root).rmdir()


# Env keywords the run's record fixes: set there, they would put a run under the wrong label.
PROTOCOL_KWARGS = {
    "split": "the protocol fixes (training on the train split, evaluation on the test split)",
    "variant": "the env ID names (choose another ID)",
    "domain": "the env ID names (choose another ID)",
    "task": "the env ID names (choose another ID)",
    "episode_length": "the protocol fixes (use --episode-steps)",
}


def check_protocol_kwargs(keys: Iterable[str]) -> None:
    """ValueError for an ``--env-kwarg`` key the protocol or the env ID fixes (``PROTOCOL_KWARGS``)."""
    for key in keys:
        if key in PROTOCOL_KWARGS:
            raise ValueError(f"--env-kwarg {key}=...: {key} is what {PROTOCOL_KWARGS[key]}")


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
