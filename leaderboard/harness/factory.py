"""Building what a run needs: envs with the protocol's kwargs, agents with overrides, policies to
evaluate, and the resolved config written beside the results."""

from __future__ import annotations

import dataclasses
import importlib
import json
import platform
import time
from pathlib import Path
from typing import Any

import gymnasium

from agents.kit.fields import parse_override
from leaderboard.harness.protocol import Protocol, check_env_id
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


def load_policy(spec: Any, env: gymnasium.Env) -> tuple[Any, int, dict[str, Any]]:
    """The policy of an --eval-only run: (policy, its env steps, a description for config.json).

    Sources, first that is given: ``--policy module:attr`` (an object with ``predict`` or a
    zero-argument factory of one), ``--sb3-zip`` (any stable-baselines3 model), ``--checkpoint``
    (what the agent's ``save`` wrote).
    """
    if spec.policy:
        module_name, _, attr = spec.policy.partition(":")
        target = getattr(importlib.import_module(module_name), attr)
        policy = target if hasattr(target, "predict") else target()
        if not hasattr(policy, "predict"):
            raise TypeError(f"{spec.policy} is neither a Policy (has predict) nor a factory of one")
        return policy, int(getattr(policy, "env_steps", 0)), {"policy": spec.policy}
    if spec.sb3_zip:
        from agents.adapters.sb3 import load_sb3_model

        model = load_sb3_model(spec.sb3_zip, spec.sb3_algo)
        return (
            model,
            int(model.num_timesteps) * action_repeat_of(env),
            {"sb3_zip": str(Path(spec.sb3_zip).resolve())},
        )
    if spec.checkpoint:
        from agents.zoo import agent_class

        agent = agent_class(spec.agent).load(spec.checkpoint, env=env)
        return agent, int(agent.env_steps), {"checkpoint": str(Path(spec.checkpoint).resolve())}
    raise ValueError("--eval-only needs --checkpoint PATH, --sb3-zip PATH or --policy MODULE:ATTR")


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
