"""``noisy_control.clierrors``: an error as one line, and a command line's error as exit status 2."""

from __future__ import annotations

import sys

import pytest

from noisy_control.clierrors import one_line, run_cli


def test_one_line_joins_the_lines_and_names_the_type() -> None:
    assert one_line(RuntimeError("first\n  second\n")) == "RuntimeError: first second"
    assert one_line(KeyError()) == "KeyError"


def test_one_line_caps_a_long_message() -> None:
    text = one_line(ValueError("x" * 1000), limit=20)
    assert text == "ValueError: " + "x" * 17 + "..."


def test_run_cli_prints_one_line_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    def main(argv: list[str]) -> int:
        raise ValueError("bad\nvalue")

    assert run_cli("tool", main, []) == 2
    assert capsys.readouterr().err == "tool: error: bad value\n"


def test_run_cli_prints_a_warning_on_one_line_and_restores_the_format(capsys: pytest.CaptureFixture[str]) -> None:
    """A warning printed with its file, line and source line broke a progress bar into pieces."""
    import warnings

    before = warnings.formatwarning

    def main(argv: list[str]) -> int:
        warnings.warn("clip cache cannot\nbe written", RuntimeWarning, stacklevel=1)
        return 0

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))  # as Python's own

    with warnings.catch_warnings():  # pytest records warnings: print them as Python does
        warnings.simplefilter("always")
        warnings.showwarning = show
        assert run_cli("tool", main, []) == 0
    assert capsys.readouterr().err == "tool: warning: clip cache cannot be written\n"
    assert warnings.formatwarning is before
