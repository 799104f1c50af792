"""The closed loop: sense, control, drive, step the physics; owns time.

Every control period T (0.2 ms, the paper's sampling time):

1. the sensor measures the plant at t_k = k*T;
2. the controller computes the force commands u_k from the reference at t_k and the measurement;
3. the drive turns u_k (or, with a computation delay, an earlier command) into currents, which
   are held (zero-order hold) while MuJoCo advances T/timestep physics steps;
4. the row of period k is recorded: reference, measurement and truth at t_k, the table's mean
   acceleration over the period, error, command, current, controller internals.

Rows go to the sinks in blocks of ``block_steps``. The sinks are closed whatever happens, with
the status of the run, so a failed or interrupted run still leaves complete recordings.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from control.base import Controller
from twin.drive import Drive
from twin.plant import AXES, CONTROL_PERIOD_S, FeedDrive, physics_substeps
from twin.recorder import Sink, run_columns
from twin.sensors import Sensor
from twin.trajectory import Trajectory

SNAPSHOT_EVERY_STEPS = 40
"""Joint positions go to the sinks every 40 control periods (8 ms, 125 Hz) for 3D views and renders."""

DIVERGENCE_BOUND_M = 1.0
"""A measured position beyond +-1 m (several times any travel) means the simulation blew up."""
TRACKING_ERROR_BOUND_M = 0.01
"""A tracking error beyond 10 mm (thousands of times what any controller here achieves) means the
loop is lost: the run stops instead of reporting numbers of a machine crashing into its stops."""
FORCE_BOUND_N = 1e9
"""A force command beyond 1 GN, or not a number, means the controller blew up."""
SATURATION_LIMIT_S = 0.5
"""A current held at the drive's limit for 0.5 s without a break (2500 periods) means the loop
has lost authority (a bang-bang chattering controller, or one winding up against the limit)."""


@dataclass(frozen=True)
class RunResult:
    """How a closed-loop run ended.

    Attributes:
        status: ``"ok"``, ``"diverged"`` or ``"interrupted"``.
        steps: control periods completed and recorded.
        message: what went wrong (empty when ok).
        signal: the signal that interrupted the run (``"SIGINT"``, ``"SIGTERM"``), if any.
    """

    status: str
    steps: int
    message: str = ""
    signal: str | None = None


def divergence_reason(pos, x_r, u, tracking_bound_m: float = TRACKING_ERROR_BOUND_M) -> str | None:
    """Why this period shows a lost simulation, or None (per-axis floats; an open loop passes
    ``tracking_bound_m=inf``: its error is a displacement)."""
    for k, (p, r, f) in enumerate(zip(pos, x_r, u)):
        if not -DIVERGENCE_BOUND_M < p < DIVERGENCE_BOUND_M:
            return f"measured position of axis {k + 1} is {p:.6g} m (beyond +-{DIVERGENCE_BOUND_M:g} m or not a number)"
        if not -tracking_bound_m < r - p < tracking_bound_m:
            return (f"tracking error of axis {k + 1} is {(r - p) * 1e3:.4g} mm "
                    f"(beyond +-{TRACKING_ERROR_BOUND_M * 1e3:g} mm: the loop is lost)")
        if not -FORCE_BOUND_N < f < FORCE_BOUND_N:
            return f"force command of axis {k + 1} is {f:.6g} N (not a number or beyond {FORCE_BOUND_N:g} N)"
    return None


def bound_violations(pos, x_r, u) -> np.ndarray:
    """Per variant of a batch (per-axis arrays), whether :func:`divergence_reason` stops it."""
    bad = np.zeros(np.shape(pos[0]), dtype=bool)
    for p, r, f in zip(pos, x_r, u):
        bad |= ~(np.abs(p) < DIVERGENCE_BOUND_M) | ~(np.abs(r - p) < TRACKING_ERROR_BOUND_M)
        bad |= ~(np.abs(f) < FORCE_BOUND_N)
    return bad


def saturation_message(t_s: float, axis: int, current_limits_A: Sequence[float]) -> str:
    """Why a run stops whose current of ``axis`` (0-based) has stayed at the limit."""
    return (f"simulation diverged at t = {t_s:.4f} s: the current of axis {axis + 1} has been at the "
            f"drive's limit ({current_limits_A[axis]:g} A) for {SATURATION_LIMIT_S:g} s")


def step_and_record(plant: FeedDrive, nsub: int, period_s: float, t_s: float, x_r, v_r, a_r, pos, vel, u, current,
                    controller: Controller) -> list:
    """Advance the physics over one period (inputs held) and return the period's row (run_columns order)."""
    table_pos, table_vel = plant.table_positions(), plant.table_velocities()
    plant.step(nsub)
    table_acc = [(v1 - v0) / period_s for v1, v0 in zip(plant.table_velocities(), table_vel)]
    row = [t_s]
    for k in range(len(pos)):
        row += (x_r[k], v_r[k], a_r[k], pos[k], vel[k], table_pos[k], table_vel[k], table_acc[k],
                x_r[k] - pos[k], x_r[k] - table_pos[k], u[k], current[k])
    row += controller.signals()
    return row


