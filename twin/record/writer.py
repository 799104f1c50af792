"""File recordings written by a process of their own, on the machine's other core.

A run recorded to files (``--rrd``, ``--mcap``, with or without renders) hands its blocks to a
forked writer process, which imports Rerun and the Foxglove SDK, builds the recorders
(twin.record.recorders) and writes the files while the simulation goes on. The simulation's process never
imports them, and its share of the recording is one copy of each block into a queue; the imports
(about half a second), the encoding and the renders' hand-off happen beside it. On a machine
with two cores this is what keeps a recorded run near the cost of an unrecorded one.

The writer ignores SIGINT and SIGTERM: the simulation decides when the run ends and always sends
the status, after which the writer finishes every file. If the simulation's process dies without
a word, the writer notices (its parent changes) and finishes the files as ``interrupted``. A
recorder that fails (a full disk) is dropped with its error; the others go on, and the error is
reported when the run ends.

Live viewing (``--serve``, ``--spawn``, ``--connect``, ``--realtime``) stays in the simulation's
process (twin.record.recorders), where the viewer's server lives and the pacing is.
"""

from __future__ import annotations

import dataclasses
import gc
import multiprocessing
import os
import queue
import signal

import numpy as np

from twin.record.children import lost
from twin.record.options import RecordingOptions
from twin.record.staging import discard_staged, disk_full
from twin.sim.rows import Sink

_POLL_S = 0.5
"""How often an idle writer checks that the simulation's process is still there [s]."""


