"""The command line: `phongcast render`, `sequence`, `devices`, `bench`, `info` and `figure`.
Each command is a thin layer over the public Python API (phongcast/__init__.py, bench/,
figures.py): parse (arguments.py), call (the command's module), report (console.py)."""

from __future__ import annotations

import argparse
import importlib
import signal
import traceback
import warnings
from collections.abc import Callable
from typing import NoReturn

from ..errors import OpenCLError, SceneError, printable
from .arguments import parser
from .console import EXIT_BAD_INPUT, error, flushed, say, show_warning

# command -> (module, function); a command's module is imported when it runs, so that --help
# and --version wait for no pipeline
COMMANDS = {"render": ("render", "run"), "sequence": ("sequence", "run"),
            "devices": ("tools", "devices"), "info": ("tools", "info"),
            "bench": ("tools", "bench"), "figure": ("tools", "figure")}


def command(name: str) -> Callable[[argparse.Namespace], int]:
    module, function = COMMANDS[name]
    return getattr(importlib.import_module(f"{__name__}.{module}"), function)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: unwinds like Ctrl-C (half-written outputs are removed on the way
    out), and exits with 128 + the signal's number, as a shell reports a process it killed."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _terminated(signum, frame) -> NoReturn:
    raise Terminated(signum)


CAUGHT_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    warnings.showwarning = show_warning
    previous = _catch_signals()
    try:
        return flushed(_run(args))
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _catch_signals() -> dict[int, object]:
    """Make SIGTERM and SIGHUP unwind like Ctrl-C; returns the handlers to put back."""
    previous = {}
    for signum in CAUGHT_SIGNALS:
        try:
            if signal.getsignal(signum) is signal.SIG_DFL:
                previous[signum] = signal.signal(signum, _terminated)
        except ValueError:  # not the main thread: signals belong to whoever runs us
            break
    return previous




def _run(args: argparse.Namespace) -> int:
    verbose = getattr(args, "verbose", False)
    try:
        return command(args.command)(args)
    except SceneError as err:  # bad input, and outputs that cannot be written
        error(str(err))
    except OpenCLError as err:
        error(str(err))
        if verbose and err.log:
            say(err.log)
    except KeyboardInterrupt as err:
        written = getattr(err, "outputs_written", ())
        done = (f"{' and '.join(str(p) for p in written)} written in full before it; "
                if written else "")
        say(printable(f"phongcast: interrupted; {done}no file was left half-written"))
        return 128 + getattr(err, "signum", signal.SIGINT)
    except MemoryError:
        error("out of memory; a smaller --width/--height needs less")
    except Exception as err:  # a bug, not bad input: still one line, the traceback on demand
        error(f"internal error ({type(err).__name__}: {err}); --verbose shows the traceback")
        if verbose:
            traceback.print_exc()
    return EXIT_BAD_INPUT

