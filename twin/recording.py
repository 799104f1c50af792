"""What a run records and where (the options of ``twin.run``), without importing the recorders."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from twin.render import DEFAULT_FRAME_HZ

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090


@dataclass(frozen=True)
class RecordingOptions:
    """What to record and where.

    Attributes:
        rrd: Rerun recording file, or None.
        mcap: MCAP file, or None.
        serve: host a Rerun gRPC server and web viewer (on 127.0.0.1).
        connect: URL of a running Rerun viewer to stream to ("" for Rerun's default), or None.
        spawn: start a native Rerun viewer and stream to it.
        realtime: pace the simulation to wall-clock time.
        render: render camera frames for the recordings.
        frame_hz: frames per simulated second.
        grpc_port, web_port: ports of ``serve``.
    """

    rrd: Path | None = None
    mcap: Path | None = None
    serve: bool = False
    connect: str | None = None
    spawn: bool = False
    realtime: bool = False
    render: bool = True
    frame_hz: float = DEFAULT_FRAME_HZ
    grpc_port: int = DEFAULT_GRPC_PORT
    web_port: int = DEFAULT_WEB_PORT

    @property
    def rerun(self) -> bool:
        return bool(self.rrd or self.serve or self.spawn or self.connect is not None)

    @property
    def any(self) -> bool:
        """Whether anything is recorded or viewed at all."""
        return self.rerun or bool(self.mcap) or self.realtime

    @property
    def live(self) -> bool:
        """Whether someone watches as it happens (then blocks are sent more often)."""
        return self.serve or self.spawn or self.connect is not None or self.realtime


def open_recorders(setup, options: RecordingOptions, controller_signals, params_text: str = ""):
    """The recorders ``options`` ask for, with ``sinks``, ``block_steps``, ``viewer_url``, ``close()``
    and, once closed, ``errors``: files only are written by a process of their own beside the
    simulation (twin.writer); live viewing runs in this process (twin.observe). Imports Rerun and
    Foxglove only in the process that writes.

    Raises:
        OSError, RuntimeError: a live recorder that cannot start (a busy port, no viewer).
    """
    if not options.live:
        from twin.writer import RecorderProcess
        return RecorderProcess(setup, options, controller_signals, params_text)
    from twin.observe import Recorders
    return Recorders(setup, options, controller_signals, params_text)
