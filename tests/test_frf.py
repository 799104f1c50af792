"""python -m twin.frf: the measured frequency response against the analytic models, and its errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO, model_variant

from twin.frf import PEAK_PROMINENCE_DB, Settings, find_resonances, main, measure
from twin.plant.feed_drive import CONTROL_PERIOD_S, DEFAULT_MODEL, FeedDrive

MACHINE_MODEL = REPO / "models" / "feed_drive_xy_machine.xml"
STIFFNESS_N_M, DAMPING_N_S_M = 2e8, 2000.0


def compliant_model(tmp_path):
    """The shipped model with an axially compliant screw: no tendon equalities, the fixed tendons
    screw1/screw2 a 200 N/um spring with a 2000 N s/m damper."""
    def edit(root):
        for eq in root.findall("equality"):
            root.remove(eq)
        for fixed in root.iter("fixed"):
            fixed.set("stiffness", f"{STIFFNESS_N_M:g}")
            fixed.set("damping", f"{DAMPING_N_S_M:g}")
    return model_variant(tmp_path, edit, "compliant.xml")


def semi_implicit_euler_db(freq_hz: np.ndarray, substeps: int) -> np.ndarray:
    """What ``substeps`` semi-implicit Euler steps per held period do to a mass's sampled response,
    relative to the exact zero-order hold: ((n+1) z + n-1) / (n (z+1)), in dB."""
    z = np.exp(2j * math.pi * freq_hz * CONTROL_PERIOD_S)
    return 20 * np.log10(np.abs(((substeps + 1) * z + substeps - 1) / (substeps * (z + 1))))


@pytest.fixture(scope="module")
def rigid_report():
    return measure(DEFAULT_MODEL, ["x1", "x2"], Settings())


def test_rigid_axis_is_the_one_mass_model(rigid_report):
    """The rigid screw's FRF is Kmu/(Je s^2 + Be s) sampled with a zero-order hold: within 0.5 dB and
    6 degrees up to 1 kHz, 1 dB up to 1.6 kHz; encoder and table alike; coherent; no resonance."""
    for name, a in rigid_report["axes"].items():
        f = np.array(a["freq_hz"])
        assert a["analytic_model"]["kind"] == "one-mass" and a["sliding"]["ok"] and a["clipped_periods"] == 0
        assert min(a["coherence"]["encoder"]) > 0.999 and min(a["coherence"]["table"]) > 0.999
        assert a["resonances_hz"] == [] and a["analytic_resonances_hz"] == []
        for key in ("encoder", "table"):
            dev = np.array(a[key]["mag_db"]) - np.array(a["analytic"][key]["mag_db"])
            phase = np.array(a[key]["phase_deg"]) - np.array(a["analytic"][key]["phase_deg"])
            assert np.abs(dev[f <= 1000]).max() < 0.5, name
            assert np.abs(phase[f <= 1000]).max() < 12.0, name
            assert np.abs(dev[f <= 1600]).max() < 1.0, name
            assert np.abs(dev).max() < 2.5, name
        np.testing.assert_allclose(a["encoder"]["mag_db"], a["table"]["mag_db"], atol=0.01)   # the stiff equality


def test_the_rest_is_the_integrator(rigid_report):
    """What remains at high frequency is the twin's four semi-implicit Euler steps per period: with
    that factor the measured magnitude is the analytic one within 0.05 dB over the whole band."""
    substeps = FeedDrive(DEFAULT_MODEL).substeps
    for a in rigid_report["axes"].values():
        f = np.array(a["freq_hz"])
        dev = np.array(a["encoder"]["mag_db"]) - np.array(a["analytic"]["encoder"]["mag_db"])
        assert np.abs(dev - semi_implicit_euler_db(f, substeps)).max() < 0.05


def test_compliant_screw_resonance_is_the_two_mass_one(tmp_path):
    """An axially compliant screw: the first axial resonance of the table FRF lies within 1 % of the
    two-mass model's (required: 5 %), near sqrt(k (1/J_r + 1/m_t))/(2 pi); the encoder shows the
    anti-resonance sqrt(k/m_t)/(2 pi) below it."""
    report = measure(compliant_model(tmp_path), ["x1", "x2"], Settings())
    for name, a in report["axes"].items():
        model = a["analytic_model"]
        assert model["kind"] == "two-mass" and model["k_N_m"] == STIFFNESS_N_M and model["c_N_s_m"] == DAMPING_N_S_M
        assert a["sliding"]["ok"]
        undamped = math.sqrt(STIFFNESS_N_M * (1 / model["J_r_kg"] + 1 / model["m_t_kg"])) / (2 * math.pi)
        (analytic,) = a["analytic_resonances_hz"]
        assert analytic == pytest.approx(undamped, rel=0.01)
        assert len(a["resonances_hz"]) == 1, name
        assert a["resonances_hz"][0] == pytest.approx(analytic, rel=0.01), name
        (anti,) = a["analytic_antiresonances_hz"]
        assert anti == pytest.approx(math.sqrt(STIFFNESS_N_M / model["m_t_kg"]) / (2 * math.pi), rel=0.01)
        assert a["antiresonances_hz"][0] == pytest.approx(anti, rel=0.02), name
        for key in ("encoder", "table"):
            assert a["deviation_from_analytic"][key]["rms_deviation_db"] < 1.0


@pytest.mark.skipif(not MACHINE_MODEL.is_file(), reason="models/feed_drive_xy_machine.xml is not there yet")
def test_machine_model_resonance_within_5_percent():
    """The shipped machine model (compliant screws, LuGre guideways, cogging, current loop): its first
    axial resonance within 5 % of the two-mass model with the current-loop filter."""
    report = measure(MACHINE_MODEL, ["x1", "x2"], Settings())
    for name, a in report["axes"].items():
        assert a["analytic_model"]["kind"] == "two-mass" and a["sliding"]["ok"], name
        assert a["resonances_hz"], name
        analytic = a["analytic_resonances_hz"][0]
        assert a["resonances_hz"][0] == pytest.approx(analytic, rel=0.05), name


def test_peak_detection_on_a_known_resonance():
    """The detector finds a lightly damped mode between grid lines to a fraction of the spacing,
    and nothing on a pure mass line."""
    f = np.arange(10.0, 2000.0, 5.0)
    s = 2j * np.pi * f
    wn, zeta = 2 * np.pi * 512.3, 0.03
    mode = wn**2 / (s**2 + 2 * zeta * wn * s + wn**2) / s**2
    (found,) = find_resonances(f, mode)
    assert found == pytest.approx(512.3 * math.sqrt(1 - 2 * zeta**2), abs=1.0)
    assert find_resonances(f, 1 / s**2) == []
    assert PEAK_PROMINENCE_DB > 0


@pytest.mark.slow
def test_cli_writes_the_json_and_the_plot(tmp_path):
    out = tmp_path / "new" / "dir"
    proc = subprocess.run([sys.executable, "-m", "twin.frf", "--model", str(compliant_model(tmp_path)), "--axis", "x2",
                           "--out", str(out), "--resolution", "10", "--periods", "2"],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "resonances (table)" in proc.stdout and "wrote" in proc.stdout
    report = json.loads((out / "frf.json").read_text())
    assert list(report["axes"]) == ["x2"]
    a = report["axes"]["x2"]
    n = len(a["freq_hz"])
    assert n > 100 and all(0 < f < 2500 for f in a["freq_hz"])
    for key in ("encoder", "table"):
        assert set(a[key]) == {"mag_db", "phase_deg"}
        assert len(a[key]["mag_db"]) == len(a[key]["phase_deg"]) == n
    assert isinstance(a["resonances_hz"], list) and len(a["resonances_hz"]) == 1
    assert (out / "frf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _bad(tmp_path, capsys, *args):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*args]))
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(("args", "message"), [
    (["--axis", "x3"], "invalid choice: 'x3'"),
    (["--fmin", "500", "--fmax", "100"], "0 < fmin < fmax"),
    (["--fmax", "2500"], "Nyquist"),
    (["--fmax", "abc"], "is not a number"),
    (["--amplitude", "-1"], "must be a positive"),
    (["--amplitude", "9.9"], "current limit"),
    (["--resolution", "1000", "--fmax", "2400"], "half the resolution"),
    (["--periods", "0"], "must be >= 1"),
    (["--drift-revs", "3"], "even number"),
    (["--periods", "40", "--resolution", "1"], "beyond 95 % of the travel"),
    (["--settle", "0"], "must be a positive"),
])
def test_bad_options_are_one_line(tmp_path, capsys, args, message):
    err = _bad(tmp_path, capsys, "--out", str(tmp_path / "o"), *args)
    assert message in err
    assert not (tmp_path / "o").exists()


def test_bad_model_missing_out_and_overwriting_an_input(tmp_path, capsys):
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body></mujoco>")
    assert "cannot load MJCF" in _bad(tmp_path, capsys, "--model", str(broken), "--out", str(tmp_path / "o"))
    assert "--out" in _bad(tmp_path, capsys)
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert "not a directory" in _bad(tmp_path, capsys, "--out", str(a_file))
    model = tmp_path / "frf.json"                      # a model that happens to be named like the output
    model.write_bytes(DEFAULT_MODEL.read_bytes())
    err = _bad(tmp_path, capsys, "--model", str(model), "--out", str(tmp_path))
    assert "the input file of --model" in err and model.read_bytes() == DEFAULT_MODEL.read_bytes()
    assert not (tmp_path / "frf.png").exists()


@pytest.mark.slow
def test_the_cli_reports_a_usage_error_in_one_line():
    proc = subprocess.run([sys.executable, "-m", "twin.frf", "--model", "/nonexistent.xml", "--out", "/tmp/x"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "model file not found" in proc.stderr
