"""An exact stick-slip reference of eq. (3), independent of MuJoCo: the plant the twin must agree with.

Per rigid axis, ``Je*xdd + Be*xd + L*sign(xd) = F`` with the net force ``F = Kmu*i - d`` held
constant over each control period (the drive's zero-order hold) and set-valued Coulomb friction:
at rest the friction takes any value in [-L, L] that keeps the axis at rest, so an axis sticks
exactly (position unchanged, velocity exactly 0.0) while ``|F| <= L``.

Between events the motion has a closed form: while sliding in direction ``s`` the velocity relaxes
exponentially, ``v(t) = v_inf + (v0 - v_inf)*exp(-t*Be/Je)`` with ``v_inf = (F - L*s)/Be``. The only
events are the instants the velocity reaches 0; there the axis sticks if ``|F| <= L`` or slides on
the other way. So :func:`advance` integrates eq. (3) exactly, to round-off, with no time step.

The class offers the read-outs the twin's loop, sensor and drive use (``twin.plant.FeedDrive``), so
the same controller, sensing, drive and reference run against it; only the physics differs.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from twin.plant import AxisParams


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


class StickSlipPlant:
    """Two independent rigid axes of eq. (3) with exact Coulomb stick.

    Args:
        params: lumped Je [N s^2/m], Be [N s/m], L [N], Kmu [N/A] per axis (e.g. ``FeedDrive.params``).
        timestep_s: the time ``step(1)`` advances [s] (the loop steps ``period/timestep`` at a time).
    """

    def __init__(self, params: tuple[AxisParams, ...], timestep_s: float = 1e-4):
        self.params = params
        self.timestep_s = timestep_s
        self.data = SimpleNamespace(qpos=np.zeros(2 * len(params)))  # the loop's 3D snapshots
        self.reset()

    def reset(self) -> None:
        n = len(self.params)
        self._x, self._v = [0.0] * n, [0.0] * n
        self._current, self._disturbance = [0.0] * n, [0.0] * n

    def set_current(self, currents_A) -> None:
        self._current = list(currents_A)

    def set_disturbance(self, disturbance_N) -> None:
        self._disturbance = list(disturbance_N)

    def step(self, nstep: int) -> None:
        for k, p in enumerate(self.params):
            net = p.Kmu * self._current[k] - self._disturbance[k]
            self._x[k], self._v[k] = advance(self._x[k], self._v[k], net, p.Je, p.Be, p.L, nstep * self.timestep_s)

    def encoder_positions(self) -> list[float]:
        return list(self._x)

    def encoder_velocities(self) -> list[float]:
        return list(self._v)

    def rotor_angles(self) -> list[float]:
        return [x * 2.0 * math.pi / p.lead_m for x, p in zip(self._x, self.params)]

    table_positions = encoder_positions
    table_velocities = encoder_velocities

    def warnings(self) -> list[str]:
        return []
