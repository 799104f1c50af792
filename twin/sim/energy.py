"""Electrical energy of a feed-drive axis, section IV of the paper (eqs. 27-31).

Per axis, ``E = sqrt(3)*Pf * integral(V*I dt)`` (eqs. 27-28) with ``V = I*Z + KE*xd`` (eq. 30).
Two currents are of interest:

- the current the motion needs, eq. (29): ``I = (L*sign(xd) + Be*xd + Je*xdd)/Kmu``; expanding
  V*I gives eq. (31), which "determines the energy only from the motion trajectory";
- the current the drive actually applied during a run (chattering included).

Eq. (31) as printed ends in ``C6*xd*xd``; expanding V*I gives ``C6*xd*xdd`` (the Be*Je cross
term and the KE*Je term both multiply xd*xdd), which is used here. Its C4 term is ``C4*sign(xd)^2``
in the expansion (the printed constant C4 equals it whenever the axis moves; at rest eq. (29) has
no Coulomb current). The power is integrated
signed, as in the paper (negative while braking: regeneration); :func:`electrical_energy` can
also discard regeneration, which is what a drive with a braking resistor consumes.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np


class ElectricalAxis(Protocol):
    """What the energy model needs of an axis (twin.plant.feed_drive.AxisParams has it): the lumped
    mechanics Je [N s^2/m], Be [N s/m], L [N], the force constant Kmu [N/A], the back-EMF
    coefficient KE [V s/m], the impedance Z [ohm] and the power factor Pf; the metrics also read the
    drive's current limit [A]."""

    Je: float
    Be: float
    L: float
    Kmu: float
    KE: float
    Z: float
    Pf: float
    current_limit_A: float


def eq31_coefficients(p: ElectricalAxis) -> tuple[float, float, float, float, float, float]:
    """C1..C6 of eq. (31) for one axis."""
    zk2 = p.Z / p.Kmu**2
    ke_k = p.KE / p.Kmu
    c1 = p.Je**2 * zk2
    c2 = p.Be * (p.Be * zk2 + ke_k)
    c3 = p.L * (2.0 * p.Be * zk2 + ke_k)
    c4 = p.L**2 * zk2
    c5 = 2.0 * p.L * p.Je * zk2
    c6 = p.Je * (2.0 * p.Be * zk2 + ke_k)
    return c1, c2, c3, c4, c5, c6


def motion_power_W(p: ElectricalAxis, vel_m_s: np.ndarray, acc_m_s2: np.ndarray) -> np.ndarray:
    """Eq. (31)'s integrand times sqrt(3)*Pf: the power [W] the motion needs, signed."""
    c1, c2, c3, c4, c5, c6 = eq31_coefficients(p)
    sgn = np.sign(vel_m_s)
    integrand = (c1 * acc_m_s2**2 + c2 * vel_m_s**2 + c3 * vel_m_s * sgn + c4 * sgn**2
                 + c5 * acc_m_s2 * sgn + c6 * vel_m_s * acc_m_s2)     # eq. (31), C6 (and C4) as expanded
    return math.sqrt(3.0) * p.Pf * integrand


def motion_energy_J(p: ElectricalAxis, t_s: np.ndarray, vel_m_s: np.ndarray, acc_m_s2: np.ndarray) -> float:
    """Eq. (31): the energy [J] of a motion, from its velocity and acceleration samples."""
    return float(np.trapezoid(motion_power_W(p, vel_m_s, acc_m_s2), t_s))


def electrical_power_W(p: ElectricalAxis, current_A: np.ndarray, vel_m_s: np.ndarray) -> np.ndarray:
    """Eqs. (27) and (30): ``sqrt(3)*Pf*V*I`` with ``V = I*Z + KE*xd`` [W], signed."""
    voltage_V = current_A * p.Z + p.KE * vel_m_s          # eq. (30)
    return math.sqrt(3.0) * p.Pf * voltage_V * current_A  # eq. (27)


def electrical_energy_J(p: ElectricalAxis, t_s: np.ndarray, current_A: np.ndarray, vel_m_s: np.ndarray,
                        regeneration: bool = True) -> float:
    """Eq. (28) with a given current [A]; ``regeneration=False`` clips the power at 0 first."""
    power = electrical_power_W(p, current_A, vel_m_s)
    if not regeneration:
        power = np.maximum(power, 0.0)
    return float(np.trapezoid(power, t_s))


def motion_current_A(p: ElectricalAxis, vel_m_s: np.ndarray, acc_m_s2: np.ndarray) -> np.ndarray:
    """Eq. (29): the current [A] the motion needs, ``(L*sign(xd) + Be*xd + Je*xdd)/Kmu``."""
    return (p.L * np.sign(vel_m_s) + p.Be * vel_m_s + p.Je * acc_m_s2) / p.Kmu
