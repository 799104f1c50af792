"""The machine model (models/feed_drive_xy_machine.xml): Table 1 from its rigid part, its elements, friction
that holds and breaks away, every controller closing the loop on it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import run_cli

from control import CONTROLLERS
from twin.errors import ParameterError
from twin.plant.feed_drive import COGGING, LUGRE_BRISTLE, LUGRE_LEVELS, FeedDrive, passive_elements
from twin.plant.model_files import MACHINE_MODEL as MACHINE
from twin.reference.scenarios import SCENARIOS
from twin.sim.batch import run_batch
from twin.sim.params import load_params
from twin.sim.simulation import RunConfig, prepare, run


@pytest.fixture(scope="module")
def machine() -> FeedDrive:
    return FeedDrive(MACHINE)


def test_lumped_parameters_of_the_rigid_part_are_table_1(machine):
    for p in machine.params:
        nominal = load_params().plant[p.name]
        for key in ("Je", "Be", "L", "Kmu"):
            assert getattr(p, key) == pytest.approx(getattr(nominal, key), rel=1e-9), (p.name, key)


def test_machine_elements(machine):
    """Compliant screws, LuGre guideways, cogging and nut torque on the rotors, a current-loop filter."""
    m = machine.model
    for i in (1, 2):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"screw{i}") < 0
        assert 1e8 <= m.tendon_stiffness[m.tendon(f"screw{i}").id] <= 4e8          # 100-400 N/um
        motor = m.actuator(f"motor{i}")
        assert motor.dyntype[0] == mujoco.mjtDyn.mjDYN_FILTEREXACT
        assert 1.0 / (2 * np.pi * 2000) <= motor.dynprm[0] <= 1.0 / (2 * np.pi * 1000)   # 1-2 kHz
    by_name = {e.name: e for e in passive_elements(m)}
    for axis, i in (("x1", 1), ("x2", 2)):
        sigma0, _sigma1, coulomb, static, stribeck = by_name[f"guideway{i}"].lugre
        assert by_name[f"guideway{i}"].joint == axis
        assert 1.2 <= static / coulomb <= 1.5 and 1e-3 <= stribeck <= 1e-2
        assert coulomb / sigma0 < 1e-6                                     # sub-um pre-sliding
        assert by_name[f"cogging{i}"].cogging[1] == 24 and by_name[f"nut{i}"].cogging[1] == 1


def test_lugre_layout_of_the_compiled_dcmotor():
    """The compiled arrays the twin reads LuGre and cogging from (MuJoCo 4.0's layout) hold what the MJCF says."""
    m = mujoco.MjModel.from_xml_string("""<mujoco><worldbody><body><joint name="j" type="slide"/>
        <geom size="0.1" mass="1"/></body></worldbody><actuator>
        <dcmotor name="f" joint="j" input="none" resistance="1" motorconst="0" lugre="1e6 20 3 4 0.01"
                 cogging="0.5 6 0.25"/></actuator></mujoco>""")
    assert tuple(m.actuator_dynprm[0][LUGRE_BRISTLE]) == (1e6, 20.0)
    assert tuple(m.actuator_biasprm[0][LUGRE_LEVELS]) == (3.0, 4.0, 0.01)
    assert tuple(m.actuator_biasprm[0][COGGING]) == (0.5, 6.0, 0.25)


@pytest.mark.parametrize("fraction", [0.6, 0.9])
def test_machine_holds_below_breakaway(machine, fraction):
    """Below L the axis deflects by its pre-sliding and then stays put: < 1 nm in 2 s, velocity exactly 0."""
    L = np.array([p.L for p in machine.params])
    machine.reset()
    machine.set_current(fraction * L / np.array([p.Kmu for p in machine.params]))
    machine.step(round(0.2 / machine.timestep_s))
    encoder, table = machine.encoder_positions(), machine.table_positions()
    assert np.abs(encoder).max() < 2e-6                                  # pre-sliding: bristles and screw
    for _ in range(round(2.0 / machine.timestep_s) // 200):
        machine.step(200)
        assert machine.encoder_velocities() == [0.0, 0.0]
    assert np.abs(np.subtract(machine.encoder_positions(), encoder)).max() < 1e-9
    assert np.abs(np.subtract(machine.table_positions(), table)).max() < 1e-9


def test_machine_breaks_away_above_static_friction(machine):
    """Above the static level (screw Coulomb + guideway static) both axes slide, on average (cogging and
    the nut's torque ripple the speed) at (F - L)/Be."""
    L = np.array([p.L for p in machine.params])
    force = 1.2 * L
    machine.reset()
    machine.set_current(force / np.array([p.Kmu for p in machine.params]))
    machine.step(round(1.0 / machine.timestep_s))
    start = np.array(machine.encoder_positions())
    machine.step(round(0.5 / machine.timestep_s))
    v = (np.array(machine.encoder_positions()) - start) / 0.5
    be = np.array([p.Be for p in machine.params])
    np.testing.assert_allclose(v, (force - L) / be, rtol=0.05)


@pytest.mark.parametrize(("controller", "scenario"), [(c, s) for c in CONTROLLERS for s in SCENARIOS])
def test_every_controller_and_scenario_closes_the_loop_on_the_machine(controller, scenario):
    """Every controller runs every scenario on the machine model and keeps tracking; the table's true error
    (after the compliance) differs from the encoder's. ASMCIG's lambda = 2000 chatters on x1 in the
    experiment, to 5 um, with the current at the drive's limit in about a third of the periods: that run
    is reported ``saturated`` (docs/model.md), not ok."""
    result = run(prepare(RunConfig(controller=controller, scenario=scenario, model=MACHINE, duration_s=1.0)))
    report = result.to_json()
    chatters = (controller, scenario) == ("asmcig", "paper-experiment")
    assert result.status == ("saturated" if chatters else "ok"), result.message
    assert (result.axes["x1"].saturated_fraction > 0.2) == chatters
    for axis in report["axes"].values():
        assert axis["max_abs_error_m"] < 1e-5
        assert axis["table_max_abs_error_m"] != axis["max_abs_error_m"]


def test_friction_factor_scales_lugre_and_batches_match_single_runs():
    """friction=1.2 scales the guideways' LuGre levels with the frictionloss (L x 1.2), stiffness=0.5 the
    screws' axial stiffness, and a batched variant of the machine model gives its single run's metrics bit
    for bit."""
    config = RunConfig(controller="asmcu", model=MACHINE, duration_s=0.3,
                       variation=(("friction", 1.2), ("stiffness", 0.5)))
    setup = prepare(config)
    for p, nominal in zip(setup.plant.params, FeedDrive(MACHINE).params):
        assert p.L == pytest.approx(1.2 * nominal.L, rel=1e-12)
    np.testing.assert_allclose(setup.plant.model.tendon_stiffness, 0.5 * FeedDrive(MACHINE).model.tendon_stiffness)
    single = run(setup)
    (batched,) = run_batch([config])
    assert batched.ok
    assert batched == single


def test_describe_lists_the_machine_elements():
    proc = run_cli("--describe", "--model", str(MACHINE))
    assert proc.returncode == 0, proc.stderr
    for text in ("axially compliant: 150 N/um", "current loop: first order, 106.1 us (1500 Hz)",
                 "LuGre 'guideway1' on x1: Coulomb 20 N, static 26 N", "cogging 'nut2' on rotor2"):
        assert text in proc.stdout


@pytest.mark.parametrize("trajectory", ["high-speed", "circle"])
def test_machine_runs_the_other_trajectories(trajectory):
    result = run(prepare(RunConfig(controller="asmcu", model=MACHINE, trajectory=trajectory, duration_s=1.0)))
    assert result.status == "ok", result.message


def test_stiffness_factor_is_refused_on_a_rigid_screw():
    with pytest.raises(ParameterError, match="compliant screws"):
        prepare(RunConfig(variation=(("stiffness", 0.5),)))
