"""Properties of the sliding-mode controllers for any finite inputs (hypothesis)."""

from __future__ import annotations

import math

from helpers import PARAMS
from hypothesis import given, settings
from hypothesis import strategies as st

from control import Readings, SlidingModeAxis

X2 = PARAMS.plant["x2"]
GAINS = PARAMS.presets["sim"]["x2"]
CONSTANTS = PARAMS.smc

positions = st.floats(-0.3, 0.3, allow_nan=False)
velocities = st.floats(-0.5, 0.5, allow_nan=False)
accelerations = st.floats(-5.0, 5.0, allow_nan=False)
samples = st.lists(st.tuples(positions, velocities, accelerations, positions, velocities), min_size=1, max_size=60)


@settings(max_examples=150, deadline=None)
@given(samples, st.sampled_from([(True, True), (False, True), (True, False)]),
       st.sampled_from(["nominal", "literal"]), st.sampled_from([3.0, 1.0]))
def test_outputs_finite_gain_floor_and_monotone_mu(steps, switches, reference_input, factor):
    """Finite in, finite out; k_hat never below varpi; mu never decreases."""
    adaptive, compensated = switches
    c = SlidingModeAxis(X2, GAINS, CONSTANTS, 2e-4, adaptive=adaptive, compensated=compensated,
                        readings=Readings(reference_input, factor))
    last_mu = 0.0
    for x_r, v_r, a_r, x, v in steps:
        u = c.update(x_r, v_r, a_r, x, v)
        assert math.isfinite(u)
        assert all(math.isfinite(s) for s in c.signals())
        assert c.k_hat >= CONSTANTS.varpi
        assert c.mu >= last_mu
        last_mu = c.mu


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 0.05, allow_nan=False), min_size=1, max_size=400))
def test_k_hat_holds_varpi_even_when_the_surface_stays_inside_the_band(errors):
    """Driven with |s_bar| < eps for a long time, k_hat decreases to varpi and no further."""
    c = SlidingModeAxis(X2, GAINS, CONSTANTS, 2e-4, adaptive=True, compensated=False)
    c.k_hat = 100.5
    for e in errors:
        c.update(e * 1e-7, 0.0, 0.0, 0.0, 0.0)
        assert c.k_hat >= CONSTANTS.varpi
