"""The energy metrics of a run (eqs. 27-31) against the recorded signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.plant.feed_drive import FeedDrive
from twin.sim.energy import motion_power_W
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run


@pytest.fixture(scope="module")
def ideal_run():
    mem = MemorySink()
    report = run(prepare(RunConfig(controller="asmcu")), [mem]).to_json()
    return report, mem


def test_energy_metrics_equal_the_integrals_of_the_recorded_signals(ideal_run):
    report, mem = ideal_run
    nominal = {p.name: p for p in FeedDrive().params}
    total = 0.0
    for axis in ("x1", "x2"):
        p = nominal[axis]
        i, v = mem[f"{axis}/current_A"], mem[f"{axis}/table/vel_m_s"]
        vr, ar = mem[f"{axis}/ref/vel_m_s"], mem[f"{axis}/ref/acc_m_s2"]
        power = math.sqrt(3) * p.Pf * (i * p.Z + p.KE * v) * i
        m = report["axes"][axis]
        assert m["energy_electrical_J"] == pytest.approx(power.sum() * 2e-4, rel=1e-9)
        assert m["energy_no_regen_J"] == pytest.approx(np.maximum(power, 0).sum() * 2e-4, rel=1e-9)
        assert m["energy_motion_J"] == pytest.approx(motion_power_W(p, vr, ar).sum() * 2e-4, rel=1e-9)
        assert m["energy_no_regen_J"] >= m["energy_electrical_J"]
        total += m["energy_electrical_J"]
    assert report["energy_electrical_J"] == pytest.approx(total, rel=1e-12)


def test_without_disturbance_the_current_is_what_the_motion_needs():
    """With d = 0 and close tracking, the applied current is eq. (29)'s, so eqs. (28) and (31) agree."""
    report = run(prepare(RunConfig(controller="cascade", disturbance_N=(0.0, 0.0)))).to_json()
    for axis in ("x1", "x2"):
        m = report["axes"][axis]
        assert m["energy_electrical_J"] == pytest.approx(m["energy_motion_J"], rel=0.02)


def test_the_disturbance_costs_energy(ideal_run):
    """d = 30 N opposes the drive: the electrical energy exceeds the motion's own (eq. 29 has no d)."""
    report, _ = ideal_run
    for axis in ("x1", "x2"):
        assert report["axes"][axis]["energy_electrical_J"] > report["axes"][axis]["energy_motion_J"]
