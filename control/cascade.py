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

import numpy as np

from control.base import CompiledAxis, CompiledLaw, NominalAxis
from control.jit import clip, jit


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


CASCADE_GAINS = np.dtype([("Kv", "f8"), ("Kp", "f8"), ("Ki", "f8"), ("Tt", "f8"), ("v_eps", "f8"),
                          ("Je", "f8"), ("Be", "f8"), ("L", "f8"), ("period_s", "f8"), ("u_max", "f8")])
"""One axis's constants: the loop gains, Table 1, T and the drive's force limit u_max [N]."""
CASCADE_STATE = np.dtype([("integral", "f8")])


@jit
def cascade_step(g, st, data, x_r, v_r, a_r, x, v, out):
    """One period of the cascade on one axis (the CompiledLaw step; the module docstring's equations)."""
    vel_cmd = v_r + g.Kv * (x_r - x)
    friction_dir = clip(v_r / g.v_eps, -1.0, 1.0)
    feedforward = g.Je * a_r + g.Be * v_r + g.L * friction_dir
    vel_error = vel_cmd - v
    u_lin = g.Kp * vel_error + st.integral + feedforward
    u = clip(u_lin, -g.u_max, g.u_max)
    st.integral += g.period_s * (g.Ki * vel_error + (u - u_lin) / g.Tt)
    out[0], out[1], out[2] = vel_cmd, feedforward, st.integral
    return u


CASCADE = CompiledLaw("cascade", cascade_step, CASCADE_GAINS, CASCADE_STATE)


class CascadeAxis(CompiledAxis):
    """P-PI cascade with feedforward and back-calculation anti-windup, one axis.

    Args:
        nominal: Table 1 values of the axis.
        gains: loop gains (see :meth:`CascadeGains.tuned`).
        period_s: control period T [s].
        force_limit_N: |u| the drive can deliver [N]; the integral stops winding beyond it.
    """

    def __init__(self, nominal: NominalAxis, gains: CascadeGains, period_s: float, force_limit_N: float):
        values = dict(Kv=gains.Kv, Kp=gains.Kp, Ki=gains.Ki, Tt=gains.Tt, v_eps=gains.v_eps, Je=nominal.Je,
                      Be=nominal.Be, L=nominal.L, period_s=period_s, u_max=force_limit_N)
        super().__init__(CASCADE, values, dict(integral=0.0), ("vel_cmd_m_s", "feedforward_N", "integral_N"))
        self.nominal, self.cascade_gains = nominal, gains
