"""The control period in machine code, for one run or a batch of variants (compiled with control.jit).

A block of control periods runs without returning to Python. Every period, for each variant
still running (twin.loop owns the rest: time, sinks, signals, messages):

1. :func:`sense`: the encoder measures the plant at t_k (twin.sensors.Encoder's model);
2. the law: each axis's compiled step (control.base.CompiledLaw) gives the force command;
3. :func:`actuate`: the bounds are checked (a variant that breaks one stops there, unrecorded),
   the drive turns the command into the current it holds (twin.drive.Drive's model), the
   physics advances T/timestep MuJoCo steps (``mj_step`` called by its C address, so no Python
   runs in between), and the row of the period is completed (twin.recorder.AXIS_COLUMNS).

The row is also the period's scratch pad: sense writes the reference and the measurement into
it, the law reads them there and writes its command and signals, actuate reads those. Every
expression is the one the Python models were written with, in the same order, so the numbers
are the same to the last bit (tests/test_golden.py).

Each variant has its own MjModel and MjData (pointers in ``ptrs``); variants are stepped one
after the other, and a batch runs groups of them on threads (the compiled code holds no GIL).
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic, overload
from numba.np import numpy_support

from control.base import CompiledLaw
from control.cascade import CASCADE
from control.jit import clip, jit
from control.open_loop import OPEN_LOOP_LAW
from control.smc import SLIDING_MODE
from twin.plant import REST_VELOCITY_M_S
from twin.recorder import AXIS_COLUMNS

(REF_POS, REF_VEL, REF_ACC, MEAS_POS, MEAS_VEL, TABLE_POS, TABLE_VEL, TABLE_ACC, ERROR, TABLE_ERROR, FORCE,
 CURRENT) = (AXIS_COLUMNS.index(c) for c in (
    "ref/pos_m", "ref/vel_m_s", "ref/acc_m_s2", "meas/pos_m", "meas/vel_m_s", "table/pos_m", "table/vel_m_s",
    "table/acc_m_s2", "error_m", "table_error_m", "force_cmd_N", "current_A"))
WIDTH = len(AXIS_COLUMNS)
"""Columns per axis; axis k's start at 1 + k*WIDTH (column 0 is the time)."""
MODEL, DATA, QPOS, QVEL, CTRL = range(5)
"""Columns of a variant's row of pointers: its mjModel, mjData, and the qpos, qvel, ctrl arrays."""
RUNNING, POSITION, TRACKING, FORCE_BOUND, SATURATION = range(5)
"""Why a variant stopped (its ``reason``): still running, or the bound it broke."""

DIVERGENCE_BOUND_M = 1.0
"""A measured position beyond +-1 m (several times any travel) means the simulation blew up."""
FORCE_BOUND_N = 1e9
"""A force command beyond 1 GN, or not a number, means the controller blew up."""


def config_dtype(axes: int) -> np.dtype:
    """The constants of a run's period, shared by its variants (twin.loop fills them)."""
    per_axis = (axes,)
    return np.dtype([
        ("period_s", "f8"), ("nsub", "i8"), ("mj_step", "i8"), ("nq", "i8"), ("nv", "i8"), ("nu", "i8"),
        ("tracking_bound_m", "f8"), ("saturation_steps", "i8"), ("snapshot_every", "i8"),
        ("rotor_qpos", "i8", per_axis), ("rotor_dof", "i8", per_axis), ("slide_qpos", "i8", per_axis),
        ("slide_dof", "i8", per_axis), ("ctrl", "i8", per_axis),
        # the encoder (twin.sensors.Encoder)
        ("meters_per_rad", "f8", per_axis), ("quantize", "i8"), ("resolution_m", "f8", per_axis),
        ("jitter", "i8"), ("shaft_velocity", "i8"), ("filtered", "i8"), ("filter_gain", "f8"),
        # the drive (twin.drive.Drive)
        ("force_constant_N_per_A", "f8", per_axis), ("current_limit_A", "f8", per_axis),
        ("saturation_limit_A", "f8", per_axis), ("delay_steps", "i8"), ("lagged", "i8"), ("lag_gain", "f8"),
        ("perturbed", "i8"), ("noisy", "i8"), ("torque_ripple", "f8"), ("electrical_per_rad", "f8"),
    ])


def variant_dtype(axes: int, delay_steps: int) -> np.dtype:
    """What the period carries over for one variant: sensor and drive memory, and how it ended."""
    per_axis = (axes,)
    return np.dtype([
        ("previous_m", "f8", per_axis), ("sampled", "i8"), ("velocity_m_s", "f8", per_axis),
        ("force_N", "f8", per_axis), ("pending_N", "f8", (max(delay_steps, 1), axes)), ("head", "i8"),
        ("current_A", "f8", per_axis), ("applied_A", "f8", per_axis),
        ("saturated", "i8", per_axis), ("snapshots", "i8"),
        ("ended", "i8"), ("reason", "i8"), ("reason_axis", "i8"), ("reason_value", "f8"),
    ])


