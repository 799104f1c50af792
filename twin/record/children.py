"""The recorders' helper processes (the file writer, the render worker): are they still working?

A helper that died (killed, out of memory) or is stopped (SIGSTOP, a debugger) would never answer;
the simulation checks at every block, so it notices within a fraction of a second and goes on
without it instead of waiting.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys

_PRCTL = ctypes.CDLL(None).prctl if sys.platform == "linux" else None
"""libc's prctl, looked up at import: a child may call it between fork and exec, where it must not load anything."""
_PR_SET_PDEATHSIG = 1


def die_with_parent(signum: int = signal.SIGTERM) -> None:
    """Have the kernel send ``signum`` to this process when its parent ends (Linux), so that no helper
    outlives the process it serves, however that one ended (SIGKILL included)."""
    if _PRCTL is not None:
        parent = os.getppid()
        _PRCTL(_PR_SET_PDEATHSIG, int(signum))
        if os.getppid() != parent:      # it ended before the request was in place
            os.kill(os.getpid(), signum)


def lost(process: multiprocessing.Process) -> str | None:
    """Why ``process`` will not answer (``died (signal 9)``, ``was stopped``), or None if it still works.
    A stopped process is killed: it would hold its resources and never finish."""
    if process.is_alive():
        if not _stopped(process.pid):
            return None
        process.kill()
        process.join()
        return "was stopped (SIGSTOP)"
    code = process.exitcode
    return f"died ({f'signal {-code}' if code is not None and code < 0 else f'exit status {code}'})"


def _stopped(pid: int) -> bool:
    """Whether the process ``pid`` is stopped (Linux: its state in /proc; elsewhere never known)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] in (b"T", b"t")
    except (OSError, IndexError):
        return False
