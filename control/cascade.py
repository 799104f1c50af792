"""The industrial baseline: P position loop, PI velocity loop, feedforward, anti-windup.

This is how a CNC axis is controlled in practice (e.g. Ellis, *Control System Design Guide*,
ch. 17; Altintas et al., "Machine tool feed drives", CIRP Annals 2011), here in force units so
it plugs into the same drive as the paper's controllers::

    e      = x_r - x
    v_cmd  = v_r + Kv*e                                    position loop (P)
    u_ff   = Je*a_r + Be*v_r + L*sat(v_r/v_eps)            acceleration, velocity, friction feedforward
    u_lin  = Kp*(v_cmd - v) + I + u_ff                     velocity loop (PI)
    u      = clip(u_lin, -u_max, u_max)
    dI/dt  = Ki*(v_cmd - v) + (u - u_lin)/Tt               integral with back-calculation anti-windup

Tuning rule (:meth:`CascadeGains.tuned`), from the nominal Je only:

- velocity-loop crossover ``w_v = 2*pi*f_v``: with the rigid plant ``Je*s`` the loop gain is
  ``Kp/(Je*s)``, so ``Kp = Je*w_v``. ``f_v`` is limited by the sampled loop of a real drive: at
  0.2 ms with a zero-order hold and one sample of computation delay (the worst case of the
  realistic profile) the phase lost at crossover is ``1.5*T*w_v`` (16 degrees at 150 Hz), and by
  the velocity noise of a differentiated 17-bit encoder that ``Kp`` amplifies;
- PI corner ``w_i = w_v/5`` (integral gain ``Ki = Kp*w_i``): costs ~11 degrees at crossover, so
  the phase margin is about 63 degrees;
- position gain ``Kv = w_v/4``: the classic bound "position loop gain at most a quarter of the
  velocity bandwidth", which keeps the outer loop from exciting the inner one;
- anti-windup tracking time ``Tt = 1/w_i`` (the integral time, Astrom and Hagglund).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.base import AxisController, NominalAxis
from control.ops import SCALAR, ScalarOps


@dataclass(frozen=True)
class CascadeTuning:
    """The user-facing tuning knobs of the cascade (``[cascade]`` in params.toml).

    Attributes:
        velocity_bandwidth_hz: velocity-loop crossover f_v [Hz].
        integral_corner_ratio: PI corner as a fraction of the crossover, w_i/w_v.
        position_gain_ratio: position-loop gain as a fraction of the crossover, Kv/w_v.
        friction_ff_velocity_m_s: v_eps [m/s], below which the friction feedforward ramps linearly.
    """

    velocity_bandwidth_hz: float = 150.0
    integral_corner_ratio: float = 0.2
    position_gain_ratio: float = 0.25
    friction_ff_velocity_m_s: float = 1e-3


@dataclass(frozen=True)
class CascadeGains:
    """Gains of one cascade axis.

    Attributes:
        Kv: position-loop gain [1/s].
        Kp: velocity-loop proportional gain [N s/m].
        Ki: velocity-loop integral gain [N/m].
        Tt: anti-windup tracking time [s].
        v_eps: friction feedforward smoothing velocity [m/s].
    """

    Kv: float
    Kp: float
    Ki: float
    Tt: float
    v_eps: float

    @classmethod
    def tuned(cls, nominal: NominalAxis, tuning: CascadeTuning) -> CascadeGains:
        """Apply the tuning rule of the module docstring to the nominal inertia."""
        w_v = 2.0 * math.pi * tuning.velocity_bandwidth_hz
        w_i = tuning.integral_corner_ratio * w_v
        kp = nominal.Je * w_v
        return cls(Kv=tuning.position_gain_ratio * w_v, Kp=kp, Ki=kp * w_i, Tt=1.0 / w_i,
                   v_eps=tuning.friction_ff_velocity_m_s)


class CascadeAxis(AxisController):
    """P-PI cascade with feedforward and back-calculation anti-windup, one axis.

    Args:
        nominal: Table 1 values of the axis.
        gains: loop gains (see :meth:`CascadeGains.tuned`).
        period_s: control period T [s].
        force_limit_N: |u| the drive can deliver [N]; the integral stops winding beyond it.
        ops: ``SCALAR`` for one simulation, ``ARRAY`` for a batch (see control.ops).
    """

    signal_names = ("vel_cmd_m_s", "feedforward_N", "integral_N")

    def __init__(self, nominal: NominalAxis, gains: CascadeGains, period_s: float, force_limit_N: float,
                 ops: ScalarOps = SCALAR):
        self.nominal = nominal
        self.gains = gains
        self.period_s = period_s
        self.force_limit_N = force_limit_N
        self.ops = ops
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._vel_cmd = 0.0
        self._feedforward = 0.0

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        g, n, u_max, clip = self.gains, self.nominal, self.force_limit_N, self.ops.clip
        vel_cmd = v_r + g.Kv * (x_r - x)
        friction_dir = clip(v_r / g.v_eps, -1.0, 1.0)
        feedforward = n.Je * a_r + n.Be * v_r + n.L * friction_dir
        vel_error = vel_cmd - v
        u_lin = g.Kp * vel_error + self._integral + feedforward
        u = clip(u_lin, -u_max, u_max)
        self._integral += self.period_s * (g.Ki * vel_error + (u - u_lin) / g.Tt)
        self._vel_cmd, self._feedforward = vel_cmd, feedforward
        return u

    def signals(self) -> tuple[float, ...]:
        return (self._vel_cmd, self._feedforward, self._integral)
