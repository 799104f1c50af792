"""Signals while a command starts: ``python -m twin.<command>`` installs these first.

Importing MuJoCo, numba and the rest takes about half a second, and a command then loads its
model and trajectory before its own handlers (twin.cli.command_signals) take over. A Ctrl-C or a
SIGTERM in that time must end the command as any other interrupt does: one line, exit 130 or 143,
never a traceback or a silent death by the signal. Nothing has been written yet at that point, so
the handler ends the process at once (``os._exit``: an exception raised inside an extension
module's initialisation, such as MuJoCo's, comes out as an ImportError with a traceback). The
command's own handlers replace these, and put them back when it has finished: a signal while it
prints its summary still ends it with 130 or 143, after what was printed.

A command also ends through :func:`run_command`: the exit handlers run, the output is flushed and
the process ends there, without the interpreter's teardown, in which Python puts the default
handlers back and a signal would kill the process without a word.
"""

from __future__ import annotations

import atexit
import os
import signal
import sys
from collections.abc import Callable
from typing import NoReturn

EXIT_SIGNAL = {"SIGINT": 130, "SIGTERM": 143}
"""Exit status of a command ended by a signal (128 + signal number, as shells report it); every
command's (twin.cli re-exports it)."""


def command_name() -> str:
    """``python -m twin.run`` for the command this process runs."""
    argv = getattr(sys, "orig_argv", [])
    if "-m" in argv[:-1]:
        return f"python -m {argv[argv.index('-m') + 1]}"
    return "twin"


def _end(signum, frame) -> None:
    _flush()
    name = signal.Signals(signum).name
    os.write(2, f"{command_name()}: interrupted by {name}\n".encode())
    os._exit(EXIT_SIGNAL[name])


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, RuntimeError, ValueError):    # closed, or interrupted in its own write
            pass


def stdout_gone() -> None:
    """The reader of stdout left (``| head``): the work is done, not an error; what is still printed goes
    to /dev/null instead of raising BrokenPipeError again at exit."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def run_command(main: Callable[[], int]) -> NoReturn:
    """End the process with ``main()``'s exit status (see the module docstring); argparse's exits
    (``--help``, a usage error) keep theirs, and a reader of stdout that left (``| head``) is not an error."""
    try:
        status = main()
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            status = exc.code or 0
        else:
            print(exc.code, file=sys.stderr)
            status = 1
    except BrokenPipeError:
        stdout_gone()
        status = 0
    atexit._run_exitfuncs()         # what the libraries registered (viewers stopped, pools joined)
    _flush()
    os._exit(status)


def end_on_signals() -> None:
    """Make SIGINT and SIGTERM end this process with one line and 128 + the signal's number.

    A shell starts background jobs with SIGINT ignored; the command's `kill -INT` must still end it.
    """
    for name in EXIT_SIGNAL:
        signal.signal(signal.Signals[name], _end)
