"""The twin's Table 1 plant agrees with an exact stick-slip solution of eq. (3) (tests/stick_slip.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import PARAMS
from stick_slip import advance, tracking_errors

from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, build_controller, prepare, run

JE, BE, L = PARAMS.plant["x1"].Je, PARAMS.plant["x1"].Be, PARAMS.plant["x1"].L


def _moreau(x, v, F, h, n):
    """First-order time-stepping of the same law, for the convergence check of the exact solution."""
    for _ in range(n):
        r = JE * v + h * F
        v = 0.0 if abs(r) <= h * L else (r - h * L * math.copysign(1.0, r)) / (JE + h * BE)
        x += h * v
    return x, v


def test_exact_solution_sticks_slides_and_reverses():
    """Below L nothing moves; from rest above L the motion is the closed form; a reversal sticks."""
    assert advance(1e-3, 0.0, 0.999 * L, JE, BE, L, 1.0) == (1e-3, 0.0)
    x, v = advance(0.0, 0.0, L + 10.0, JE, BE, L, 0.1)
    a = BE / JE
    assert v == pytest.approx(10.0 / BE * (1.0 - math.exp(-a * 0.1)), rel=1e-12)
    assert x == pytest.approx(10.0 / BE * (0.1 - (1.0 - math.exp(-a * 0.1)) / a), rel=1e-12)
    x, v = advance(0.0, 1e-3, -30.0, JE, BE, L, 0.01)   # braked by friction and the force, |F| < L: sticks
    assert v == 0.0 and x > 0.0


def test_exact_solution_is_the_limit_of_time_stepping():
    """Under a random held force sequence, Moreau's scheme converges to the exact solution (first order)."""
    rng = np.random.default_rng(3)
    forces = rng.uniform(-120.0, 120.0, 200)
    exact = [(0.0, 0.0)]
    for F in forces:
        exact.append(advance(*exact[-1], F, JE, BE, L, CONTROL_PERIOD_S))
    errors = []
    for n in (20, 200):
        state, worst = (0.0, 0.0), 0.0
        for F, ref in zip(forces, exact[1:]):
            state = _moreau(*state, F, CONTROL_PERIOD_S / n, n)
            worst = max(worst, abs(state[0] - ref[0]))
        errors.append(worst)
    assert errors[1] < 0.2 * errors[0]
    assert errors[1] < 1e-9


def _max_mean_um(errors_m: np.ndarray) -> tuple[float, float]:
    return float(np.abs(errors_m).max() * 1e6), float(np.abs(errors_m).mean() * 1e6)


@pytest.mark.parametrize("controller", ["asmc", "asmcig", "smcu", "asmcu"])
def test_twin_agrees_with_exact_stick_slip_in_paper_sim(controller):
    """The same controller, reference, sensing and drive against the MuJoCo plant and against the exact
    solution: max |e| within 10 %, mean |e| within 20 % or 0.015 um, per axis, over the whole run."""
    setup = prepare(RunConfig(controller=controller, scenario="paper-sim"))
    memory = MemorySink()
    result = run(setup, [memory])
    assert result.status == "ok"
    exact = tracking_errors(build_controller(setup), setup.plant.params, [setup.params.plant[a].Kmu for a in AXES],
                            setup.trajectory, setup.duration_s, setup.disturbance_N, CONTROL_PERIOD_S)
    for k, axis in enumerate(AXES):
        twin_max, twin_mean = _max_mean_um(memory[f"{axis}/error_m"])
        exact_max, exact_mean = _max_mean_um(exact[:, k])
        assert twin_max == pytest.approx(exact_max, rel=0.10), axis
        assert abs(twin_mean - exact_mean) < max(0.2 * exact_mean, 0.015), axis
