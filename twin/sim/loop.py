"""The closed loop: sense, control, drive, step the physics; owns time. One loop for a single run
and for a batch of variants.

Every control period T (0.2 ms, the paper's sampling time), for each variant:

1. the sensor measures the plant at t_k = k*T;
2. the controller computes the force commands u_k from the reference at t_k and the measurement;
3. the drive turns u_k (or, with a computation delay, an earlier command) into currents, which
   are held (zero-order hold) while MuJoCo advances T/timestep physics steps;
4. the row of period k is recorded: reference, measurement and truth at t_k, the table's mean
   acceleration over the period, error, command, current, controller internals.

The periods run in blocks of ``block_steps`` in compiled code (twin.sim.kernel: for the compiled laws
the whole block is machine code; a law written in Python runs the same block, interpreted, and
is called every period). Python keeps what belongs there, between blocks: the reference and the
noise of the next block, the sinks, MuJoCo's warnings, the messages. A batch runs its variants'
blocks on threads, a group of variants each. SIGINT and SIGTERM stop the run at the next period.
A run is a :class:`ClosedLoop`, advanced by the whole run at once (:func:`run_variants`) or a few
periods at a time by a caller that acts in between (twin.gym), the same blocks either way.
The sinks are closed whatever happens, with the status of the run, so a failed or interrupted
run still leaves complete recordings.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import signal
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from control.base import CompiledController, Controller
from control.jit import announce_compiling
from twin.plant import period
from twin.plant.drive import Drive
from twin.plant.feed_drive import (
    AXES,
    CONTROL_PERIOD_S,
    FeedDrive,
    flag_warnings_here,
    mujoco_warnings_captured,
    physics_substeps,
)
from twin.plant.sensors import Encoder
from twin.reference.trajectory import Trajectory
from twin.sim import kernel
from twin.sim.kernel import DIVERGENCE_BOUND_M, FORCE_BOUND_N
from twin.sim.rows import Sink, run_columns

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
        signal: the signal that interrupted the run (``"SIGINT"``, ``"SIGTERM"``), if any; with a status
            other than ``"interrupted"``, one that came after the last period, while the sinks closed.
    """

    status: str
    steps: int
    message: str = ""
    signal: str | None = None


def stop_message(variant: np.void, period_s: float, current_limits_A: Sequence[float],
                 warnings: Sequence[str] = (), warning_texts: Sequence[str] = ()) -> str:
    """Why a variant stopped, from the bound it broke (twin.sim.kernel's ``reason`` of ``variant``), or
    the MuJoCo warnings its simulation raised (names, and the texts MuJoCo gave, if known)."""
    t_s, axis, value = variant["ended"] * period_s, int(variant["reason_axis"]), float(variant["reason_value"])
    if variant["reason"] == kernel.WARNING:
        text = f" ({warning_texts[-1]})" if warning_texts else ""
        return (f"simulation unstable at t = {t_s:.4f} s: MuJoCo warning "
                f"{', '.join(warnings) or 'raised'}{text}")
    why = {
        kernel.POSITION: f"measured position of axis {axis + 1} is {value:.6g} m "
                         f"(beyond +-{DIVERGENCE_BOUND_M:g} m or not a number)",
        kernel.TRACKING: f"tracking error of axis {axis + 1} is {value * 1e3:.4g} mm "
                         f"(beyond +-{TRACKING_ERROR_BOUND_M * 1e3:g} mm: the loop is lost)",
        kernel.FORCE_BOUND: f"force command of axis {axis + 1} is {value:.6g} N (not a number or beyond "
                            f"{FORCE_BOUND_N:g} N)",
        kernel.SATURATION: f"the current of axis {axis + 1} has been at the drive's limit "
                           f"({current_limits_A[axis]:g} A) for {SATURATION_LIMIT_S:g} s",
    }[int(variant["reason"])]
    return f"simulation diverged at t = {t_s:.4f} s: {why}"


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
    loop = ClosedLoop(plants, controllers, drive, sensor, trajectory, disturbances_N, sinks, infos, period_s,
                      block_steps, threads, snapshots)
    with loop.deferring_signals():      # also between the last period and the closing of the sinks
        try:
            loop.advance(round(duration_s / period_s))
        finally:
            loop.close()
    return loop.close()                 # again, out of the context: with a signal that came until its end


