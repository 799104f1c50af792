"""The industrial baseline: its tuning rule, its anti-windup, and its closed loop on the twin."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import PARAMS

from control import CascadeAxis, CascadeGains, CascadeTuning
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run

NOMINAL = PARAMS.plant["x1"]   # Table 1: Je 88.08, Be 467.2, L 45.5 (the numbers below)


def test_tuning_rule_by_hand():
    """150 Hz crossover: Kp = Je*w_v, Ki = Kp*w_v/5, Kv = w_v/4, Tt = 5/w_v."""
    g = CascadeGains.tuned(NOMINAL, CascadeTuning())
    w_v = 2 * math.pi * 150.0
    assert g.Kp == pytest.approx(88.08 * 942.477796, rel=1e-9)
    assert g.Ki == pytest.approx(88.08 * 942.477796 * 188.4955592, rel=1e-9)
    assert g.Kv == pytest.approx(235.619449, rel=1e-9)
    assert g.Tt == pytest.approx(5 / w_v, rel=1e-12)


def test_one_update_by_hand():
    """x_r = 1 um ahead, v_r = 0.05 m/s, a_r = 0.2 m/s^2, at rest: the output worked out by hand."""
    g = CascadeGains(Kv=200.0, Kp=80000.0, Ki=1.0e7, Tt=0.005, v_eps=1e-3)
    c = CascadeAxis(NOMINAL, g, 2e-4, force_limit_N=1e4)
    u = c.update(1e-6, 0.05, 0.2, 0.0, 0.0)
    vel_cmd = 0.05 + 200.0 * 1e-6                       # 0.0502 m/s
    ff = 88.08 * 0.2 + 467.2 * 0.05 + 45.5 * 1.0        # 86.976 N
    assert u == pytest.approx(80000.0 * vel_cmd + ff, rel=1e-12)
    assert c.signals() == pytest.approx((vel_cmd, ff, 2e-4 * 1.0e7 * vel_cmd), rel=1e-12)


def test_anti_windup_limits_the_integral():
    """Held in saturation for 1 s, the integral stays bounded (back-calculation), and the command
    leaves the limit as soon as the error reverses instead of staying wound up."""
    g = CascadeGains.tuned(NOMINAL, CascadeTuning())
    c = CascadeAxis(NOMINAL, g, 2e-4, force_limit_N=200.0)
    for _ in range(5000):
        u = c.update(0.0, 0.0, 0.0, -0.001, 0.0)     # 1 mm behind, the axis cannot move
    assert u == 200.0
    integral = c.signals()[2]
    assert abs(integral) < 2 * 200.0
    u = c.update(0.0, 0.0, 0.0, 0.0, 0.001)          # now moving towards the target too fast
    assert u < 200.0

    free = CascadeAxis(NOMINAL, g, 2e-4, force_limit_N=1e12)   # no limit: the integral winds up
    for _ in range(5000):
        free.update(0.0, 0.0, 0.0, -0.001, 0.0)
    assert free.signals()[2] > 100 * abs(integral)


def test_closed_loop_on_the_nominal_trajectory():
    """The baseline tracks the nominal trajectory to a few um with d = 30 N and settles after it."""
    setup = prepare(RunConfig(controller="cascade", duration_s=3.5))
    mem = MemorySink()
    result = run(setup, [mem])
    report = result.to_json()
    assert result.status == "ok" and result.periods == 17500
    for axis, m in report["axes"].items():
        assert m["max_abs_error_m"] < 5e-6
        assert m["mean_abs_error_m"] < 0.5e-6
        assert m["max_abs_current_A"] < 3.0
        settled = mem["time_s"] > 3.0                 # 0.4 s after the trajectory ends
        assert np.abs(mem[f"{axis}/error_m"][settled]).max() < 0.3e-6
