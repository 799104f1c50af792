"""The recorders a run can have, built from the command line: Rerun (file, server and web
viewer, spawned or connected viewer), MCAP, off-screen renders, wall-clock pacing.

Importing this module imports Rerun and the Foxglove SDK; a run without recordings never does."""

from __future__ import annotations

import socket
import time
import urllib.parse

import numpy as np
import rerun as rr

from twin.record.derived import DerivedSignals
from twin.record.mcap_sink import McapSink
from twin.record.options import RecordingOptions
from twin.record.render import FrameSink
from twin.record.rerun_sink import APPLICATION_ID, RerunSink, default_blueprint
from twin.sim.loop import CONTROL_PERIOD_S
from twin.sim.rows import Sink
from twin.sim.simulation import Setup

DEFAULT_CONNECT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where a Rerun viewer listens by default."""


def _check_listening(url: str) -> None:
    """Refuse to stream to a URL where nothing listens (Rerun would drop the data silently)."""
    parsed = urllib.parse.urlparse(url.removeprefix("rerun+"))
    host, port = parsed.hostname or "127.0.0.1", parsed.port or 9876
    try:
        socket.create_connection((host, port), timeout=2.0).close()
    except OSError as exc:
        raise OSError(f"no Rerun viewer listens at {url} ({exc.strerror or exc}); start one with `rerun`") from None


class RealtimePacer(Sink):
    """Holds each block back until the wall clock has caught up with its simulated time."""

    def open(self, columns, info) -> None:
        super().open(columns, info)
        self._start = time.perf_counter()

    def write(self, block: np.ndarray) -> None:
        ahead = block[-1, 0] + CONTROL_PERIOD_S - (time.perf_counter() - self._start)
        if ahead > 0:
            time.sleep(ahead)


class Recorders:
    """The sinks of one run, and the Rerun stream and viewer URL behind them.

    Args:
        setup: the prepared run.
        options: what to record.
        controller_signals: the controller's axis-prefixed signal names (for the blueprint).
        params_text: the parameter file's text (MCAP metadata).
    """

    def __init__(self, setup: Setup, options: RecordingOptions, controller_signals: tuple[str, ...],
                 params_text: str = ""):
        self.options = options
        self.viewer_url: str | None = None
        self.errors: list[str] = []
        """What failed while recording (a live recorder raises instead)."""
        self.rec: rr.RecordingStream | None = None
        derived = DerivedSignals({p.name: p for p in setup.plant.params}, CONTROL_PERIOD_S)   # once per block
        consumers: list[Sink] = []
        if options.rerun:
            self.rec = self._rerun_stream(options, default_blueprint(derived.axes, controller_signals))
            consumers.append(RerunSink(self.rec, setup.plant.model, setup.trajectory, derived))
        if options.mcap:
            consumers.append(McapSink(options.mcap, derived, params_text))
        self.frames = FrameSink(setup.plant.path, consumers, options.frame_hz) if consumers and options.render else None
        # The frame sink goes first: closing it delivers the last frames before the files are finished.
        self.sinks: list[Sink] = [*([self.frames] if self.frames else []), *consumers,
                                  *([RealtimePacer()] if options.realtime else [])]

    def _rerun_stream(self, options: RecordingOptions, blueprint) -> rr.RecordingStream:
        rec = rr.RecordingStream(APPLICATION_ID)
        sinks = []
        if options.rrd:
            options.rrd.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(options.rrd)))
        if options.serve:
            server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=options.grpc_port)
            sinks.append(server)
        if options.spawn:
            rr.spawn(port=options.grpc_port, connect=False, recording=rec)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{options.grpc_port}/proxy"))
        if options.connect is not None:
            url = options.connect or DEFAULT_CONNECT_URL
            _check_listening(url)
            sinks.append(rr.GrpcSink(url))
        rec.set_sinks(*sinks, default_blueprint=blueprint)
        if options.serve:
            rr.serve_web_viewer(web_port=options.web_port, open_browser=False, connect_to=server.uri)
            self.viewer_url = f"http://127.0.0.1:{options.web_port}/?url={urllib.parse.quote(server.uri, safe='')}"
        return rec

    @property
    def block_steps(self) -> int:
        """Rows per block: 1 s of simulation, or 50 ms when someone watches live."""
        return 250 if self.options.live else 5000

    def close(self) -> None:
        """Flush and let go of the Rerun stream (the files are finished by the sinks)."""
        if self.rec is not None:
            self.rec.flush(timeout_sec=10.0)
