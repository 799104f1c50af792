"""The nonlinear sliding surface, eqs. (7)-(8) of the paper.

``psi = beta*cosh(kbar*e_sat)`` with ``e_sat = clip(e, -e_max, e_max)`` (eq. 8), the surface
slope ``A = lambda + psi*gamma`` and the sliding variable ``s_bar = A*e + e_dot`` (eq. 7).

The paper's text says psi is small when the error is large, but cosh grows with |e|; eq. (8)
is implemented as printed (the reading notes' default), so ``beta <= psi <= beta*cosh(kbar*e_max)``.
"""

from __future__ import annotations

import math

from control.jit import clip, jit


@jit
def psi(e, beta, kbar, e_max):
    """Eq. (8): the nonlinear damping term, ``beta*cosh(kbar*clip(e, -e_max, e_max))``.

    Args:
        e: tracking error [m].
        beta: final damping gain (Table 2) [-].
        kbar: variation rate [1/m].
        e_max: error beyond which psi stops growing [m].
    """
    e_sat = clip(e, -e_max, e_max)              # eq. (8), the clipped error e~
    return beta * math.cosh(kbar * e_sat)       # eq. (8)


@jit
def sliding_surface(e, e_dot, lam, gamma, psi_value):
    """Eq. (7): the sliding variable and the surface slope.

    Args:
        e, e_dot: tracking error [m] and its rate [m/s] (eq. 4: e = x_r - x).
        lam: linear term lambda [1/s].
        gamma: gain on psi [1/s].
        psi_value: psi of eq. (8).

    Returns:
        (s_bar [m/s], A [1/s]) with ``A = lambda + psi*gamma`` and ``s_bar = A*e + e_dot``.
    """
    slope = lam + psi_value * gamma             # eq. (7), A
    return slope * e + e_dot, slope             # eq. (7), s_bar = [A I][e; e_dot]
