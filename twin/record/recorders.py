"""The recorders a run can have, built from the command line: Rerun (file, server and web
viewer, spawned or connected viewer), MCAP, off-screen renders, wall-clock pacing.

Importing this module imports Rerun and the Foxglove SDK; a run without recordings never does."""

from __future__ import annotations

import atexit
import socket
import subprocess
import sys
import time
import urllib.parse
from pathlib import Path

import numpy as np
import rerun as rr

from twin.record.children import die_with_parent
from twin.record.derived import DerivedSignals
from twin.record.mcap_sink import McapSink
from twin.record.options import RecordingOptions
from twin.record.render import FrameSink
from twin.record.rerun_sink import APPLICATION_ID, RerunSink, default_blueprint
from twin.record.staging import StagedFile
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
            rrd = StagedFile(options.rrd) if options.rrd else None
            self.rec = self._rerun_stream(options, default_blueprint(derived.axes, controller_signals), rrd)
            consumers.append(RerunSink(self.rec, setup.plant.model, setup.trajectory, derived, rrd))
        if options.mcap:
            consumers.append(McapSink(options.mcap, derived, params_text))
        self.frames = FrameSink(setup.plant.path, consumers, options.frame_hz) if consumers and options.render else None
        # The frame sink goes first: closing it delivers the last frames before the files are finished.
        self.sinks: list[Sink] = [*([self.frames] if self.frames else []), *consumers,
                                  *([RealtimePacer()] if options.realtime else [])]

    def _rerun_stream(self, options: RecordingOptions, blueprint, rrd: StagedFile | None) -> rr.RecordingStream:
        rec = rr.RecordingStream(APPLICATION_ID)
        sinks = []
        if rrd is not None:
            rrd.final.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(rrd.temp)))
        if options.serve:
            server = rr.GrpcServerSink(bind_ip=options.bind, port=options.grpc_port)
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
            self._web_viewer = _serve_web_viewer(options.bind, options.web_port, server.uri)
            self.viewer_url = (f"http://{_url_host(options.bind)}:{options.web_port}/"
                               f"?url={urllib.parse.quote(server.uri, safe='')}")
        return rec

    @property
    def block_steps(self) -> int:
        """Rows per block: 1 s of simulation, or 50 ms when someone watches live."""
        return 250 if self.options.live else 5000

    def close(self) -> None:
        """Flush and let go of the Rerun stream (the files are finished by the sinks)."""
        if self.rec is not None:
            self.rec.flush(timeout_sec=10.0)


WEB_VIEWER_START_S = 20.0
"""Longest wait for the web viewer to answer [s]."""


def _serve_web_viewer(bind: str, port: int, grpc_uri: str) -> subprocess.Popen:
    """Rerun's web viewer of the run's gRPC server, on ``bind`` only: the bundled CLI
    (``rerun --serve-web --bind``; the SDK's ``serve_web_viewer`` listens on every interface). It runs
    until this process ends, and dies with it (Linux: the parent-death signal)."""
    command = [_rerun_executable(), "--serve-web", "--bind", bind, "--web-viewer-port", str(port), grpc_uri]
    viewer = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              preexec_fn=die_with_parent if sys.platform == "linux" else None)
    atexit.register(_stop, viewer)
    deadline = time.monotonic() + WEB_VIEWER_START_S
    while time.monotonic() < deadline:
        if viewer.poll() is not None:
            reason = " ".join(viewer.stderr.read().decode(errors="replace").split()[-30:])
            raise RuntimeError(f"the web viewer did not start ({reason or f'exit {viewer.returncode}'})")
        try:
            with socket.create_connection((_url_host(bind, connect=True), port), timeout=0.5):
                return viewer
        except OSError:
            time.sleep(0.1)
    _stop(viewer)
    raise RuntimeError(f"the web viewer did not answer on port {port} within {WEB_VIEWER_START_S:g} s")


def _rerun_executable() -> str:
    """The rerun-sdk's own viewer binary (``python -m rerun`` would run it as a grandchild, which
    neither the parent-death signal nor a terminate would reach)."""
    import rerun_cli  # the binary's package, installed with rerun-sdk

    here = Path(rerun_cli.__file__).parent
    for name in ("rerun", "rerun.exe", "Rerun.app/Contents/MacOS/Rerun"):
        if (here / name).is_file():
            return str(here / name)
    raise RuntimeError(f"the Rerun viewer binary is not in {here}")


def _url_host(bind: str, connect: bool = False) -> str:
    """The host to reach an address bound to ``bind`` (any-address binds are reached on loopback)."""
    if bind in ("0.0.0.0", "::", ""):
        return "127.0.0.1" if connect else socket.gethostname()
    return f"[{bind}]" if ":" in bind and not connect else bind


def _stop(viewer: subprocess.Popen) -> None:
    if viewer.poll() is None:
        viewer.terminate()
        try:
            viewer.wait(timeout=5)
        except subprocess.TimeoutExpired:
            viewer.kill()
