"""Failure paths of a run: divergence, interrupts, bad outputs, numerically impossible parameters."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import PARAMS, REPO, drop_element, model_variant, params_variant, run_cli, set_attributes

from control import AxisController, Controller, make_controller
from twin.errors import ModelError, ParameterError
from twin.plant.drive import Drive
from twin.plant.feed_drive import AXES, FeedDrive
from twin.plant.profiles import SensingProfile
from twin.plant.sensors import Encoder
from twin.reference.trajectory import get_trajectory
from twin.sim.loop import run_closed_loop
from twin.sim.params import load_params
from twin.sim.rows import Sink


def test_a_blown_up_controller_stops_the_run_with_a_failure_status(tmp_path):
    """A 1 MHz velocity loop goes unstable: the run stops, says when and why, and still writes
    its metrics, marked diverged, and exits 1."""
    params = params_variant(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 1e6")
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
    drive = Drive([PARAMS.plant[a].Kmu for a in AXES], [p.current_limit_A for p in plant.params])
    sensor = Encoder(SensingProfile(), [0.01, 0.01], 2e-4, np.random.default_rng(0))
    result = run_closed_loop(plant, Controller("push", {"x1": _Push(), "x2": _Push()}), drive, sensor,
                             get_trajectory("nominal"), 2.0, (0.0, 0.0), [])
    assert result.status == "diverged" and "the loop is lost" in result.message
    assert 0.05 < result.steps * 2e-4 < 1.0


@pytest.mark.slow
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
    assert proc.returncode == 2 and "must be between one control period" in proc.stderr


def test_metrics_json_is_strict_json(tmp_path):
    out = tmp_path / "m.json"
    assert run_cli("--duration", "0.01", "--metrics-json", str(out)).returncode == 0
    json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert (os.stat(out).st_mode & 0o644) == 0o644


@pytest.mark.parametrize("dangling", [False, True])
def test_an_output_through_a_symlink_is_refused(tmp_path, dangling):
    # never written through a link unless asked (asking = naming the target), and no file created
    target = tmp_path / "real.json"
    if not dangling:
        target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    proc = run_cli("--duration", "0.01", "--metrics-json", str(link))
    assert proc.returncode == 2 and "symbolic link" in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert link.is_symlink() and (target.read_text() == "{}" if not dangling else not target.exists())


def test_metrics_path_is_checked_before_the_run(tmp_path):
    start = time.perf_counter()
    proc = run_cli("--duration", "100", "--metrics-json", str(tmp_path))
    assert proc.returncode == 2 and "is a directory" in proc.stderr
    assert time.perf_counter() - start < 30      # refused before simulating 100 s


def test_kbar_that_overflows_cosh_is_refused(tmp_path):
    with pytest.raises(ParameterError, match=r"kbar\*e_max = .* overflows cosh"):
        load_params(params_variant(tmp_path, "kbar = 1.3169578969e5", "kbar = 1e10"))


def test_timestep_that_does_not_divide_the_period_is_refused_at_load(tmp_path):
    def edit(root):
        root.find("option").set("timestep", "0.00015")
    path = model_variant(tmp_path, edit)
    with pytest.raises(ModelError, match=r"not an integer multiple of the model timestep 0\.15 ms") as info:
        FeedDrive(path)
    assert str(path) in str(info.value)
    assert run_cli("--model", str(path), "--describe").returncode == 2


def _csv(tmp_path, text, name="bad.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _rows(times, x1=lambda t: 0.0):
    return "t,x1,x2\n" + "".join(f"{t!r},{x1(t)!r},0\n" for t in times)


def _ms(n):
    """n sample times 1 ms apart [s]."""
    return [k * 1e-3 for k in range(n)]


def _model(tmp_path, edit):
    return str(model_variant(tmp_path, edit))


def _carriage_mass(mass):
    def edit(root):
        for body in root.iter("body"):
            if body.get("name") == "carriage1":
                body.find("inertial").set("mass", mass)
    return edit


def _option(**attributes):
    def edit(root):
        root.find("option").attrib.update(attributes)
    return edit


def _rename_all(old, new):
    def edit(root):
        for el in root.iter():
            for attr in ("name", "joint", "tendon1"):
                if el.get(attr) == old:
                    el.set(attr, new)
    return edit


def _zero_lead(root):
    for fixed in root.iter("fixed"):
        if fixed.get("name") == "screw1":
            fixed[1].set("coef", "0")


BAD_INPUTS = {
    # model files
    "missing model": (lambda d: ["--model", str(d / "absent.xml")], "model file not found"),
    "binary model": (lambda d: ["--model", _csv(d, "\x00\x01garbage", "bin.xml")], "cannot load MJCF"),
    "XML that does not parse": (lambda d: ["--model", _csv(d, "<mujoco><worldbody>", "broken.xml")],
                                "cannot load MJCF"),
    "joint missing": (lambda d: ["--model", _model(d, _rename_all("x2", "y"))], "slide joint 'x2' is missing"),
    "tendon renamed": (lambda d: ["--model", _model(d, _rename_all("screw1", "ballscrew1"))],
                       "fixed tendon 'screw1' is missing"),
    "actuator missing": (lambda d: ["--model", _model(d, drop_element("motor", "motor1"))],
                         "actuator 'motor1' is missing"),
    "wrong joint type": (lambda d: ["--model", _model(d, set_attributes("joint", "rotor1", type="slide"))],
                         "joint 'rotor1' must be a hinge joint"),
    "zero lead": (lambda d: ["--model", _model(d, _zero_lead)], "gives a lead of 0 m"),
    # model edits that compile but cannot be a machine
    "massless carriage": (lambda d: ["--model", _model(d, _carriage_mass("0"))],
                          "body 'carriage1' has mass 0 kg"),
    "negative damping": (lambda d: ["--model", _model(d, set_attributes("joint", "x1", damping="-1"))],
                         "joint 'x1' has damping -1"),
    "negative frictionloss": (lambda d: ["--model", _model(d, set_attributes("joint", "x1", frictionloss="-5"))],
                              "joint 'x1' has frictionloss -5"),
    "home beyond travel": (lambda d: ["--model", _model(d, set_attributes("key", "home", qpos="0 5 0 0"))],
                           "beyond its travel"),
    "home off the screw": (lambda d: ["--model", _model(d, set_attributes("key", "home", qpos="0 0.01 0 0"))],
                           "the home state of axis 1 is 10 mm off its screw"),
    "hours-long timestep": (lambda d: ["--model", _model(d, _option(timestep="1e-7"))],
                            "2000 physics steps per control period"),
    "power factor above 1": (lambda d: ["--model", _model(d, set_attributes("numeric", "motor1_power_factor",
                                                                           data="1.3"))], "at most 1, got 1.3"),
    "negative impedance": (lambda d: ["--model", _model(d, set_attributes("numeric", "motor2_impedance_ohm",
                                                                         data="-15"))], "must be positive, got -15"),
    # trajectory files
    "empty CSV": (lambda d: ["--trajectory", _csv(d, "")], "empty trajectory file"),
    "CSV with NaN": (lambda d: ["--trajectory", _csv(d, _rows(_ms(8)).replace(",0.0,", ",nan,", 1))],
                     "NaN and Inf are not allowed"),
    "CSV with Inf": (lambda d: ["--trajectory", _csv(d, _rows(_ms(8)).replace(",0.0,", ",inf,", 1))],
                     "NaN and Inf are not allowed"),
    "non-monotonic time": (lambda d: ["--trajectory", _csv(d, _rows([0, 1e-3, 3e-3, 2e-3, 4e-3, 5e-3, 6e-3]))],
                           "not strictly increasing"),
    "duplicated time": (lambda d: ["--trajectory", _csv(d, _rows([0, 1e-3, 2e-3, 2e-3, 3e-3, 4e-3, 5e-3]))],
                        "not strictly increasing"),
    "too few samples": (lambda d: ["--trajectory", _csv(d, _rows([0, 1e-3, 2e-3]))], "at least 6"),
    "beyond the travel": (lambda d: ["--trajectory", _csv(d, _rows(_ms(301), lambda t: t))],
                          "beyond its travel"),
    # parameter files
    "unknown key": (lambda d: ["--params", str(params_variant(d, "xi = 1.3e6", "xii = 1.3e6"))], "unknown key 'xii'"),
    "wrong type": (lambda d: ["--params", str(params_variant(d, "xi = 1.3e6", 'xi = "fast"'))], "xi must be a number"),
    "non-positive gain": (lambda d: ["--params", str(params_variant(d, "alpha = 10.0 ", "alpha = -10.0 "))],
                          "alpha must be positive"),
    # options
    "serve and spawn": (lambda d: ["--serve", "--spawn"], "choose one"),
    "describe and record": (lambda d: ["--describe", "--rrd", str(d / "x.rrd")],
                            "drop the recording and metrics options"),
    "describe and metrics": (lambda d: ["--describe"], "drop the recording and metrics options"),
    "a Rerun file named .mcap": (lambda d: ["--rrd", str(d / "run.mcap")], "named like an MCAP file; name it *.rrd"),
    "an MCAP file named .rrd": (lambda d: ["--mcap", str(d / "x.rrd")], "named like a Rerun file; name it *.mcap"),
    "negative duration": (lambda d: ["--duration", "-1"], "must be a positive"),
    "zero duration": (lambda d: ["--duration", "0"], "must be a positive"),
    "duration not a number": (lambda d: ["--duration", "ten"], "is not a number"),
    "NaN duration": (lambda d: ["--duration", "nan"], "must be a positive"),
    # outputs
    "unwritable Rerun file": (lambda d: ["--rrd", "/proc/twin.rrd"], "/proc/twin.rrd: cannot write"),
    "unwritable MCAP file": (lambda d: ["--mcap", "/proc/twin.mcap"], "/proc/twin.mcap: cannot write"),
    "MCAP path is a directory": (lambda d: ["--mcap", str(d)], "is a directory"),
    "Rerun and MCAP to one file": (lambda d: ["--rrd", str(d / "run.out"), "--mcap", str(d / "run.out")],
                                   "--rrd and --mcap name the same file"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_status_2_and_leaves_no_outputs(tmp_path, case):
    """Every bad input: exit 2, one line naming the problem, no traceback, and none of the
    requested outputs (metrics, Rerun, MCAP, time series) written."""
    make_args, message = BAD_INPUTS[case]
    outputs = [tmp_path / "m.json", tmp_path / "run.rrd", tmp_path / "run.mcap", tmp_path / "series.parquet"]
    args = make_args(tmp_path)
    recording = [] if "--describe" in args else ["--rrd", str(outputs[1]), "--mcap", str(outputs[2]),
                                                 "--timeseries", str(outputs[3])]
    proc = run_cli("--metrics-json", str(outputs[0]), *recording, *args)    # the case's own options win
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not any(p.exists() for p in outputs)


@pytest.mark.slow
def test_divergence_finishes_the_recordings_with_a_failure_status(tmp_path):
    """A run that blows up stops at once, writes its metrics marked diverged and closes both
    recordings, readable, with the failure recorded."""
    import rerun as rr
    from mcap.reader import make_reader
    params = params_variant(tmp_path, "velocity_bandwidth_hz = 150.0", "velocity_bandwidth_hz = 1e6")
    out, rrd, mcap = tmp_path / "m.json", tmp_path / "d.rrd", tmp_path / "d.mcap"
    proc = run_cli("--controller", "cascade", "--params", str(params), "--metrics-json", str(out),
                   "--rrd", str(rrd), "--mcap", str(mcap), "--no-render")
    assert proc.returncode == 1 and "diverged at t = " in proc.stderr
    assert json.loads(out.read_text())["status"] == "diverged"
    statuses = [c.to_record_batch().column("TextDocument:text").to_pylist()
                for c in rr.chunk.RrdReader(str(rrd)).stream() if c.entity_path == "/run/status"]
    assert statuses and statuses[0][0] == ["diverged"]
    with open(mcap, "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta["status"]["status"] == "diverged"


def test_saturated_current_for_long_stops_the_run(tmp_path):
    """A gain so high that the command chatters between the current limits is stopped after
    0.5 s at the limit, instead of being reported ok."""
    params = params_variant(tmp_path, "k = 1000.0          #", "k = 1e8          #")
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "smcu", "--params", str(params), "--metrics-json", str(out))
    assert proc.returncode == 1 and "at the drive's limit (10 A) for 0.5 s" in proc.stderr
    assert json.loads(out.read_text())["status"] == "diverged"


@pytest.mark.slow
def test_a_lost_loop_through_the_cli(tmp_path):
    """A cascade that believes the axis weighs 1 g is far too weak: the error passes 10 mm, the
    run stops there, exit 1, metrics marked diverged."""
    params = params_variant(tmp_path, "Je = 88.08", "Je = 0.001")
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "cascade", "--params", str(params), "--metrics-json", str(out))
    assert proc.returncode == 1 and "the loop is lost" in proc.stderr
    metrics = json.loads(out.read_text())
    assert metrics["status"] == "diverged" and metrics["simulated_s"] < 1.0


class _WarnOnce(Sink):
    """Raises a MuJoCo warning in the plant after the first block, as an unstable step would."""

    def __init__(self, plant):
        self.plant = plant

    def write(self, block):
        import mujoco
        self.plant.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number += 1


def test_a_mujoco_warning_stops_the_run():
    plant = FeedDrive()
    drive = Drive([PARAMS.plant[a].Kmu for a in AXES], [p.current_limit_A for p in plant.params])
    sensor = Encoder(SensingProfile(), [0.01, 0.01], 2e-4, np.random.default_rng(0))
    controller = make_controller("cascade", load_params(), 2e-4, {"x1": 1248.0, "x2": 2002.0})
    result = run_closed_loop(plant, controller, drive, sensor, get_trajectory("nominal"), 2.0, (30.0, 30.0),
                             [_WarnOnce(plant)], block_steps=1000)
    assert result.status == "diverged" and "mjWARN_BADQACC" in result.message
    assert result.steps == 1000


@pytest.fixture
def full_disk(tmp_path):
    """A folder on a 256 kB tmpfs that a recording fills within a second of simulated time (root only)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    folder = tmp_path / "small"
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(folder)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.mark.slow
@pytest.mark.parametrize("full", ["mcap", "rrd"])
def test_a_recording_that_fills_the_disk_fails_alone_and_leaves_no_truncated_file(tmp_path, full_disk, full):
    """The disk under one recording fills during the run: the run goes on, the metrics and the other
    recording are written whole, the failed file is removed (no truncated file a reader rejects, no
    staging file), and the failure is one line naming the file and the cause, with exit status 1."""
    other = "rrd" if full == "mcap" else "mcap"
    paths = {full: full_disk / f"run.{full}", other: tmp_path / f"run.{other}"}
    metrics = tmp_path / "m.json"
    proc = run_cli("--duration", "1.0", "--no-render", "--mcap", str(paths["mcap"]), "--rrd", str(paths["rrd"]),
                   "--metrics-json", str(metrics))
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"recording {paths[full]}" in lines[0] and "no space left" in lines[0], lines
    assert list(full_disk.iterdir()) == []
    assert json.loads(metrics.read_text())["status"] == "ok"
    if other == "rrd":
        import rerun as rr
        assert sum(1 for _ in rr.chunk.RrdReader(str(paths["rrd"])).stream()) > 10
    else:
        from mcap.reader import make_reader
        with paths["mcap"].open("rb") as fh:
            assert sum(1 for _ in make_reader(fh).iter_messages()) == 3 * 5000   # /x1, /x2, /xy per period


