"""Open-loop runs: ``python -m twin.run --controller open-loop --excitation FILE.csv``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO, run_cli

from control import OPEN_LOOP, OpenLoopAxis
from twin.errors import ExcitationError, ParameterError
from twin.reference.excitation import load_excitation
from twin.sim.loop import CONTROL_PERIOD_S
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run

LIMITS = (10.0, 10.0)


def _write(tmp_path, text, name="ex.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


# Times off the period grid, two rows inside one period, a row 1e-15 s before a period boundary (as
# times summed up row by row land; it counts from period 3), a row past the last period.
PROFILE = """t,i1,i2
0,0.8,0.1
0.00031,-0.2,0.35
0.000599999999999999,0.5,-0.3
0.00105,1.5,0.0
0.00112,-1.0,2.0
0.002,0.0,-0.4
0.0113,0.25,0.0
0.02,0,0
"""


def _zoh_by_hand(t_rows, currents, n):
    """The current of period k: the last row with t <= k*T (rounded times count from the period they reach)."""
    out = []
    for k in range(n):
        rows = [j for j, t in enumerate(t_rows) if t <= k * CONTROL_PERIOD_S + 1e-12]
        out.append(currents[rows[-1]])
    return np.array(out)


def test_the_applied_current_is_the_files(tmp_path):
    """The drive applies the file's current in every period (to round-off), the zero-order hold of its
    rows at t_k = k*T; the reference holds at home, so the errors are the displacements; the run lasts
    the last row's time; there is no disturbance."""
    path = _write(tmp_path, PROFILE)
    setup = prepare(RunConfig(controller=OPEN_LOOP, excitation=path))
    assert setup.duration_s == 0.02 and setup.disturbance_N == (0.0, 0.0) and setup.trajectory.name == "home"
    sink = MemorySink()
    result = run(setup, [sink])
    report = result.to_json()
    assert result.status == "ok" and result.periods == 100
    assert report["controller"] == "open-loop" and report["excitation"]["sha256"] == setup.excitation.sha256
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    expected = _zoh_by_hand(rows[:, 0].tolist(), rows[:, 1:].tolist(), result.periods)
    np.testing.assert_array_equal(setup.excitation.per_period(result.periods, CONTROL_PERIOD_S), expected)
    assert expected[3].tolist() == [0.5, -0.3] and expected[2].tolist() == [-0.2, 0.35]   # the row just before 3 T
    for k, axis in enumerate(("x1", "x2")):
        np.testing.assert_allclose(sink[f"{axis}/current_A"], expected[:, k], rtol=1e-15, atol=0.0)
        np.testing.assert_array_equal(sink[f"{axis}/ctrl/current_cmd_A"], expected[:, k])
        assert np.all(sink[f"{axis}/ref/pos_m"] == 0.0)
        np.testing.assert_array_equal(sink[f"{axis}/error_m"], -sink[f"{axis}/meas/pos_m"])


def test_open_loop_physics_break_away(tmp_path):
    """1 A on x1 (124.8 N) exceeds its 45.5 N friction and the axis moves forward as eq. (3) says;
    0.2 A on x2 (40 N < 54.8 N) leaves its rotor at rest to round-off (the table moves by the stiff screw
    equality's pm of compliance). A held row past the end of the file keeps acting."""
    path = _write(tmp_path, "t,i1,i2\n0,1.0,0.2\n0.05,1.0,0.2\n")
    sink = MemorySink()
    result = run(prepare(RunConfig(controller=OPEN_LOOP, excitation=path, duration_s=0.1)), [sink])
    assert result.status == "ok" and result.periods == 500
    x1 = sink["x1/table/pos_m"]
    assert np.all(np.diff(x1[1:]) > 0)
    assert np.abs(sink["x2/meas/pos_m"]).max() < 1e-18 and np.abs(sink["x2/table/pos_m"]).max() < 1e-10
    np.testing.assert_array_equal(sink["x1/current_A"][-1], 1.0)
    # eq. (3) with the model's Je, Be, L: x(t) = (F - L)/Be * (t - Je/Be (1 - exp(-Be t/Je)))
    je, be, force = 88.08, 467.2, 124.76 - 45.5
    t = 0.1
    assert x1[-1] == pytest.approx(force / be * (t - je / be * (1 - np.exp(-be * t / je))), rel=0.02)


