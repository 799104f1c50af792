"""The command line, run as a user runs it: in a subprocess."""

from __future__ import annotations

import json

import pytest
from helpers import run_cli

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses

AXIS_KEYS = {"max_abs_error_m", "mean_abs_error_m", "rms_error_m", "table_max_abs_error_m",
             "table_mean_abs_error_m", "input_std_N"}


def test_cascade_run_writes_metrics(tmp_path):
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "cascade", "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(out.read_text())
    assert metrics["controller"] == "cascade" and metrics["trajectory"] == "nominal"
    assert metrics["duration_s"] == pytest.approx(2.6) and metrics["status"] == "ok"
    for axis in ("x1", "x2"):
        assert AXIS_KEYS <= set(metrics["axes"][axis])
        assert 0 < metrics["axes"][axis]["max_abs_error_m"] < 5e-6
    # the summary prints the same numbers in um
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("x1"))
    assert float(line.split()[1]) == pytest.approx(metrics["axes"]["x1"]["max_abs_error_m"] * 1e6, abs=1e-4)


def test_same_command_same_numbers(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for out in (a, b):
        assert run_cli("--duration", "0.5", "--seed", "3", "--metrics-json", str(out)).returncode == 0
    assert json.loads(a.read_text()) == json.loads(b.read_text())


def test_main_command_runs_asmcu_in_paper_sim(tmp_path):
    """`python -m twin.run --controller asmcu` with no other option is the Table 4 scenario."""
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "asmcu", "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    m = json.loads(out.read_text())
    assert (m["controller"], m["scenario"], m["trajectory"], m["preset"], m["profile"]) == \
        ("asmcu", "paper-sim", "nominal", "sim", "ideal")
    assert m["disturbance_N"] == [30.0, 30.0]
    assert m["readings"] == {"reference_input": "nominal", "switching_factor": 3.0}


def test_readings_on_the_command_line(tmp_path):
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "smcu", "--duration", "0.3", "--reference-input", "literal",
                   "--switching-factor", "1", "--preset", "experiment", "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    m = json.loads(out.read_text())
    assert m["readings"] == {"reference_input": "literal", "switching_factor": 1.0} and m["preset"] == "experiment"


def test_describe_prints_table_1_next_to_the_model():
    proc = run_cli("--describe")
    assert proc.returncode == 0, proc.stderr
    assert "88.0800" in proc.stdout and "97.9000" in proc.stdout and "+0.00%" in proc.stdout
    rows = {tuple(line.split()[:2]): line.split()[2:] for line in proc.stdout.splitlines()}
    for axis, electrical in (("x1", ("140.0000", "10.0000", "0.4300")), ("x2", ("200.0000", "15.0000", "0.4500"))):
        for quantity, table_1 in zip(("KE", "Z", "Pf"), electrical):   # Table 1's motor data, model and paper
            assert rows[(axis, quantity)][-3:] == [table_1, table_1, "+0.00%"], rows[(axis, quantity)]


def test_the_summary_names_the_model_and_the_parameter_file(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text("[smc]\nkbar = 5000.0\n")
    proc = run_cli("--duration", "0.01", "--params", str(mine))
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.splitlines()[1]
    assert "models/feed_drive_xy.xml (sha256 " in line and f"parameters {mine} on the shipped file" in line


def test_duration_longer_than_the_trajectory_holds_the_end(tmp_path):
    out = tmp_path / "m.json"
    proc = run_cli("--trajectory", "high-speed", "--duration", "2.0", "--disturbance", "10,20",
                   "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(out.read_text())
    assert metrics["simulated_s"] == pytest.approx(2.0) and metrics["disturbance_N"] == [10.0, 20.0]


def test_csv_trajectory(tmp_path):
    csv = tmp_path / "line.csv"
    rows = ["t,x1,x2"] + [f"{k * 1e-3:.3f},{0.01 * (k * 1e-3) ** 3:.12g},0" for k in range(501)]
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "m.json"
    proc = run_cli("--trajectory", str(csv), "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["trajectory"] == str(csv)


def test_trajectory_beyond_travel_is_refused(tmp_path):
    csv = tmp_path / "far.csv"
    csv.write_text("t,x1,x2\n" + "".join(f"{k * 1e-3:.3f},{k * 1e-3:.4f},0\n" for k in range(301)))
    proc = run_cli("--trajectory", str(csv))
    assert proc.returncode == 2 and "beyond its travel" in proc.stderr


@pytest.mark.parametrize(("value", "forces"), [("-30,-20", [-30.0, -20.0]), ("-1.5e1", [-15.0, -15.0]),
                                               ("30,-20", [30.0, -20.0]), ("-.5,-2e-1", [-0.5, -0.2])])
def test_a_disturbance_may_start_with_a_negative_force(tmp_path, value, forces):
    out = tmp_path / "m.json"
    proc = run_cli("--duration", "0.01", "--disturbance", value, "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["disturbance_N"] == forces