def _mujoco_library() -> ctypes.CDLL:
    """The MuJoCo library the bindings loaded (the same file: the same process-wide handle)."""
    here = Path(mujoco.__file__).parent
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco*.dll"):
        found = sorted(here.glob(pattern))
        if found:
            return ctypes.CDLL(str(found[0]))
    raise ImportError(f"the MuJoCo library is not in {here}")


MJ_STEP = ctypes.cast(_mujoco_library().mj_step, ctypes.c_void_p).value
"""The C address of ``mj_step(const mjModel*, mjData*)``."""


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


def new_config(plant, nsub: int, period_s: float) -> np.recarray:
    """A one-element period configuration with ``plant``'s part filled in (its model's sizes, where
    each axis lives in it, the address of mj_step); the sensor, the drive and the loop add theirs."""
    cfg = np.zeros(1, config_dtype(len(plant.params))).view(np.recarray)
    m = plant.model
    cfg["period_s"], cfg["nsub"], cfg["mj_step"] = period_s, nsub, MJ_STEP
    cfg["nq"], cfg["nv"], cfg["nu"] = m.nq, m.nv, m.nu
    for name, values in plant.layout().items():
        cfg[name] = values
    return cfg


def pointers(models_and_datas) -> np.ndarray:
    """The (variants, 5) pointer table of :data:`MODEL` ... :data:`CTRL` for (MjModel, MjData) pairs."""
    return np.array([[m._address, d._address, d.qpos.ctypes.data, d.qvel.ctypes.data, d.ctrl.ctypes.data]
                     for m, d in models_and_datas], dtype=np.int64)


@jit
def _end(v, period, reason, axis, value):
    v.ended, v.reason, v.reason_axis, v.reason_value = period, reason, axis, value


@jit
def measure(cfg, qpos, qvel, v, jitter):
    """The encoder (twin.sensors.Encoder) reads the state: ``v.previous_m`` and ``v.velocity_m_s``
    become this period's measured positions [m] and velocities [m/s]; ``jitter`` [counts] per axis."""
    for k in range(cfg.rotor_qpos.shape[0]):
        x = qpos[cfg.rotor_qpos[k]] * cfg.meters_per_rad[k]
        if cfg.quantize:
            x = np.floor(x / cfg.resolution_m[k] + (jitter[k] if cfg.jitter else 0.0)) * cfg.resolution_m[k]
        if cfg.shaft_velocity:
            raw = qvel[cfg.rotor_dof[k]] * cfg.meters_per_rad[k]
            raw = raw if abs(raw) >= REST_VELOCITY_M_S else 0.0
        elif not v.sampled:
            raw = 0.0
        else:
            raw = (x - v.previous_m[k]) / cfg.period_s
        v.previous_m[k] = x
        if cfg.filtered:
            raw = v.velocity_m_s[k] + cfg.filter_gain * (raw - v.velocity_m_s[k])
        v.velocity_m_s[k] = raw
    v.sampled = 1


@jit
def drive(cfg, qpos, ctrl, v, noise):
    """The drive (twin.drive.Drive) turns the commands ``v.force_N`` [N] into the currents it sets in
    ``ctrl`` and leaves in ``v.applied_A`` [A]; ``noise`` [A] per axis."""
    for k in range(cfg.rotor_qpos.shape[0]):
        force = v.force_N[k]
        if cfg.delay_steps > 0:           # the command computed delay_steps periods ago
            force, v.pending_N[v.head, k] = v.pending_N[v.head, k], force
        limit = cfg.current_limit_A[k]
        current = clip(force / cfg.force_constant_N_per_A[k], -limit, limit)
        if cfg.lagged:
            current = v.current_A[k] + cfg.lag_gain * (current - v.current_A[k])
        v.current_A[k] = current
        if cfg.perturbed:
            angle = qpos[cfg.rotor_qpos[k]]
            current = clip(current * (1.0 + cfg.torque_ripple * math.sin(cfg.electrical_per_rad * angle))
                           + (noise[k] if cfg.noisy else 0.0), -limit, limit)
        ctrl[cfg.ctrl[k]] = current
        v.applied_A[k] = current
    if cfg.delay_steps > 0:
        v.head = (v.head + 1) % cfg.delay_steps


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
def actuate(cfg, ptr, v, j, first_period, noise, row):
    """Check period j's command, drive it, step the physics and complete the row; False if the
    variant stopped here (``v`` says why; its row is not part of the record)."""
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
    drive(cfg, qpos, carray(_doubles(ptr[CTRL]), cfg.nu), v, noise[j])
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
    The block ends early when ``stop[0]`` is set (by a signal) or no variant runs any more.
    """
    cfg, ptrs, variants, times_s, ref, sensor_noise, drive_noise, rows, snapshots, first_period, stop = loop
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
            actuate(c, ptrs[i], v, j, first_period, drive_noise, row)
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
