"""Eqs. (27)-(31): the expanded eq. (31) against V*I, hand-computed cases, braking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.plant.feed_drive import FeedDrive
from twin.reference.trajectory import get_trajectory
from twin.sim.energy import electrical_energy_J, eq31_coefficients, motion_current_A, motion_energy_J, motion_power_W

X1 = FeedDrive().params[0]   # the model realises Table 1: Je 88.08, Be 467.2, L 45.5, Kmu 124.76, KE 140, Z 10, Pf 0.43


def test_eq31_equals_the_integral_of_v_times_i():
    """Eq. (31) is V*I expanded: on the nominal trajectory both give the same energy."""
    tr = get_trajectory("nominal")
    t = np.arange(0.0, tr.duration_s, 1e-4)
    _, vel, acc = tr.sample(t)
    current = motion_current_A(X1, vel[0], acc[0])
    assert motion_energy_J(X1, t, vel[0], acc[0]) == pytest.approx(
        electrical_energy_J(X1, t, current, vel[0]), rel=1e-12)


def test_constant_velocity_by_hand():
    """0.1 m/s for 2 s: I = (45.5 + 46.72)/124.76 A, V = 10 I + 14 V, E = sqrt(3)*0.43*V*I*2 s."""
    t = np.linspace(0.0, 2.0, 2001)
    vel, acc = np.full_like(t, 0.1), np.zeros_like(t)
    current = (45.5 + 467.2 * 0.1) / 124.76
    expected = math.sqrt(3) * 0.43 * (10.0 * current + 140.0 * 0.1) * current * 2.0
    assert motion_energy_J(X1, t, vel, acc) == pytest.approx(expected, rel=1e-12)


def test_constant_acceleration_by_hand():
    """a = 0.5 m/s^2 from rest for 1 s: integrate the polynomial in t by hand."""
    t = np.linspace(0.0, 1.0, 200001)
    a = 0.5
    vel, acc = a * t, np.full_like(t, a)
    # I(t) = (L + Be*a*t + Je*a)/Kmu = i0 + i1*t ; V = Z*I + KE*a*t
    i0, i1 = (45.5 + 88.08 * a) / 124.76, 467.2 * a / 124.76
    # integral_0^1 (Z*(i0 + i1 t)^2 + KE*a*t*(i0 + i1 t)) dt
    integral = 10.0 * (i0**2 + i0 * i1 + i1**2 / 3) + 140.0 * a * (i0 / 2 + i1 / 3)
    # rel 1e-6: at the first sample xd = 0 and sign(0) = 0 drops the friction terms for dt/2
    assert motion_energy_J(X1, t, vel, acc) == pytest.approx(math.sqrt(3) * 0.43 * integral, rel=1e-6)


def test_braking_power_is_negative_and_regeneration_can_be_discarded():
    """Hard braking at speed returns energy (V*I < 0); without regeneration the energy is larger."""
    t = np.linspace(0.0, 0.1, 1001)
    vel = 0.2 - 2.0 * t                      # from 0.2 m/s down to 0 at -2 m/s^2
    acc = np.full_like(t, -2.0)
    power = motion_power_W(X1, vel, acc)
    assert power[0] < 0.0
    current = motion_current_A(X1, vel, acc)
    signed = electrical_energy_J(X1, t, current, vel)
    clipped = electrical_energy_J(X1, t, current, vel, regeneration=False)
    assert signed < clipped and clipped >= 0.0


def test_coefficients_by_hand():
    c1, c2, c3, c4, c5, c6 = eq31_coefficients(X1)
    zk2 = 10.0 / 124.76**2
    assert c1 == pytest.approx(88.08**2 * zk2)
    assert c2 == pytest.approx(467.2 * (10.0 * 467.2 / 124.76**2 + 140.0 / 124.76))
    assert c4 == pytest.approx(45.5**2 * zk2)
    assert c5 == pytest.approx(2 * 45.5 * 88.08 * zk2)
    assert c3 / 45.5 == pytest.approx(c6 / 88.08)
