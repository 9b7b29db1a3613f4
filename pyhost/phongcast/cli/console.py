"""The command line's console: one-line messages on stderr, lines on stdout that fail as bad
output (a full disk, a closed pipe), and the exit status of bad input."""

from __future__ import annotations

import contextlib
import os
import sys

from ..errors import SceneError, printable

EXIT_BAD_INPUT = 2


def colour(text: str, code: str) -> str:
    """ANSI colour on a terminal only, and not when NO_COLOR is set (no-color.org)."""
    if sys.stderr is not None and sys.stderr.isatty() and not os.environ.get("NO_COLOR"):
        return f"\033[{code}m{text}\033[0m"
    return text


def say(line: str) -> None:
    """One line on stderr; nothing if there is no stderr (closed: `2>&-`), so that a message
    that cannot be shown never changes the exit status."""
    if sys.stderr is None:
        return
    with contextlib.suppress(OSError, ValueError):  # ValueError: closed in Python
        print(line, file=sys.stderr, flush=True)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    say(f"phongcast: {colour('warning:', '33')} {printable(str(message))}")


def error(message: str) -> None:
    say(f"phongcast: {colour('error:', '31')} {printable(message)}")



def stdout_error(err: Exception) -> SceneError:
    return SceneError("standard output", "",
                      f"cannot be written: {getattr(err, 'strerror', None) or err}")


def print_line(line: str) -> None:
    """A line on standard output; a full disk or a closed pipe behind it is bad output."""
    try:
        print(line)
    except (OSError, ValueError) as err:
        raise stdout_error(err) from None


def flushed(status: int) -> int:
    """Standard output written out now, so that a full disk or a closed pipe behind it is one
    line and a failing status, not a traceback when the interpreter exits."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError) as err:
        error(str(stdout_error(err)))
        with contextlib.suppress(OSError, ValueError):  # what it holds goes nowhere, quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BAD_INPUT
    return status

