"""python -m twin.calibrate: the open constants fitted to target metrics of one controller."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from helpers import REPO, cli, run_cli

from control import DEFAULT_PARAMS_FILE
from twin.calibrate import TARGETS_DIR, calibrated_params_text, load_targets
from twin.errors import ParameterError
from twin.sim.params import load_params

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses

SHORT = """controller = "asmc"
scenario = "paper-sim"
seeds = 1
duration_s = 0.3
[targets.x1]
max_abs_error_m = {x1}
[targets.x2]
max_abs_error_m = {x2}
[fit]
eps = [1.0e-4, 1.0e-2]
"""


def _calibrate(*args):
    return cli("twin.calibrate", *args)


def test_shipped_targets_load():
    for name in ("table4_asmc.toml", "table5_asmc.toml"):
        t = load_targets(TARGETS_DIR / name)
        assert t.controller == "asmc" and set(t.ranges) == {"eps", "xi", "varpi"} and len(t.metrics) == 4


def test_calibration_finds_the_constant_that_made_the_targets(tmp_path):
    """Targets made by a run with eps x 4: the fit lands near it, the file it writes is a parameter file,
    and a run with that file gives the report's metrics exactly."""
    made = tmp_path / "made.toml"
    made.write_text(calibrated_params_text(DEFAULT_PARAMS_FILE, {"eps": 4 * 3.8147e-4}, ""))
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "asmc", "--duration", "0.3", "--params", str(made), "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    axes = json.loads(out.read_text())["axes"]
    targets = tmp_path / "targets.toml"
    targets.write_text(SHORT.format(x1=axes["x1"]["max_abs_error_m"], x2=axes["x2"]["max_abs_error_m"]))
    params = tmp_path / "calibrated.toml"
    proc = _calibrate(str(targets), "--out", str(params), "--grid", "5", "--max-evaluations", "8", "--quiet")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(params.with_suffix(".json").read_text())
    assert report["J"] < 1e-3
    eps = load_params(params).smc.eps
    assert eps == report["fitted_constants"]["eps"]
    assert 2.5 * 3.8147e-4 < eps < 6 * 3.8147e-4
    proc = run_cli("--controller", "asmc", "--duration", "0.3", "--params", str(params), "--metrics-json", str(out))
    assert proc.returncode == 0, proc.stderr
    again = json.loads(out.read_text())["axes"]
    assert again["x1"]["max_abs_error_m"] == report["metrics"]["x1.max_abs_error_m"]


@pytest.mark.parametrize(("text", "message"), [
    ("controller = 'cascade'\nscenario = 'paper-sim'\n[targets.x1]\nmax_abs_error_m = 1e-6\n"
     "[fit]\neps = [1e-4, 1e-3]\n", "sliding-mode controllers"),
    ("controller = 'asmc'\nscenario = 'nowhere'\n", "scenario must be one of"),
    ("controller = 'asmc'\nscenario = 'paper-sim'\n[targets.x1]\nspeed = 1.0\n[fit]\neps = [1e-4, 1e-3]\n",
     "unknown metric targets.x1.speed"),
    ("controller = 'asmc'\nscenario = 'paper-sim'\n[targets.x1]\nmax_abs_error_m = 1e-6\n[fit]\neps = [1e-3, 1e-4]\n",
     "is empty"),
    ("controller = 'asmc'\nscenario = 'paper-sim'\n[targets.x1]\nmax_abs_error_m = 1e-6\n[fit]\nlam = [1, 2]\n",
     "not an open constant"),
    ("controller = 'asmc'\nscenario = 'paper-sim'\n[targets.x1]\nmax_abs_error_m = 1e-6\n[fit]\n"
     "eps = [1e-4, 1e-3]\nxi = [1e5, 1e7]\n", "2 constants cannot be fitted to 1 targets"),
    ("controller = 'asmc'\nscenario = 'paper-sim'\nseed = 3\n", "unknown key 'seed'"),
    ("not toml [", "not a TOML file"),
])
def test_bad_target_files(tmp_path, text, message):
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=message):
        load_targets(path)
    proc = _calibrate(str(path), "--out", str(tmp_path / "p.toml"))
    assert proc.returncode == 2 and message.split("'")[0] in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "p.toml").exists()


def test_the_output_is_never_an_input(tmp_path):
    proc = _calibrate(str(TARGETS_DIR / "table4_asmc.toml"), "--out", str(DEFAULT_PARAMS_FILE))
    assert proc.returncode == 2 and "overwrite" in proc.stderr


def test_batched_constant_variations_equal_single_runs():
    """const.<name> variations (what the calibration's grid runs) give a batched variant its single run's
    metrics bit for bit."""
    from twin.sim.batch import run_batch
    from twin.sim.simulation import RunConfig, prepare, run
    configs = [RunConfig(controller="asmcu", scenario="paper-experiment", duration_s=0.3,
                         variation=(("const.eps", f), ("const.varpi", 1 / f))) for f in (0.5, 3.0)]
    batched = run_batch(configs)
    for config, report in zip(configs, batched):
        assert report.ok
        assert report == run(prepare(config))


def test_ctrl_c_stops_the_search_and_its_workers(tmp_path):
    """SIGINT mid-search: exit 130 within seconds, one line, nothing written, no worker left behind."""
    import signal
    import time
    out = tmp_path / "p.toml"
    proc = subprocess.Popen([sys.executable, "-m", "twin.calibrate", str(TARGETS_DIR / "table5_asmc.toml"),
                             "--out", str(out), "--quiet"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    time.sleep(5.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted by SIGINT" in err
    assert not out.exists() and not out.with_suffix(".json").exists()
    time.sleep(0.5)
    left = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)   # forked workers: same cmdline
    assert left.stdout.strip() == "", f"workers left: {left.stdout}"
