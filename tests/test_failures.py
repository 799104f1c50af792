"""Failure paths of a run: divergence, interrupts, bad outputs, numerically impossible parameters."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import REPO, model_variant, run_cli
from control import DEFAULT_PARAMS_FILE, AxisController, Controller
from twin.drive import Drive
from twin.errors import ModelError, ParameterError
from twin.loop import run_closed_loop
from twin.params import load_params
from twin.plant import FeedDrive
from twin.profiles import SensingProfile
from twin.sensors import Encoder
from twin.trajectory import get_trajectory


def _params(tmp_path, old, new):
    text = DEFAULT_PARAMS_FILE.read_text()
    assert old in text
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_blown_up_controller_stops_the_run_with_a_failure_status(tmp_path):
    """A 1 MHz velocity loop goes unstable: the run stops, says when and why, and still writes
    its metrics, marked diverged, and exits 1."""
    params = _params(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 1e6")
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "cascade", "--params", str(params), "--metrics-json", str(out))
    assert proc.returncode == 1
    assert "simulation diverged at t = " in proc.stderr and "Traceback" not in proc.stderr
    metrics = json.loads(out.read_text())
    assert metrics["status"] == "diverged" and 0 < metrics["simulated_s"] < 0.5


class _Push(AxisController):
    """A broken controller: full force in one direction, whatever the error."""

    def reset(self) -> None:
        pass

    def update(self, x_r, v_r, a_r, x, v) -> float:
        return 400.0


def test_a_lost_loop_is_not_reported_ok():
    """When the axis runs away (error beyond 10 mm) the run stops, diverged, with the time."""
    plant = FeedDrive()
    drive = Drive([124.76, 200.22], [p.current_limit_A for p in plant.params])
    sensor = Encoder(SensingProfile(), [0.01, 0.01], 2e-4, np.random.default_rng(0))
    result = run_closed_loop(plant, Controller("push", {"x1": _Push(), "x2": _Push()}), drive, sensor,
                             get_trajectory("nominal"), 2.0, (0.0, 0.0), [])
    assert result.status == "diverged" and "the loop is lost" in result.message
    assert 0.05 < result.steps * 2e-4 < 1.0


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signals_end_the_run_cleanly(tmp_path, sig, status):
    out = tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "120", "--metrics-json", str(out)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr and "interrupted by" in stderr
    metrics = json.loads(out.read_text())
    assert metrics["status"] == "interrupted" and 0 < metrics["simulated_s"] < 120
    assert metrics["axes"]["x1"]["max_abs_error_m"] > 0


def test_too_short_a_duration_is_refused():
    proc = run_cli("--duration", "0.0001")
    assert proc.returncode == 2 and "at least one control period" in proc.stderr


def test_metrics_json_is_strict_json(tmp_path):
    out = tmp_path / "m.json"
    assert run_cli("--duration", "0.01", "--metrics-json", str(out)).returncode == 0
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert (os.stat(out).st_mode & 0o644) == 0o644


def test_metrics_json_through_a_symlink_writes_the_target(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert run_cli("--duration", "0.01", "--metrics-json", str(link)).returncode == 0
    assert link.is_symlink() and json.loads(target.read_text())["status"] == "ok"


def test_metrics_path_is_checked_before_the_run(tmp_path):
    start = time.perf_counter()
    proc = run_cli("--duration", "100", "--metrics-json", str(tmp_path))
    assert proc.returncode == 2 and "is a directory" in proc.stderr
    assert time.perf_counter() - start < 30      # refused before simulating 100 s


def test_kbar_that_overflows_cosh_is_refused(tmp_path):
    with pytest.raises(ParameterError, match=r"kbar\*e_max = .* overflows cosh"):
        load_params(_params(tmp_path, "kbar = 1.3169578969e5", "kbar = 1e10"))


def test_timestep_that_does_not_divide_the_period_is_refused_at_load(tmp_path):
    def edit(root):
        root.find("option").set("timestep", "0.00015")
    path = model_variant(tmp_path, edit)
    with pytest.raises(ModelError, match=r"not an integer multiple of the model timestep 0\.15 ms") as info:
        FeedDrive(path)
    assert str(path) in str(info.value)
    assert run_cli("--model", str(path), "--describe").returncode == 2
