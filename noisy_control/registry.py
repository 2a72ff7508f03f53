"""The one table of every Gymnasium ID this package provides.

Everything else (registration, ``list_ids``, the generated tests, the README table) reads this
module. Importing it is cheap: entry points are strings, so no simulator is loaded until ``make``.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

VARIANTS: tuple[str, ...] = ("noiseless", "uniform", "diverse")
SPLITS: tuple[str, ...] = ("train", "test")
VERSION = 0

# NoisyDMC's noise beyond the background (noisy_control.dmc.axes), and the registered levels of
# all of them together: ``distracting-{level}`` is the diverse background plus every axis at the
# level (static), registered for the paper's six tasks.
NOISE_AXES: tuple[str, ...] = ("camera", "colour", "jitter", "sensor")
NOISE_LEVELS: tuple[str, ...] = ("easy", "medium", "hard")
# Every task of the table pays a reward in [0, 1] per control step (an env step; dm_control's
# suite by its design, Dot and RoboDesk's TV task by their clipping), so an episode's return lies
# between 0 and its length in env steps: the leaderboard refuses rows outside.
REWARD_PER_STEP: tuple[float, float] = (0.0, 1.0)
# The strength each level stands for: the Distracting Control Suite's scales.
NOISE_LEVEL_STRENGTHS: Mapping[str, float] = MappingProxyType(dict(zip(NOISE_LEVELS, (0.1, 0.2, 0.3), strict=True)))
DISTRACTING_VARIANTS: tuple[str, ...] = tuple(f"distracting-{level}" for level in NOISE_LEVELS)
ALL_VARIANTS: tuple[str, ...] = (*VARIANTS, *DISTRACTING_VARIANTS)


def variant_kwargs(variant: str) -> dict[str, Any]:
    """The env keywords a registered variant name stands for."""
    if variant in DISTRACTING_VARIANTS:
        level = variant.removeprefix("distracting-")
        return {"variant": "diverse", **{f"{axis}_noise": level for axis in NOISE_AXES}}
    return {"variant": variant}


# dm_control 1.0.41's suite.ALL_TASKS, written out so registering needs no dm_control import;
# tests/noisy_control/test_registry.py checks it against the installed suite.
DMC_SUITE_TASKS: tuple[tuple[str, str], ...] = (
    ("acrobot", "swingup"), ("acrobot", "swingup_sparse"), ("ball_in_cup", "catch"),
    ("cartpole", "balance"), ("cartpole", "balance_sparse"), ("cartpole", "swingup"),
    ("cartpole", "swingup_sparse"), ("cartpole", "two_poles"), ("cartpole", "three_poles"),
    ("cheetah", "run"), ("dog", "stand"), ("dog", "walk"), ("dog", "trot"), ("dog", "run"),
    ("dog", "fetch"), ("finger", "spin"), ("finger", "turn_easy"), ("finger", "turn_hard"),
    ("fish", "upright"), ("fish", "swim"), ("hopper", "stand"), ("hopper", "hop"),
    ("humanoid", "stand"), ("humanoid", "walk"), ("humanoid", "run"), ("humanoid", "run_pure_state"),
    ("humanoid_CMU", "stand"), ("humanoid_CMU", "walk"), ("humanoid_CMU", "run"),
    ("lqr", "lqr_2_1"), ("lqr", "lqr_6_2"), ("manipulator", "bring_ball"), ("manipulator", "bring_peg"),
    ("manipulator", "insert_ball"), ("manipulator", "insert_peg"), ("pendulum", "swingup"),
    ("point_mass", "easy"), ("point_mass", "hard"), ("quadruped", "walk"), ("quadruped", "run"),
    ("quadruped", "escape"), ("quadruped", "fetch"), ("reacher", "easy"), ("reacher", "hard"),
    ("stacker", "stack_2"), ("stacker", "stack_4"), ("swimmer", "swimmer6"), ("swimmer", "swimmer15"),
    ("walker", "stand"), ("walker", "walk"), ("walker", "run"),
)  # fmt: skip

# The six tasks of the paper's tables (section 4, appendix C).
PAPER_DMC_TASKS: frozenset[tuple[str, str]] = frozenset(
    {
        ("cartpole", "swingup"), ("cheetah", "run"), ("ball_in_cup", "catch"),
        ("finger", "spin"), ("reacher", "easy"), ("walker", "run"),
    }
)  # fmt: skip

# Default camera where camera 0 does not show the agent well (``camera_id`` still overrides):
# quadruped's camera 0 sees the body small and far (pixel-based agents on dm_control commonly use
# camera 2 there); dog fetch's camera 0 follows the ball, camera 2 is the dog's ``y-axis`` view,
# the camera 0 of the other dog tasks.
DMC_CAMERAS: Mapping[tuple[str, str] | str, int] = MappingProxyType({"quadruped": 2, ("dog", "fetch"): 2})


def dmc_camera(domain: str, task: str) -> int:
    """The registered default camera of a dm_control task."""
    return DMC_CAMERAS.get((domain, task), DMC_CAMERAS.get(domain, 0))


# Defaults written into every DMC registration so that env.spec.kwargs is the full noise setup.
DMC_DEFAULTS: Mapping[str, Any] = MappingProxyType(
    {
        "split": "train",
        "size": 64,  # pixels, square
        "camera_id": 0,  # replaced per task by dmc_camera
        "action_repeat": 2,
        "episode_length": 1000,  # control steps (= 500 decisions at action repeat 2)
        "render_quality": "default",
        "video_dir": None,
        "video_classes": None,
        "uniform_video": 0,  # which training video the uniform variant shows
        "procedural_videos": None,  # clips per split of the embedded source (None: 200 train / 100 test)
    }
)


# NoisyDMCEnv's keywords left out of its registrations: every noise axis off (a distracting
# variant's ID sets its axes), no layers in ``info``, no render mode.
DMC_UNREGISTERED: Mapping[str, Any] = MappingProxyType(
    {
        "layers": False,
        "render_mode": None,
        **{key: value for axis in NOISE_AXES for key, value in ((f"{axis}_noise", 0.0), (f"{axis}_mode", "static"))},
    }
)
# What NoisyRoboDeskEnv's None distractor keywords resolve to per variant: all on but noiseless.
ROBODESK_RESOLVED: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        key: MappingProxyType(
            {
                variant: (on if key == "tv_video" else float(on))
                for variant, on in (("noiseless", False), ("uniform", True), ("diverse", True))
            }
        )
        for key in ("tv_video", "flicker", "light_swing", "camera_jitter", "button_noise")
    }
)


def camel_case(snake: str) -> str:
    """``ball_in_cup`` -> ``BallInCup``; ``humanoid_CMU`` -> ``HumanoidCMU``."""
    return "".join(part[:1].upper() + part[1:] for part in snake.split("_"))


@dataclass(frozen=True)
class TaskEntry:
    """One task of the table; it is registered once per variant."""

    namespace: str
    name: str
    entry_point: str
    kwargs: Mapping[str, Any]
    tags: frozenset[str]
    variants: tuple[str, ...] = VARIANTS
    max_episode_steps: int | None = None  # the envs truncate themselves (length depends on kwargs)
    description: str = field(default="", compare=False)
    resolved: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """For a keyword registered as None (the variant's setting): the value each variant's env
    resolves it to, so a run that passes that value is labelled as the plain ID (the leaderboard
    builds no env); tests/noisy_control/test_registry.py checks it against the envs."""
    defaults: Mapping[str, Any] = field(default_factory=dict)
    """The constructor's keywords the ID does not register (so env.spec stays as it was), at the
    values the env takes when they are left out: a run that passes one at that value is labelled
    as the plain ID. tests/noisy_control/test_registry.py checks them against the constructors."""

    def env_id(self, variant: str) -> str:
        return f"{self.namespace}/{self.name}-{variant}-v{VERSION}"

    def setup_kwargs(self, variant: str) -> dict[str, Any]:
        """Every keyword's value in the setup the variant's ID stands for: the registered ones
        (None settings resolved where ``resolved`` says how), then the constructor's defaults."""
        kwargs = {**self.defaults, **self.kwargs, **variant_kwargs(variant)}
        for key, by_variant in self.resolved.items():
            if kwargs.get(key) is None and variant in by_variant:
                kwargs[key] = by_variant[variant]
        return kwargs


def _dmc_entries() -> list[TaskEntry]:
    entries = []
    for domain, task in DMC_SUITE_TASKS:
        tags = {"dmc", domain}
        variants = VARIANTS
        if (domain, task) in PAPER_DMC_TASKS:
            tags.add("paper")
            variants = ALL_VARIANTS
        entries.append(
            TaskEntry(
                namespace="NoisyDMC",
                name=camel_case(domain) + camel_case(task),
                entry_point="noisy_control.dmc.env:NoisyDMCEnv",
                kwargs=MappingProxyType(
                    {"domain": domain, "task": task, **DMC_DEFAULTS, "camera_id": dmc_camera(domain, task)}
                ),
                tags=frozenset(tags),
                variants=variants,
                description=f"dm_control suite {domain}/{task}",
                defaults=DMC_UNREGISTERED,
            )
        )
    return entries


TABLE: tuple[TaskEntry, ...] = (
    *_dmc_entries(),
    TaskEntry(
        namespace="NoisySynthetic",
        name="Dot",
        entry_point="noisy_control.synthetic:NoisyDotEnv",
        # num_distractors None = the variant's count (4 discs; none when noiseless).
        kwargs=MappingProxyType(
            {"split": "train", "size": 32, "action_repeat": 2, "episode_length": 200, "num_distractors": None}
        ),
        tags=frozenset({"synthetic"}),
        description="a controllable dot that must reach a target over moving distractors (CPU-fast)",
        resolved=MappingProxyType({"num_distractors": MappingProxyType({"noiseless": 0, "uniform": 4, "diverse": 4})}),
        defaults=MappingProxyType({"dot_speed": 0.06, "random_target": False, "render_mode": "rgb_array"}),
    ),
    TaskEntry(
        namespace="NoisyRoboDesk",
        name="TVGreen",
        entry_point="noisy_control.robodesk.env:NoisyRoboDeskEnv",
        # Distractor keywords None = the variant's setting (env.unwrapped.noise_setup() resolves them).
        kwargs=MappingProxyType(
            {
                "split": "train",
                "size": 96,
                "action_repeat": 2,
                "episode_length": 1000,  # sub-steps of 20 ms (= 500 decisions at action repeat 2)
                "render_quality": "default",
                "video_dir": None,
                "video_classes": None,
                "uniform_video": 0,
                "tv_video": None,
                "flicker": None,
                "light_swing": None,
                "camera_jitter": None,
                "button_noise": None,
            }
        ),
        tags=frozenset({"robodesk"}),
        resolved=ROBODESK_RESOLVED,
        defaults=MappingProxyType({"render_mode": None}),
        description="push the button that turns the TV green (robosuite Panda; needs the robodesk extra)",
    ),
)


def entries(tag: str | None = None) -> list[TaskEntry]:
    """Entries of the table, optionally only those carrying ``tag``."""
    return [entry for entry in TABLE if tag is None or tag in entry.tags]


def list_ids(tag: str | None = None, variant: str | None = None) -> list[str]:
    """Every registered ID, optionally filtered by tag (``paper``, ``dmc``, ``cheetah``...) and variant."""
    if variant is not None and variant not in ALL_VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; choose from {ALL_VARIANTS}")
    return [entry.env_id(v) for entry in entries(tag) for v in entry.variants if variant is None or v == variant]


def all_tags() -> list[str]:
    return sorted({tag for entry in TABLE for tag in entry.tags})


def lookup(env_id: str) -> tuple[TaskEntry, str]:
    """The entry and variant behind an ID, or a ValueError listing close matches."""
    for entry in TABLE:
        for variant in entry.variants:
            if entry.env_id(variant) == env_id:
                return entry, variant
    close = difflib.get_close_matches(env_id, list_ids(), n=5, cutoff=0.5)
    hint = f" Did you mean: {', '.join(close)}?" if close else " See noisy_control.list_ids()."
    raise ValueError(f"unknown environment ID {env_id!r}.{hint}")


def axis_strength(key: str, value: Any) -> Any:
    """A noise axis's level name as its strength (``camera_noise="easy"`` is 0.1: one setting
    however written); any other keyword or value as it is."""
    if isinstance(value, str) and key.endswith("_noise") and key.removesuffix("_noise") in NOISE_AXES:
        return NOISE_LEVEL_STRENGTHS.get(value, value)
    return value


def contradicted_keyword(env_id: str, kwargs: Mapping[str, Any]) -> str:
    """'' when ``kwargs`` (what ``gymnasium.make`` passed) keep what ``env_id`` names (its task,
    variant and a distracting level's axes); else a one-line error naming the keyword and the way
    out. An ID outside the table names nothing here."""
    try:
        entry, variant = lookup(env_id)
    except ValueError:
        return ""
    named = {**{key: entry.kwargs[key] for key in ("domain", "task") if key in entry.kwargs}, **variant_kwargs(variant)}

    for key, value in named.items():
        if key in kwargs and axis_strength(key, kwargs[key]) != axis_strength(key, value):
            return (
                f"{env_id} stands for {key}={value!r}, but {key}={kwargs[key]!r} was passed: results would be "
                "filed under an ID that did not run; make the ID of the setup you want (noisy-control list)"
            )
    return ""


def max_episode_return(env_id: str, episode_length: int | None = None) -> float | None:
    """The highest return an episode of ``env_id`` can have (``REWARD_PER_STEP``'s top times its
    length in env steps: ``episode_length``, else the registered one); None for other IDs."""
    try:
        entry, _ = lookup(env_id)
    except ValueError:
        return None
    return REWARD_PER_STEP[1] * float(episode_length or entry.kwargs.get("episode_length") or 1000)


def register_envs() -> None:
    """Register every ID with Gymnasium (idempotent; cheap: no simulator is imported)."""
    from gymnasium.envs.registration import register, registry

    for entry in TABLE:
        for variant in entry.variants:
            env_id = entry.env_id(variant)
            if env_id in registry:
                continue
            register(
                id=env_id,
                entry_point=entry.entry_point,
                kwargs={**entry.kwargs, **variant_kwargs(variant)},
                max_episode_steps=entry.max_episode_steps,
                disable_env_checker=False,
            )