class ClosedLoop:
    """A run of the loop that is advanced some periods at a time, then closed: :func:`run_variants`
    advances it once by the whole run; a caller that acts between periods (twin.gym: an agent's
    action every few periods) advances it step by step. Either way the periods are the same
    blocks (a block never spans two calls), so the rows are the same to the last bit.

    Built, it has reset the plants, controllers, drive and sensor and opened every sink; the
    arguments are :func:`run_variants`'s (no duration: the caller says how far to go).
    """

    def __init__(self, plants: Sequence[FeedDrive], controllers: Sequence[Controller], drive: Drive,
                 sensor: Encoder, trajectory: Trajectory, disturbances_N: Sequence[Sequence[float]],
                 sinks: Sequence[Sequence[Sink]], infos: Sequence[dict], period_s: float = CONTROL_PERIOD_S,
                 block_steps: int = 5000, threads: int = 1, snapshots: bool = False):
        nsub = physics_substeps(plants[0].timestep_s, period_s)
        for plant, controller, disturbance in zip(plants, controllers, disturbances_N):
            plant.reset()
            controller.reset()
            plant.set_disturbance(disturbance)
        drive.reset()
        sensor.reset()
        self._run = _Variants(plants, controllers, drive, sensor, nsub, period_s, block_steps, threads, snapshots)
        self.trajectory, self.sinks, self.block_steps = trajectory, sinks, block_steps
        self.period = 0
        """The next period to run (their count so far, while running)."""
        self._stop: list[str] = []      # the signal that stopped the run, if any
        self._failure = ""              # a control law's arithmetic failure, if any
        self._results: list[RunResult] | None = None
        with self.deferring_signals():  # a signal while the sinks open (a writer starts): a run of 0 periods
            for variant_sinks, info in zip(sinks, infos):
                for sink in variant_sinks:
                    sink.open(self._run.columns, dict(info))

    def deferring_signals(self):
        """A context in which SIGINT and SIGTERM only stop the run at its next period (noted, not raised)."""
        return signals_stop_the_loop(self._stop, self._run.stop_flag)

    @property
    def running(self) -> bool:
        """Whether a further period may run: not closed, no signal, no failure, some variant still running."""
        return (self._results is None and not (self._stop or self._failure or self._run.stop_flag[0])
                and bool(self._run.running().any()))

    @property
    def variants(self) -> np.ndarray:
        """Each variant's record (twin.plant.period.variant_dtype): ``ended`` >= 0 once it has stopped."""
        return self._run.variants

    def advance(self, n_periods: int) -> bool:
        """Run the next ``n_periods`` periods (fewer if the run stops), in blocks of at most
        ``block_steps``, the rows to the sinks; return :attr:`running`. SIGINT and SIGTERM stop
        the run at the next period while this runs."""
        run = self._run
        with self.deferring_signals(), run.threads(), mujoco_warnings_captured():
            try:
                end = self.period + n_periods
                while self.running and self.period < end:
                    nb = min(self.block_steps, end - self.period)
                    run.block(self.period, nb, self.trajectory, self.sinks)
                    self.period += nb
            except KeyboardInterrupt as exc:    # a signal the handlers did not see: stop the threads' periods
                run.stop_flag[0] = 1
                self._stop.append(getattr(exc, "signal_name", "SIGINT"))
            except ArithmeticError as exc:      # e.g. an overflow inside a control law written in Python
                self._failure = f"{type(exc).__name__} ({exc})"
        return self.running

    def close(self) -> list[RunResult]:
        """End the run (once; later calls return the same results, with a signal noted since): each
        variant's result, in order, and every sink closed with its status, a signal meanwhile only noted."""
        if self._results is None:
            with self.deferring_signals():
                results = self._run.results(self._stop[0] if self._stop else None, self._failure)
                self._results = results
                for result, variant_sinks in zip(results, self.sinks):
                    for sink in variant_sinks:
                        sink.close(result.status)
        if self._stop and not any(r.signal for r in self._results):
            # The signal came after the last period, while the sinks closed: the run is whole, but the
            # caller must still learn of the signal (a command then ends with 130/143, never 0).
            self._results = [dataclasses.replace(r, signal=self._stop[0]) for r in self._results]
        return self._results


