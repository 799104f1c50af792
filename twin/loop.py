"""The closed loop: sense, control, drive, step the physics; owns time. One loop for a single run
and for a batch of variants.

Every control period T (0.2 ms, the paper's sampling time), for each variant:

1. the sensor measures the plant at t_k = k*T;
2. the controller computes the force commands u_k from the reference at t_k and the measurement;
3. the drive turns u_k (or, with a computation delay, an earlier command) into currents, which
   are held (zero-order hold) while MuJoCo advances T/timestep physics steps;
4. the row of period k is recorded: reference, measurement and truth at t_k, the table's mean
   acceleration over the period, error, command, current, controller internals.

The periods run in blocks of ``block_steps`` in compiled code (twin.kernel: for the compiled laws
the whole block is machine code; a law written in Python runs the same block, interpreted, and
is called every period). Python keeps what belongs there, between blocks: the reference and the
noise of the next block, the sinks, MuJoCo's warnings, the messages. A batch runs its variants'
blocks on threads, a group of variants each. SIGINT and SIGTERM stop the run at the next period.
The sinks are closed whatever happens, with the status of the run, so a failed or interrupted
run still leaves complete recordings.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from control.base import CompiledController, Controller
from control.jit import announce_compiling
from twin import kernel
from twin.drive import Drive
from twin.kernel import DIVERGENCE_BOUND_M, FORCE_BOUND_N
from twin.plant import AXES, CONTROL_PERIOD_S, FeedDrive, physics_substeps
from twin.recorder import Sink, run_columns
from twin.sensors import Encoder
from twin.trajectory import Trajectory

SNAPSHOT_EVERY_STEPS = 40
"""Joint positions go to the sinks every 40 control periods (8 ms, 125 Hz) for 3D views and renders."""

TRACKING_ERROR_BOUND_M = 0.01
"""A tracking error beyond 10 mm (thousands of times what any controller here achieves) means the
loop is lost: the run stops instead of reporting numbers of a machine crashing into its stops."""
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


def stop_message(variant: np.void, period_s: float, current_limits_A: Sequence[float]) -> str:
    """Why a variant stopped, from the bound it broke (twin.kernel's ``reason`` of ``variant``)."""
    t_s, axis, value = variant["ended"] * period_s, int(variant["reason_axis"]), float(variant["reason_value"])
    if variant["reason"] == kernel.SATURATION:
        return saturation_message(t_s, axis, current_limits_A)
    why = {
        kernel.POSITION: f"measured position of axis {axis + 1} is {value:.6g} m "
                         f"(beyond +-{DIVERGENCE_BOUND_M:g} m or not a number)",
        kernel.TRACKING: f"tracking error of axis {axis + 1} is {value * 1e3:.4g} mm "
                         f"(beyond +-{TRACKING_ERROR_BOUND_M * 1e3:g} mm: the loop is lost)",
        kernel.FORCE_BOUND: f"force command of axis {axis + 1} is {value:.6g} N (not a number or beyond "
                            f"{FORCE_BOUND_N:g} N)",
    }[int(variant["reason"])]
    return f"simulation diverged at t = {t_s:.4f} s: {why}"


def saturation_message(t_s: float, axis: int, current_limits_A: Sequence[float]) -> str:
    """Why a run stops whose current of ``axis`` (0-based) has stayed at the limit."""
    return (f"simulation diverged at t = {t_s:.4f} s: the current of axis {axis + 1} has been at the "
            f"drive's limit ({current_limits_A[axis]:g} A) for {SATURATION_LIMIT_S:g} s")


def run_closed_loop(plant: FeedDrive, controller: Controller, drive: Drive, sensor: Encoder,
                    trajectory: Trajectory, duration_s: float, disturbance_N: Sequence[float],
                    sinks: Sequence[Sink], info: dict | None = None,
                    period_s: float = CONTROL_PERIOD_S, block_steps: int = 5000) -> RunResult:
    """Run the closed loop for ``duration_s`` from the plant's home state.

    Args:
        plant: the MuJoCo feed drive (reset here).
        controller: computes force commands [N] (reset here): compiled, or any Controller of
            Python AxisControllers (slower).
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
    return run_variants([plant], [controller], drive, sensor, trajectory, duration_s, [disturbance_N], [sinks],
                        [info or {}], period_s, block_steps, snapshots=True)[0]


def run_variants(plants: Sequence[FeedDrive], controllers: Sequence[Controller], drive: Drive, sensor: Encoder,
                 trajectory: Trajectory, duration_s: float, disturbances_N: Sequence[Sequence[float]],
                 sinks: Sequence[Sequence[Sink]], infos: Sequence[dict], period_s: float = CONTROL_PERIOD_S,
                 block_steps: int = 5000, threads: int = 1, snapshots: bool = False) -> list[RunResult]:
    """Run variants of one run together: each its own plant (own MjModel and MjData), controller
    (the same compiled law, its own gains), disturbance and sinks; the drive, the sensor and their
    noise, the trajectory and the duration shared. A variant gives bit for bit the rows it gives
    alone. Returns each variant's result, in order.

    Args:
        threads: threads stepping the variants (each a group of them).
        snapshots: send joint positions to the sinks every SNAPSHOT_EVERY_STEPS periods.
        The others as :func:`run_closed_loop`, one per variant where a sequence.
    """
    n = len(plants)
    compiled = all(isinstance(c, CompiledController) for c in controllers)
    if not compiled and n != 1:
        raise ValueError("a batch runs compiled controllers; a controller in Python runs alone")
    if compiled and len({(c.law, c.signal_names) for c in controllers}) != 1:
        raise ValueError("the variants of a batch run one compiled law, with the same signals")
    nsub = physics_substeps(plants[0].timestep_s, period_s)
    n_steps = round(duration_s / period_s)
    columns = run_columns(AXES, controllers[0].signal_names)

    for plant, controller, disturbance in zip(plants, controllers, disturbances_N):
        plant.reset()
        controller.reset()
        plant.set_disturbance(disturbance)
    drive.reset()
    sensor.reset()
    for variant_sinks, info in zip(sinks, infos):
        for sink in variant_sinks:
            sink.open(columns, dict(info))

    tracking = TRACKING_ERROR_BOUND_M if controllers[0].tracks_reference else math.inf
    cfg = _configuration(plants[0], nsub, period_s, drive, sensor, tracking, SNAPSHOT_EVERY_STEPS if snapshots else 0)
    variants = np.zeros(n, kernel.variant_dtype(len(AXES), drive.profile.delay_steps)).view(np.recarray)
    variants["ended"] = -1
    ptrs = kernel.pointers([(p.model, p.data) for p in plants])
    rows = np.zeros((n, block_steps, len(columns)))
    nq = plants[0].model.nq
    snaps = np.zeros((n, block_steps // SNAPSHOT_EVERY_STEPS + 1 if snapshots else 0, nq))
    stop_flag = np.zeros(1, dtype=np.int64)
    groups = np.array_split(np.arange(n), max(1, min(threads, n)))
    if compiled:
        law = controllers[0].law
        block = kernel.compiled_block(law)
        gains = np.stack([c.gains() for c in controllers])
        states = np.stack([c.initial_state() for c in controllers])
        data = controllers[0].data
        announce_compiling(block, f"the {law.name} control period")
    recorded = np.zeros(n, dtype=np.int64)     # periods recorded per variant
    messages = [""] * n
    stop: list[str] = []
    status_of_stop: dict[str, str] = {}
    pool = ThreadPoolExecutor(len(groups)) if compiled else None

    def run_group(group: np.ndarray, loop_tail: tuple) -> int:
        lo, hi = group[0], group[-1] + 1
        loop = (cfg, ptrs[lo:hi], variants[lo:hi], *loop_tail[:4], rows[lo:hi], snaps[lo:hi], *loop_tail[4:])
        if compiled:
            return block(gains[lo:hi], states[lo:hi], data, loop)
        axes = _axes_of(controllers[0])
        return kernel.run_block(axes, axes, None, loop)

    with signals_stop_the_loop(stop, stop_flag):
        try:
            for start in range(0, n_steps, block_steps):
                nb = min(block_steps, n_steps - start)
                t = (start + np.arange(nb)) * period_s
                ref = np.ascontiguousarray(np.stack([r.T for r in trajectory.sample(t)], axis=1))
                tail = (t, ref, sensor.noise.rows(nb), drive.noise.rows(nb), start, stop_flag)
                running = variants["ended"] < 0
                variants["snapshots"] = 0
                if pool is not None:
                    counts = [f.result() for f in [pool.submit(run_group, g, tail) for g in groups]]
                else:
                    counts = [run_group(groups[0], tail)]
                for group, count in zip(groups, counts):
                    for i in group[running[group]]:
                        ended = variants["ended"][i]
                        mine = count if ended < 0 else ended - start
                        recorded[i] += mine
                        for sink in sinks[i] if mine > 0 else ():
                            sink.write(rows[i, :mine])
                        if snapshots and variants["snapshots"][i]:
                            first = (-start) % SNAPSHOT_EVERY_STEPS
                            times = t[first::SNAPSHOT_EVERY_STEPS][:variants["snapshots"][i]]
                            for sink in sinks[i]:
                                sink.write_snapshots(times, snaps[i, :len(times)].copy())
                        if ended >= 0:
                            messages[i] = stop_message(variants[i], period_s, drive.current_limits_A)
                        elif plants[i].warnings():
                            variants["ended"][i] = start + mine
                            messages[i] = (f"simulation unstable before t = {(recorded[i] * period_s):.4f} s: "
                                           f"MuJoCo warning {', '.join(plants[i].warnings())}")
                if stop or stop_flag[0] or (variants["ended"] >= 0).all():
                    break
        except KeyboardInterrupt as exc:    # outside the main thread, signals arrive as exceptions
            stop_flag[0] = 1
            stop.append(getattr(exc, "signal_name", "SIGINT"))
        except ArithmeticError as exc:      # e.g. an overflow inside a control law written in Python
            status_of_stop["diverged"] = f"{type(exc).__name__} ({exc})"
        finally:
            if pool is not None:
                pool.shutdown(wait=True)
            results = []
            for i in range(n):
                if variants["ended"][i] >= 0:
                    result = RunResult("diverged", int(recorded[i]), messages[i])
                elif status_of_stop:
                    result = RunResult("diverged", int(recorded[i]), f"simulation diverged at t = "
                                       f"{recorded[i] * period_s:.4f} s: {status_of_stop['diverged']}")
                elif stop:
                    result = RunResult("interrupted", int(recorded[i]),
                                       f"interrupted by {stop[0]} at t = {recorded[i] * period_s:.4f} s", stop[0])
                else:
                    result = RunResult("ok", int(recorded[i]))
                for sink in sinks[i]:
                    sink.close(result.status)
                results.append(result)
    return results


def _configuration(plant: FeedDrive, nsub: int, period_s: float, drive: Drive, sensor: Encoder,
                   tracking_bound_m: float, snapshot_every: int) -> np.ndarray:
    """The period's constants (twin.kernel.config_dtype) for variants of ``plant``'s model."""
    cfg = kernel.new_config(plant, nsub, period_s)
    cfg["tracking_bound_m"], cfg["saturation_steps"] = tracking_bound_m, round(SATURATION_LIMIT_S / period_s)
    cfg["snapshot_every"] = snapshot_every
    sensor.configure(cfg)
    drive.configure(cfg)
    return cfg


def _axes_of(controller: Controller) -> np.ndarray:
    """The controller's axis laws as a (1, axes) object array: the ``gains`` of the interpreted block."""
    axes = np.empty((1, len(controller.axes)), dtype=object)
    axes[0, :] = list(controller.axes.values())
    return axes


@contextlib.contextmanager
def signals_stop_the_loop(stop: list[str], flag: np.ndarray):
    """While the loop runs, SIGINT and SIGTERM only ask it to stop at the next period (``flag``,
    which the compiled periods read), so that every sink is closed with what was simulated."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request_stop(signum, frame):
        stop.append(signal.Signals(signum).name)
        flag[0] = 1

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