def _writer(setup, options: RecordingOptions, controller_signals, params_text: str,
            tasks: multiprocessing.Queue, replies: multiprocessing.Queue) -> None:
    """The writer process: build the recorders, then serve the loop's calls until ``close``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # The writer only reads the tasks: close its inherited copy of the pipe's write end, so that a
    # block half-sent when the simulation's process is killed ends in EOF, not in a read that waits
    # forever for the rest (seen: 1 run in 5 of tests/test_recordings.py's SIGKILL test).
    tasks._writer.close()
    errors: list[str] = []
    try:
        _serve(setup, options, controller_signals, params_text, tasks, errors)
    except BaseException as exc:        # a bug: say so rather than leave the simulation waiting
        errors.append(f"recording: the writer process failed: {type(exc).__name__}: {exc}")
    replies.put(errors)
    replies.close()
    replies.join_thread()
    os._exit(0)       # the files are finished; skip the exit handlers inherited from the simulation's process


def _serve(setup, options: RecordingOptions, controller_signals, params_text: str, tasks: multiprocessing.Queue,
           errors: list[str]) -> None:
    parent = os.getppid()
    # The writer reports what fails itself, once: no Rerun errors or warnings (raw Rust log lines), and none of
    # the Foxglove SDK's errors, which a failed MCAP file repeats for every message logged after it.
    os.environ["RUST_LOG"] = "off"
    import foxglove
    foxglove.set_log_level("CRITICAL")

    recorders = _start(setup, options, controller_signals, params_text, errors)
    sinks = list(recorders.sinks) if recorders is not None else []
    status = "interrupted"
    failed: list[Sink] = []     # kept until the process ends: a failed writer's destructor would log again
    while True:
        try:
            kind, *args = tasks.get(timeout=_POLL_S)
        except queue.Empty:
            if os.getppid() != parent:          # the simulation's process is gone
                break
            continue
        except (EOFError, OSError):             # it died while sending a block: what came is written
            break
        if kind == "close":
            status = args[0]
            break
        for sink in list(sinks):
            try:
                getattr(sink, kind)(*args)
            except WRITE_ERRORS as exc:
                errors.append(f"recording {_name(sink)}: {_reason(exc, sink)}; the recording stops there and "
                              "its file is removed")
                sinks.remove(sink)
                _discard(sink)
                failed.append(sink)     # not closed: its file cannot be finished, and closing would fail again
    for sink in sinks:
        try:
            sink.close(status)
        except WRITE_ERRORS as exc:
            errors.append(f"recording {_name(sink)}: {_reason(exc, sink)} while finishing the file; the file is "
                          "removed")
            failed.append(sink)
    if recorders is not None:
        try:
            recorders.close()
        except WRITE_ERRORS as exc:     # the files are finished (or removed) already: only the stream failed
            if not failed:
                errors.append(f"recording: {_reason(exc)} while closing the Rerun stream")


def _discard(sink: Sink) -> None:
    """Remove the file of a recorder that failed (a frame sink has none)."""
    discard = getattr(sink, "discard", None)
    if discard is not None:
        discard()


WRITE_ERRORS = (OSError, RuntimeError)
"""What a recorder raises when its file cannot be written (the Foxglove SDK raises RuntimeError)."""


def _start(setup, options: RecordingOptions, controller_signals, params_text: str, errors: list[str]):
    """The recorders (twin.record.recorders.Recorders); if they cannot start, those of the file that still
    can (a Rerun file on a full disk must not take the MCAP file with it), or None."""
    from twin.record.recorders import Recorders  # Rerun and Foxglove: imported here only

    try:
        return Recorders(setup, options, controller_signals, params_text)
    except Exception as exc:
        reason = _reason(exc)
    if options.rrd and options.mcap:
        for dropped, rest in ((options.rrd, dataclasses.replace(options, rrd=None)),
                              (options.mcap, dataclasses.replace(options, mcap=None))):
            try:
                recorders = Recorders(setup, rest, controller_signals, params_text)
            except Exception:
                continue
            errors.append(f"recording {dropped}: cannot start ({reason}); the other recording goes on")
            return recorders
    errors.append(f"recording: cannot start the recorders: {reason}")
    return None


def _name(sink: Sink) -> str:
    return str(getattr(sink, "path", None) or type(sink).__name__)


def _reason(exc: BaseException, sink: Sink | None = None) -> str:
    """The cause in words; Rerun's and Foxglove's errors often hide a full disk, so say so when it is."""
    reason = " ".join(str(getattr(exc, "strerror", None) or exc).split()) or type(exc).__name__
    file = getattr(sink, "file", None)
    if file is not None and getattr(exc, "strerror", None) is None and (file.disk_was_full
                                                                        or disk_full(file.final.parent)):
        reason = f"no space left on the disk ({reason})"
    if file is not None and isinstance(exc, FileNotFoundError) and not file.final.parent.is_dir():
        reason = f"its folder {file.final.parent} was removed during the run"
    return reason


class RecorderProcess(Sink):
    """The file recorders of a run, in a writer process (see the module docstring).

    Offers what twin.record.recorders.Recorders offers the CLI: ``sinks``, ``block_steps``, ``viewer_url``
    and ``close()``; ``errors`` lists what failed once the run has ended.

    Args: as twin.record.recorders.Recorders (the setup, the options, the controller's signal names and
        the parameter file's text); the options must not ask for live viewing.
    """

    viewer_url = None
    block_steps = 5000

    def __init__(self, setup, options: RecordingOptions, controller_signals, params_text: str = ""):
        if options.live:
            raise ValueError("live viewing runs in the simulation's process (twin.record.recorders.Recorders)")
        context = multiprocessing.get_context("fork")
        self._tasks, self._replies = context.Queue(), context.Queue()
        self._process = context.Process(target=_writer, daemon=False,
                                        args=(setup, options, tuple(controller_signals), params_text,
                                              self._tasks, self._replies))
        gc.freeze()   # the child's garbage collector then leaves the inherited objects' pages shared
        self._process.start()
        gc.unfreeze()
        self.sinks = [self]
        self.errors: list[str] = []
        self._files = (options.rrd, options.mcap)
        self._closed = False

    def open(self, columns, info) -> None:
        super().open(columns, info)
        self._send("open", tuple(columns), info)

    def write(self, block: np.ndarray) -> None:
        self._send("write", block.copy())      # the loop reuses its block; the queue pickles later

    def write_snapshots(self, times_s: np.ndarray, qpos: np.ndarray) -> None:
        self._send("write_snapshots", times_s, qpos)

    def _send(self, *task) -> None:
        """Queue a call for the writer, if it still lives: a writer that died (killed, out of memory) is
        noticed at the next block (a simulated second, a fraction of a second of wall clock), its
        unfinished files removed, and the run goes on without them."""
        if not (self.errors or self._lost()):
            self._tasks.put(task)

    def _lost(self) -> bool:
        """Whether the writer is gone or stopped; then say so once and remove its unfinished files."""
        how = lost(self._process)
        if how is None:
            return False
        self._process.join()
        discard_staged(self._files, self._process.pid)
        names = " and ".join(str(f) for f in self._files if f is not None)
        self.errors = [f"recording: the writer process {how} during the run; {names} not written"]
        return True

    def close(self, status: str = "interrupted") -> None:
        """Send the status and wait until the writer has finished every file (again: nothing)."""
        if self._closed:
            return
        self._closed = True
        if not self.errors and not self._lost():
            self._tasks.put(("close", status))
            while True:
                try:
                    self.errors = self._replies.get(timeout=_POLL_S)
                    break
                except queue.Empty:
                    if self._lost():
                        break
        self._tasks.cancel_join_thread()   # what the writer did not read is not needed: never wait on it at exit
        self._process.join()


def open_recorders(setup, options: RecordingOptions, controller_signals, params_text: str = ""):
    """The recorders ``options`` ask for, with ``sinks``, ``block_steps``, ``viewer_url``, ``close()``
    and, once closed, ``errors``: files only are written by a process of their own beside the
    simulation (twin.record.writer); live viewing runs in this process (twin.record.recorders). Imports Rerun and
    Foxglove only in the process that writes.

    Raises:
        OSError, RuntimeError: a live recorder that cannot start (a busy port, no viewer).
    """
    if not options.live:
        return RecorderProcess(setup, options, controller_signals, params_text)
    from twin.record.recorders import Recorders  # Rerun and Foxglove: imported here only
    return Recorders(setup, options, controller_signals, params_text)
