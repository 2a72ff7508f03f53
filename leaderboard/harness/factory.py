"""Building what a run needs: envs with the protocol's kwargs, agents with overrides, policies to
evaluate, and the resolved config written beside the results."""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import numbers
import platform
import time
import zipfile
from pathlib import Path
from typing import Any

import gymnasium

from agents.kit.fields import parse_override
from leaderboard.harness.protocol import MAX_COUNT, Protocol, check_env_id
from noisy_control.clierrors import one_line
from noisy_control.conventions import action_repeat_of
from noisy_control.fileio import json_default
from noisy_control.keywords import check_keywords
from noisy_control.registry import lookup, variant_kwargs


def make_env(env_id: str, split: str, episode_steps: int | None, env_kwargs: dict[str, Any]) -> gymnasium.Env:
    """``gymnasium.make`` with the split and episode length of the protocol."""
    check_env_id(env_id)
    kwargs = {"split": split, **env_kwargs}
    if episode_steps is not None:
        kwargs.setdefault("episode_length", episode_steps)
    return gymnasium.make(env_id, **kwargs)


def parse_value(text: str) -> Any:
    """``--env-kwarg`` values: JSON where it parses (numbers, true, [1, 2], null), else the string;
    the env's own keyword checks then say what each keyword takes."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def apply_overrides(config: Any, overrides: tuple[tuple[str, str], ...]) -> Any:
    """``dataclasses.replace`` with ``key=value`` strings, each parsed as its field's declared type."""
    if not overrides:
        return config
    changes = {key: parse_override(type(config), key, raw) for key, raw in overrides}
    return dataclasses.replace(config, **changes)


def check_env_kwargs(
    env_id: str, split: str, episode_steps: int | None, env_kwargs: dict[str, Any]
) -> dict[str, Any] | None:
    """The env's own keyword checks on what the run would pass, without building the env
    (ValueError naming the keyword): the checked keywords, registry defaults included (``size``
    as (height, width)); None for IDs from outside this package (left to ``gymnasium.make``)."""
    try:
        entry, variant = lookup(env_id)
    except ValueError:
        return None
    module_name, class_name = entry.entry_point.split(":")
    env_class = getattr(importlib.import_module(module_name), class_name)
    fixed = variant_kwargs(variant)  # what the ID names (a distracting level's noise axes)
    for key in env_kwargs:
        if key in fixed and key != "variant":
            raise ValueError(
                f"--env-kwarg {key}=...: {env_id} sets {key}={fixed[key]!r} (its results are filed under that ID); "
                "choose the ID of the setup you want (noisy-control list)"
            )
    # As make_env passes them: the protocol's episode length over the registered one.
    length = {"episode_length": episode_steps} if episode_steps is not None else {}
    given = {**entry.kwargs, **fixed, **length, **env_kwargs, "split": split}
    try:
        return check_keywords(env_id, env_class.KEYWORDS, given)
    except ValueError as error:
        raise ValueError(f"--env-kwarg: {error}") from None


def resolve_agent(name: str, preset: str, overrides: tuple[tuple[str, str], ...], seed: int) -> tuple[Any, Any]:
    """The agent class and its resolved config (preset, then overrides, then the run's seed)."""
    from agents.zoo import agent_class

    cls = agent_class(name)
    config = apply_overrides(cls.config_preset(preset), overrides)
    if "seed" in {f.name for f in dataclasses.fields(config)}:
        config = dataclasses.replace(config, seed=seed)
    return cls, config


def env_spec_json(env: gymnasium.Env | None) -> Any:
    """``env.spec`` as JSON (its own ``to_json`` when the kwargs allow, else id + kwargs)."""
    if env is None or env.spec is None:
        return None
    try:
        return json.loads(env.spec.to_json())
    except Exception:  # kwargs holding non-JSON values: keep what identifies the env
        kwargs = {k: v if _jsonable(v) else repr(v) for k, v in (env.spec.kwargs or {}).items()}
        return {"id": env.spec.id, "entry_point": repr(env.spec.entry_point), "kwargs": kwargs}


def noise_setup(env: gymnasium.Env | None) -> Any:
    """What the agent really sees: the env's resolved ``noise_setup()`` (video source included,
    also one that came from ``$NOISY_CONTROL_VIDEO_DIR``); None for envs without one."""
    setup = getattr(getattr(env, "unwrapped", None), "noise_setup", None)
    if not callable(setup):
        return None
    return json.loads(json.dumps(setup(), default=json_default))


def _jsonable(value: Any) -> bool:
    try:
        json.dumps(value)
    except (TypeError, ValueError):
        return False
    return True


