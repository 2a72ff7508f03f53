"""What a run's ``config.json`` says about the env it ran: the label of its setup, and the length
of its test episodes and its action repeat as the row checks read them.

Read from the config alone (nothing here makes an env): the resolved test env's spec
(``test_env_spec``), the env keywords the run passed (``env_kwargs``), its protocol, and this
package's registry for what an ID registers.
"""

from __future__ import annotations

import json
import re
from typing import Any

from leaderboard.harness.protocol import Protocol
from noisy_control.registry import axis_strength, lookup


def task_name(env_id: str) -> str:
    """``NoisyDMC/BallInCupCatch-diverse-v0`` -> ``BallInCupCatch`` (the key of reported CSVs);
    an ID outside this package's registry is its own task name."""
    try:
        return lookup(env_id)[0].name
    except ValueError:
        return env_id


def env_variant(env_id: str) -> str:
    """The registered variant of this package's IDs (``noiseless``, ``uniform``, ``diverse``,
    ``distracting-{level}``), '' for any other."""
    try:
        return lookup(env_id)[1]
    except ValueError:
        return ""


# Gymnasium's grammar of env IDs ([namespace/]name[-vN], gymnasium.envs.registration.ENV_ID_RE),
# spelled here so that reading runs never imports Gymnasium; a test holds the two together.
ENV_ID_RE = re.compile(r"(?:[\w:-]+/)?[\w:.-]+?(?:-v\d+)?")
# Env keywords that say where videos are read from, not which noise is shown (the resolved source
# is in config.json's noise setup), or how frames are handed out: no part of a row's label.
UNLABELLED_KEYWORDS = frozenset({"video_dir", "render_mode"})


def setup_label(env_id: str, env_kwargs: Any, protocol: Protocol) -> str:
    """``key=value, ...`` of the env keywords a run passed that differ from the setup its ID stands
    for (``TaskEntry.setup_kwargs``: its registered keywords, then its constructor's defaults; for
    the episode length, the protocol's, which the budget label names); a ``split`` always
    differs, as it replaces the protocol's. Sorted by key; '' when none differ."""
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs {env_kwargs!r} is not an object")
    try:
        entry, variant = lookup(env_id)
        registered = entry.setup_kwargs(variant)
        unresolved = {key for key, value in entry.kwargs.items() if value is None}  # "the variant's setting"
    except ValueError:  # an ID from outside this package: every keyword passed is its own setup
        registered, unresolved = {}, set()
    registered.pop("split", None)
    if protocol.episode_steps is not None:
        registered["episode_length"] = protocol.episode_steps
    registered = json.loads(json.dumps(registered, default=str))  # tuples as the lists config.json holds
    differ = [
        (key, canonical(key, value))
        for key, value in sorted(env_kwargs.items())
        if key not in UNLABELLED_KEYWORDS
        and (key not in registered or canonical(key, registered[key]) != canonical(key, value))
        and not (value is None and key in unresolved)  # None: the variant's setting, as the ID registers it
    ]
    return ", ".join(f"{k}={_shown(v)}" for k, v in differ)


def _shown(value: Any) -> str:
    """A label's value: a string as it is, anything else as JSON; a string that reads as JSON of
    something else (``"5"``, ``"true"``) quoted, so that it never shares the label of 5 or true."""
    if not isinstance(value, str):
        return json.dumps(value, default=str)
    try:
        json.loads(value)
    except ValueError:
        return value
    return json.dumps(value)


def mistyped_keyword(env_id: str, env_kwargs: Any) -> str:
    """Why ``env_kwargs`` hold a keyword ``env_id``'s env does not take, or a string where its setup
    has a number ('' when neither): its constructor refuses both (every number keyword of this
    package's envs refuses a string: ``noisy_control.keywords``), so ``gymnasium.make`` never ran
    such a run, and its label would read as another setup's. A noise axis takes its level's name
    (``easy``), and an ID from outside this package is left alone."""
    if not isinstance(env_kwargs, dict):
        return ""
    try:
        entry, variant = lookup(env_id)
    except ValueError:
        return ""
    registered = entry.setup_kwargs(variant)
    for key, value in sorted(env_kwargs.items()):
        if key not in registered and key != "render_mode":  # Gymnasium's own keyword, every env takes it
            return f"env_kwargs {str(key)[:40]!r} is no keyword of {env_id} (gymnasium.make refuses it)"
        number = registered.get(key)
        if (
            isinstance(value, str)
            and isinstance(number, int | float)
            and not isinstance(number, bool)
            and not key.endswith("_noise")
        ):
            return f"env_kwargs {key} {value[:40]!r} is a string, where {env_id} takes a number ({number!r})"
    return ""


