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
import numpy as np
from foxglove.channels import CompressedImageChannel
from foxglove.messages import CompressedImage, Timestamp
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from twin.energy import ElectricalAxis, electrical_power_W
from twin.recorder import Sink
from twin.rerun_sink import contour_error_m

PACKAGE = "feed_drive"

# recorded column (after the axis prefix) -> (sub-message, field)
AXIS_FIELDS = {
    "ref/pos_m": ("reference", "position_m"),
    "ref/vel_m_s": ("reference", "velocity_m_s"),
    "ref/acc_m_s2": ("reference", "acceleration_m_s2"),
    "meas/pos_m": ("state", "measured_position_m"),
    "meas/vel_m_s": ("state", "measured_velocity_m_s"),
    "table/pos_m": ("state", "table_position_m"),
    "table/vel_m_s": ("state", "table_velocity_m_s"),
    "table/acc_m_s2": ("state", "table_acceleration_m_s2"),
    "error_m": ("error", "error_m"),
    "table_error_m": ("error", "table_error_m"),
    "force_cmd_N": ("command", "force_N"),
    "current_A": ("command", "current_A"),
}
TOOL_FIELDS = ("time_s", "tool_x_m", "tool_y_m", "reference_x_m", "reference_y_m", "contour_error_um")


def _file_descriptor(internals: Sequence[str]) -> descriptor_pb2.FileDescriptorProto:
    """The protobuf schema of the axis and tool-path messages."""
    fdp = descriptor_pb2.FileDescriptorProto(name=f"{PACKAGE}/twin.proto", package=PACKAGE, syntax="proto3")
    double, message = descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE, descriptor_pb2.FieldDescriptorProto.TYPE_MESSAGE

    def add(name: str, fields: Sequence[tuple[str, str | None]]):
        m = fdp.message_type.add(name=name)
        for number, (field, type_name) in enumerate(fields, start=1):
            if type_name is None:
                m.field.add(name=field, number=number, type=double)
            else:
                m.field.add(name=field, number=number, type=message, type_name=f".{PACKAGE}.{type_name}")

    groups: dict[str, list[str]] = {}
    for group, field in AXIS_FIELDS.values():
        groups.setdefault(group, []).append(field)
    groups["error"] += ["error_um", "table_error_um"]
    groups["internals"] = list(internals)
    for group, fields in groups.items():
        add(group.capitalize(), [(f, None) for f in fields])
    add("AxisSample", [("time_s", None), *((g, g.capitalize()) for g in groups), ("energy_J", None)])
    add("ToolPath", [(f, None) for f in TOOL_FIELDS])
    return fdp


