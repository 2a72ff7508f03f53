"""A result file's numbers, checked where a table shows them (``scripts/doc_tables.py`` and the
table modules beside it).

Python shows true as 1.0 and NaN as nan, and a string is dropped by a filter or fails deep in a
format call; a table must instead refuse the file, naming the key. ``located`` turns a result
file's JSON into containers that know their keys; ``number`` and its kin read from them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

from leaderboard.row_checks import real_number


class NotANumberError(ValueError):
    """A result file's value where a table shows a number is not one; the message names its key,
    ``file`` the result file when the value came from ``located`` (else the reader names it)."""

    def __init__(self, message: str, file: str = "") -> None:
        super().__init__(message)
        self.file = file


class ResultDict(dict):
    """A result file's object that knows where it is: ``file`` and ``where``, its keys from the
    top (``envs.X.runs[0]``), so that a refused value can be named by its key."""

    file = ""
    where = ""


class ResultList(list):
    """A result file's array, knowing where it is as ``ResultDict`` does."""

    file = ""
    where = ""


def key_of(container: Any, key: str | int) -> str:
    """The key of ``container[key]`` from the top of its file, as far as ``container`` knows it."""
    where = getattr(container, "where", "")
    if isinstance(key, int) and isinstance(container, list):
        return f"{where}[{key}]"
    return f"{where}.{key}" if where else str(key)


def _json(value: Any) -> str:
    """``value`` as the file spells it (true, null, NaN), cut short: for an error message."""
    shown = json.dumps(value)
    return shown if len(shown) <= 40 else shown[:37] + "..."


def _is_number(value: Any) -> bool:
    """An int or a finite float a table can show (``leaderboard.row_checks.real_number``: not a bool,
    no int beyond a float's range, which a format call would refuse naming nothing)."""
    number = real_number(value)
    return number is not None and math.isfinite(number)


def _refuse(container: Any, key: str | int, why: str) -> NotANumberError:
    """The error for ``container[key]``, naming its key (and its file, when ``located`` knows it)."""
    value = container[key]
    shown = "null or NaN" if value is None else _json(value)  # ``located`` reads NaN as null
    message = f"{key_of(container, key)} is {shown}, {why}"
    return NotANumberError(message, getattr(container, "file", ""))


def number(container: Any, key: str | int) -> float:
    """``container[key]`` where a table shows a number; NotANumberError naming the key for
    anything else: a bool, a string, a list, NaN or null (a table with no missing value there)."""
    if not _is_number(container[key]):
        raise _refuse(container, key, "not a number")
    return container[key]


def at_least(container: Any, key: str | int, least: float, strictly: bool = False) -> float:
    """``number(container, key)`` that is at least ``least`` (above it, ``strictly``): a time of
    -3 s or a negative difference is no measurement; NotANumberError naming the key."""
    value = number(container, key)
    if value < least or (strictly and value == least):
        raise _refuse(container, key, f"not {'above' if strictly else 'at least'} {least:g}")
    return value


def derived(container: Any, key: str | int, expected: float, how: str) -> float:
    """``number(container, key)`` that equals ``expected`` (``how`` it is made from the file's other
    numbers) to 1e-6: a table would otherwise show a ratio its own columns contradict."""
    value = number(container, key)
    if not math.isclose(value, expected, rel_tol=1e-6, abs_tol=1e-12):
        raise _refuse(container, key, f"where {how} is {expected:.6g}")
    return value


def count(container: Any, key: str | int, least: int = 1) -> int:
    """``container[key]`` where a table shows a count (episodes, workers): an int of at least
    ``least``; NotANumberError naming the key for anything else (a bool, a float, a string, NaN or
    null, a negative count), which a table would show as it is ("None x the env's", "-4")."""
    value = container[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise _refuse(container, key, f"not a whole number of at least {least}")
    return value


def optional_count(container: Any, key: str | int, least: int = 1) -> int | None:
    """``container[key]`` as ``count``, or None where the file holds null (the default it stands for)."""
    return None if container[key] is None else count(container, key, least)


def flag(container: Any, key: str | int) -> bool:
    """``container[key]`` where a table shows yes or no: true or false; NotANumberError naming the
    key for anything else (a string "no", 1, null), which a test of ``is True`` reads as no."""
    if not isinstance(container[key], bool):
        raise _refuse(container, key, "not true or false")
    return container[key]


def optional_number(container: Any, key: str | int) -> float | None:
    """``container[key]`` where a table shows a number or – : None when absent, null or NaN (what
    a probe writes for an R2 it could not compute), else as ``number``."""
    value = container[key] if isinstance(container, list) else container.get(key)
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else number(container, key)


def numbers(container: Any, key: str | int) -> list[float]:
    """Every item of the list ``container[key]``, each as ``number``."""
    items = container[key]
    if not isinstance(items, list):
        raise _refuse(container, key, "not a list of numbers")
    return [number(items, index) for index in range(len(items))]


def present(containers: Iterable[Any], key: str) -> list[float]:
    """The numbers at ``key`` of those of ``containers`` that have one (as ``optional_number``):
    what a mean over seeds is taken of."""
    return [value for container in containers if (value := optional_number(container, key)) is not None]


def located(data: dict, file: str = "") -> ResultDict:
    """A result file's object as ``ResultDict`` and ``ResultList`` that know their keys, NaN as
    null (the tables' missing value); NotANumberError naming the key of an infinity or of an int
    beyond a float's range, which no table shows. Iterative: a deep file costs no recursion."""
    top = ResultDict()
    top.file = file
    stack: list[tuple[Any, Any]] = [(data, top)]
    while stack:
        source, target = stack.pop()
        for key in source if isinstance(source, dict) else range(len(source)):
            value = source[key]
            if isinstance(value, dict | list):
                child = ResultDict() if isinstance(value, dict) else ResultList()
                child.file, child.where = file, key_of(target, key if isinstance(source, dict) else len(target))
                stack.append((value, child))
                value = child
            elif isinstance(value, float) and math.isnan(value):
                value = None
            elif isinstance(value, int | float) and not isinstance(value, bool) and not _is_number(value):
                where = key_of(target, key if isinstance(source, dict) else len(target))
                raise NotANumberError(f"{where} is {_json(value)}, beyond what a table can show", file)
            if isinstance(target, dict):
                target[key] = value
            else:
                target.append(value)
    return top
