"""An exact stick-slip reference of eq. (3), independent of MuJoCo: the plant the twin must agree with.

Per rigid axis, ``Je*xdd + Be*xd + L*sign(xd) = F`` with the net force ``F = Kmu*i - d`` held
constant over each control period (the drive's zero-order hold) and set-valued Coulomb friction:
at rest the friction takes any value in [-L, L] that keeps the axis at rest, so an axis sticks
exactly (position unchanged, velocity exactly 0.0) while ``|F| <= L``.

Between events the motion has a closed form: while sliding in direction ``s`` the velocity relaxes
exponentially, ``v(t) = v_inf + (v0 - v_inf)*exp(-t*Be/Je)`` with ``v_inf = (F - L*s)/Be``. The only
events are the instants the velocity reaches 0; there the axis sticks if ``|F| <= L`` or slides on
the other way. So :func:`advance` integrates eq. (3) exactly, to round-off, with no time step.

:func:`tracking_errors` closes the paper's ideal loop around it (exact sensing, an instantaneous
drive), so the same controller and reference run against it as against the twin.
"""

from __future__ import annotations

import math

import numpy as np

from twin.plant.feed_drive import AxisParams


def advance(x: float, v: float, F: float, Je: float, Be: float, L: float, duration_s: float) -> tuple[float, float]:
    """Position [m] and velocity [m/s] after ``duration_s`` under the constant net force ``F`` [N]."""
    a = Be / Je                                   # 1/s
    left = duration_s
    while left > 0.0:
        if v == 0.0:
            if abs(F) <= L:
                return x, 0.0                     # sticks for the rest of the interval
            s = math.copysign(1.0, F)
        else:
            s = math.copysign(1.0, v)
        v_inf = (F - L * s) / Be
        t = left
        if v != 0.0 and v_inf * s < 0.0:          # decelerating: it reaches 0 at t0 = ln(1 - v/v_inf)/a
            t0 = math.log1p(-v / v_inf) / a
            if t0 < left:
                t = t0
        decay = math.expm1(-a * t)                # exp(-a t) - 1
        x += v_inf * t - (v - v_inf) * decay / a
        v = 0.0 if t < left else v_inf + (v - v_inf) * (decay + 1.0)
        left -= t
    return x, v


def tracking_errors(controller, params: tuple[AxisParams, ...], nominal_Kmu, trajectory, duration_s: float,
                    disturbance_N, period_s: float) -> np.ndarray:
    """The tracking errors x_r - x [m] (periods x axes) of ``controller`` on two exact rigid axes of eq. (3).

    The loop of the paper's simulation, written here on its own: the exact position and velocity
    are measured at t_k, the drive sets ``i = clip(u/Kmu_nominal, +-limit)`` at once, and the axis
    advances exactly over the period under ``Kmu*i - d`` (Kmu from ``params``, as the model realises it).

    Args:
        controller: any twin controller (stepped through its Python interface, ``update``).
        params: the axes' lumped parameters (``FeedDrive.params``).
        nominal_Kmu: the force constants the drive divides by [N/A].
        trajectory: the reference.
        duration_s, period_s: the run's length and the control period [s].
        disturbance_N: the constant disturbance d per axis [N].
    """
    n = round(duration_s / period_s)
    x, v = [0.0] * len(params), [0.0] * len(params)
    ref_pos, ref_vel, ref_acc = (r.T for r in trajectory.sample(np.arange(n) * period_s))
    errors = np.empty((n, len(params)))
    controller.reset()
    for k in range(n):
        u = controller.update(ref_pos[k], ref_vel[k], ref_acc[k], x, v)
        errors[k] = ref_pos[k] - np.array(x)
        for a, p in enumerate(params):
            current = min(max(u[a] / nominal_Kmu[a], -p.current_limit_A), p.current_limit_A)
            x[a], v[a] = advance(x[a], v[a], p.Kmu * current - disturbance_N[a], p.Je, p.Be, p.L, period_s)
    return errors