def canonical(key: str, value: Any) -> Any:
    """One spelling per setting, whichever way it was written: a square ``size`` (64, 64) is 64, a
    noise axis at ``easy`` is its strength 0.1, one ``video_classes`` name is a list of one."""
    if key == "size" and isinstance(value, list | tuple) and len(value) == 2 and value[0] == value[1]:
        return value[0]
    if key.endswith("_noise"):
        return axis_strength(key, value)
    if key == "video_classes" and isinstance(value, str):
        return [value]
    return value


def _whole(value: Any, name: str, unit: str) -> int | None:
    """``value`` as a whole number above 0 (None stays None); ValueError naming ``name`` otherwise."""
    if value is None:
        return None
    if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
        raise ValueError(f"{name} {str(value)[:40]!r} is not a whole number of {unit}")
    return value


def _recorded(config: dict[str, Any], key: str) -> tuple[Any, Any]:
    """``key`` as the run's resolved test env records it, and as its env keywords ask it."""
    spec = config.get("test_env_spec")
    resolved = spec.get("kwargs") if isinstance(spec, dict) else None
    asked = config.get("env_kwargs")
    return (
        resolved.get(key) if isinstance(resolved, dict) else None,
        asked.get(key) if isinstance(asked, dict) else None,
    )


def _registered(env_id: str, key: str) -> Any:
    """``key`` as ``env_id`` registers it (its keywords, then its constructor's defaults); None
    for an ID outside this package's registry or one that registers none."""
    try:
        entry, variant = lookup(id_part(env_id))
    except ValueError:
        return None
    return entry.setup_kwargs(variant).get(key)


def recorded_episode_length(config: dict[str, Any], protocol: Protocol) -> int | None:
    """The length in env steps of a run's test episodes, as the label reads it too: its env
    keywords', else its protocol's, else its ID's (what noisy-eval passes to make); None when none
    is known. ValueError when a recorded length is no whole number above 0, or when the resolved
    test env records another length than that (the rows would be checked against one length and
    labelled by another)."""
    resolved, asked = (_whole(value, "episode_length", "env steps") for value in _recorded(config, "episode_length"))
    env_id = config.get("env_id")
    if asked is None:
        asked = protocol.episode_steps
    if asked is None and isinstance(env_id, str):
        asked = _whole(_registered(env_id, "episode_length"), "episode_length", "env steps")
    if resolved is not None and asked is not None and resolved != asked:
        raise ValueError(
            f"test_env_spec records episode_length {resolved}, but the run's env keywords and protocol "
            f"give {asked} env steps"
        )
    return asked if asked is not None else resolved


def recorded_action_repeat(config: dict[str, Any]) -> int:
    """Env steps per decision of a run: its resolved test env's, else its env keywords', else its
    ID's, else 1 (``noisy_control.conventions.action_repeat_of``'s order). ValueError when one is
    recorded that is no whole number above 0, or the resolved env and the keywords differ."""
    resolved, asked = (_whole(value, "action_repeat", "env steps") for value in _recorded(config, "action_repeat"))
    if resolved is not None and asked is not None and resolved != asked:
        raise ValueError(f"test_env_spec records action_repeat {resolved}, but the run's env keywords give {asked}")
    env_id = config.get("env_id")
    registered = _registered(env_id, "action_repeat") if isinstance(env_id, str) else None
    return resolved or asked or _whole(registered, "action_repeat", "env steps") or 1


def id_part(env_id: str) -> str:
    """``module:NS/Name-v0`` -> ``NS/Name-v0``: the ID ``gymnasium.make`` registers after
    importing the module (``check_env_id`` lets the module form through)."""
    return env_id.rsplit(":", 1)[-1]