def resolved_config(spec: Any, protocol: Protocol, config: Any, train_env: Any, test_env: Any) -> dict[str, Any]:
    """The JSON written to config.json: what decides the results, and where they came from."""
    from leaderboard.rundir import git_commit
    from noisy_control import __version__

    return {
        "env_id": spec.env_id,
        "agent": spec.agent,
        "seed": spec.seed,
        "agent_preset": spec.agent_preset or protocol.agent_preset,
        "agent_config": dataclasses.asdict(config) if config is not None else None,
        "agent_config_class": f"{type(config).__module__}.{type(config).__qualname__}" if config else None,
        "protocol": protocol.to_dict(),
        "budget": protocol.label,
        "env_kwargs": dict(spec.env_kwargs),
        "train_env_spec": env_spec_json(train_env),
        "test_env_spec": env_spec_json(test_env),
        "train_noise_setup": noise_setup(train_env),
        "test_noise_setup": noise_setup(test_env),
        "package_version": __version__,
        "git_commit": git_commit(),
        "host": platform.node(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


SB3_ALGOS = ("a2c", "ddpg", "dqn", "ppo", "sac", "td3")
"""The stable-baselines3 algorithms ``--sb3-algo`` names (``agents.adapters.sb3.load_sb3_model``)."""

# What each algorithm's zip holds in its plain-JSON ``data`` entry (its attributes) and the others'
# lack, first match wins: TD3 and DDPG (a TD3 with other defaults) save the same attributes.
_SB3_MARKS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("clip_range", ("ppo",)),
    ("exploration_fraction", ("dqn",)),
    ("target_entropy", ("sac",)),
    ("policy_delay", ("td3", "ddpg")),
    ("rollout_buffer_class", ("a2c",)),  # on-policy without PPO's clip_range
)
_MAX_SB3_DATA_BYTES = 64 << 20


def sb3_zip_algorithms(path: str | Path) -> tuple[str, ...] | None:
    """The algorithm(s) whose ``save`` wrote the stable-baselines3 zip at ``path``, read from its
    ``data`` entry as plain JSON (nothing is unpickled); None when the zip does not tell (not a
    zip, no ``data``, an SB3 version or algorithm that saves other attributes)."""
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("data")
            if info.file_size > _MAX_SB3_DATA_BYTES:
                return None
            data = json.loads(archive.read(info))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, RuntimeError, EOFError):
        return None
    if not isinstance(data, dict):
        return None
    for key, algos in _SB3_MARKS:
        if key in data:
            return algos
    return None


def check_env_steps(value: Any, source: str) -> int:
    """The env steps a policy to evaluate was trained for, as an int: a whole number in [0,
    ``MAX_COUNT``] (an integral float such as 1e6 too, never a bool), else a one-line ValueError
    naming ``source`` (the flag and its value) and the value."""
    whole = isinstance(value, numbers.Integral) or (
        isinstance(value, float) and math.isfinite(value) and value.is_integer()
    )
    if isinstance(value, bool) or not whole or not 0 <= value <= MAX_COUNT:
        raise ValueError(
            f"{source}: env_steps {repr(value)[:40]} is not a whole number of env steps in [0, {MAX_COUNT:.0e}] "
            "(the env steps the policy was trained for, as the results file them); give the policy an env_steps "
            "attribute that is one, or leave it out (0)"
        )
    return int(value)


def check_policy_decisions(steps: int, repeat: Any, source: str, env: str) -> int:
    """``steps`` of a policy to evaluate are whole decisions of ``env``'s action repeat
    (``repeat``; anything but an int > 1 checks nothing): the results file a policy at the env
    steps it was trained for, which a run of that env only reaches in whole decisions. Else a
    one-line ValueError naming ``source``."""
    if isinstance(repeat, int) and not isinstance(repeat, bool) and repeat > 1 and steps % repeat:
        low = steps // repeat * repeat
        raise ValueError(
            f"{source}: env_steps {steps} is not a multiple of {env}'s action_repeat {repeat} (a policy trained "
            f"there took whole decisions: {low} or {low + repeat}); give the policy its true env steps"
        )
    return steps


