"""The records of a plant's control period: what twin.sim.kernel and the plant's compiled models
(the encoder, twin.plant.sensors; the drive, twin.plant.drive) read and update every period.

The configuration holds a run's constants (its model's sizes and where each axis lives in it, the
encoder's and the drive's models, the loop's bounds); a variant's record holds what a period
carries over to the next (the encoder's previous sample and filter, the drive's pending commands
and current loop) and how the variant ended. Both are numpy structured arrays, which the compiled
code reads by field name (``cfg.period_s``, ``v.current_A[k]``).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
import numpy as np

MODEL, DATA, QPOS, QVEL, CTRL = range(5)
"""Columns of a variant's row of pointers: its mjModel, mjData, and the qpos, qvel, ctrl arrays."""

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


def config_dtype(axes: int) -> np.dtype:
    """The constants of a run's period, shared by its variants (twin.sim.loop fills them)."""
    per_axis = (axes,)
    return np.dtype([
        ("period_s", "f8"), ("nsub", "i8"), ("mj_step", "i8"), ("nq", "i8"), ("nv", "i8"), ("nu", "i8"),
        ("tracking_bound_m", "f8"), ("saturation_steps", "i8"), ("snapshot_every", "i8"),
        ("rotor_qpos", "i8", per_axis), ("rotor_dof", "i8", per_axis), ("slide_qpos", "i8", per_axis),
        ("slide_dof", "i8", per_axis), ("ctrl", "i8", per_axis),
        # the encoder (twin.plant.sensors.Encoder)
        ("meters_per_rad", "f8", per_axis), ("quantize", "i8"), ("resolution_m", "f8", per_axis),
        ("jitter", "i8"), ("shaft_velocity", "i8"), ("filtered", "i8"), ("filter_gain", "f8"),
        # the drive (twin.plant.drive.Drive)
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


def standalone(plant, period_s: float, configure, axes: int, delay_steps: int = 0) -> tuple[np.recarray, np.ndarray]:
    """A configuration (filled by ``configure(cfg)``) and one variant's record, for running a compiled
    model of the period (the encoder, the drive) by hand on ``plant``, outside the loop."""
    cfg = new_config(plant, plant.substeps, period_s)
    configure(cfg)
    return cfg, np.zeros(1, variant_dtype(axes, delay_steps))


def pointers(models_and_datas) -> np.ndarray:
    """The (variants, 5) pointer table of :data:`MODEL` ... :data:`CTRL` for (MjModel, MjData) pairs."""
    return np.array([[m._address, d._address, d.qpos.ctypes.data, d.qvel.ctypes.data, d.ctrl.ctypes.data]
                     for m, d in models_and_datas], dtype=np.int64)
