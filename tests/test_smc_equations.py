"""Each equation of the paper's controllers against values worked out by hand."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers import PARAMS
from scipy.integrate import solve_ivp

from control import Readings, SlidingModeAxis
from control.adaptive_gain import adaptive_gain_rate, adaptive_gain_step
from control.compensator import (
    adaptive_mu_step,
    compensator_input,
    smoothed_sign,
    uncertainty_states,
    uncertainty_surface,
)
from control.reference_model import ReferenceModel
from control.sliding_surface import psi, sliding_surface
from control.smc import control_law

X1 = PARAMS.plant["x1"]                 # Table 1 (88.08, 467.2, 45.5, 124.76: the numbers worked by hand below)
TABLE2 = PARAMS.presets["sim"]["x1"]    # Table 2 (lambda 510, k 1000, gamma 1.5, beta 5, ...)
CONSTANTS = dataclasses.replace(PARAMS.smc, kbar=math.acosh(2.0) / PARAMS.smc.e_max)  # kbar exact: psi(e_max) = 2 beta


def test_eq8_psi():
    """psi = beta*cosh(kbar*e~): beta at 0, 2*beta at e_max (kbar = acosh 2/e_max), clipped beyond, even."""
    assert psi(0.0, 5.0, CONSTANTS.kbar, 1e-5) == 5.0
    assert psi(1e-5, 5.0, CONSTANTS.kbar, 1e-5) == pytest.approx(10.0, rel=1e-12)
    assert psi(3e-3, 5.0, CONSTANTS.kbar, 1e-5) == pytest.approx(10.0, rel=1e-12)
    assert psi(-3e-3, 5.0, CONSTANTS.kbar, 1e-5) == psi(3e-3, 5.0, CONSTANTS.kbar, 1e-5)
    # 5 um: cosh(acosh(2)/2) = sqrt((2 + 1)/2) by the half-angle formula
    assert psi(5e-6, 5.0, CONSTANTS.kbar, 1e-5) == pytest.approx(5.0 * math.sqrt(1.5), rel=1e-12)


def test_eq7_sliding_surface():
    """A = 510 + 6*1.5 = 519 1/s; s_bar = 519*2e-6 + 1e-4 = 1.138e-3 m/s."""
    s_bar, slope = sliding_surface(2e-6, 1e-4, 510.0, 1.5, 6.0)
    assert slope == 519.0
    assert s_bar == pytest.approx(1.138e-3, rel=1e-12)


def test_eq12_control_law():
    """u_bar = Je*(a_r + A*e_dot + k*s_bar + B*e) + Be*xd + L*sign(xd), numbers by hand."""
    u_bar, a_c = control_law(X1.Je, X1.Be, X1.L, a_r=0.3, e=2e-6, e_dot=1e-4, s_bar=1.138e-3, slope=519.0, b_gain=9.0,
                             k_hat=1000.0, x_dot=-0.05)
    a_expected = 0.3 + 519.0 * 1e-4 + 1000.0 * 1.138e-3 + 9.0 * 2e-6     # 1.489918 m/s^2
    assert a_c == pytest.approx(1.489918, rel=1e-12) and a_c == pytest.approx(a_expected, rel=1e-12)
    assert u_bar == pytest.approx(88.08 * 1.489918 + 467.2 * (-0.05) - 45.5, rel=1e-12)


def test_eq13_adaptive_gain():
    """Outside the band k grows by xi*|s_bar|, inside it shrinks, at or below varpi it grows by zeta."""
    c = CONSTANTS
    assert adaptive_gain_rate(1000.0, 1e-3, c.xi, c.eps, c.varpi, c.zeta) == pytest.approx(1300.0)
    assert adaptive_gain_rate(1000.0, -1e-4, c.xi, c.eps, c.varpi, c.zeta) == pytest.approx(-130.0)
    assert adaptive_gain_rate(100.0, 1e-3, c.xi, c.eps, c.varpi, c.zeta) == 1000.0
    assert adaptive_gain_step(1000.0, 1e-3, 2e-4, c.xi, c.eps, c.varpi, c.zeta) == pytest.approx(1000.26)
    # a step that would cross varpi stops at varpi
    assert adaptive_gain_step(100.01, -1e-4, 1.0, c.xi, c.eps, c.varpi, c.zeta) == 100.0


def test_eq6_reference_model_against_an_ode_solver():
    """The ZOH discretisation equals integrating Je*x'' + Be*x' = u with a held input."""
    model = ReferenceModel(88.08, 467.2, 2e-4)
    x, xd = 0.01, 0.05
    inputs = [120.0, -40.0, 300.0, 0.0, 55.5]
    state = np.array([x, xd])
    for u in inputs:
        x, xd = model.step(x, xd, u)
        sol = solve_ivp(lambda t, y, u=u: [y[1], (u - 467.2 * y[1]) / 88.08], (0.0, 2e-4), state,
                        rtol=1e-12, atol=1e-15)
        state = sol.y[:, -1]
        assert (x, xd) == pytest.approx(tuple(state), rel=1e-10, abs=1e-15)


