"""One-line errors for every command line of the project (``--debug`` or an env var for tracebacks),
and the path flags' argparse types (``path_value``, ``home_text``: ``~`` expanded, empty refused).

A user who passes a bad value wants to read what was wrong and what is allowed, not a traceback;
whoever debugs the project wants the traceback. ``run_cli`` gives the first by default and the
second with ``--debug`` or ``NOISY_CONTROL_DEBUG=1``.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

DEBUG_ENV_VAR = "NOISY_CONTROL_DEBUG"
DEBUG_HELP = f"show tracebacks instead of one-line errors (or set {DEBUG_ENV_VAR}=1)"


def one_line(error: BaseException, limit: int = 300) -> str:
    """``ExcType: message`` of ``error`` on one line: its lines joined, white space collapsed, at
    most ``limit`` characters of message (a user's exception may spread over many lines)."""
    message = " ".join(str(error).split())
    if len(message) > limit:
        message = message[: limit - 3] + "..."
    return f"{type(error).__name__}: {message}" if message else type(error).__name__


def run_cli(prog: str, main: Callable[[list[str]], int], argv: Sequence[str] | None = None) -> int:
    """Call ``main(argv)``; an exception becomes ``prog: error: message`` on stderr and exit status 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get(DEBUG_ENV_VAR, "") not in ("", "0")
    default_format = warnings.formatwarning
    if not debug:  # a warning as one line too, not with the file, line and source line it came from

        def one_line_warning(message: Warning | str, category: type[Warning], *_: object, **__: object) -> str:
            return f"{prog}: warning: {' '.join(str(message).split())}\n"

        warnings.formatwarning = one_line_warning  # type: ignore[assignment]
    try:
        return main(args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        if debug:
            raise
        message = " ".join(str(error).split()) or type(error).__name__
        print(f"{prog}: error: {message}", file=sys.stderr)
        return 2
    finally:
        warnings.formatwarning = default_format


def home_text(text: str) -> str:
    """An argparse ``type`` for a path flag kept as text (a trailing slash can mean a folder): a
    leading ``~`` or ``~user`` is expanded, as a shell would, so the path checked is the path
    written (a literal ``./~`` folder otherwise); an unknown user is refused."""
    expanded = os.path.expanduser(text)
    if expanded.startswith("~"):
        user = expanded[1:].split("/", 1)[0] or os.environ.get("USER", "")
        raise argparse.ArgumentTypeError(f"{text}: no home folder of {'user ' + repr(user) if user else 'this user'} "
                                         "is known; give the path in full")  # fmt: skip
    return expanded


def path_value(text: str) -> Path:
    """An argparse ``type`` for a path flag: an empty value is refused, where ``Path("")`` would
    quietly be the working directory (a run or a figure written into the source tree); ``~`` is
    expanded (``home_text``)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("takes a path, got an empty one (leave the flag out for its default)")
    return Path(home_text(text))
