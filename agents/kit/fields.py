"""Typed fields of the agents' frozen config dataclasses: parsing ``--set`` strings and checking values.

``parse_override(config_class, key, text)`` turns ``--set key=text`` into a value of the field's
declared type (int, float, bool, str, ``Literal`` choices, ``tuple[X, ...]``, ``X | None``) or
raises a ValueError naming the field, the text and what the field takes; nothing is guessed
(``4.5`` is not an int, ``abc`` not a number). ``check_fields(config)`` applies the same rules to
a config built in code or read from a file, normalising ints to floats and lists to tuples.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import types
import typing
from typing import Any, Literal, Union

from agents.kit.bounds import check_range

_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def _describe(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _describe(a) for a in args)
    if origin is tuple:
        return f"a list of {_describe(args[0])}" if len(args) == 2 and args[1] is Ellipsis else "a list"
    names = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}
    return names.get(hint, getattr(hint, "__name__", str(hint)))


def coerce(hint: Any, value: Any) -> Any:
    """``value`` as the type ``hint`` declares, or TypeError/ValueError (no lossy conversion)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Literal:
        if value not in args:
            raise ValueError
        return value
    if origin in (Union, types.UnionType):
        for option in args:
            if option is type(None):
                if value is None:
                    return None
                continue
            try:
                return coerce(option, value)
            except (TypeError, ValueError):
                continue
        raise ValueError
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise TypeError
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(args[0], item) for item in value)
        if len(args) != len(value):
            raise ValueError
        return tuple(coerce(a, item) for a, item in zip(args, value, strict=True))
    if hint is bool:
        if not isinstance(value, bool):
            raise TypeError
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise TypeError
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise TypeError
        return value
    if hint is Any:
        return value
    raise TypeError(f"unsupported field type {hint!r}")


def field_types(config_class: type) -> dict[str, Any]:
    """Field name -> resolved type hint of a dataclass."""
    hints = typing.get_type_hints(config_class)
    return {f.name: hints[f.name] for f in dataclasses.fields(config_class)}


def parse_override(config_class: type, key: str, text: str) -> Any:
    """The value ``--set key=text`` gives the field ``key`` of ``config_class`` (ValueError if none)."""
    types_ = field_types(config_class)
    if key not in types_:
        raise ValueError(f"{config_class.__name__} has no field {key!r}; fields: {', '.join(types_)}")
    hint = types_[key]
    candidates: list[Any] = []
    if hint is bool or (typing.get_origin(hint) in (Union, types.UnionType) and bool in typing.get_args(hint)):
        lowered = text.strip().lower()
        if lowered in _TRUE + _FALSE:
            candidates.append(lowered in _TRUE)
    with contextlib.suppress(ValueError):
        candidates.append(json.loads(text))
    candidates.append(text)  # a bare string (str fields, Literal choices)
    for candidate in candidates:
        try:
            return coerce(hint, candidate)
        except (TypeError, ValueError):
            continue
    raise ValueError(f"--set {key}={text}: {key} takes {_describe(hint)}, got {text!r}")


def check_fields(config: Any) -> None:
    """Validate and normalise every field of a frozen dataclass in place (for ``__post_init__``):
    the declared type, then the range the field's name gives (``agents.kit.bounds``)."""
    for key, hint in field_types(type(config)).items():
        value = getattr(config, key)
        try:
            normalised = coerce(hint, value)
        except (TypeError, ValueError):
            raise ValueError(
                f"{type(config).__name__}.{key} takes {_describe(hint)}, got {value!r} ({type(value).__name__})"
            ) from None
        if normalised is not value:
            object.__setattr__(config, key, normalised)
        check_range(type(config).__name__, key, normalised)
