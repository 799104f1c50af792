"""Recordings read back with the libraries' own readers (rerun's RrdReader, mcap's reader with
the protobuf decoder), never with the project's writer code."""

from __future__ import annotations

import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from helpers import REPO, run_cli
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from PIL import Image

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses

DURATION_S = 0.6
STEPS = 3000


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    rrd, mcap, metrics = out / "run.rrd", out / "run.mcap", out / "m.json"
    proc = run_cli("--duration", str(DURATION_S), "--rrd", str(rrd), "--mcap", str(mcap),
                   "--metrics-json", str(metrics))
    assert proc.returncode == 0, proc.stderr
    return rrd, mcap, json.loads(metrics.read_text())


def _rrd_scalars(path) -> dict[str, np.ndarray]:
    """Entity path -> all Scalars values of the non-static chunks, in time order."""
    values: dict[str, list] = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        if "Scalars:scalars" not in batch.schema.names:
            continue
        times = batch.column("sim_time").to_numpy()
        scalars = np.concatenate(batch.column("Scalars:scalars").to_numpy(zero_copy_only=False))
        values.setdefault(chunk.entity_path, []).append((times, scalars))
    out = {}
    for path, parts in values.items():
        t = np.concatenate([p[0] for p in parts])
        v = np.concatenate([p[1] for p in parts])
        out[path] = v[np.argsort(t, kind="stable")]
    return out


def _not_blank(jpeg: bytes) -> bool:
    pixels = np.asarray(Image.open(io.BytesIO(jpeg)).convert("RGB"), dtype=float)
    return pixels.shape[0] > 100 and pixels.std() > 10.0


def test_rerun_recording_has_every_sample_and_the_metrics_values(recorded):
    rrd, _, metrics = recorded
    scalars = _rrd_scalars(rrd)
    for axis in ("x1", "x2"):
        for name in ("ref/pos_m", "meas/pos_m", "error_m", "force_cmd_N", "current_A", "ctrl/k_hat_1_s",
                     "ctrl/z_m", "error_um"):
            assert len(scalars[f"/{axis}/{name}"]) == STEPS, name
        m = metrics["axes"][axis]
        assert np.abs(scalars[f"/{axis}/error_m"]).max() == pytest.approx(m["max_abs_error_m"], rel=1e-12)
        assert np.abs(scalars[f"/{axis}/error_m"]).mean() == pytest.approx(m["mean_abs_error_m"], rel=1e-9)
        assert scalars[f"/{axis}/force_cmd_N"].std() == pytest.approx(m["input_std_N"], rel=1e-9)
        assert scalars[f"/energy/{axis}_J"][-1] == pytest.approx(m["energy_electrical_J"], rel=1e-9)
    assert len(scalars["/xy/contour_error_um"]) == STEPS


def test_rerun_recording_has_frames_geometry_and_blueprint(recorded):
    rrd, _, _ = recorded
    reader = rr.chunk.RrdReader(str(rrd))
    frames, geometry, transforms = [], set(), 0
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.entity_path == "/camera/image" and "EncodedImage:blob" in names:
            frames += [bytes(b[0]) for b in batch.column("EncodedImage:blob").to_pylist() if b]
        if chunk.entity_path.startswith("/world/") and any(n.startswith(("Boxes3D", "Cylinders3D")) for n in names):
            geometry.add(chunk.entity_path)
        if chunk.entity_path == "/world/carriage2" and "Transform3D:translation" in names:
            transforms += batch.num_rows
    assert len(frames) >= int(DURATION_S * 30) - 2 and _not_blank(frames[0])
    assert {"/world/base", "/world/carriage1/saddle", "/world/carriage2/table", "/world/rotor1/screw1"} <= geometry
    assert transforms == int(DURATION_S / 0.008)
    assert reader.blueprints                      # the default layout travels with the file


