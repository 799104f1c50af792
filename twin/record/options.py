"""What a run records and where (the options of ``twin.run``), without importing the recorders."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from twin.record.render import DEFAULT_FRAME_HZ

DEFAULT_GRPC_PORT = 9876
DEFAULT_WEB_PORT = 9090
LOOPBACK = "127.0.0.1"
"""Where ``--serve`` listens by default: this machine only."""


@dataclass(frozen=True)
class RecordingOptions:
    """What to record and where.

    Attributes:
        rrd: Rerun recording file, or None.
        mcap: MCAP file, or None.
        serve: host a Rerun gRPC server and web viewer, both on ``bind``.
        connect: URL of a running Rerun viewer to stream to ("" for Rerun's default), or None.
        spawn: start a native Rerun viewer and stream to it.
        realtime: pace the simulation to wall-clock time.
        render: render camera frames for the recordings.
        frame_hz: frames per simulated second.
        grpc_port, web_port: ports of ``serve``.
        bind: the address ``serve`` listens on: loopback unless a user asks for a LAN viewer.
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
    bind: str = LOOPBACK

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