def resolve_sb3_algo(path: str | Path, algo: str | None) -> tuple[str, tuple[str, ...] | None]:
    """The ``--sb3-algo`` to load the zip at ``path`` with (``algo``, else the zip's own, else ppo)
    and the algorithm(s) the zip's data entry names (None: it does not tell); a one-line ValueError
    naming ``--sb3-algo`` for an unknown name or one that is not the zip's."""
    saved = sb3_zip_algorithms(path)
    chosen = (algo or (saved[0] if saved else "ppo")).lower()
    if chosen not in SB3_ALGOS:
        raise ValueError(f"--sb3-algo {algo}: unknown SB3 algorithm; choose from {', '.join(SB3_ALGOS)}")
    if saved is not None and chosen not in saved:
        names = " or ".join(a.upper() for a in saved)
        raise ValueError(
            f"--sb3-algo {algo}: --sb3-zip {path} holds an SB3 {names} model (read from its data entry); "
            f"pass --sb3-algo {saved[0]}, or leave --sb3-algo out to use the zip's own"
        )
    return chosen, saved


def load_sb3_zip(path: str | Path, algo: str | None) -> Any:
    """``load_sb3_model`` with a one-line ValueError naming ``--sb3-algo`` when the zip is no
    model of ``algo`` (SB3's own load fails deep inside, e.g. an AttributeError on ``actor``)."""
    from agents.adapters.sb3 import load_sb3_model

    chosen, _ = resolve_sb3_algo(path, algo)
    try:
        return load_sb3_model(path, chosen)
    except Exception as error:  # SB3 builds the model from the zip's objects: any error may come out
        raise ValueError(
            f"--sb3-zip {path} does not load as an SB3 {chosen.upper()} model (--sb3-algo {chosen}: "
            f"{one_line(error, 200)}); pass the --sb3-algo of the algorithm that saved it"
        ) from None


def load_policy(spec: Any, env: gymnasium.Env) -> tuple[Any, int, dict[str, Any]]:
    """The policy of an --eval-only run: (policy, its env steps, a description for config.json).

    Sources, first that is given: ``--policy module:attr`` (an object with ``predict`` or a
    zero-argument factory of one), ``--sb3-zip`` (any stable-baselines3 model), ``--checkpoint``
    (what the agent's ``save`` wrote). The env steps are a whole number >= 0 (``check_env_steps``),
    else a ValueError naming the source.
    """
    if spec.policy:
        module_name, _, attr = spec.policy.partition(":")
        target = getattr(importlib.import_module(module_name), attr)
        policy = target if hasattr(target, "predict") else target()
        if not hasattr(policy, "predict"):
            raise TypeError(f"{spec.policy} is neither a Policy (has predict) nor a factory of one")
        source = f"--policy {spec.policy}"
        steps = check_env_steps(getattr(policy, "env_steps", 0), source)
        if env is not None:
            check_policy_decisions(steps, action_repeat_of(env), source, _env_name(env))
        return policy, steps, {"policy": spec.policy}
    if spec.sb3_zip:
        model = load_sb3_zip(spec.sb3_zip, spec.sb3_algo)
        timesteps = check_env_steps(model.num_timesteps, f"--sb3-zip {spec.sb3_zip} (its num_timesteps)")
        steps = check_env_steps(timesteps * action_repeat_of(env), f"--sb3-zip {spec.sb3_zip}")
        return model, steps, {"sb3_zip": str(Path(spec.sb3_zip).resolve())}
    if spec.checkpoint:
        from agents.zoo import agent_class

        agent = agent_class(spec.agent).load(spec.checkpoint, env=env)
        steps = check_env_steps(agent.env_steps, f"--checkpoint {spec.checkpoint}")
        check_policy_decisions(steps, action_repeat_of(env), f"--checkpoint {spec.checkpoint}", _env_name(env))
        return agent, steps, {"checkpoint": str(Path(spec.checkpoint).resolve())}
    raise ValueError("--eval-only needs --checkpoint PATH, --sb3-zip PATH or --policy MODULE:ATTR")


def _env_name(env: Any) -> str:
    spec = getattr(env, "spec", None)
    return str(getattr(spec, "id", None) or "the env")


class ProgressWrapper(gymnasium.Wrapper):
    """Counts env steps of training (decisions x action repeat) to drive the live progress bar.

    Agents report only at evaluation points; this keeps steps/s current in between at no cost
    to the agent (one integer add per step, a bar refresh every ~0.5 s).
    """

    def __init__(self, env: gymnasium.Env) -> None:
        super().__init__(env)
        self._repeat = action_repeat_of(env)
        self._progress: Any = None
        self._steps = 0
        self._next_refresh = 0.0

    def attach(self, progress: Any, env_steps: int) -> None:
        self._progress, self._steps = progress, env_steps

    def step(self, action: Any) -> Any:
        out = self.env.step(action)
        self._steps += self._repeat
        if self._progress is not None and time.perf_counter() >= self._next_refresh:
            self._progress.update(self._steps)
            self._next_refresh = time.perf_counter() + 0.5
        return out