ENV_RECORDS = (
    ("test", "test_env_spec", "test_noise_setup"),
    ("train", "train_env_spec", "train_noise_setup"),
)
"""Each env a run makes, the key of its resolved spec in ``config.json`` and of its noise setup."""
CHECKED_APART = frozenset({"split", "episode_length", "action_repeat"})
"""Keywords checked by their own rules (the split's protocol field, the length and repeat readers)."""


def check_test_env(config: dict[str, Any], protocol: Protocol) -> None:
    """ValueError when a resolved env the run recorded (``test_env_spec``, ``train_env_spec``, and
    their noise setups) is not the one the config names: another ID than ``env_id`` (the module
    form's ID, or for an ID without a version the version Gymnasium picked), another split than
    the run's (its ``split`` env keyword, else the protocol's ``test_split`` or ``train_split``, as
    ``harness.factory.make_env`` passes them), or another value of a keyword than its label's
    (the ID's setup, ``TaskEntry.setup_kwargs``, with the run's ``env_kwargs`` over it). The label
    would name one env and the rows would be another's. Nothing is checked that a record lacks
    (older runs, hand-made ones), nor for an ID from outside this package but its ID and split."""
    env_id = config.get("env_id")
    asked = config.get("env_kwargs") if isinstance(config.get("env_kwargs"), dict) else {}
    expected = _labelled_setup(env_id, asked) if isinstance(env_id, str) else {}
    for split_name, spec_key, setup_key in ENV_RECORDS:
        spec = config.get(spec_key)
        if isinstance(spec, dict) and "id" in spec and isinstance(env_id, str):
            _check_id(spec_key, spec["id"], env_id)
        kwargs = spec.get("kwargs") if isinstance(spec, dict) else None
        setup = config.get(setup_key)
        for where, recorded in ((spec_key, kwargs), (setup_key, setup)):
            if not isinstance(recorded, dict):
                continue
            if "split" in recorded:
                _check_split(where, recorded["split"], asked, protocol, split_name)
            for key, value in sorted(recorded.items()):
                if key in CHECKED_APART or key in UNLABELLED_KEYWORDS or key not in expected:
                    continue
                if value is None and expected[key] is not None and where == spec_key:
                    continue  # None passed to the constructor: the variant's setting, which the setup records
                if canonical(key, value) != canonical(key, expected[key]):
                    raise ValueError(
                        f"{where} records {key}={json.dumps(value, default=str)[:60]}, but the run's label says "
                        f"{json.dumps(expected[key], default=str)[:60]} (its env_kwargs over {env_id}'s setup)"
                    )


def _labelled_setup(env_id: str, asked: dict[str, Any]) -> dict[str, Any]:
    """The setup a run's label stands for: ``env_id``'s (``TaskEntry.setup_kwargs``) with the
    run's ``asked`` keywords over it, as config.json holds values (tuples as lists); {} for an ID
    from outside this package."""
    try:
        entry, variant = lookup(id_part(env_id))
    except ValueError:
        return {}
    return json.loads(json.dumps({**entry.setup_kwargs(variant), **asked}, default=str))


def _check_id(where: str, resolved: Any, env_id: str) -> None:
    named = id_part(env_id)
    versioned = re.search(r"-v\d+$", named) is not None
    picked = isinstance(resolved, str) and not versioned and re.fullmatch(re.escape(named) + r"-v\d+", resolved)
    if resolved != named and not picked:
        # A module:Name env_id stands for the ID after its module part, which a resolved spec holds alone.
        stands = f" (the ID {named!r} after its module part)" if named != env_id else ""
        raise ValueError(f"{where} records id {str(resolved)[:80]!r}, but the config's env_id is {env_id!r}{stands}")


def _check_split(where: str, recorded: Any, asked: dict[str, Any], protocol: Protocol, split_name: str) -> None:
    if "split" in asked:  # make_env passes the keyword over the protocol's
        expected, source = asked["split"], "env_kwargs split"
    else:
        expected, source = getattr(protocol, f"{split_name}_split"), f"protocol {split_name}_split"
    if recorded != expected:
        raise ValueError(
            f"{where} records split {str(recorded)[:40]!r}, but the run's {source} is {str(expected)[:40]!r}"
        )
