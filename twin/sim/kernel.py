"""The control period in machine code, for one run or a batch of variants (compiled with control.jit).

A block of control periods runs without returning to Python. Every period, for each variant
still running (twin.sim.loop owns the rest: time, sinks, signals, messages):

1. :func:`sense`: the encoder measures the plant at t_k (twin.plant.sensors.Encoder's model);
2. the law: each axis's compiled step (control.base.CompiledLaw) gives the force command;
3. :func:`actuate`: the bounds are checked (a variant that breaks one stops there, unrecorded),
   the drive turns the command into the current it holds (twin.plant.drive.Drive's model), the
   physics advances T/timestep MuJoCo steps (``mj_step`` called by its C address, so no Python
   runs in between), and the row of the period is completed (twin.sim.rows.AXIS_COLUMNS).

The row is also the period's scratch pad: sense writes the reference and the measurement into
it, the law reads them there and writes its command and signals, actuate reads those. Every
expression is the one the Python models were written with, in the same order, so the numbers
are the same to the last bit (tests/test_golden.py).

The records it works on are twin.plant.period's; the encoder and the drive are the plant's own
compiled models (twin.plant.sensors.measure, twin.plant.drive.drive_currents). Each variant has
its own MjModel and MjData (pointers in ``ptrs``); variants are stepped one
after the other, and a batch runs groups of them on threads (the compiled code holds no GIL).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic, overload
from numba.np import numpy_support

from control.base import CompiledLaw
from control.cascade import CASCADE
from control.jit import jit
from control.open_loop import OPEN_LOOP_LAW
from control.smc import SLIDING_MODE
from twin.plant.drive import drive_currents
from twin.plant.period import CTRL, DATA, MODEL, QPOS, QVEL
from twin.plant.sensors import measure
from twin.sim.rows import AXIS_COLUMNS

(REF_POS, REF_VEL, REF_ACC, MEAS_POS, MEAS_VEL, TABLE_POS, TABLE_VEL, TABLE_ACC, ERROR, TABLE_ERROR, FORCE,
 CURRENT) = (AXIS_COLUMNS.index(c) for c in (
    "ref/pos_m", "ref/vel_m_s", "ref/acc_m_s2", "meas/pos_m", "meas/vel_m_s", "table/pos_m", "table/vel_m_s",
    "table/acc_m_s2", "error_m", "table_error_m", "force_cmd_N", "current_A"))
WIDTH = len(AXIS_COLUMNS)
"""Columns per axis; axis k's start at 1 + k*WIDTH (column 0 is the time)."""
RUNNING, POSITION, TRACKING, FORCE_BOUND, SATURATION, WARNING = range(6)
"""Why a variant stopped (its ``reason``): still running, the bound it broke, or a MuJoCo warning."""

DIVERGENCE_BOUND_M = 1.0
"""A measured position beyond +-1 m (several times any travel) means the simulation blew up."""
FORCE_BOUND_N = 1e9
"""A force command beyond 1 GN, or not a number, means the controller blew up."""