def test_a_trajectory_and_a_duration_override_the_defaults(tmp_path):
    path = _write(tmp_path, PROFILE)
    setup = prepare(RunConfig(controller=OPEN_LOOP, excitation=path, trajectory="nominal", duration_s=0.05,
                              disturbance_N=(5.0, 5.0)))
    assert setup.trajectory.name == "nominal" and setup.duration_s == 0.05 and setup.disturbance_N == (5.0, 5.0)


@pytest.mark.parametrize(("text", "message"), [
    ("", "empty excitation file (expected a header t,i1,i2)"),
    ("t,i1\n0,1\n0.1,0\n", "missing column 'i2'"),
    ("t,i1,i2,i3\n0,1,0,0\n0.1,0,0,0\n", "unknown column 'i3'"),
    ("t,i1,i1\n0,1,0\n0.1,0,0\n", "appears twice"),
    ("t,i1,i2\n0,1,0\n0.1,0\n", "line 3 has 2 values, the header has 3"),
    ("t,i1,i2\n0,1,zero\n0.1,0,0\n", "line 2 has a value that is not a number"),
    ("t,i1,i2\n0,nan,0\n0.1,0,0\n", "i1 is nan (NaN and Inf are not allowed)"),
    ("t,i1,i2\n0,0,0\n0.1,0,inf\n", "i2 is inf"),
    ("t,i1,i2\n0,0,0\n", "1 row; an excitation needs at least two"),
    ("t,i1,i2\n0.01,0,0\n0.1,0,0\n", "time must start at 0 s"),
    ("t,i1,i2\n0,0,0\n0.2,1,0\n0.1,0,0\n", "time is not strictly increasing at line 4"),
    ("t,i1,i2\n0,0,0\n0.1,1,0\n0.1,0,0\n", "not strictly increasing at line 4 (t = 0.1 s repeated)"),
    ("t,i1,i2\n0,0,0\n0.00001,0,0\n", "before one control period"),
    ("t,i1,i2\n0,0,0\n0.1,0,-10.5\n", "line 3: i2 = -10.5 A is beyond the current limit of axis x2 (+-10 A"),
])
def test_bad_files_are_refused_with_one_line(tmp_path, text, message):
    with pytest.raises(ExcitationError) as exc:
        load_excitation(_write(tmp_path, text), LIMITS)
    assert message in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize(("text", "message"), [
    (None, "cannot read excitation file (No such file or directory)"),
    ("t,i1,i2\n", "0 rows; an excitation needs at least two"),
    ("time,i1,i2\n0,0,0\n0.1,0,0\n", "unknown column 'time'"),
    ("t,i1,i2\n0,1,x\n0.1,0,0\n", "not a number"),
    ("t,i1,i2\n0,0,0\n0.1,inf,0\n", "NaN and Inf are not allowed"),
    ("t,i1,i2\n0,0,0\n0.1,0,0\n0.05,0,0\n", "time is not strictly increasing at line 4"),
    ("t,i1,i2\n1,0,0\n2,0,0\n", "time must start at 0 s"),
    ("t,i1,i2\n0,12,0\n0.1,0,0\n", "i1 = 12 A is beyond the current limit of axis x1"),
])
def test_bad_files_through_the_cli(tmp_path, text, message):
    """Through the real command: one line naming the file and the problem, exit 2, nothing written."""
    path = tmp_path / "ex.csv" if text is None else _write(tmp_path, text)
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "open-loop", "--excitation", str(path), "--metrics-json", str(out))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert message in proc.stderr and str(path) in proc.stderr
    assert not out.exists() and proc.stdout == ""