@pytest.mark.slow
def test_a_full_disk_never_replaces_the_previous_recording(full_disk):
    previous = full_disk / "run.mcap"
    previous.write_bytes(b"an earlier recording")
    proc = run_cli("--duration", "1.0", "--no-render", "--mcap", str(previous))
    assert proc.returncode == 1 and "no space left" in proc.stderr
    assert previous.read_bytes() == b"an earlier recording" and list(full_disk.iterdir()) == [previous]


def test_an_unknown_gl_backend_is_one_line_and_exit_2():
    env = {**os.environ, "MUJOCO_GL": "bogus"}
    proc = subprocess.run([sys.executable, "-m", "twin.run", "--duration", "0.01"], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "twin: error: invalid value for environment variable MUJOCO_GL: bogus (unset it, or use egl, osmesa or glfw)"]


@pytest.mark.parametrize("kind", ["device", "fifo", "directory"])
def test_an_output_that_is_not_a_regular_file_is_refused(tmp_path, kind):
    """Only regular files (and /dev/null) take outputs: a pipe would hang the run, a device eat it."""
    path = {"device": Path("/dev/full"), "directory": tmp_path}.get(kind, tmp_path / "pipe")
    if kind == "fifo":
        os.mkfifo(path)
    for option in ("--mcap", "--rrd", "--metrics-json"):
        proc = run_cli("--duration", "0.01", option, str(path))
        assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
        assert f"{path}: is a" in proc.stderr


