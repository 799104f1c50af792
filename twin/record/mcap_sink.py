"""Record a run to MCAP for Foxglove: typed protobuf channels, camera frames, run metadata.

Channels (log time = simulated time):

- ``/x1``, ``/x2``: ``feed_drive.AxisSample`` at the control rate, one message per period with
  the axis's ``reference`` (position, velocity, acceleration), ``state`` (measured and true
  position and velocity, true acceleration), ``error`` (m and um, measured and true),
  ``command`` (force, current), ``internals`` (the controller's signals) and the cumulative
  electrical ``energy_J``. Foxglove plots e.g. ``/x1.error.error_um`` without configuration.
- ``/xy``: ``feed_drive.ToolPath``: tool and reference position in the X-Y plane, contour error.
- ``/camera``: ``foxglove.CompressedImage`` JPEG renders of the scene.
- metadata ``run`` (controller, scenario, trajectory, seed, model path and sha256, ...),
  ``params`` (the parameter file's text) and ``status`` (how the run ended).

Why protobuf: Foxglove decodes it from the schema embedded in the file, with no configuration,
and a message costs a few microseconds to build, against about ten for JSON; at 5 kHz per axis
that decides whether recording is affordable.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import foxglove
import foxglove.mcap
import numpy as np
from foxglove.channels import CompressedImageChannel
from foxglove.messages import CompressedImage, Timestamp
from google.protobuf import descriptor_pb2

from twin.record.derived import DerivedSignals
from twin.record.staging import StagedFile
from twin.sim.rows import Sink

PACKAGE = "feed_drive"

Spec = list[tuple[str, "Spec | None"]]
"""A message made of double fields (None) and nested messages (their own Spec), in field order."""

# recorded column (after the axis prefix) -> field path in AxisSample
AXIS_COLUMNS = {
    "ref/pos_m": "reference.position_m",
    "ref/vel_m_s": "reference.velocity_m_s",
    "ref/acc_m_s2": "reference.acceleration_m_s2",
    "meas/pos_m": "state.measured_position_m",
    "meas/vel_m_s": "state.measured_velocity_m_s",
    "table/pos_m": "state.table_position_m",
    "table/vel_m_s": "state.table_velocity_m_s",
    "table/acc_m_s2": "state.table_acceleration_m_s2",
    "error_m": "error.error_m",
    "table_error_m": "error.table_error_m",
    "force_cmd_N": "command.force_N",
    "current_A": "command.current_A",
}
TOOL_SPEC: Spec = [(f, None) for f in ("time_s", "tool_x_m", "tool_y_m", "reference_x_m", "reference_y_m",
                                      "contour_error_um")]


def axis_spec(internals: Sequence[str]) -> Spec:
    """The AxisSample message: one per axis per control period."""
    groups: dict[str, list[str]] = {}
    for path in AXIS_COLUMNS.values():
        group, field = path.split(".")
        groups.setdefault(group, []).append(field)
    groups["error"] += ["error_um", "table_error_um"]
    groups["internals"] = list(internals)
    return [("time_s", None), *((g, [(f, None) for f in fields]) for g, fields in groups.items()),
            ("energy_J", None)]


def _file_descriptor(messages: dict[str, Spec]) -> descriptor_pb2.FileDescriptorProto:
    """The protobuf schema of ``messages`` (nested message types are named after their field)."""
    fdp = descriptor_pb2.FileDescriptorProto(name=f"{PACKAGE}/twin.proto", package=PACKAGE, syntax="proto3")
    double, message = descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE, descriptor_pb2.FieldDescriptorProto.TYPE_MESSAGE
    added: set[str] = set()

    def add(name: str, spec: Spec) -> None:
        if name in added:
            return
        added.add(name)
        m = fdp.message_type.add(name=name)
        for number, (field, sub) in enumerate(spec, start=1):
            if sub is None:
                m.field.add(name=field, number=number, type=double)
            else:
                add(field.capitalize(), sub)
                m.field.add(name=field, number=number, type=message, type_name=f".{PACKAGE}.{field.capitalize()}")

    for name, spec in messages.items():
        add(name, spec)
    return fdp


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte, n = n & 0x7F, n >> 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


class WireLayout:
    """Encodes a block of messages of a :data:`Spec` at once, in the protobuf wire format.

    Every field is a double (wire type 1, eight bytes) or a nested message of doubles, so each
    message has the same bytes at the same places: the layout is a numpy structured dtype of
    constant tag and length bytes and double slots, filled column by column for a whole block.
    This is what the protobuf library would write (every field present, in field order) at a
    twentieth of the cost per message; the tests decode the files with the protobuf library.
    """

    def __init__(self, spec: Spec):
        self.paths: list[str] = []
        self._constants: list[tuple[str, np.ndarray]] = []
        fields: list[tuple] = []

        def build(spec: Spec, prefix: str) -> int:
            size = 0
            for number, (name, sub) in enumerate(spec, start=1):
                if sub is None:
                    self._constant(fields, _varint(number << 3 | 1))
                    fields.append((f"d{len(self.paths)}", "<f8"))
                    self.paths.append(prefix + name)
                    size += len(_varint(number << 3 | 1)) + 8
                else:
                    start = len(fields)
                    inner = build(sub, f"{prefix}{name}.")
                    head = _varint(number << 3 | 2) + _varint(inner)
                    fields.insert(start, (f"c{len(self._constants)}", "u1", (len(head),)))
                    self._constants.append((f"c{len(self._constants)}", np.frombuffer(head, np.uint8)))
                    size += len(head) + inner
            return size

        self.size = build(spec, "")
        self.dtype = np.dtype(fields)
        if self.dtype.itemsize != self.size:
            raise AssertionError("protobuf layout size mismatch")

    def _constant(self, fields: list, data: bytes) -> None:
        name = f"c{len(self._constants)}"
        fields.append((name, "u1", (len(data),)))
        self._constants.append((name, np.frombuffer(data, np.uint8)))

    def encode(self, values: dict[str, np.ndarray], n: int) -> list[bytes]:
        """``n`` serialized messages from one array of ``n`` values per field path."""
        out = np.empty(n, dtype=self.dtype)
        for name, data in self._constants:
            out[name] = data
        for k, path in enumerate(self.paths):
            out[f"d{k}"] = values[path]
        buffer, size = out.tobytes(), self.size
        return [buffer[i * size:(i + 1) * size] for i in range(n)]


class McapSink(Sink):
    """Writes a run to an MCAP file with foxglove-sdk; the file is finished in :meth:`close`,
    also after a failure or an interrupt, so it always has its summary.

    Args:
        path: the MCAP file (written under a temporary name and moved over ``path`` when finished:
            twin.record.staging).
        derived: the run's derived signals (cumulative energy, contour error), shared with its other recorders.
        params_text: the parameter file's text, stored as metadata.
    """

    def __init__(self, path: str | Path, derived: DerivedSignals, params_text: str = ""):
        self.path = Path(path)
        self.file = StagedFile(self.path)
        self.derived, self.params_text = derived, params_text
        self.axes = derived.axes
        self._writer = None

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        prefix = f"{self.axes[0]}/ctrl/"
        self._internals = [c[len(prefix):] for c in self.columns if c.startswith(prefix)]
        messages = {"AxisSample": axis_spec(self._internals), "ToolPath": TOOL_SPEC}
        self._layouts = {name: WireLayout(spec) for name, spec in messages.items()}
        schema_data = descriptor_pb2.FileDescriptorSet(file=[_file_descriptor(messages)]).SerializeToString()
        self._context = foxglove.Context()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # LZ4 chunks: cheaper than the default zstd at this message rate (41 vs 74 ms of CPU per
        # 40k messages, measured here); Foxglove reads both
        options = foxglove.mcap.MCAPWriteOptions(compression=foxglove.mcap.MCAPCompression.Lz4)
        self._writer = foxglove.open_mcap(self.file.temp, allow_overwrite=True, context=self._context,
                                          writer_options=options)

        def channel(topic: str, message: str) -> foxglove.Channel:
            schema = foxglove.Schema(name=f"{PACKAGE}.{message}", encoding="protobuf", data=schema_data)
            return foxglove.Channel(topic, schema=schema, message_encoding="protobuf", context=self._context)

        self._axis_channels = {axis: channel(f"/{axis}", "AxisSample") for axis in self.axes}
        self._tool_channel = channel("/xy", "ToolPath")
        self._camera = CompressedImageChannel("/camera", context=self._context)
        self._writer.write_metadata("run", {k: v if isinstance(v, str) else json.dumps(v) for k, v in info.items()})
        if self.params_text:
            self._writer.write_metadata("params", {"toml": self.params_text})
        self.derived.reset()    # a new run (the recorders of one run share it: each opens before any write)

    def write(self, block: np.ndarray) -> None:
        index, n = self.index, len(block)
        times = block[:, index["time_s"]]
        log_ns = np.rint(times * 1e9).astype(np.int64).tolist()
        derived = self.derived.of(block, index)
        for axis in self.axes:
            col = {name: block[:, index[f"{axis}/{name}"]] for name in AXIS_COLUMNS}
            values = {path: col[name] for name, path in AXIS_COLUMNS.items()}
            values["error.error_um"] = col["error_m"] * 1e6
            values["error.table_error_um"] = col["table_error_m"] * 1e6
            values.update({f"internals.{s}": block[:, index[f"{axis}/ctrl/{s}"]] for s in self._internals})
            values.update({"time_s": times, "energy_J": derived.energy_J[axis]})
            self._log(self._axis_channels[axis], self._layouts["AxisSample"].encode(values, n), log_ns)
        first, second = self.axes[:2]
        tool = {"time_s": times, "tool_x_m": block[:, index[f"{first}/table/pos_m"]],
                "tool_y_m": block[:, index[f"{second}/table/pos_m"]],
                "reference_x_m": block[:, index[f"{first}/ref/pos_m"]],
                "reference_y_m": block[:, index[f"{second}/ref/pos_m"]],
                "contour_error_um": derived.contour_error_m * 1e6}
        self._log(self._tool_channel, self._layouts["ToolPath"].encode(tool, n), log_ns)

    @staticmethod
    def _log(channel: foxglove.Channel, messages: list[bytes], log_ns: list[int]) -> None:
        log = channel.log
        for message, ns in zip(messages, log_ns):
            log(message, log_time=ns)

    def write_frames(self, times_s: list[float], jpegs: list[bytes]) -> None:
        for t, jpeg in zip(times_s, jpegs):
            ns = round(t * 1e9)
            stamp = Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
            self._camera.log(CompressedImage(timestamp=stamp, frame_id="overview", data=jpeg, format="jpeg"),
                             log_time=ns)

    def close(self, status: str) -> None:
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.write_metadata("status", {"status": status})
            writer.close()
        except BaseException:
            self.file.discard()
            raise
        self.file.commit()

    def discard(self) -> None:
        """The file failed during the run: remove what was written of it."""
        self._writer = None
        self.file.discard()
