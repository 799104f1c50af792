"""The reference model, eq. (6) of the paper: ``Je*xbar_dd + Be*xbar_d = u_in``.

The model is linear, so it is discretised exactly for an input held over the control period
(zero-order hold), like the plant it stands for: with ``b = Be/Je`` and ``a = u_in/Je``,

    xbar_d(k+1) = exp(-b T)*xbar_d(k) + (1 - exp(-b T))/b * a
    xbar(k+1)   = xbar(k) + (1 - exp(-b T))/b * xbar_d(k) + (T - (1 - exp(-b T))/b)/b * a
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.jit import jit


@dataclass(frozen=True)
class ReferenceModel:
    """Eq. (6) for one axis, discretised at the control period.

    Args:
        Je: nominal equivalent inertia [N s^2/m].
        Be: nominal equivalent damping [N s/m].
        period_s: control period T [s].
    """

    Je: float
    Be: float
    period_s: float

    def __post_init__(self):
        b, t = self.Be / self.Je, self.period_s
        decay = math.exp(-b * t)
        gain = (1.0 - decay) / b if b > 0.0 else t            # integral of exp(-b tau) over T
        object.__setattr__(self, "_decay", decay)
        object.__setattr__(self, "_vel_from_acc", gain)
        object.__setattr__(self, "_pos_from_vel", gain)
        object.__setattr__(self, "_pos_from_acc", (t - gain) / b if b > 0.0 else 0.5 * t * t)

    @property
    def coefficients(self) -> tuple[float, float, float, float]:
        """(pos_from_vel [s], pos_from_acc [s^2], decay [-], vel_from_acc [s]) of the held-input step."""
        return self._pos_from_vel, self._pos_from_acc, self._decay, self._vel_from_acc

    def step(self, xbar, xbar_dot, u_in):
        """Advance eq. (6) by one period with the input ``u_in`` [N] held (see :func:`model_step`)."""
        return model_step(xbar, xbar_dot, u_in, self.Je, *self.coefficients)

    def step_self_compensated(self, xbar, xbar_dot, a_c):
        """Advance eq. (6) driven by eq. (12) on the model itself (see :func:`self_compensated_step`)."""
        return self_compensated_step(xbar, xbar_dot, a_c, self.period_s)


@jit
def model_step(xbar, xbar_dot, u_in, Je, pos_from_vel, pos_from_acc, decay, vel_from_acc):
    """Eq. (6) over one period with the input ``u_in`` [N] held, from :attr:`ReferenceModel.coefficients`.

    Returns:
        (xbar [m], xbar_dot [m/s]) at the next sample.
    """
    acc = u_in / Je
    return (xbar + pos_from_vel * xbar_dot + pos_from_acc * acc,   # eq. (6), position
            decay * xbar_dot + vel_from_acc * acc)                  # eq. (6), velocity


@jit
def self_compensated_step(xbar, xbar_dot, a_c, period_s):
    """Eq. (6) over one period driven by eq. (12) evaluated on the model itself (the nominal reading).

    The input ``Je*a_c + Be*xbar_dot`` cancels the model's own damping at every instant, so
    ``xbar_dd = a_c``: a double integrator, integrated exactly with ``a_c`` held. (Holding the
    force instead would leave an O(Be/Je*T) error in the cancellation.)
    """
    t = period_s
    return xbar + t * xbar_dot + 0.5 * t * t * a_c, xbar_dot + t * a_c