class _Variants:
    """The arrays twin.sim.kernel runs a block of periods on, for every variant, and what Python does
    with them between blocks (the reference and noise in, the rows and snapshots out, the warnings)."""

    def __init__(self, plants: Sequence[FeedDrive], controllers: Sequence[Controller], drive: Drive, sensor: Encoder,
                 nsub: int, period_s: float, block_steps: int, threads: int, snapshots: bool):
        n = len(plants)
        self.compiled = all(isinstance(c, CompiledController) for c in controllers)
        if not self.compiled and n != 1:
            raise ValueError("a batch runs compiled controllers; a controller in Python runs alone")
        if self.compiled and len({(c.law, c.signal_names) for c in controllers}) != 1:
            raise ValueError("the variants of a batch run one compiled law, with the same signals")
        self.plants, self.controllers, self.drive, self.sensor = plants, controllers, drive, sensor
        self.period_s, self.snapshots = period_s, snapshots
        self.columns = run_columns(AXES, controllers[0].signal_names)
        tracking = TRACKING_ERROR_BOUND_M if controllers[0].tracks_reference else math.inf
        self.cfg = _configuration(plants[0], nsub, period_s, drive, sensor, tracking,
                                  SNAPSHOT_EVERY_STEPS if snapshots else 0)
        self.variants = np.zeros(n, period.variant_dtype(len(AXES), drive.profile.delay_steps)).view(np.recarray)
        self.variants["ended"] = -1
        self.ptrs = period.pointers([(p.model, p.data) for p in plants])
        self.rows = np.zeros((n, block_steps, len(self.columns)))
        self.snaps = np.zeros((n, block_steps // SNAPSHOT_EVERY_STEPS + 1 if snapshots else 0, plants[0].model.nq))
        self.stop_flag = np.zeros(1, dtype=np.int64)
        """Set (by a signal handler) to stop every thread's block at its next period."""
        self.groups = np.array_split(np.arange(n), max(1, min(threads, n)))
        self.recorded = np.zeros(n, dtype=np.int64)     # periods recorded per variant
        self.messages = [""] * n
        self.warning_texts: list[str] = []
        """MuJoCo's warning texts, as they came (list.append is atomic: the threads share it)."""
        self._pool: ThreadPoolExecutor | None = None
        if self.compiled:
            law = controllers[0].law
            self._block = kernel.compiled_block(law)
            self._gains = np.stack([c.gains() for c in controllers])
            self._states = np.stack([c.initial_state() for c in controllers])
            announce_compiling(self._block, f"the {law.name} control period")
        else:
            self._axes = np.empty((1, len(controllers[0].axes)), dtype=object)
            self._axes[0, :] = list(controllers[0].axes.values())

    def running(self) -> np.ndarray:
        return self.variants["ended"] < 0

    @contextlib.contextmanager
    def threads(self):
        """The thread pool of the compiled blocks (none for a law in Python: it runs in this thread)."""
        if self.compiled:
            self._pool = ThreadPoolExecutor(len(self.groups))
        try:
            yield
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)

    def block(self, start: int, nb: int, trajectory: Trajectory, sinks: Sequence[Sequence[Sink]]) -> None:
        """Run periods ``start`` to ``start + nb - 1`` and hand each variant's rows to its sinks."""
        t = (start + np.arange(nb)) * self.period_s
        ref = np.ascontiguousarray(np.stack([r.T for r in trajectory.sample(t)], axis=1))
        tail = (t, ref, self.sensor.noise.rows(nb), self.drive.noise.rows(nb))
        running = self.running()
        self.variants["snapshots"] = 0
        if self._pool is not None:
            futures = [self._pool.submit(self._run_group, group, start, tail) for group in self.groups]
            try:
                counts = [f.result() for f in futures]
            except KeyboardInterrupt:       # let the threads stop at their next period, keep what they ran
                self.stop_flag[0] = 1
                counts = [f.result() for f in futures]
                self._record(start, t, running, counts, sinks)
                raise
        else:
            counts = [self._run_group(self.groups[0], start, tail)]
        self._record(start, t, running, counts, sinks)

    def _run_group(self, group: np.ndarray, start: int, tail: tuple) -> int:
        lo, hi = group[0], group[-1] + 1
        warned = np.zeros(1, dtype=np.int64)
        loop = (self.cfg, self.ptrs[lo:hi], self.variants[lo:hi], *tail, self.rows[lo:hi], self.snaps[lo:hi], start,
                self.stop_flag, warned)
        flag_warnings_here(warned, self.warning_texts)    # this thread runs this group's physics
        try:
            if self.compiled:
                return self._block(self._gains[lo:hi], self._states[lo:hi], self.controllers[0].data, loop)
            return kernel.run_block(self._axes, self._axes, None, loop)
        finally:
            flag_warnings_here(None)

    def _record(self, start: int, t: np.ndarray, running: np.ndarray, counts: Sequence[int],
                sinks: Sequence[Sequence[Sink]]) -> None:
        """Each running variant's rows (up to where it stopped) and snapshots to its sinks; its warnings."""
        for group, count in zip(self.groups, counts):
            for i in group[running[group]]:
                ended = self.variants["ended"][i]
                mine = count if ended < 0 else ended - start
                self.recorded[i] += mine
                for sink in sinks[i] if mine > 0 else ():
                    sink.write(self.rows[i, :mine])
                taken = self.variants["snapshots"][i]
                if taken:
                    times = t[(-start) % SNAPSHOT_EVERY_STEPS::SNAPSHOT_EVERY_STEPS][:taken]
                    for sink in sinks[i]:
                        sink.write_snapshots(times, self.snaps[i, :taken].copy())
                if ended >= 0:
                    texts = self.warning_texts if len(self.plants) == 1 else ()   # a batch's: whose is which?
                    self.messages[i] = stop_message(self.variants[i], self.period_s, self.drive.current_limits_A,
                                                    self.plants[i].warnings(), texts)
                elif self.plants[i].data.warning.number.any():   # raised outside a period's physics: seen
                    # at the block's end (counted first: naming them takes 0.1 ms, a short block's time)
                    self.variants["ended"][i] = start + mine
                    self.messages[i] = (f"simulation unstable before t = {(self.recorded[i] * self.period_s):.4f} s: "
                                        f"MuJoCo warning {', '.join(self.plants[i].warnings())}")

    def results(self, signal_name: str | None, failure: str) -> list[RunResult]:
        """How each variant ended: stopped by a bound or a warning, by a failure of the law, by a signal, or ok."""
        out = []
        for i, periods in enumerate(self.recorded.tolist()):
            t_s = periods * self.period_s
            if self.variants["ended"][i] >= 0:
                out.append(RunResult("diverged", periods, self.messages[i]))
            elif failure:
                out.append(RunResult("diverged", periods, f"simulation diverged at t = {t_s:.4f} s: {failure}"))
            elif signal_name:
                out.append(RunResult("interrupted", periods, f"interrupted by {signal_name} at t = {t_s:.4f} s",
                                     signal_name))
            else:
                out.append(RunResult("ok", periods))
        return out


def _configuration(plant: FeedDrive, nsub: int, period_s: float, drive: Drive, sensor: Encoder,
                   tracking_bound_m: float, snapshot_every: int) -> np.ndarray:
    """The period's constants (twin.plant.period.config_dtype) for variants of ``plant``'s model."""
    cfg = period.new_config(plant, nsub, period_s)
    cfg["tracking_bound_m"], cfg["saturation_steps"] = tracking_bound_m, round(SATURATION_LIMIT_S / period_s)
    cfg["snapshot_every"] = snapshot_every
    sensor.configure(cfg)
    drive.configure(cfg)
    return cfg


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