def run_closed_loop(plant: FeedDrive, controller: Controller, drive: Drive, sensor: Sensor,
                    trajectory: Trajectory, duration_s: float, disturbance_N: Sequence[float],
                    sinks: Sequence[Sink], info: dict | None = None,
                    period_s: float = CONTROL_PERIOD_S, block_steps: int = 5000) -> RunResult:
    """Run the closed loop for ``duration_s`` from the plant's home state.

    Args:
        plant: the MuJoCo feed drive (reset here).
        controller: computes force commands [N] (reset here).
        drive: force command -> current.
        sensor: plant -> measurement.
        trajectory: the reference (held at its last point after its end).
        duration_s: simulated time [s]; round(duration_s/period_s) control periods are run.
        disturbance_N: constant external disturbance d per axis [N], eq. (3) sign.
        sinks: receive the recorded rows; always opened and closed.
        info: description of the run, passed to the sinks.
        period_s: control period T [s].
        block_steps: rows per block handed to the sinks.
    """
    nsub = physics_substeps(plant.timestep_s, period_s)
    n_steps = round(duration_s / period_s)
    columns = run_columns(AXES, controller.signal_names)

    plant.reset()
    controller.reset()
    drive.reset()
    sensor.reset()
    plant.set_disturbance(disturbance_N)
    for sink in sinks:
        sink.open(columns, dict(info or {}))

    block = np.empty((block_steps, len(columns)))
    snap_times: list[float] = []
    snap_qpos: list[np.ndarray] = []
    done = rows = 0
    status, message, signal_name = "ok", "", None

    def flush() -> None:
        nonlocal done, rows
        n, rows = rows, 0       # counted before writing: an interrupt inside a write never repeats it
        done += n
        if n:
            for sink in sinks:
                sink.write(block[:n])
        if snap_times:
            times, qpos = np.array(snap_times), np.array(snap_qpos)
            for sink in sinks:
                sink.write_snapshots(times, qpos)
            snap_times.clear()
            snap_qpos.clear()

    tracking_bound = TRACKING_ERROR_BOUND_M if controller.tracks_reference else math.inf
    limits = [lim * (1.0 - 1e-9) for lim in drive.current_limits_A]
    saturated = [0] * len(limits)
    saturation_steps = round(SATURATION_LIMIT_S / period_s)
    stop: list[str] = []
    with signals_stop_the_loop(stop):
        try:
            for start in range(0, n_steps, block_steps):
                nb = min(block_steps, n_steps - start)
                t = (start + np.arange(nb)) * period_s
                ref_pos, ref_vel, ref_acc = (r.T.tolist() for r in trajectory.sample(t))
                for j in range(nb):
                    if stop:
                        break
                    x_r, v_r, a_r = ref_pos[j], ref_vel[j], ref_acc[j]
                    if (start + j) % SNAPSHOT_EVERY_STEPS == 0:
                        snap_times.append(t[j])
                        snap_qpos.append(plant.data.qpos.copy())
                    pos, vel = sensor.measure(plant)
                    u = controller.update(x_r, v_r, a_r, pos, vel)
                    why = divergence_reason(pos, x_r, u, tracking_bound)
                    if why is not None:
                        status, message = "diverged", f"simulation diverged at t = {t[j]:.4f} s: {why}"
                        break
                    current = drive.apply(u, plant)
                    for k, (c, lim) in enumerate(zip(current, limits)):
                        saturated[k] = saturated[k] + 1 if not -lim < c < lim else 0
                    if max(saturated) >= saturation_steps:
                        status = "diverged"
                        message = saturation_message(t[j], saturated.index(max(saturated)), drive.current_limits_A)
                        break
                    block[j] = step_and_record(plant, nsub, period_s, t[j], x_r, v_r, a_r, pos, vel, u, current,
                                               controller)
                    rows += 1
                flush()
                warnings = plant.warnings()
                if status == "ok" and warnings:
                    status = "diverged"
                    message = (f"simulation unstable before t = {(done * period_s):.4f} s: "
                               f"MuJoCo warning {', '.join(warnings)}")
                if status != "ok" or stop:
                    break
            if status == "ok" and stop:
                status, signal_name = "interrupted", stop[0]
        except KeyboardInterrupt as exc:    # outside the main thread, signals arrive as exceptions
            flush()
            status, signal_name = "interrupted", getattr(exc, "signal_name", "SIGINT")
        except ArithmeticError as exc:      # e.g. an overflow inside a control law
            flush()
            status = "diverged"
            message = f"simulation diverged at t = {done * period_s:.4f} s: {type(exc).__name__} ({exc})"
        finally:
            if status == "interrupted":
                message = f"interrupted by {signal_name} at t = {done * period_s:.4f} s"
            for sink in sinks:
                sink.close(status)
    return RunResult(status, done, message, signal_name)


@contextlib.contextmanager
def signals_stop_the_loop(stop: list[str]):
    """While the loop runs, SIGINT and SIGTERM only ask it to stop at the next period, so that
    no block is cut in half and every sink is closed with what was simulated."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request_stop(signum, frame):
        stop.append(signal.Signals(signum).name)

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