class McapSink(Sink):
    """Writes a run to an MCAP file with foxglove-sdk; the file is finished in :meth:`close`,
    also after a failure or an interrupt, so it always has its summary.

    Args:
        path: the MCAP file (overwritten).
        electrical: axis name -> the plant's parameters (twin.plant.AxisParams), for the cumulative energy.
        period_s: control period [s].
        params_text: the parameter file's text, stored as metadata.
    """

    def __init__(self, path: str | Path, electrical: dict[str, ElectricalAxis], period_s: float, params_text: str = ""):
        self.path = Path(path)
        self.electrical, self.period_s, self.params_text = electrical, period_s, params_text
        self.axes = tuple(electrical)
        self._writer = None

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        prefix = f"{self.axes[0]}/ctrl/"
        internals = [c[len(prefix):] for c in self.columns if c.startswith(prefix)]
        fdp = _file_descriptor(internals)
        pool = descriptor_pool.DescriptorPool()
        pool.Add(fdp)
        self._types = {name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{PACKAGE}.{name}"))
                       for name in ("AxisSample", "ToolPath", *(g.capitalize() for g in
                                                                 ("reference", "state", "error", "command",
                                                                  "internals")))}
        schema_data = descriptor_pb2.FileDescriptorSet(file=[fdp]).SerializeToString()
        self._context = foxglove.Context()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._context)
        self._axis_channels = {axis: foxglove.Channel(
            f"/{axis}", schema=foxglove.Schema(name=f"{PACKAGE}.AxisSample", encoding="protobuf", data=schema_data),
            message_encoding="protobuf", context=self._context) for axis in self.axes}
        self._tool_channel = foxglove.Channel(
            "/xy", schema=foxglove.Schema(name=f"{PACKAGE}.ToolPath", encoding="protobuf", data=schema_data),
            message_encoding="protobuf", context=self._context)
        self._camera = CompressedImageChannel("/camera", context=self._context)
        self._writer.write_metadata("run", {k: v if isinstance(v, str) else json.dumps(v) for k, v in info.items()})
        if self.params_text:
            self._writer.write_metadata("params", {"toml": self.params_text})
        self._internals = internals
        self._energy = dict.fromkeys(self.axes, 0.0)

    def write(self, block: np.ndarray) -> None:
        index = self.index
        times = block[:, index["time_s"]]
        log_ns = (np.rint(times * 1e9)).astype(np.int64).tolist()
        for axis in self.axes:
            groups: dict[str, dict[str, list[float]]] = {}
            for column, (group, field) in AXIS_FIELDS.items():
                groups.setdefault(group, {})[field] = block[:, index[f"{axis}/{column}"]].tolist()
            groups["error"]["error_um"] = (block[:, index[f"{axis}/error_m"]] * 1e6).tolist()
            groups["error"]["table_error_um"] = (block[:, index[f"{axis}/table_error_m"]] * 1e6).tolist()
            groups["internals"] = {n: block[:, index[f"{axis}/ctrl/{n}"]].tolist() for n in self._internals}
            power = electrical_power_W(self.electrical[axis], block[:, index[f"{axis}/current_A"]],
                                       block[:, index[f"{axis}/table/vel_m_s"]])
            energy = self._energy[axis] + np.cumsum(power) * self.period_s
            self._energy[axis] = float(energy[-1])
            self._log_axis(axis, times.tolist(), log_ns, groups, energy.tolist())
        contour = (contour_error_m(block, index, self.axes) * 1e6).tolist()
        tool = [block[:, index[f"{a}/table/pos_m"]].tolist() for a in self.axes[:2]]
        ref = [block[:, index[f"{a}/ref/pos_m"]].tolist() for a in self.axes[:2]]
        path_type, channel = self._types["ToolPath"], self._tool_channel
        for k, ns in enumerate(log_ns):
            msg = path_type(time_s=times[k], tool_x_m=tool[0][k], tool_y_m=tool[1][k], reference_x_m=ref[0][k],
                            reference_y_m=ref[1][k], contour_error_um=contour[k])
            channel.log(msg.SerializeToString(), log_time=ns)

    def _log_axis(self, axis: str, times: list[float], log_ns: list[int], groups: dict[str, dict[str, list[float]]],
                  energy: list[float]) -> None:
        sample_type = self._types["AxisSample"]
        sub_types = {g: self._types[g.capitalize()] for g in groups}
        columns = {g: list(fields.items()) for g, fields in groups.items()}
        channel = self._axis_channels[axis]
        for k, ns in enumerate(log_ns):
            parts = {g: sub_types[g](**{f: values[k] for f, values in cols}) for g, cols in columns.items()}
            channel.log(sample_type(time_s=times[k], energy_J=energy[k], **parts).SerializeToString(), log_time=ns)

    def write_frames(self, times_s: list[float], jpegs: list[bytes]) -> None:
        for t, jpeg in zip(times_s, jpegs):
            ns = round(t * 1e9)
            stamp = Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
            self._camera.log(CompressedImage(timestamp=stamp, frame_id="overview", data=jpeg, format="jpeg"),
                             log_time=ns)

    def close(self, status: str) -> None:
        if self._writer is None:
            return
        self._writer.write_metadata("status", {"status": status})
        self._writer.close()
        self._writer = None