def test_mcap_has_typed_channels_frames_and_metadata(recorded):
    _, mcap, metrics = recorded
    with open(mcap, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {c.topic: summary.statistics.channel_message_counts[c.id] for c in summary.channels.values()}
        assert counts["/x1"] == counts["/x2"] == counts["/xy"] == STEPS
        assert counts["/camera"] >= int(DURATION_S * 30) - 2
        schemas = {summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert {"feed_drive.AxisSample", "feed_drive.ToolPath", "foxglove.CompressedImage"} <= schemas
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["run"]["controller"] == "asmcu" and json.loads(meta["run"]["model"])["sha256"]
        assert "[preset.sim.x1]" in meta["params"]["toml"] and meta["status"]["status"] == "ok"
        errors, frames = [], []
        for _, channel, _, message in reader.iter_decoded_messages(topics=["/x1", "/camera"]):
            if channel.topic == "/x1":
                errors.append(message.error.error_m)
            else:
                frames.append(message.data)
    assert max(abs(e) for e in errors) == pytest.approx(metrics["axes"]["x1"]["max_abs_error_m"], rel=1e-12)
    assert frames and _not_blank(frames[-1])


def test_interrupted_run_leaves_complete_readable_recordings(tmp_path):
    """Ctrl-C during a long run: both files are finished and readable up to that moment."""
    rrd, mcap, metrics = tmp_path / "i.rrd", tmp_path / "i.mcap", tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "120", "--rrd", str(rrd),
                             "--mcap", str(mcap), "--metrics-json", str(metrics)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(6.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    steps = round(json.loads(metrics.read_text())["simulated_s"] / 2e-4)
    assert steps > 1000
    assert len(_rrd_scalars(rrd)["/x1/error_m"]) == steps
    with open(mcap, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None            # the file was finished: it has its summary section
        counts = {c.topic: summary.statistics.channel_message_counts[c.id] for c in summary.channels.values()}
        assert counts["/x1"] == steps
        assert {m.name: m.metadata for m in reader.iter_metadata()}["status"]["status"] == "interrupted"


LOOPBACK_HEX = {"0100007F", "00000000000000000000000001000000"}
"""127.0.0.1 and ::1 as /proc/net/tcp and tcp6 write them."""


def _listening_addresses(port: int) -> set[str]:
    """The local addresses (hex, as the kernel lists them) of the TCP sockets listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def test_serve_prints_the_viewer_url_serves_it_and_stops_on_ctrl_c():
    """--serve: the URL is printed, the web viewer answers over HTTP, the run streams, and Ctrl-C
    ends the serving with status 0."""
    import urllib.request
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--serve", "--duration", "0.2", "--no-render",
                             "--grpc-port", "9987", "--web-port", "9187"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stdout:
            if line.startswith("Rerun web viewer: "):
                url = line.split(": ", 1)[1].strip()
            if "serving the recording" in line:
                break
        assert url is not None and url.startswith("http://127.0.0.1:9187/?url=")
        with urllib.request.urlopen("http://127.0.0.1:9187/", timeout=10) as response:
            assert response.status == 200 and b"rerun" in response.read().lower()
        for port in (9987, 9187):      # both the gRPC server and the web viewer: this machine only
            addresses = _listening_addresses(port)
            assert addresses and addresses <= LOOPBACK_HEX, (port, addresses)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            _, stderr = proc.communicate(timeout=30)
        finally:
            proc.kill()        # never leave a server holding the ports
    assert proc.returncode == 0, stderr


def test_serve_on_a_busy_port_is_a_one_line_error():
    import socket
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 9988))
        busy.listen()
        proc = run_cli("--serve", "--duration", "0.1", "--grpc-port", "9988", "--web-port", "9188")
    assert proc.returncode == 2 and "port 9988 is not free" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_the_writer_finishes_the_files_when_the_run_is_killed(tmp_path):
    """SIGKILL of the simulation's process (nothing can be caught there): the writer process notices
    and finishes both files, marked interrupted."""
    rrd, mcap = tmp_path / "k.rrd", tmp_path / "k.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "120", "--no-render", "--rrd", str(rrd),
                             "--mcap", str(mcap)], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(5.0)
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.monotonic() + 30.0
    while _processes_with(str(mcap)) and time.monotonic() < deadline:     # the writer, forked from the run
        time.sleep(0.2)
    assert not _processes_with(str(mcap))
    with open(mcap, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        assert {m.name: m.metadata for m in reader.iter_metadata()}["status"]["status"] == "interrupted"
        assert summary.statistics.message_count > 1000
    assert len(_rrd_scalars(rrd)["/x1/error_m"]) > 1000


def _processes_with(text: str) -> list[int]:
    """The processes whose command line contains ``text``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text in (entry / "cmdline").read_bytes().decode(errors="replace"):
                    found.append(int(entry.name))
            except OSError:
                pass
    return found


def test_a_bind_address_that_is_not_one_is_a_usage_error():
    proc = run_cli("--serve", "--bind", "everywhere", "--duration", "0.1")
    assert proc.returncode == 2 and "not an IP address: 'everywhere'" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