def test_eq6_reference_model_with_nominal_input_is_a_double_integrator():
    """Nominal reading: eq. (6) with input Je*a_c + Be*xbar_d is xbar_dd = a_c, exactly."""
    model = ReferenceModel(88.08, 467.2, 2e-4)
    x, xd, a = 0.0, 0.1, 2.0
    for _ in range(100):
        x, xd = model.step_self_compensated(x, xd, a)
    assert xd == pytest.approx(0.1 + a * 0.02, rel=1e-12)
    assert x == pytest.approx(0.1 * 0.02 + 0.5 * a * 0.02**2, rel=1e-12)


def test_eq14_to_eq21_compensator():
    z, z_dot = uncertainty_states(0.0102, 0.101, 0.01, 0.1)              # eq. (14)
    assert (z, z_dot) == pytest.approx((2e-4, 1e-3))
    s = uncertainty_surface(z, z_dot, 10.0)                               # eq. (18): 10*2e-4 + 1e-3
    assert s == pytest.approx(3e-3)
    # eq. (22): inside |s| <= delta, s/(|s| + delta); outside, sign(s); the printed jump at delta
    assert smoothed_sign(0.05, 0.1) == pytest.approx(0.05 / 0.15)
    assert smoothed_sign(-0.3, 0.1) == -1.0
    assert smoothed_sign(0.1, 0.1) == pytest.approx(0.5) and smoothed_sign(0.1000001, 0.1) == 1.0
    # eq. (20): v = -alpha*z_dot - 3*mu*sign~(s) as printed, -mu*sign~(s) as in the proof
    v3 = compensator_input(1e-3, 0.05, 0.6, 10.0, 0.1, 3.0)
    v1 = compensator_input(1e-3, 0.05, 0.6, 10.0, 0.1, 1.0)
    assert v3 == pytest.approx(-0.01 - 1.8 * 0.05 / 0.15)
    assert v1 == pytest.approx(-0.01 - 0.6 * 0.05 / 0.15)
    assert adaptive_mu_step(0.6, -0.05, 3.0, 2e-4) == pytest.approx(0.6 + 3e-5)   # eq. (21)


def test_the_compiled_equations_give_cpythons_bits():
    """Each compiled equation returns exactly what its own source gives run by CPython (no fast maths,
    numba's cosh is the C library's), on random inputs spanning the signs and scales of a run."""
    rng = np.random.default_rng(7)
    for _ in range(2000):
        e, e_dot, x_dot, s = rng.normal(0.0, 1e-5), rng.normal(0.0, 1e-3), rng.normal(0.0, 0.05), rng.normal(0.0, 0.1)
        cases = [
            (psi, (e, 5.0, CONSTANTS.kbar, 1e-5)),
            (sliding_surface, (e, e_dot, 510.0, 1.5, 6.0)),
            (control_law, (X1.Je, X1.Be, X1.L, 0.3, e, e_dot, 1e-3, 519.0, 9.0, 1000.0, x_dot)),
            (adaptive_gain_step, (rng.uniform(50.0, 2000.0), e_dot, 2e-4, CONSTANTS.xi, CONSTANTS.eps,
                                  CONSTANTS.varpi, CONSTANTS.zeta)),
            (smoothed_sign, (s, 0.1)),
            (compensator_input, (e_dot, s, 0.6, 10.0, 0.1, 3.0)),
        ]
        for function, args in cases:
            assert function(*args) == function.py_func(*args), function.__name__


def test_asmcu_first_update_by_hand():
    """From rest at x = 0 with the reference 1 um ahead: the compensator is silent (z = 0), u = u_bar."""
    c = SlidingModeAxis(X1, TABLE2, CONSTANTS, 2e-4, adaptive=True, compensated=True)
    u = c.update(1e-6, 0.0, 0.0, 0.0, 0.0)
    p = 5.0 * math.cosh(CONSTANTS.kbar * 1e-6)
    slope = 510.0 + 1.5 * p
    s_bar = slope * 1e-6
    assert u == pytest.approx(88.08 * (1000.0 * s_bar + 1.5 * p * 1e-6), rel=1e-12)
    sig = dict(zip(c.signal_names, c.signals()))
    assert sig["z_m"] == 0.0 and sig["v_m_s2"] == 0.0 and sig["mu_m_s2"] == 0.0 and sig["k_hat_1_s"] == 1000.0
    # the reference model moved with xbar_dd = a_c (nominal reading), so z is non-zero next time
    a_c = 1000.0 * s_bar + 1.5 * p * 1e-6
    assert c.xbar_dot == pytest.approx(a_c * 2e-4, rel=1e-3)


def test_readings_are_validated():
    with pytest.raises(ValueError, match="reference_input"):
        SlidingModeAxis(X1, TABLE2, CONSTANTS, 2e-4, True, True, readings=Readings(reference_input="plant"))
    with pytest.raises(ValueError, match="switching_factor"):
        SlidingModeAxis(X1, TABLE2, CONSTANTS, 2e-4, True, True, readings=Readings(switching_factor=2.0))


def test_asmcig_uses_the_raised_lambda():
    c = SlidingModeAxis(X1, TABLE2, CONSTANTS, 2e-4, adaptive=True, compensated=False, raised_lambda=True)
    c.update(1e-6, 0.0, 0.0, 0.0, 0.0)
    sig = dict(zip(c.signal_names, c.signals()))
    assert sig["s_bar_m_s"] == pytest.approx((850.0 + 1.5 * sig["psi"]) * 1e-6, rel=1e-12)
