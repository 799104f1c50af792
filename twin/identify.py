"""Identify the lumped parameters of eq. (3) from a simulated open-loop run.

What one does on a real machine to check a model: excite each axis with a known force
(current times the nominal Kmu), record the motion, and fit ``u = Je*xdd + Be*xd + L*sign(xd)``
by least squares. Run on the twin it checks that the MJCF realises Table 1 through the
dynamics (not only through the numbers in the XML), and it shows what an MJCF edit did.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from twin.plant import AXES, FeedDrive

MOVING_SPEED_M_S = 2e-3
"""Samples slower than this are left out of the fit (sticking, the instants of reversal)."""


@dataclass(frozen=True)
class OpenLoopRun:
    """Samples of an open-loop run at every physics step, arrays shaped (steps, axes)."""

    t_s: np.ndarray
    force_N: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray


def default_excitation(t_s: float) -> list[float]:
    """Two sines per axis [N]: velocities of +-0.1 m/s with frequent reversals, inside the travel."""
    w = 2.0 * math.pi
    return [260.0 * math.sin(w * 1.3 * t_s) + 90.0 * math.sin(w * 4.1 * t_s),
            300.0 * math.sin(w * 1.1 * t_s) + 110.0 * math.sin(w * 3.7 * t_s)]


def open_loop(plant: FeedDrive, force_N: Callable[[float], Sequence[float]], duration_s: float,
              force_constants_N_per_A: Sequence[float], disturbance_N: Sequence[float] = (0.0, 0.0)) -> OpenLoopRun:
    """Apply ``force_N(t)`` through the nominal force constants and record the table's motion.

    The acceleration is MuJoCo's ``qacc`` of each step (what an ideal accelerometer reads).
    """
    kmu = np.asarray(force_constants_N_per_A, dtype=float)
    plant.reset()
    plant.set_disturbance(disturbance_N)
    n = round(duration_s / plant.timestep_s)
    slide_dof = [plant.model.joint(a).dofadr[0] for a in AXES]
    t = np.arange(n) * plant.timestep_s
    u, x, xd, xdd = (np.empty((n, len(AXES))) for _ in range(4))
    for k in range(n):
        u[k] = force_N(t[k])
        plant.set_current(u[k] / kmu)
        x[k] = plant.table_positions()
        xd[k] = plant.table_velocities()
        plant.step(1)
        xdd[k] = plant.data.qacc[slide_dof]
    return OpenLoopRun(t, u, x, xd, xdd)


def fit_eq3(run: OpenLoopRun) -> dict[str, dict[str, float]]:
    """Least-squares Je [N s^2/m], Be [N s/m], L [N] per axis, and the fraction of samples used."""
    out = {}
    for i, axis in enumerate(AXES):
        xd = run.vel_m_s[:, i]
        moving = np.abs(xd) > MOVING_SPEED_M_S
        regressors = np.column_stack([run.acc_m_s2[moving, i], xd[moving], np.sign(xd[moving])])
        (je, be, coulomb), *_ = np.linalg.lstsq(regressors, run.force_N[moving, i], rcond=None)
        out[axis] = {"Je": float(je), "Be": float(be), "L": float(coulomb), "used": float(moving.mean())}
    return out
