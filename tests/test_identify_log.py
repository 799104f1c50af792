"""python -m twin.identify LOG.csv --out FITTED.xml: a machine fitted from its drive's log."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import REPO, cli, run_cli

from twin.errors import LogError
from twin.identify import fit_axis, identify_log, load_log
from twin.plant.feed_drive import DEFAULT_MODEL, FeedDrive

pytestmark = pytest.mark.slow   # runs the command lines in subprocesses

_spec = importlib.util.spec_from_file_location("make_log", REPO / "scripts" / "make_log.py")
make_log = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_log)


def _varied_plant(tmp_path: Path, mass: float, damping: float, friction: float) -> Path:
    """The shipped model with every mass and inertia, damping and frictionloss scaled (MjSpec edits)."""
    spec = mujoco.MjSpec.from_file(str(DEFAULT_MODEL))
    for body in spec.bodies:
        body.mass *= mass
        body.inertia = [v * mass for v in body.inertia]
    for joint in spec.joints:
        joint.damping = [v * damping for v in joint.damping]
        joint.frictionloss *= friction
    path = tmp_path / f"plant_{mass}_{damping}_{friction}.xml"
    path.write_text(spec.to_xml())
    return path


def _cli(*args, **kwargs):
    return cli("twin.identify", *args, timeout=120, **kwargs)


@pytest.mark.parametrize(("mass", "damping", "friction"), [(1.3, 0.75, 1.2), (0.7, 1.4, 0.8), (1.1, 1.0, 1.4)])
def test_identified_lumped_values_within_2_percent(tmp_path, mass, damping, friction):
    """A log the twin makes on a varied plant (17-bit encoder with jitter, current noise and ripple), fitted
    against the shipped model: Je, Be, L of both axes within 2 % of the varied plant's own."""
    plant_path = _varied_plant(tmp_path, mass, damping, friction)
    truth = FeedDrive(plant_path).params
    log = make_log.make_log(plant_path, tmp_path / "log.csv", duration_s=4.0, seed=3)
    base = FeedDrive(DEFAULT_MODEL)
    fits = identify_log(load_log(log, base), base)
    for fit, p in zip(fits.values(), truth):
        for name in ("Je", "Be", "L"):
            assert fit.identified[name]
            assert fit.values[name] == pytest.approx(getattr(p, name), rel=0.02), (p.name, name)


def test_the_cli_writes_a_model_that_runs_and_a_report(tmp_path):
    plant_path = _varied_plant(tmp_path, 1.2, 0.9, 1.1)
    truth = FeedDrive(plant_path).params
    log = make_log.make_log(plant_path, tmp_path / "log.csv", duration_s=3.0)
    out = tmp_path / "fitted.xml"
    proc = _cli(str(log), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.with_suffix(".json").read_text())
    fitted = FeedDrive(out).params
    for p, t in zip(fitted, truth):
        assert report["axes"][p.name]["Je"]["value"] == pytest.approx(p.Je, rel=1e-9)
        assert p.Je == pytest.approx(t.Je, rel=0.02) and p.L == pytest.approx(t.L, rel=0.02)
        assert report["axes"][p.name]["Je"]["table_1"] == pytest.approx(88.08 if p.name == "x1" else 97.9)
    # the rotor/table split of the base model is kept: the rotor's share of Be stays the base's
    base, fit = FeedDrive(DEFAULT_MODEL).model, FeedDrive(out).model
    def rotor_share(m, slide, rotor):
        return m.joint(rotor).damping[0] / (m.joint(slide).damping[0] + m.joint(rotor).damping[0])

    for slide, rotor in (("x1", "rotor1"), ("x2", "rotor2")):
        assert rotor_share(fit, slide, rotor) == pytest.approx(rotor_share(base, slide, rotor), rel=1e-9)
    proc = run_cli("--model", str(out), "--duration", "0.2")
    assert proc.returncode == 0, proc.stderr


def test_a_log_at_constant_speed_does_not_identify_the_inertia(tmp_path):
    """One direction at one speed: the fit says Je, Be, L cannot be told apart, and keeps the base's values."""
    t = np.arange(0.0, 2.0, 2e-4)
    q = 0.01 / 2**17
    x = np.floor(0.05 * t / q) * q
    rng = np.random.default_rng(0)
    force = 467.2 * 0.05 + 45.5 + rng.normal(0.0, 0.5, t.size)
    fit = fit_axis(t, x, force)
    assert not fit.identified["Je"] and not fit.identified["L"]


def _log_text(t, x1, x2, i1, i2) -> str:
    rows = "\n".join(",".join(f"{v:.12g}" for v in row) for row in zip(t, x1, x2, i1, i2))
    return "t,x1,x2,i1,i2\n" + rows + "\n"


