"""The simulated plant behaves as eq. (3) says: identification, coupling, stiction, disturbance."""

from __future__ import annotations

import numpy as np
import pytest

from twin.identify import default_excitation, fit_eq3, open_loop
from twin.plant.feed_drive import AXES, FeedDrive
from twin.sim.params import load_params
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run


def _open_loop(plant: FeedDrive, force_N, duration_s: float, disturbance_N=(0.0, 0.0)):
    kmu = [load_params().plant[a].Kmu for a in AXES]
    r = open_loop(plant, force_N, duration_s, kmu, disturbance_N)
    return r.t_s, r.force_N, r.pos_m, r.vel_m_s, r.acc_m_s2


def test_least_squares_identification_recovers_table_1():
    """A fit of u = Je*xdd + Be*xd + L*sign(xd) to an open-loop run gives Table 1 within 1 %."""
    plant = FeedDrive()
    run_ = open_loop(plant, default_excitation, 4.0, [load_params().plant[a].Kmu for a in AXES])
    assert np.abs(run_.pos_m).max() < 0.15
    fitted = fit_eq3(run_)
    for axis, n in load_params().plant.items():
        assert fitted[axis]["used"] > 0.8
        assert fitted[axis]["Je"] == pytest.approx(n.Je, rel=0.01)
        assert fitted[axis]["Be"] == pytest.approx(n.Be, rel=0.01)
        assert fitted[axis]["L"] == pytest.approx(n.L, rel=0.01)


def test_screw_coupling_slips_less_than_1_nm_at_200_mm_s():
    """|x - p/(2 pi) theta| stays below 1 nm over the 200 mm/s trajectory in closed loop."""
    setup = prepare(RunConfig(controller="cascade", trajectory="high-speed"))
    mem = MemorySink()
    result = run(setup, [mem])
    assert result.status == "ok"
    for axis in AXES:
        assert np.abs(mem[f"{axis}/ref/vel_m_s"]).max() == pytest.approx(0.2, rel=1e-3)
        assert np.abs(mem[f"{axis}/table/vel_m_s"]).max() > 0.19
        slip = np.abs(mem[f"{axis}/table/pos_m"] - mem[f"{axis}/meas/pos_m"]).max()
        assert slip < 1e-9


@pytest.mark.parametrize("fraction", [0.6, 0.999])
def test_coulomb_friction_holds_exactly_below_breakaway(fraction):
    """A constant force below L holds the axis as eq. (3)'s set-valued friction does: over 2 s the
    table and the encoder move less than 1 nm and the encoder's velocity is exactly 0 throughout."""
    plant = FeedDrive()
    coulomb = np.array([p.L for p in plant.params])
    plant.reset()
    plant.set_current(fraction * coulomb / np.array([p.Kmu for p in plant.params]))
    for _ in range(round(2.0 / plant.timestep_s) // 100):
        plant.step(100)
        assert plant.encoder_velocities() == [0.0, 0.0]
    assert np.abs(plant.table_positions()).max() < 1e-9
    assert np.abs(plant.encoder_positions()).max() < 1e-9


@pytest.mark.parametrize("fraction", [1.001, 1.02])
def test_coulomb_friction_breaks_away_above_it(fraction):
    """Above L the table accelerates; its steady force balance is L + Be*v."""
    plant = FeedDrive()
    coulomb = np.array([p.L for p in plant.params])
    _, _, x, xd, _ = _open_loop(plant, lambda t: fraction * coulomb, 1.0)
    assert np.all(x[-1] > 0.0)
    be = np.array([p.Be for p in plant.params])
    np.testing.assert_allclose(xd[-1], (fraction - 1.0) * coulomb / be, rtol=0.02)   # terminal velocity


def test_disturbance_opposes_positive_drive_force():
    """Eq. (3): u = ... + d, so with no current a disturbance d > L pushes the axis negative."""
    plant = FeedDrive()
    coulomb = np.array([p.L for p in plant.params])
    _, _, x, _, _ = _open_loop(plant, lambda t: np.zeros(2), 0.2, disturbance_N=tuple(coulomb + 50.0))
    assert np.all(x[-1] < -1e-4)
    _, _, x, _, _ = _open_loop(plant, lambda t: np.zeros(2), 0.2, disturbance_N=(30.0, 30.0))
    assert np.abs(x[-1]).max() < 1e-8   # the paper's 30 N is below breakaway on both axes