def test_dev_null_takes_every_output():
    proc = run_cli("--duration", "0.05", "--no-render", "--mcap", os.devnull, "--rrd", os.devnull,
                   "--metrics-json", os.devnull)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("option", ["--model", "--params", "--trajectory"])
def test_an_input_that_is_a_pipe_is_refused_without_waiting_on_it(tmp_path, option):
    pipe = tmp_path / "input.csv"
    os.mkfifo(pipe)                         # nobody writes it: opening it would wait forever
    proc = run_cli("--duration", "0.01", option, str(pipe))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert "is a pipe (FIFO), not a regular file" in proc.stderr and option in proc.stderr


def test_an_output_hard_linked_to_an_input_is_refused(tmp_path):
    model = tmp_path / "model.xml"
    model.write_bytes(Path(REPO / "models" / "feed_drive_xy.xml").read_bytes())
    link = tmp_path / "out.mcap"
    os.link(model, link)
    proc = run_cli("--duration", "0.01", "--model", str(model), "--mcap", str(link))
    assert proc.returncode == 2 and "the input file of --model" in proc.stderr
    assert link.read_bytes() == model.read_bytes()


@pytest.mark.slow
def test_two_runs_writing_one_file_leave_one_whole_recording(tmp_path):
    out = tmp_path / "run.mcap"
    command = [sys.executable, "-m", "twin.run", "--duration", "1.0", "--no-render", "--mcap", str(out)]
    runs = [subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for _ in range(2)]
    assert [p.wait(timeout=120) for p in runs] == [0, 0]
    from mcap.reader import make_reader
    with out.open("rb") as fh:
        assert sum(1 for _ in make_reader(fh).iter_messages()) == 3 * 5000
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap"]