def _good(n=10000, rate=5000.0):
    t = np.arange(n) / rate
    return t, 0.01 * np.sin(2 * np.pi * t), 0.01 * np.cos(2 * np.pi * t), 2 * np.sin(7 * t), 2 * np.cos(5 * t)


def _bad_logs():
    t, x1, x2, i1, i2 = _good()
    clipped = np.clip(i1 * 3, -3.5, 3.5)
    yield "too short", _log_text(*(a[:3000] for a in (t, x1, x2, i1, i2))), "0.6 s long"
    yield "no motion", _log_text(t, 0 * x1, 0 * x2, 0.05 * i1, i2), "barely moves"
    yield "clipped", _log_text(t, x1, x2, clipped, i2), "clipped"
    yield "nan", _log_text(t, x1, x2, i1, i2).replace("\n0.0002,", "\nnan,", 1), "NaN"
    yield "unsorted", _log_text(t[[0, 2, 1, *range(3, len(t))]], x1, x2, i1, i2), "not strictly increasing"
    yield "time in ms", _log_text(t * 1e3, x1, x2, i1, i2), "is the time in seconds"
    yield "positions in mm", _log_text(t, x1 * 1e3 * 10, x2, i1, i2), "are the positions in m"
    yield "currents in mA", _log_text(t, x1, x2, i1 * 1e3, i2), "are the currents in A"
    yield "columns", _log_text(t, x1, x2, i1, i2).replace("t,x1,x2,i1,i2", "t,x1,x2,i1,u2", 1), "a log has exactly"
    yield "no current", _log_text(t, x1, x2, 0 * i1, i2), "i1 is zero throughout"


@pytest.mark.parametrize(("name", "text", "message"), list(_bad_logs()), ids=[b[0] for b in _bad_logs()])
def test_bad_logs_are_one_line_and_exit_2(tmp_path, name, text, message):
    log = tmp_path / "log.csv"
    log.write_text(text)
    out = tmp_path / "fitted.xml"
    proc = _cli(str(log), "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_outputs_never_overwrite_the_log_or_the_model(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text(_log_text(*_good()))
    for args in (("--out", str(log)), ("--out", str(tmp_path / "f.xml"), "--report", str(log)),
                 ("--out", str(DEFAULT_MODEL))):
        proc = _cli(str(log), *args)
        assert proc.returncode == 2 and "overwrite" in proc.stderr, proc.stderr


def test_load_log_refuses_a_gap(tmp_path):
    t, x1, x2, i1, i2 = _good()
    keep = np.r_[0:5000, 5050:len(t)]
    path = tmp_path / "gap.csv"
    path.write_text(_log_text(t[keep], x1[keep], x2[keep], i1[keep], i2[keep]))
    with pytest.raises(LogError, match=r"a gap of 10\.2 ms"):
        load_log(path, FeedDrive())


def test_a_reversed_sign_is_named(tmp_path):
    """A current logged with the wrong sign gives a negative Je and Be: the tool says so, exit 2, nothing written."""
    log = make_log.make_log(DEFAULT_MODEL, tmp_path / "log.csv", duration_s=2.0)
    text = log.read_text().splitlines()
    flipped = [text[0]] + [",".join([*r.split(",")[:3], str(-float(r.split(",")[3])), r.split(",")[4]])
                           for r in text[1:]]
    log.write_text("\n".join(flipped) + "\n")
    out = tmp_path / "fitted.xml"
    proc = _cli(str(log), "--out", str(out))
    assert proc.returncode == 2 and "sign of the current or of the position reversed" in proc.stderr, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("window_ms", ["0.1", "1000", "1e9"])
def test_a_window_outside_the_log_is_refused(tmp_path, window_ms):
    log = tmp_path / "log.csv"
    log.write_text(_log_text(*_good()))
    proc = _cli(str(log), "--out", str(tmp_path / "f.xml"), "--window-ms", window_ms)
    assert proc.returncode == 2 and "samples" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_fifo_is_refused(tmp_path):
    import os
    fifo = tmp_path / "log.csv"
    os.mkfifo(fifo)
    proc = _cli(str(fifo), "--out", str(tmp_path / "f.xml"))
    assert proc.returncode == 2 and "not a regular file" in proc.stderr


def test_make_log_refuses_to_overwrite_the_model_and_bad_options(tmp_path):
    import subprocess
    import sys
    script = str(REPO / "scripts" / "make_log.py")
    for args in (["--out", str(DEFAULT_MODEL)], ["--out", str(tmp_path / "l.csv"), "--duration", "0"],
                 ["--out", str(tmp_path / "l.csv"), "--profile", "foo"]):
        proc = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, cwd=REPO, timeout=60)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
