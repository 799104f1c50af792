"""The shipped MJCF: contract, Table 1 lumped parameters, the stacked split, numerics."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S, FeedDrive, physics_substeps
from twin.sim.params import load_params

MODELS = sorted((Path(__file__).resolve().parent.parent / "models").glob("*.xml"))


def test_contract_names_and_types(plant: FeedDrive):
    """The public names exist with the documented kinds."""
    m = plant.model
    for i in (1, 2):
        assert m.joint(f"x{i}").type == mujoco.mjtJoint.mjJNT_SLIDE
        assert m.joint(f"rotor{i}").type == mujoco.mjtJoint.mjJNT_HINGE
        assert m.tendon(f"screw{i}").id >= 0
        assert m.eq(f"screw{i}").type == mujoco.mjtEq.mjEQ_TENDON
        act = m.actuator(f"motor{i}")
        assert act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.trnid[0] == m.joint(f"rotor{i}").id
        assert act.ctrllimited and act.ctrlrange[0] == -10.0 and act.ctrlrange[1] == 10.0


def test_lumped_parameters_are_table_1(plant: FeedDrive):
    """Je, Be, L, Kmu derived from the compiled model equal Table 1 (eq. 3)."""
    nominal = load_params().plant
    for p in plant.params:
        n = nominal[p.name]
        for got, want in ((p.Je, n.Je), (p.Be, n.Be), (p.L, n.L), (p.Kmu, n.Kmu)):
            assert got == pytest.approx(want, rel=1e-9)
    # KE follows from the motor's back-EMF constant and the lead, as Kmu from kt and the lead
    electrical = {"x1": (140.0, 10.0, 0.43), "x2": (200.0, 15.0, 0.45)}
    for p in plant.params:
        assert (p.KE, p.Z, p.Pf) == pytest.approx(electrical[p.name], rel=1e-9)
        assert p.lead_m == pytest.approx(0.01, rel=1e-12)


def test_stacking_split(plant: FeedDrive):
    """Axis 1 carries axis 2 (more moving mass), yet Je1 < Je2 through the larger rotor of motor 2.

    Je = n*(2*pi/p)^2 + m, with n the rotor inertia about its hinge and m the mass on the slide.
    """
    m = plant.model
    je = {}
    for i, p in enumerate(plant.params, start=1):
        slide, rotor = m.joint(p.name), m.joint(f"rotor{i}")
        mass = m.body_subtreemass[slide.bodyid[0]]
        axis = int(np.argmax(np.abs(rotor.axis)))
        n = m.body_inertia[rotor.bodyid[0]][axis]
        je[p.name] = (n * (2 * math.pi / p.lead_m) ** 2 + mass, n, mass)
        assert je[p.name][0] == pytest.approx(p.Je, rel=1e-9)
    assert je["x1"][2] == pytest.approx(31.5) and je["x2"][2] == pytest.approx(12.0)
    assert je["x1"][2] > je["x2"][2] and je["x1"][1] < je["x2"][1]
    assert je["x1"][0] < je["x2"][0]


def test_numerics_and_collisions(plant: FeedDrive):
    """Contacts off, implicitfast, NoSlip, and the 0.2 ms period is a whole number of physics steps."""
    m = plant.model
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert physics_substeps(plant.timestep_s, CONTROL_PERIOD_S) == 4
    assert m.opt.noslip_iterations >= 5     # exact Coulomb stick (docs/model.md)


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_every_model_steps_without_warnings(path):
    """Each model under models/ loads as a feed drive and steps 1 s of random currents cleanly."""
    drive = FeedDrive(path)
    rng = np.random.default_rng(0)
    for _ in range(50):
        drive.set_current(rng.uniform(-3.0, 3.0, size=len(AXES)))
        drive.step(100)
    assert drive.warnings() == []
    assert all(math.isfinite(x) for x in drive.table_positions())


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_every_model_is_plain_xml(path):
    """Every shipped MJCF parses as standard XML (no '--' inside a comment): the fitted-model and
    variant writers edit it with xml.etree, not only MuJoCo's lenient parser."""
    import xml.etree.ElementTree as ET
    ET.parse(path)
