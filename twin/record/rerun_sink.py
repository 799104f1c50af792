"""Stream a run to Rerun: every control-rate signal, a live 3D twin, camera frames, a default layout.

Entity paths (timeline ``sim_time``, simulated seconds):

- every recorded column under its own name, e.g. ``x1/ref/pos_m``, ``x1/meas/pos_m``,
  ``x1/error_m``, ``x1/force_cmd_N``, ``x1/current_A``, ``x1/ctrl/k_hat_1_s`` (docs/observability.md);
- ``x1/error_um``, ``x1/table_error_um``: the tracking errors in um;
- ``energy/x1_J``, ``energy/x2_J``, ``energy/total_J``: cumulative electrical energy (eqs. 27-30);
- ``xy/reference_path`` (static), ``xy/tool``, ``xy/reference``: the tool path in the X-Y plane [mm];
  ``xy/contour_error_um``: the tool's distance from the reference path, signed (left of the motion +);
- ``camera/image``: JPEG frames of the MuJoCo scene;
- ``world/<body>/<geom>``: the model's geometry (static), moved by ``world/<body>`` transforms;
- ``run/config``: the run's configuration (static text).

All control-rate signals go out at the full 5 kHz in blocks with ``send_columns``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from twin.record.derived import DerivedSignals
from twin.record.scene import Kinematics, moving_bodies, visual_geoms
from twin.record.staging import StagedFile
from twin.reference.trajectory import Trajectory
from twin.sim.rows import Sink

APPLICATION_ID = "feed_drive_twin"
TIMELINE = "sim_time"

# Controller internals grouped into one time-series view each (signals not listed go to "internals").
SIGNAL_GROUPS = {
    "sliding variables": ("s_bar_m_s", "s_m_s"),
    "adaptive gains": ("k_hat_1_s", "mu_m_s2"),
    "uncertainty states": ("z_m", "z_dot_m_s", "xbar_m", "xbar_dot_m_s"),
    "compensator": ("v_m_s2", "u_bar_N"),
}


def _time(times_s) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=np.asarray(times_s, dtype=float))]


def default_blueprint(axes: Sequence[str], controller_signals: Sequence[str]) -> rrb.Blueprint:
    """The layout a run opens with.

    Left, in tabs: per axis, reference vs measured position, the tracking error in um, the force
    command and the current; per axis, the controller's internals, one plot each, grouped
    (sliding variables, adaptive gains, uncertainty states, compensator, then the rest); the
    cumulative energy and the contour error. Right: the X-Y tool path, the camera, the 3D twin.
    The time panel follows the newest data, so a live run is seen as it happens.

    Args:
        axes: axis names.
        controller_signals: the controller's axis-prefixed signal names (``x1/k_hat_1_s``).
    """
    order = [name for names in SIGNAL_GROUPS.values() for name in names]
    tabs = []
    for axis in axes:
        tabs.append(rrb.Vertical(
            rrb.TimeSeriesView(name=f"{axis} position [m]", contents=[f"{axis}/ref/pos_m", f"{axis}/meas/pos_m"]),
            rrb.TimeSeriesView(name=f"{axis} tracking error [um]",
                               contents=[f"{axis}/error_um", f"{axis}/table_error_um"]),
            rrb.TimeSeriesView(name=f"{axis} force command [N]", contents=[f"{axis}/force_cmd_N"]),
            rrb.TimeSeriesView(name=f"{axis} current [A]", contents=[f"{axis}/current_A"]),
            name=axis))
    for axis in axes:
        own = [name.split("/", 1)[1] for name in controller_signals if name.startswith(f"{axis}/")]
        own.sort(key=lambda n: order.index(n) if n in order else len(order))
        if own:
            tabs.append(rrb.Grid(*(rrb.TimeSeriesView(name=f"{axis} {n}", contents=[f"{axis}/ctrl/{n}"]) for n in own),
                                 name=f"{axis} internals"))
    tabs.append(rrb.Vertical(rrb.TimeSeriesView(name="cumulative electrical energy [J]", origin="energy"),
                             rrb.TimeSeriesView(name="contour error [um]", contents=["xy/contour_error_um"]),
                             name="energy & contour"))
    eye = rrb.EyeControls3D(position=[0.75, -0.85, 0.6], look_target=[0.0, 0.0, 0.05], eye_up=[0.0, 0.0, 1.0])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(*tabs),
            rrb.Vertical(
                rrb.Spatial2DView(name="X-Y tool path [mm]", origin="xy",
                                  contents=["xy/reference_path", "xy/tool", "xy/reference"]),
                rrb.Spatial2DView(name="camera", origin="camera"),
                rrb.Spatial3DView(name="3D twin", origin="world", eye_controls=eye),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, play_state="following", state="collapsed"),
        collapse_panels=True,
    )


def _log_geometry(rec: rr.RecordingStream, model: mujoco.MjModel) -> None:
    """Log every visual geom once, static, under ``world/<body>/<geom>``."""
    for g in visual_geoms(model):
        path = f"world/{g.name}" if g.body == "world" else f"world/{g.body}/{g.name}"
        w, x, y, z = g.quat
        rec.log(path, rr.Transform3D(translation=g.pos, quaternion=[x, y, z, w]), static=True)
        color = [round(255 * c) for c in g.rgba]
        if g.kind == "box":
            shape = rr.Boxes3D(half_sizes=[g.size], colors=[color], fill_mode="solid")
        elif g.kind == "cylinder":
            shape = rr.Cylinders3D(lengths=[2 * g.size[1]], radii=[g.size[0]], colors=[color], fill_mode="solid")
        elif g.kind == "capsule":
            shape = rr.Capsules3D(lengths=[2 * g.size[1]], radii=[g.size[0]], colors=[color])
        elif g.kind in ("sphere", "ellipsoid"):
            half = [g.size[0]] * 3 if g.kind == "sphere" else g.size
            shape = rr.Ellipsoids3D(half_sizes=[half], colors=[color], fill_mode="solid")
        else:        # planes (the floor), meshes, hfields, SDFs: not drawn in the Rerun twin
            continue
        rec.log(path, shape, static=True)


class RerunSink(Sink):
    """Sends a run to a Rerun recording stream (file, server, viewer; the caller sets its sinks).

    Args:
        rec: the recording stream.
        model: the compiled model (for the 3D twin).
        trajectory: the reference (for the static X-Y reference path).
        derived: the run's derived signals (cumulative energy, contour error), shared with its other recorders.
        file: the .rrd file the stream writes (moved into place when the recording is finished), or None.
    """

    def __init__(self, rec: rr.RecordingStream, model: mujoco.MjModel, trajectory: Trajectory,
                 derived: DerivedSignals, file: StagedFile | None = None):
        self.rec, self.model, self.trajectory = rec, model, trajectory
        self.file = file
        self.path = file.final if file is not None else None
        self.derived = derived
        self.axes = derived.axes
        self._kinematics = Kinematics(model, moving_bodies(model), tool_site="tool")

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        rec = self.rec
        rec.log("run/config", rr.TextDocument(json.dumps(info, indent=2), media_type="text/markdown"), static=True)
        for axis in self.axes:
            rec.log(f"{axis}/ref/pos_m", rr.SeriesLines(names="reference"), static=True)
            rec.log(f"{axis}/meas/pos_m", rr.SeriesLines(names="measured (encoder)"), static=True)
            rec.log(f"{axis}/error_um", rr.SeriesLines(names="measured error"), static=True)
            rec.log(f"{axis}/table_error_um", rr.SeriesLines(names="true table error"), static=True)
        t = np.linspace(0.0, self.trajectory.duration_s, max(2, math.ceil(self.trajectory.duration_s * 1000)))
        ref, _, _ = self.trajectory.sample(t)
        rec.log("xy/reference_path", rr.LineStrips2D([ref[:2].T * 1e3], colors=[[120, 120, 120]], radii=[0.15]),
                static=True)
        _log_geometry(rec, self.model)
        self.derived.reset()    # a new run (the recorders of one run share it: each opens before any write)

    def _column(self, block: np.ndarray, name: str) -> np.ndarray:
        return block[:, self.index[name]]

    def write(self, block: np.ndarray) -> None:
        rec, col = self.rec, self._column
        times = _time(col(block, "time_s"))
        for name in self.columns[1:]:
            rec.send_columns(name, indexes=times, columns=rr.Scalars.columns(scalars=col(block, name)))
        derived = self.derived.of(block, self.index)
        for axis in self.axes:
            for name in ("error", "table_error"):
                rec.send_columns(f"{axis}/{name}_um", indexes=times,
                                 columns=rr.Scalars.columns(scalars=col(block, f"{axis}/{name}_m") * 1e6))
            rec.send_columns(f"energy/{axis}_J", indexes=times,
                             columns=rr.Scalars.columns(scalars=derived.energy_J[axis]))
        rec.send_columns("energy/total_J", indexes=times, columns=rr.Scalars.columns(scalars=derived.total_energy_J))
        rec.send_columns("xy/contour_error_um", indexes=times,
                         columns=rr.Scalars.columns(scalars=derived.contour_error_m * 1e6))

    def write_snapshots(self, times_s: np.ndarray, qpos: np.ndarray) -> None:
        rec = self.rec
        times = _time(times_s)
        positions, quaternions, tool = self._kinematics.poses(qpos)
        for b, body in enumerate(self._kinematics.bodies):
            rec.send_columns(f"world/{body}", indexes=times,
                             columns=rr.Transform3D.columns(translation=positions[:, b], quaternion=quaternions[:, b]))
        tool = tool[:, :2] * 1e3
        rec.send_columns("xy/tool", indexes=times,
                         columns=rr.Points2D.columns(positions=tool, colors=[[230, 60, 40]] * len(tool),
                                                     radii=[1.0] * len(tool)))

    def write_frames(self, times_s: list[float], jpegs: list[bytes]) -> None:
        self.rec.send_columns("camera/image", indexes=_time(times_s),
                              columns=rr.EncodedImage.columns(blob=jpegs, media_type=["image/jpeg"] * len(jpegs)))

    def close(self, status: str) -> None:
        try:
            self.rec.log("run/status", rr.TextDocument(status), static=True)
            self.rec.flush(timeout_sec=10.0)     # a viewer that went away must not hang the run
        except BaseException:
            self.discard()
            raise
        if self.file is not None:
            self.file.commit()

    def discard(self) -> None:
        """The file failed during the run: remove what was written of it."""
        if self.file is not None:
            self.file.discard()
