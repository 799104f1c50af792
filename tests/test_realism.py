"""The realistic profile: encoder quantization, differentiation, drive delay/lag/noise, seeds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import PARAMS, run_cli

from twin.plant.drive import Drive
from twin.plant.feed_drive import AXES, FeedDrive
from twin.plant.profiles import PROFILES, DriveProfile, SensingProfile
from twin.plant.sensors import Encoder
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, prepare, run

Q = 0.01 / 2**17        # 76.29 nm


def test_encoder_resolution_is_the_papers():
    assert Q == pytest.approx(76.29e-9, rel=1e-4)


def test_quantized_position_and_backward_difference():
    """Positions are whole counts below the true one; velocity is the count difference over T."""
    plant = FeedDrive()
    sensor = Encoder(SensingProfile(counts_per_rev=2**17, velocity="difference"), [0.01, 0.01], 2e-4,
                     np.random.default_rng(0))
    truth, measured, velocity = [], [], []
    for k in range(50):
        plant.data.qpos[plant.model.joint("rotor1").qposadr[0]] = 2 * math.pi * (3e-7 * k + 1e-9) / 0.01
        pos, vel = sensor.measure(plant)
        truth.append(plant.encoder_positions()[0])
        measured.append(pos[0])
        velocity.append(vel[0])
    counts = np.array(measured) / Q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.all(np.array(measured) <= np.array(truth) + 1e-15)
    assert np.all(np.array(truth) - np.array(measured) < Q)
    np.testing.assert_allclose(velocity[1:], np.diff(measured) / 2e-4, rtol=1e-12)
    assert velocity[0] == 0.0


def test_jitter_is_seeded():
    def sample(seed):
        plant = FeedDrive()
        sensor = Encoder(SensingProfile(counts_per_rev=2**17, noise_counts=0.3, velocity="difference"),
                         [0.01, 0.01], 2e-4, np.random.default_rng(seed))
        return [sensor.measure(plant)[0][0] for _ in range(200)]
    a, b, c = sample(1), sample(1), sample(2)
    assert a == b and a != c
    assert set(np.round(np.array(a) / Q).astype(int)) <= {-2, -1, 0, 1}   # 0.3 count jitter around 0


def test_velocity_filter_is_first_order():
    plant = FeedDrive()
    f = 500.0
    sensor = Encoder(SensingProfile(velocity="shaft", velocity_filter_hz=f), [0.01, 0.01], 2e-4,
                     np.random.default_rng(0))
    plant.data.qvel[plant.model.joint("rotor1").dofadr[0]] = 2 * math.pi * 0.1 / 0.01    # 0.1 m/s
    out = [sensor.measure(plant)[1][0] for _ in range(10)]
    a = 1 - math.exp(-2 * math.pi * f * 2e-4)
    np.testing.assert_allclose(out, [0.1 * (1 - (1 - a) ** (k + 1)) for k in range(10)], rtol=1e-12)


def _drive(profile, rng=None):
    return Drive([PARAMS.plant[a].Kmu for a in AXES], [10.0, 10.0], profile, 2e-4, rng)


def test_drive_delay_lag_saturation():
    plant = FeedDrive()
    delayed = _drive(DriveProfile(delay_steps=1))
    assert delayed.apply([124.76, 0.0], plant) == [0.0, 0.0]       # computed at k, applied at k+1
    assert delayed.apply([0.0, 0.0], plant) == [1.0, 0.0]
    assert list(plant.data.ctrl) == [1.0, 0.0]
    lag = _drive(DriveProfile(current_loop_hz=2000.0))
    a = 1 - math.exp(-2 * math.pi * 2000.0 * 2e-4)
    currents = [lag.apply([1247.6, 0.0], plant)[0] for _ in range(3)]
    np.testing.assert_allclose(currents, [10 * (1 - (1 - a) ** k) for k in (1, 2, 3)], rtol=1e-12)
    assert _drive(DriveProfile()).apply([1e6, -1e6], plant) == [10.0, -10.0]


def test_drive_noise_and_ripple():
    plant = FeedDrive()
    noisy = _drive(DriveProfile(current_noise_A=0.02), np.random.default_rng(3))
    samples = np.array([noisy.apply([124.76, 0.0], plant) for _ in range(4000)])
    assert samples[:, 0].mean() == pytest.approx(1.0, abs=0.002) and samples[:, 0].std() == pytest.approx(0.02, rel=0.1)
    ripple = _drive(DriveProfile(torque_ripple=0.01, pole_pairs=4))
    plant.data.qpos[plant.model.joint("rotor1").qposadr[0]] = math.pi / 48    # 6*4*theta = pi/2
    assert ripple.apply([124.76, 0.0], plant)[0] == pytest.approx(1.01, rel=1e-12)


@pytest.mark.slow
def test_same_seed_same_numbers_different_seed_different_numbers(tmp_path):
    """A realistic scenario run twice with one seed gives identical metrics JSON; another seed does not."""
    paths = [tmp_path / f"{name}.json" for name in ("a", "b", "c")]
    for path, seed in zip(paths, ("7", "7", "8")):
        proc = run_cli("--scenario", "paper-experiment", "--duration", "0.6", "--seed", seed,
                       "--metrics-json", str(path))
        assert proc.returncode == 0, proc.stderr
    a, b, c = (json.loads(p.read_text()) for p in paths)
    assert a == b
    assert a["axes"] != c["axes"]


@pytest.fixture(scope="module")
def experiment():
    out = {}
    for name in ("asmc", "asmcig", "asmcu"):
        mem = MemorySink()
        result = run(prepare(RunConfig(controller=name, scenario="paper-experiment")), [mem])
        report = result.to_json()
        assert result.status == "ok"
        out[name] = (report, mem)
    return out


def test_raising_lambda_raises_chattering_and_energy(experiment):
    """Table 5's mechanism: ASMCIG (lambda 2000) has a larger std(u) and uses more electrical energy."""
    asmc, asmcig = experiment["asmc"][0], experiment["asmcig"][0]
    for axis in ("x1", "x2"):
        assert asmcig["axes"][axis]["input_std_N"] > 1.05 * asmc["axes"][axis]["input_std_N"]
        assert asmcig["axes"][axis]["energy_electrical_J"] > asmc["axes"][axis]["energy_electrical_J"]
        assert asmcig["axes"][axis]["max_abs_error_m"] < asmc["axes"][axis]["max_abs_error_m"]


def test_asmcu_max_error_below_asmc_in_the_experiment(experiment):
    for axis in ("x1", "x2"):
        assert experiment["asmcu"][0]["axes"][axis]["max_abs_error_m"] < \
            experiment["asmc"][0]["axes"][axis]["max_abs_error_m"]


def test_realistic_measurement_is_quantized_and_noisy(experiment):
    report, mem = experiment["asmcu"]
    assert report["profile"] == "realistic" and report["preset"] == "experiment"
    counts = mem["x1/meas/pos_m"] / Q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-5)
    assert np.any(mem["x1/current_A"] != mem["x1/force_cmd_N"] / 124.76)    # the drive's current errs
    assert set(PROFILES) == {"ideal", "realistic"}