@pytest.mark.parametrize(("args", "message"), [
    (["--controller", "open-loop"], "--controller open-loop needs --excitation FILE.csv"),
    (["--controller", "cascade", "--excitation", "ex.csv"], "--excitation drives the axes open loop"),
    (["--excitation", "ex.csv"], "it needs --controller open-loop"),
])
def test_excitation_and_open_loop_go_together(tmp_path, args, message):
    proc = run_cli(*args, "--metrics-json", str(tmp_path / "m.json"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and message in proc.stderr
    assert not (tmp_path / "m.json").exists()


@pytest.mark.slow
def test_outputs_never_overwrite_the_excitation(tmp_path):
    path = _write(tmp_path, PROFILE)
    before = path.read_bytes()
    for option in ("--metrics-json", "--mcap", "--rrd"):
        proc = run_cli("--controller", "open-loop", "--excitation", str(path), option, str(path))
        assert proc.returncode == 2 and "the input file of --excitation" in proc.stderr, proc.stderr
        assert proc.stderr.count("\n") == 1 and path.read_bytes() == before


@pytest.mark.slow
def test_open_loop_run_through_the_cli(tmp_path):
    path = _write(tmp_path, PROFILE)
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "open-loop", "--excitation", str(path), "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("open-loop in paper-sim on 'home', 0.020 s simulated, d = 0, 0 N")
    metrics = json.loads(out.read_text())
    assert metrics["controller"] == "open-loop" and metrics["duration_s"] == 0.02
    assert metrics["excitation"]["path"] == str(path)
    # the 1.5 A row at 1.05 ms is followed by another within the same period: it never applies
    assert metrics["axes"]["x1"]["max_abs_current_A"] == 1.0 and metrics["axes"]["x2"]["max_abs_current_A"] == 2.0


def test_sweeps_and_batches_refuse_the_open_loop(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "twin.sweep", "--controller", "open-loop", "--vary", "inertia=1",
                           "--out", str(tmp_path / "s.csv")], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "invalid choice: 'open-loop'" in proc.stderr
    with pytest.raises(ParameterError, match="needs an excitation file"):
        prepare(RunConfig(controller=OPEN_LOOP))
    with pytest.raises(ParameterError, match="needs the open-loop controller"):
        prepare(RunConfig(controller="asmcu", excitation=_write(tmp_path, PROFILE)))


def test_the_open_loop_axis_holds_and_resets():
    law = OpenLoopAxis(np.array([[0.0, 1.0], [0.0004, -2.0], [0.001, 3.0]]), 1, 100.0, 2e-4)
    forces = [law.update(0.0, 0.0, 0.0, 0.0, 0.0) for _ in range(8)]
    assert forces == [100.0, 100.0, -200.0, -200.0, -200.0, 300.0, 300.0, 300.0]
    law.reset()
    assert law.update(0.0, 0.0, 0.0, 0.0, 0.0) == 100.0 and law.signals() == (1.0,)


def test_an_open_loop_move_beyond_the_following_error_bound_runs_on(tmp_path):
    """An open loop's error is a displacement: a 70 mm move is not a lost loop (closed loops stop at 10 mm)."""
    path = _write(tmp_path, "t,i1,i2\n0,1.5,0\n0.4,1.5,0\n")
    result = run(prepare(RunConfig(controller=OPEN_LOOP, excitation=path)))
    report = result.to_json()
    assert result.status == "ok", result.message
    assert report["axes"]["x1"]["max_abs_error_m"] > 0.05


def test_the_end_stops_hold_the_carriages(tmp_path):
    """Full current into the end of travel: the carriages stop at their joint ranges (within 0.2 mm)."""
    path = _write(tmp_path, "t,i1,i2\n0,9.99,9.99\n1.5,9.99,9.99\n")
    sink = MemorySink()
    result = run(prepare(RunConfig(controller=OPEN_LOOP, excitation=path)), [sink])
    assert result.status == "ok"
    for axis, stop in (("x1", 0.2), ("x2", 0.15)):
        assert stop < np.abs(sink[f"{axis}/table/pos_m"]).max() < stop + 2e-4