@intrinsic
def _call_mj_step(typingctx, function, model, data):
    """Call ``void function(void*, void*)`` at address ``function`` (an integer), as C does."""
    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        prototype = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        callee = builder.inttoptr(args[0], prototype.as_pointer())
        builder.call(callee, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()
    return types.void(types.intp, types.intp, types.intp), codegen


@intrinsic
def _doubles(typingctx, address):
    """The address (an integer) as a pointer to float64, for numba.carray."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())
    return types.CPointer(types.float64)(types.intp), codegen


@jit
def _end(v, period, reason, axis, value):
    v.ended, v.reason, v.reason_axis, v.reason_value = period, reason, axis, value


@jit
def sense(cfg, ptr, v, j, t_s, ref, noise, row, snapshots, first_period):
    """Period j's time, reference and measurement into ``row`` (and a snapshot of qpos when due)."""
    qpos = carray(_doubles(ptr[QPOS]), cfg.nq)
    if cfg.snapshot_every > 0 and (first_period + j) % cfg.snapshot_every == 0:
        snapshots[v.snapshots, :] = qpos
        v.snapshots += 1
    measure(cfg, qpos, carray(_doubles(ptr[QVEL]), cfg.nv), v, noise[j])
    row[0] = t_s
    for k in range(cfg.rotor_qpos.shape[0]):
        b = 1 + k * WIDTH
        row[b + REF_POS], row[b + REF_VEL], row[b + REF_ACC] = ref[j, 0, k], ref[j, 1, k], ref[j, 2, k]
        row[b + MEAS_POS], row[b + MEAS_VEL] = v.previous_m[k], v.velocity_m_s[k]


@jit
def actuate(cfg, ptr, v, j, first_period, noise, row, warned):
    """Check period j's command, drive it, step the physics and complete the row; False if the
    variant stopped here (``v`` says why; its row is not part of the record). ``warned[0]`` counts
    the MuJoCo warnings of this thread (twin.plant.feed_drive.flag_warnings_here): one raised by
    this period's physics stops the variant (MuJoCo has reset its state)."""
    axes = cfg.rotor_qpos.shape[0]
    period = first_period + j
    for k in range(axes):
        b = 1 + k * WIDTH
        p, r, f = row[b + MEAS_POS], row[b + REF_POS], row[b + FORCE]
        if not -DIVERGENCE_BOUND_M < p < DIVERGENCE_BOUND_M:
            _end(v, period, POSITION, k, p)
            return False
        if not -cfg.tracking_bound_m < r - p < cfg.tracking_bound_m:
            _end(v, period, TRACKING, k, r - p)
            return False
        if not -FORCE_BOUND_N < f < FORCE_BOUND_N:
            _end(v, period, FORCE_BOUND, k, f)
            return False
        v.force_N[k] = f

    qpos = carray(_doubles(ptr[QPOS]), cfg.nq)
    qvel = carray(_doubles(ptr[QVEL]), cfg.nv)
    drive_currents(cfg, qpos, carray(_doubles(ptr[CTRL]), cfg.nu), v, noise[j])
    worst = 0
    for k in range(axes):
        current = v.applied_A[k]
        row[1 + k * WIDTH + CURRENT] = current
        held = cfg.saturation_limit_A[k]
        v.saturated[k] = v.saturated[k] + 1 if not -held < current < held else 0
        if v.saturated[k] > v.saturated[worst]:
            worst = k
    if v.saturated[worst] >= cfg.saturation_steps:
        _end(v, period, SATURATION, worst, v.applied_A[worst])
        return False

    for k in range(axes):
        b = 1 + k * WIDTH
        row[b + TABLE_POS], row[b + TABLE_VEL] = qpos[cfg.slide_qpos[k]], qvel[cfg.slide_dof[k]]
    for _ in range(cfg.nsub):
        _call_mj_step(cfg.mj_step, ptr[MODEL], ptr[DATA])
    if warned[0]:
        warned[0] = 0
        _end(v, period, WARNING, 0, 0.0)
        return False
    for k in range(axes):
        b = 1 + k * WIDTH
        row[b + TABLE_ACC] = (qvel[cfg.slide_dof[k]] - row[b + TABLE_VEL]) / cfg.period_s
        row[b + ERROR] = row[b + REF_POS] - row[b + MEAS_POS]
        row[b + TABLE_ERROR] = row[b + REF_POS] - row[b + TABLE_POS]
    return True


STEPS: dict[np.dtype, object] = {}
"""A compiled law's gains dtype -> its step (control.base.CompiledLaw); see :func:`law_step`."""


def law_step(g, st, data, x_r, v_r, a_r, x, v, out):
    """One axis's law for one period: in compiled code, the step of the CompiledLaw whose gains
    record ``g`` is (chosen when the block is compiled); run by Python, ``g`` is the axis's
    AxisController (a law written in Python) and ``st``, ``data`` are unused."""
    u = g.update(x_r, v_r, a_r, x, v)
    out[:] = g.signals()
    return u


@overload(law_step, jit_options={"nogil": True, "error_model": "numpy"})
def _law_step_compiled(g, st, data, x_r, v_r, a_r, x, v, out):
    step = STEPS[numpy_support.as_dtype(g)]

    def call(g, st, data, x_r, v_r, a_r, x, v, out):
        return step(g, st, data, x_r, v_r, a_r, x, v, out)
    return call


def run_block(gains, state, data, loop):
    """Run periods ``first_period ...`` of every running variant; return how many periods were run.

    The law of every axis is :func:`law_step`, with ``gains`` and ``state`` of shape
    (variants, axes). Compiled, this is the whole period in machine code; run by Python, the
    gains are the axes' AxisControllers (a law written in Python, called every period).
    The block ends early when ``stop[0]`` is set (by a signal) or no variant runs any more;
    ``warned`` is the thread's count of MuJoCo warnings (see :func:`actuate`).
    """
    cfg, ptrs, variants, times_s, ref, sensor_noise, drive_noise, rows, snapshots, first_period, stop, warned = loop
    c = cfg[0]
    axes = c.rotor_qpos.shape[0]
    signals = (rows.shape[2] - 1 - axes * WIDTH) // axes
    for j in range(times_s.shape[0]):
        if stop[0]:
            return j
        running = False
        for i in range(ptrs.shape[0]):
            v = variants[i]
            if v.ended >= 0:
                continue
            running = True
            row = rows[i, j]
            sense(c, ptrs[i], v, j, times_s[j], ref, sensor_noise, row, snapshots[i], first_period)
            for k in range(axes):
                b, s = 1 + k * WIDTH, 1 + axes * WIDTH + k * signals
                row[b + FORCE] = law_step(gains[i, k], state[i, k], data, row[b + REF_POS], row[b + REF_VEL],
                                          row[b + REF_ACC], row[b + MEAS_POS], row[b + MEAS_VEL],
                                          row[s:s + signals])
            actuate(c, ptrs[i], v, j, first_period, drive_noise, row, warned)
        if not running:
            return j
    return times_s.shape[0]


_cached_block = jit(run_block)
"""The compiled block of the built-in laws, cached (the project's sources are its stamp)."""
_uncached_block = njit(nogil=True, error_model="numpy")(run_block)
"""The same for a user's compiled law: compiled in each process (its source is not in the stamp)."""
BUILT_IN = (SLIDING_MODE, CASCADE, OPEN_LOOP_LAW)


def register(law: CompiledLaw) -> None:
    """Let the compiled block run ``law`` (its gains dtype names it: one law per dtype)."""
    known = STEPS.get(law.gains)
    if known is not None and known is not law.step:
        raise ValueError(f"the compiled law {law.name!r} has the gains dtype of another law; give it its own")
    STEPS[law.gains] = law.step


for _law in BUILT_IN:
    register(_law)


def compiled_block(law: CompiledLaw):
    """The compiled block that runs ``law``: cached for the built-in laws; a user's compiled law is
    registered and compiled in each process (a few seconds on its first call)."""
    if law in BUILT_IN:
        return _cached_block
    register(law)
    return _uncached_block