@pytest.mark.slow
@pytest.mark.parametrize(("victim", "sig"), [("writer", signal.SIGKILL), ("render worker", signal.SIGKILL),
                                             ("writer", signal.SIGSTOP), ("render worker", signal.SIGSTOP)])
def test_a_killed_or_stopped_writer_or_render_worker_is_noticed_at_once(tmp_path, victim, sig):
    """SIGKILL or SIGSTOP to the recording's writer process (or its render worker): the run goes on to
    its end; a lost writer's files are removed, with one line and exit 1; a lost render worker costs
    the frames after it, with one warning line. Nothing waits on the lost process."""
    rrd, mcap_path, metrics = tmp_path / "run.rrd", tmp_path / "run.mcap", tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "60", "--rrd", str(rrd), "--mcap",
                             str(mcap_path), "--metrics-json", str(metrics)], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    target = _descendant(proc.pid, depth=1 if victim == "writer" else 2)
    os.kill(target, sig)
    killed = time.monotonic()
    _, stderr = proc.communicate(timeout=300)
    assert json.loads(metrics.read_text())["status"] == "ok"
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    if victim == "writer":
        how = "died (signal 9)" if sig == signal.SIGKILL else "was stopped"
        assert proc.returncode == 1 and f"writer process {how}" in lines[0]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]
    else:
        assert proc.returncode == 0 and "render worker" in lines[0] and "no more camera frames" in lines[0]
        from mcap.reader import make_reader
        with mcap_path.open("rb") as fh:
            assert make_reader(fh).get_summary().statistics.message_count > 0
    assert time.monotonic() - killed < 120


def _descendant(pid: int, depth: int, timeout_s: float = 60.0) -> int:
    """The first child (depth 1) or grandchild (depth 2) of ``pid``, once it has started."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        current = [pid]
        for _ in range(depth):
            children = []
            for p in current:
                try:
                    children += [int(c) for c in Path(f"/proc/{p}/task/{p}/children").read_text().split()]
                except OSError:
                    pass
            current = children
        if current:
            time.sleep(0.5)         # let it start writing
            return current[0]
        time.sleep(0.05)
    raise AssertionError(f"no descendant at depth {depth} of {pid}")


@pytest.mark.slow
def test_a_mujoco_warning_is_one_line_and_never_a_log_file(tmp_path):
    """A model whose physics MuJoCo flags (a huge initial carriage velocity: mjWARN_BADQVEL) fails the run with
    one line that names the warning; MuJoCo prints nothing raw and writes no MUJOCO_LOG.TXT."""
    model = model_variant(tmp_path, set_attributes("key", "home", qvel="0 1e200 0 0"))
    proc = run_cli("--model", str(model), "--duration", "0.05", "--no-render", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "mjWARN_BADQVEL" in proc.stderr and proc.stderr.count("\n") == 1
    assert "unstable at t = 0.0000 s" in proc.stderr        # the very period whose physics warned
    assert "WARNING" not in proc.stdout + proc.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.slow
def test_a_chattering_loop_is_saturated_not_ok(tmp_path):
    """ASMCIG (lambda 2000) on the machine model in the experiment chatters with its current at the drive's
    limit a third of the time, never 0.5 s in a row: status saturated, exit 1, one line, metrics written."""
    out = tmp_path / "m.json"
    proc = run_cli("--controller", "asmcig", "--scenario", "paper-experiment", "--model",
                   str(REPO / "models" / "feed_drive_xy_machine.xml"), "--duration", "1.0", "--no-render",
                   "--metrics-json", str(out))
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.count("\n") == 1 and "at the drive's limit in" in proc.stderr
    metrics = json.loads(out.read_text())
    assert metrics["status"] == "saturated" and metrics["axes"]["x1"]["saturated_fraction"] > 0.05
    assert metrics["axes"]["x1"]["force_shortfall_rms_N"] > 100.0


def test_a_reference_that_starts_away_from_home_is_refused(tmp_path):
    """A CSV whose first point is 5 mm from where the axes rest would be a 5 mm error from the first period:
    refused, one line, exit 2, nothing run."""
    path = tmp_path / "away.csv"
    path.write_text("t,x1,x2\n" + "".join(f"{k * 1e-3!r},{0.005 + 1e-5 * k!r},0\n" for k in range(400)))
    out = tmp_path / "m.json"
    proc = run_cli("--trajectory", str(path), "--duration", "0.1", "--no-render", "--metrics-json", str(out))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "starts away from where the axes are: x1 at 5 mm" in proc.stderr and not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_outputs_are_written_with_the_users_umask(tmp_path, umask):
    outputs = [tmp_path / "run.rrd", tmp_path / "run.mcap", tmp_path / "m.json"]
    proc = subprocess.run([sys.executable, "-m", "twin.run", "--duration", "0.05", "--no-render", "--rrd",
                           str(outputs[0]), "--mcap", str(outputs[1]), "--metrics-json", str(outputs[2])],
                          cwd=REPO, capture_output=True, text=True, timeout=120, preexec_fn=lambda: os.umask(umask))
    assert proc.returncode == 0, proc.stderr
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in outputs} == {p.name: oct(0o666 & ~umask) for p in outputs}


COMMANDS = {"run": ["--duration", "0.3", "--no-render"],
            "sweep": ["--vary", "inertia=0.9,1.1", "--duration", "0.05"],
            "reproduce": ["--duration", "0.05", "--seeds", "1", "--no-progress"],
            "frf": ["--help"], "identify": ["--help"], "calibrate": ["--help"]}


@pytest.mark.slow
@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_a_command_starts_is_one_line(tmp_path, command, sig, status):
    """A signal at any moment of the start (the imports, the parsing, the loading): exit 130 or 143
    and one line, never a traceback, a death by the signal or a lost signal (exit 0). The moments
    are spread over the first second, after Python's own start (about 20 ms, before any line of
    the twin runs: docs/reliability.md)."""
    for delay_s in (0.05, 0.15, 0.3, 0.5, 0.8):
        proc = subprocess.Popen([sys.executable, "-m", f"twin.{command}", *COMMANDS[command]], cwd=tmp_path,
                                env={**os.environ, "PYTHONPATH": str(REPO)}, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(delay_s)
        if proc.poll() is not None:         # it finished before the signal (--help, a short run): a clean end
            assert proc.returncode == 0, (delay_s, proc.stderr.read())
            proc.stderr.close()
            continue
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
        assert proc.returncode == status, (delay_s, stderr)
        lines = [line for line in stderr.splitlines() if not line.startswith(f"{command}: ")]   # progress
        assert len(lines) == 1 and "interrupted by" in lines[0] and "Traceback" not in stderr, (delay_s, stderr)


@pytest.mark.slow
def test_a_sigterm_while_a_large_csv_loads_ends_the_command_within_a_second(tmp_path):
    path = tmp_path / "large.csv"
    t = np.arange(400_000) * 2e-4
    x = 1e-3 * np.sin(t)
    np.savetxt(path, np.c_[t, x, -x], delimiter=",", header="t,x1,x2", comments="", fmt="%.9g")
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--trajectory", str(path), "--duration", "0.01"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)                         # imported, and reading or fitting the file (about 3 s)
    proc.send_signal(signal.SIGTERM)
    sent = time.monotonic()
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143 and len(stderr.splitlines()) == 1 and "SIGTERM" in stderr, stderr
    assert time.monotonic() - sent < 1.0


@pytest.mark.slow
def test_a_recording_folder_removed_during_the_run_is_named_and_the_metrics_still_written(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "twin.run", "--duration", "30", "--no-render", "--rrd",
                             str(out / "a.rrd"), "--mcap", str(out / "a.mcap"), "--metrics-json", str(out / "m.json")],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(list(out.glob(".*.part"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)                    # until the writer has started both files
    shutil.rmtree(out)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 1 and "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 2 and all(f"folder {out} was removed during the run" in line for line in lines), lines
    assert sorted(p.name for p in out.iterdir()) == ["m.json"]      # no half file came back with the folder


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_as_a_recorded_run_finishes_is_never_lost(tmp_path, sig, status):
    """SIGINT or SIGTERM at moments spread over a recorded run's end (the last periods, the sinks
    closing, the metrics written): 130/143 and one line each time, never exit 0 unless the command
    had already ended; the recordings stay readable."""
    outputs = {"--rrd": tmp_path / "r.rrd", "--mcap": tmp_path / "r.mcap", "--metrics-json": tmp_path / "m.json"}
    command = [sys.executable, "-m", "twin.run", "--duration", "1.0",
               *(arg for option, path in outputs.items() for arg in (option, str(path)))]
    start = time.monotonic()
    subprocess.run(command, cwd=REPO, capture_output=True, timeout=120, check=True)
    whole_s = time.monotonic() - start
    signalled = 0
    for fraction in (0.55, 0.65, 0.75, 0.8, 0.85, 0.9, 0.95):
        proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(fraction * whole_s)
        if proc.poll() is not None:
            assert proc.returncode == 0
            proc.stderr.close()
            continue
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
        signalled += 1
        lines = stderr.strip().splitlines()
        assert proc.returncode == status and len(lines) == 1 and "interrupted by" in lines[0], (fraction, stderr)
        from mcap.reader import make_reader
        with outputs["--mcap"].open("rb") as fh:
            assert make_reader(fh).get_summary() is not None
    assert signalled >= 3
