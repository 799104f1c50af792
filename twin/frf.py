"""Frequency response of the feed drive: ``python -m twin.frf --model FILE --out DIR``.

Measures, per axis, the frequency response from the motor current to the encoder position (rotor
angle * p/(2 pi)) and to the table position (slide joint) by exciting the twin, as a drive's
commissioning tool does on a machine, and sets it beside the analytic linear model read off the
compiled MJCF. Writes ``DIR/frf.json`` and a Bode plot ``DIR/frf.png``. The method (docs/frf.md):

* Excitation: an odd random-phase multisine (seeded; crest factor reduced by clipping) of
  ``--amplitude`` A peak on the odd harmonics of f0 = resolution/2 within [fmin, fmax], periodic
  in P = 1/f0 (by default f0 = 2.5 Hz, P = 0.4 s, 398 lines from 12.5 to 1997.5 Hz), added to
  the current of a weak position/velocity loop (double pole at 5 Hz, with friction and damping
  feedforward) that drags the axis through the measurement at a constant drift of exactly
  ``--drift-revs`` (even) screw revolutions per period. The axis keeps sliding, so Coulomb
  friction is a constant force and the plant is its linear part; every disturbance periodic in
  the rotor angle (cogging, the nut's once-per-revolution torque) falls on even harmonics of f0,
  which are not excited.
* Estimate: after ``--settle`` seconds (whole periods), the exact DFT of each of ``--periods``
  periods of the applied current i and of the position increments; H = sum(D I*)/sum(|I|^2)/(z - 1)
  at every excited line, z = exp(j 2 pi f T). From the applied current, so the loop's feedback
  does not bias it. Coherence over the periods (1 for a linear, periodic response).
* Analytic model: one-mass ``Kmu/(Je s^2 + Be s)`` for a rigid screw (tendon equality
  ``screw{i}``); the two-mass model for an axially compliant one (rotor side J_r, table side m_t,
  the tendon's stiffness k and damping c between), with the motor's current-loop filter if it has
  one. ``analytic`` is its exact zero-order-hold response at the control period (what a perfectly
  integrated twin sampled at 5 kHz gives), ``analytic_continuous`` the continuous-time one.
* Resonances: peaks (prominence >= 3 dB) of the table's accelerance |H_table|*(2 pi f)^2 on the
  coherent lines, refined by a parabola; anti-resonances: dips of the encoder's accelerance.

Every user error ends with one line on stderr and exit status 2; a simulation that fails, with 1.
"""

from __future__ import annotations

import argparse
import io
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.linalg import eigvals, expm
from scipy.signal import find_peaks

from twin.cli import (
    EXIT_RUN_FAILED,
    Parser,
    check_distinct_outputs,
    check_output_path,
    guarded,
    integer,
    positive,
    seed,
    write_atomic,
    write_json_atomic,
)
from twin.errors import ParameterError, SimulationError, TwinError
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S, DEFAULT_MODEL, FeedDrive
from twin.startup import run_command

DEFAULT_AMPLITUDE_A = 1.5
"""Peak current of the multisine [A] (a sixth of the shipped model's limit)."""
DEFAULT_FMIN_HZ = 10.0
DEFAULT_FMAX_HZ = 2000.0
DEFAULT_RESOLUTION_HZ = 5.0
"""Spacing of the excited lines [Hz]: odd harmonics of f0 = 2.5 Hz, a period of 0.4 s."""
DEFAULT_PERIODS = 3
DEFAULT_SETTLE_S = 0.6
"""Time run before measuring [s], rounded up to whole periods: the drift's start and the loop's
transient (double pole at LOOP_HZ) decay to ~1e-7 of their size (coherence 1 - 1e-9)."""
DEFAULT_DRIFT_REVS = 2
"""Screw revolutions per multisine period: 50 mm/s on a 10 mm lead at the default resolution."""
LOOP_HZ = 5.0
"""Double pole of the drift loop [Hz], below the excited band."""
RAMP_S = 0.1
"""The drift's smooth start [s] (inside the first settling period)."""
CLIPPING_ITERATIONS = 30
"""Crest-factor reduction of the multisine: clip at 90 % of the peak, restore the line amplitudes."""
COHERENT = 0.9
"""Lines with a coherence below this are left out of resonance detection and comparisons."""
PEAK_PROMINENCE_DB = 3.0
"""A resonance (or anti-resonance) stands out of the accelerance by at least this much [dB]."""
MAX_DURATION_S = 600.0
"""Longest simulated measurement per axis [s]."""
NYQUIST_HZ = 0.5 / CONTROL_PERIOD_S


@dataclass(frozen=True)
class Settings:
    """How an FRF is measured (the command line's options)."""

    amplitude_A: float = DEFAULT_AMPLITUDE_A
    fmin_hz: float = DEFAULT_FMIN_HZ
    fmax_hz: float = DEFAULT_FMAX_HZ
    resolution_hz: float = DEFAULT_RESOLUTION_HZ
    periods: int = DEFAULT_PERIODS
    settle_s: float = DEFAULT_SETTLE_S
    drift_revs: int = DEFAULT_DRIFT_REVS
    seed: int = 0

    @property
    def period_samples(self) -> int:
        """Control periods in one multisine period (P = 2/resolution)."""
        return max(1, round(2.0 / (self.resolution_hz * CONTROL_PERIOD_S)))

    @property
    def f0_hz(self) -> float:
        """Frequency of the multisine's period [Hz]; the excited lines are its odd harmonics."""
        return 1.0 / (self.period_samples * CONTROL_PERIOD_S)

    def lines(self) -> np.ndarray:
        """Harmonic numbers of the excited lines: odd, within [fmin, fmax]."""
        n = self.period_samples
        k = np.arange(1, n // 2, 2)
        f = k * self.f0_hz
        return k[(f >= self.fmin_hz * (1 - 1e-9)) & (f <= self.fmax_hz * (1 + 1e-9))]

    @property
    def settle(self) -> int:
        """Periods run before measuring: settle_s rounded up (at least one)."""
        return max(1, math.ceil(self.settle_s / (self.period_samples * CONTROL_PERIOD_S) - 1e-9))

    @property
    def duration_s(self) -> float:
        """Simulated time per axis [s]."""
        return (self.settle + self.periods) * self.period_samples * CONTROL_PERIOD_S

    def check(self) -> None:
        """Raise ParameterError for settings that cannot give an FRF."""
        if not 0.0 < self.fmin_hz < self.fmax_hz:
            raise ParameterError(f"the frequency range must have 0 < fmin < fmax, got {self.fmin_hz:g} to "
                                 f"{self.fmax_hz:g} Hz")
        if self.fmax_hz >= NYQUIST_HZ:
            raise ParameterError(f"--fmax {self.fmax_hz:g} Hz must be below {NYQUIST_HZ:g} Hz, the Nyquist frequency "
                                 f"of the {1e-3 / CONTROL_PERIOD_S:g} kHz control rate")
        if 2.0 / self.resolution_hz > MAX_DURATION_S / 2:
            raise ParameterError(f"--resolution {self.resolution_hz:g} Hz needs a {2.0 / self.resolution_hz:g} s "
                                 f"period; at most {MAX_DURATION_S / 2:g} s")
        if self.fmin_hz < self.f0_hz * (1 - 1e-9):
            raise ParameterError(f"--fmin {self.fmin_hz:g} Hz is below half the resolution ({self.f0_hz:g} Hz, the "
                                 "lowest line a period of the multisine has)")
        if len(self.lines()) < 2:
            raise ParameterError(f"{self.fmin_hz:g} to {self.fmax_hz:g} Hz holds fewer than two lines "
                                 f"{2 * self.f0_hz:g} Hz apart; widen the range or refine --resolution")
        if self.drift_revs < 2 or self.drift_revs % 2:
            raise ParameterError(f"--drift-revs must be an even number of revolutions >= 2, got {self.drift_revs} "
                                 "(the rotor-periodic disturbances then miss the excited odd lines)")
        if self.duration_s > MAX_DURATION_S:
            raise ParameterError(f"the measurement lasts {self.duration_s:g} s per axis, more than "
                                 f"{MAX_DURATION_S:g} s; fewer --periods or a coarser --resolution")


def multisine(settings: Settings) -> np.ndarray:
    """One period of the excitation, peak 1 (multiply by the amplitude [A]): equal amplitudes on
    the odd lines, random phases (``settings.seed``), crest factor reduced by iterative clipping."""
    n, lines = settings.period_samples, settings.lines()
    rng = np.random.default_rng(settings.seed)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[lines] = np.exp(1j * rng.uniform(0.0, 2.0 * math.pi, len(lines)))
    x = np.fft.irfft(spectrum, n)
    for _ in range(CLIPPING_ITERATIONS):
        peak = np.abs(x).max()
        phases = np.angle(np.fft.rfft(np.clip(x, -0.9 * peak, 0.9 * peak))[lines])
        spectrum[:] = 0.0
        spectrum[lines] = np.exp(1j * phases)
        x = np.fft.irfft(spectrum, n)
    return x / np.abs(x).max()


# -- the analytic model -------------------------------------------------------------------

@dataclass(frozen=True)
class AxisModel:
    """The linear model of one axis, from the commanded current [A] to positions [m].

    Continuous state space ``xdot = A x + B i``; ``encoder`` and ``table`` are output rows.
    """

    kind: str
    parameters: dict
    A: np.ndarray
    B: np.ndarray
    encoder: np.ndarray
    table: np.ndarray


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    return mujoco.mj_name2id(model, kind, name)


def analytic_model(plant: FeedDrive, axis: int) -> AxisModel:
    """The linear part of axis ``axis`` (0-based) of the compiled model (friction excluded).

    Rigid screw (a tendon equality ``screw{i}``): one mass, ``Kmu/(Je s^2 + Be s)`` with Je, Be of
    FeedDrive.params. Axially compliant screw (none): two masses in the table's coordinates, the
    rotor side ``J_r = M_rotor*(2 pi/p)^2`` (mass matrix diagonal, armature included) with damping
    ``h*(2 pi/p)^2``, the table side ``m_t = M_slide`` with its joint damping, the tendon's stiffness
    k and damping c between them, and the force Kmu*i on the rotor side. A motor whose current loop
    is a filter (dyntype filter or filterexact, time constant dynprm[0]) adds its first-order lag.
    """
    m, p = plant.model, plant.params[axis]
    i = axis + 1
    slide = m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, f"x{i}")]
    rotor = m.jnt_dofadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, f"rotor{i}")]
    tendon = _id(m, mujoco.mjtObj.mjOBJ_TENDON, f"screw{i}")
    actuator = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{i}")
    rigid = _id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"screw{i}") >= 0
    ratio = 2.0 * math.pi / p.lead_m
    if rigid:
        A = np.array([[0.0, 1.0], [0.0, -p.Be / p.Je]])
        B = np.array([[0.0], [p.Kmu / p.Je]])
        enc = tab = np.array([[1.0, 0.0]])
        kind, params = "one-mass", {"Je_kg": p.Je, "Be_N_s_m": p.Be, "Kmu_N_A": p.Kmu}
    else:
        data = mujoco.MjData(m)
        mujoco.mj_forward(m, data)
        mass = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, data, mass)
        jr, br = mass[rotor, rotor] * ratio**2, m.dof_damping[rotor] * ratio**2
        mt, bt = mass[slide, slide], float(m.dof_damping[slide])
        k, c = float(np.ravel(m.tendon_stiffness)[tendon]), float(np.ravel(m.tendon_damping)[tendon])
        # states: rotor-side position y (encoder) and velocity, table position x and velocity
        A = np.array([[0.0, 1.0, 0.0, 0.0],
                      [-k / jr, -(br + c) / jr, k / jr, c / jr],
                      [0.0, 0.0, 0.0, 1.0],
                      [k / mt, c / mt, -k / mt, -(bt + c) / mt]])
        B = np.array([[0.0], [p.Kmu / jr], [0.0], [0.0]])
        enc, tab = np.array([[1.0, 0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0, 0.0]])
        kind = "two-mass"
        params = {"J_r_kg": jr, "B_r_N_s_m": br, "m_t_kg": mt, "B_t_N_s_m": bt, "k_N_m": k, "c_N_s_m": c,
                  "Kmu_N_A": p.Kmu,
                  "undamped_resonance_hz": math.sqrt(k * (1.0 / jr + 1.0 / mt)) / (2.0 * math.pi)}
    if int(m.actuator_dyntype[actuator]) in (int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT)):
        tau = float(m.actuator_dynprm[actuator, 0])
        n = A.shape[0]
        A = np.block([[A, B], [np.zeros((1, n)), np.array([[-1.0 / tau]])]])
        B = np.vstack([np.zeros((n, 1)), [[1.0 / tau]]])
        enc, tab = np.hstack([enc, [[0.0]]]), np.hstack([tab, [[0.0]]])
        params["current_loop_time_constant_s"] = tau
    return AxisModel(kind, params, A, B, enc, tab)


def _evaluate(A: np.ndarray, B: np.ndarray, C: np.ndarray, points: np.ndarray) -> np.ndarray:
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(s * eye - A, B))[0, 0] for s in points])


def sampled_response(model: AxisModel, freq_hz: np.ndarray, period_s: float = CONTROL_PERIOD_S) -> dict:
    """Encoder and table response of ``model`` with the current held over each period and the
    positions sampled at its start (the exact zero-order-hold discretisation), complex [m/A]."""
    n = model.A.shape[0]
    aug = expm(np.block([[model.A, model.B], [np.zeros((1, n + 1))]]) * period_s)
    ad, bd = aug[:n, :n], aug[:n, n:]
    z = np.exp(2j * math.pi * freq_hz * period_s)
    return {"encoder": _evaluate(ad, bd, model.encoder, z), "table": _evaluate(ad, bd, model.table, z)}


def continuous_response(model: AxisModel, freq_hz: np.ndarray) -> dict:
    """Encoder and table response H(j 2 pi f) of the continuous model, complex [m/A]."""
    s = 2j * math.pi * freq_hz
    return {"encoder": _evaluate(model.A, model.B, model.encoder, s),
            "table": _evaluate(model.A, model.B, model.table, s)}


def analytic_modes(model: AxisModel) -> tuple[list[float], list[float]]:
    """Natural frequencies [Hz] of the model's lightly damped poles (resonances) and of the
    encoder's complex zeros (anti-resonances), ascending."""
    def natural(roots) -> list[float]:
        return sorted(float(abs(r)) / (2.0 * math.pi) for r in roots
                      if np.isfinite(r) and r.imag > 1e-9 * max(1.0, abs(r)))
    n = model.A.shape[0]
    # transmission zeros: finite generalised eigenvalues of the system pencil [[A, B], [C, 0]]
    pencil = np.block([[model.A, model.B], [model.encoder, np.zeros((1, 1))]])
    zeros = eigvals(pencil, np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n + 1))]]))
    return natural(np.linalg.eigvals(model.A)), natural(zeros)


# -- the measurement ----------------------------------------------------------------------

@dataclass
class Measurement:
    """One axis's measured response on the excited lines."""

    freq_hz: np.ndarray
    encoder: np.ndarray
    table: np.ndarray
    coherence_encoder: np.ndarray
    coherence_table: np.ndarray
    drift_m_s: float
    min_encoder_velocity_m_s: float
    min_table_velocity_m_s: float
    max_abs_current_A: float
    clipped_periods: int

    @property
    def sliding(self) -> bool:
        """Whether the rotor and the table moved forward through the whole measurement."""
        return self.min_encoder_velocity_m_s > 0.0 and self.min_table_velocity_m_s > 0.0


def check_feasible(plant: FeedDrive, axis: int, settings: Settings) -> None:
    """Refuse (ParameterError) a measurement that needs more current than the drive's limit or more
    travel than the axis has."""
    p = plant.params[axis]
    drift = settings.drift_revs * p.lead_m * settings.f0_hz
    steady = (p.L + p.Be * drift) / p.Kmu
    if settings.amplitude_A + steady >= p.current_limit_A:
        raise ParameterError(f"axis {p.name}: the excitation's {settings.amplitude_A:g} A peak plus the "
                             f"{steady:.3g} A that drag the axis at {drift * 1e3:g} mm/s reach the current "
                             f"limit {p.current_limit_A:g} A; lower --amplitude")
    plant.reset()
    start = plant.table_positions()[axis]
    end = start + drift * settings.duration_s
    if end > p.travel_m[1] - 0.05 * (p.travel_m[1] - p.travel_m[0]):
        raise ParameterError(f"axis {p.name}: the measurement drifts {drift * settings.duration_s * 1e3:.0f} mm "
                             f"from {start * 1e3:g} mm, beyond 95 % of the travel (to {p.travel_m[1] * 1e3:g} mm); "
                             "fewer --periods, --settle or --drift-revs, or a coarser --resolution")


def measure_axis(plant: FeedDrive, axis: int, settings: Settings) -> Measurement:
    """Excite axis ``axis`` (0-based; the other gets no current) from the home state and estimate
    its responses (raises SimulationError if the simulation fails)."""
    check_feasible(plant, axis, settings)
    p = plant.params[axis]
    period = CONTROL_PERIOD_S
    n_per, lines = settings.period_samples, settings.lines()
    wave = settings.amplitude_A * multisine(settings)
    drift = settings.drift_revs * p.lead_m * settings.f0_hz
    w = 2.0 * math.pi * LOOP_HZ
    kd, kp = max(0.0, 2.0 * p.Je * w - p.Be), p.Je * w * w      # closed loop Je*(s + w)^2
    limit = p.current_limit_A
    n = (settings.settle + settings.periods) * n_per + 1
    enc, tab, enc_v, tab_v, cur = (np.empty(n) for _ in range(5))
    plant.reset()
    x0 = plant.encoder_positions()[axis]
    currents = [0.0] * len(AXES)
    clipped = 0
    for k in range(n):
        t = k * period
        tau = min(t / RAMP_S, 1.0)
        v_r = drift * (3.0 * tau**2 - 2.0 * tau**3)
        x_r = x0 + (drift * RAMP_S * (tau**3 - tau**4 / 2.0) if tau < 1.0 else drift * (RAMP_S / 2.0 + t - RAMP_S))
        x, v = plant.encoder_positions()[axis], plant.encoder_velocities()[axis]
        enc[k], enc_v[k] = x, v
        tab[k], tab_v[k] = plant.table_positions()[axis], plant.table_velocities()[axis]
        force = p.Be * v_r + (p.L if v_r > 0.0 else 0.0) + kp * (x_r - x) + kd * (v_r - v)
        c = force / p.Kmu + wave[k % n_per]
        if not -limit < c < limit:
            clipped += 1
            c = min(max(c, -limit), limit)
        cur[k] = currents[axis] = c
        plant.set_current(currents)
        plant.step(plant.substeps)
    warnings = plant.warnings()
    if warnings or not (np.all(np.isfinite(enc)) and np.all(np.isfinite(tab))):
        raise SimulationError(f"axis {p.name}: the simulation failed during the measurement"
                              + (f" (MuJoCo warning {', '.join(warnings)})" if warnings else " (not finite)"))
    s, m = settings.settle * n_per, settings.periods
    window = slice(s, s + m * n_per)
    current = np.fft.rfft(cur[window].reshape(m, n_per), axis=1)[:, lines]
    z = np.exp(2j * math.pi * lines / n_per)

    def estimate(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = np.fft.rfft(np.diff(y[s:s + m * n_per + 1]).reshape(m, n_per), axis=1)[:, lines]
        cross = (steps * current.conj()).sum(axis=0)
        power_i, power_y = (np.abs(current) ** 2).sum(axis=0), (np.abs(steps) ** 2).sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            coherence = np.abs(cross) ** 2 / (power_i * power_y)
        return cross / power_i / (z - 1.0), np.nan_to_num(coherence)

    h_enc, coh_enc = estimate(enc)
    h_tab, coh_tab = estimate(tab)
    return Measurement(lines * settings.f0_hz, h_enc, h_tab, coh_enc, coh_tab, drift,
                       float(enc_v[window].min()), float(tab_v[window].min()),
                       float(np.abs(cur[window]).max()), clipped)


def accelerance_db(freq_hz: np.ndarray, response: np.ndarray) -> np.ndarray:
    """|H|*(2 pi f)^2 in dB of (m/s^2)/A: flat for a rigid mass, peaks at resonances."""
    return 20.0 * np.log10(np.abs(response) * (2.0 * math.pi * freq_hz) ** 2)


def find_resonances(freq_hz: np.ndarray, response: np.ndarray, coherence: np.ndarray | None = None,
                    dips: bool = False) -> list[float]:
    """Frequencies [Hz] of the peaks (``dips``: the minima) of the accelerance that stand out by
    PEAK_PROMINENCE_DB, on the lines with a coherence of at least COHERENT, each refined by the
    parabola through it and its neighbours (in dB over frequency)."""
    keep = np.ones(len(freq_hz), dtype=bool) if coherence is None else coherence >= COHERENT
    f, a = freq_hz[keep], accelerance_db(freq_hz[keep], response[keep])
    if len(f) < 3:
        return []
    signal = -a if dips else a
    peaks, _ = find_peaks(signal, prominence=PEAK_PROMINENCE_DB)
    found = []
    for j in peaks:
        c2, c1, _ = np.polyfit(f[j - 1:j + 2] - f[j], signal[j - 1:j + 2], 2)
        shift = -c1 / (2.0 * c2) if c2 < 0.0 else 0.0
        found.append(float(f[j] + np.clip(shift, f[j - 1] - f[j], f[j + 1] - f[j])))
    return found


def bode(response: np.ndarray) -> dict:
    """Magnitude [dB of m/A] and phase [deg, unwrapped along frequency, the first line's within
    (-360, 0]] of a complex response."""
    phase = np.degrees(np.unwrap(np.angle(response)))
    if len(phase):
        phase -= 360.0 * math.ceil(phase[0] / 360.0)
    return {"mag_db": (20.0 * np.log10(np.abs(response))).tolist(), "phase_deg": phase.tolist()}


def axis_report(plant: FeedDrive, axis: int, settings: Settings) -> dict:
    """Measure one axis and build its part of frf.json."""
    meas = measure_axis(plant, axis, settings)
    model = analytic_model(plant, axis)
    f = meas.freq_hz
    sampled, continuous = sampled_response(model, f), continuous_response(model, f)
    resonances, antiresonances = analytic_modes(model)
    comparison = {}
    for name, measured, coherence in (("encoder", meas.encoder, meas.coherence_encoder),
                                      ("table", meas.table, meas.coherence_table)):
        ok = coherence >= COHERENT
        dev = 20.0 * np.log10(np.abs(measured[ok]) / np.abs(sampled[name][ok]))
        comparison[name] = {"max_abs_deviation_db": float(np.abs(dev).max()) if dev.size else None,
                            "rms_deviation_db": float(np.sqrt(np.mean(dev**2))) if dev.size else None,
                            "coherent_lines": int(ok.sum()), "lines": len(f)}
    return {
        "freq_hz": f.tolist(),
        "encoder": bode(meas.encoder),
        "table": bode(meas.table),
        "resonances_hz": find_resonances(f, meas.table, meas.coherence_table),
        "antiresonances_hz": find_resonances(f, meas.encoder, meas.coherence_encoder, dips=True),
        "coherence": {"encoder": meas.coherence_encoder.tolist(), "table": meas.coherence_table.tolist()},
        "analytic": {"encoder": bode(sampled["encoder"]), "table": bode(sampled["table"])},
        "analytic_continuous": {"encoder": bode(continuous["encoder"]), "table": bode(continuous["table"])},
        "analytic_resonances_hz": [r for r in resonances if r < NYQUIST_HZ],
        "analytic_antiresonances_hz": [r for r in antiresonances if r < NYQUIST_HZ],
        "analytic_model": {"kind": model.kind, **model.parameters},
        "deviation_from_analytic": comparison,
        "sliding": {"ok": meas.sliding, "drift_m_s": meas.drift_m_s,
                    "min_encoder_velocity_m_s": meas.min_encoder_velocity_m_s,
                    "min_table_velocity_m_s": meas.min_table_velocity_m_s},
        "max_abs_current_A": meas.max_abs_current_A,
        "clipped_periods": meas.clipped_periods,
    }


def measure(model_path: Path, axes: list[str], settings: Settings) -> dict:
    """The whole frf.json: settings, units, model identity and every requested axis."""
    settings.check()
    plant = FeedDrive(model_path)
    for name in axes:
        check_feasible(plant, AXES.index(name), settings)
    report = {
        "model": {"path": str(plant.path), "sha256": plant.sha256},
        "settings": {**asdict(settings), "f0_hz": settings.f0_hz, "settle_periods": settings.settle,
                     "period_s": settings.period_samples * CONTROL_PERIOD_S,
                     "lines": len(settings.lines()), "control_period_s": CONTROL_PERIOD_S,
                     "timestep_s": plant.timestep_s, "loop_hz": LOOP_HZ, "input": "commanded motor current (ctrl)",
                     "excitation": "odd random-phase multisine on a constant drift", "coherent": COHERENT},
        "units": {"freq_hz": "Hz", "mag_db": "dB of m/A (20 log10 |H|)", "phase_deg": "deg, unwrapped",
                  "coherence": "1", "*_kg": "kg (table coordinates)", "*_N_s_m": "N s/m", "k_N_m": "N/m"},
        "axes": {},
    }
    for name in axes:
        report["axes"][name] = axis_report(plant, AXES.index(name), settings)
    return report


# -- output -------------------------------------------------------------------------------

def plot_png(report: dict) -> bytes:
    """Bode plot: per axis, the measured encoder and table magnitude and phase over the analytic model."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = report["axes"]
    fig, grid = plt.subplots(2, len(axes), figsize=(6.4 * len(axes), 7.0), squeeze=False, sharex="col")
    for col, (name, a) in enumerate(axes.items()):
        f = np.array(a["freq_hz"])
        mag, ph = grid[0, col], grid[1, col]
        for key, colour in (("encoder", "C0"), ("table", "C1")):
            mag.semilogx(f, a[key]["mag_db"], color=colour, lw=1.4, label=f"{key}, measured")
            mag.semilogx(f, a["analytic"][key]["mag_db"], color="k" if key == "encoder" else "0.45", lw=1.0,
                         ls="--", label=f"{key}, analytic (sampled)")
            mag.semilogx(f, a["analytic_continuous"][key]["mag_db"], color=colour, lw=0.8, ls=":",
                         label=f"{key}, analytic (continuous)")
            ph.semilogx(f, a[key]["phase_deg"], color=colour, lw=1.4)
            ph.semilogx(f, a["analytic"][key]["phase_deg"], color="k" if key == "encoder" else "0.45", lw=1.0,
                        ls="--")
            ph.semilogx(f, a["analytic_continuous"][key]["phase_deg"], color=colour, lw=0.8, ls=":")
        for r in a["resonances_hz"]:
            for ax in (mag, ph):
                ax.axvline(r, color="C3", lw=0.8, ls="-.")
        model = a["analytic_model"]
        def listed(values) -> str:
            return ", ".join(f"{r:.1f}" for r in values) + " Hz" if values else "none"
        mag.set_title(f"{name}: {model['kind']} model; resonances measured {listed(a['resonances_hz'])}, "
                      f"analytic {listed(a['analytic_resonances_hz'])}", fontsize=9)
        mag.set_ylabel("|position / current| [dB m/A]")
        ph.set_ylabel("phase [deg]")
        ph.set_xlabel("frequency [Hz]")
        for ax in (mag, ph):
            ax.grid(True, which="both", alpha=0.3)
        mag.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Frequency response, current to position: {Path(report['model']['path']).name}", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def summary(report: dict) -> str:
    lines = []
    for name, a in report["axes"].items():
        model = a["analytic_model"]
        if model["kind"] == "two-mass":
            what = (f"two-mass: J_r {model['J_r_kg']:.2f} kg, m_t {model['m_t_kg']:.2f} kg, "
                    f"k {model['k_N_m'] * 1e-6:g} N/um, c {model['c_N_s_m']:g} N s/m")
        else:
            what = f"one-mass: Je {model['Je_kg']:.2f} kg, Be {model['Be_N_s_m']:.1f} N s/m"
        if "current_loop_time_constant_s" in model:
            what += f", current loop {model['current_loop_time_constant_s'] * 1e6:.1f} us"
        lines.append(f"{name} ({what})")
        for label, measured, analytic in (("resonances (table)", a["resonances_hz"], a["analytic_resonances_hz"]),
                                          ("anti-resonances (encoder)", a["antiresonances_hz"],
                                           a["analytic_antiresonances_hz"])):
            if not (measured or analytic):
                continue
            pairs = []
            for r in measured:
                ref = min(analytic, key=lambda x, r=r: abs(x - r)) if analytic else None
                pairs.append(f"{r:.1f} Hz" + (f" (analytic {ref:.1f} Hz, {(r - ref) / ref * 100:+.2f} %)"
                                              if ref else ""))
            lines.append(f"  {label}: {', '.join(pairs) or 'none'}; analytic: "
                         f"{', '.join(f'{r:.1f}' for r in analytic) or 'none'} Hz")
        for key in ("encoder", "table"):
            d = a["deviation_from_analytic"][key]
            if d["max_abs_deviation_db"] is not None:
                lines.append(f"  {key}: |measured - analytic| max {d['max_abs_deviation_db']:.2f} dB, rms "
                             f"{d['rms_deviation_db']:.2f} dB over {d['coherent_lines']}/{d['lines']} coherent lines")
        s = a["sliding"]
        lines.append(f"  drift {s['drift_m_s'] * 1e3:g} mm/s, slowest rotor / table "
                     f"{s['min_encoder_velocity_m_s'] * 1e3:.1f} / {s['min_table_velocity_m_s'] * 1e3:.1f} mm/s, "
                     f"peak current {a['max_abs_current_A']:.2f} A")
    return "\n".join(lines)


def warnings_of(report: dict) -> list[str]:
    """What makes a measured FRF doubtful: the axis stopped (friction acted), the current clipped."""
    out = []
    for name, a in report["axes"].items():
        s = a["sliding"]
        if not s["ok"]:
            slowest = min(s["min_encoder_velocity_m_s"], s["min_table_velocity_m_s"])
            out.append(f"axis {name} stopped or reversed during the measurement (slowest {slowest * 1e3:.2f} mm/s): "
                       "friction distorts the FRF; lower --amplitude or raise --drift-revs")
        if a["clipped_periods"]:
            out.append(f"axis {name}: the current reached the drive's limit in {a['clipped_periods']} periods; "
                       "lower --amplitude")
    return out


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.frf", description=__doc__.split("\n\n")[0])
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL, metavar="FILE",
                   help="MJCF of the plant (default: models/feed_drive_xy.xml)")
    p.add_argument("--axis", choices=[*AXES, "both"], default="both", help="axis to measure (default: both)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory for frf.json and frf.png (created if needed)")
    p.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                   help="write the Bode plot here instead of DIR/frf.png")
    p.add_argument("--amplitude", type=positive("A"), default=DEFAULT_AMPLITUDE_A, metavar="A",
                   help="peak current of the multisine in A (default: %(default)g)")
    p.add_argument("--fmin", type=positive("Hz"), default=DEFAULT_FMIN_HZ, metavar="HZ",
                   help="lowest excited frequency in Hz (default: %(default)g)")
    p.add_argument("--fmax", type=positive("Hz"), default=DEFAULT_FMAX_HZ, metavar="HZ",
                   help=f"highest excited frequency in Hz, below {NYQUIST_HZ:g} (default: %(default)g)")
    p.add_argument("--resolution", type=positive("Hz"), default=DEFAULT_RESOLUTION_HZ, metavar="HZ",
                   help="spacing of the excited lines in Hz; the multisine's period is 2/resolution "
                        "(default: %(default)g)")
    p.add_argument("--periods", type=integer(1), default=DEFAULT_PERIODS, metavar="N",
                   help="measured periods, averaged (default: %(default)s)")
    p.add_argument("--settle", type=positive("seconds"), default=DEFAULT_SETTLE_S, metavar="S",
                   help="time run before measuring while the start transient dies out, rounded up to whole "
                        "periods (default: %(default)g)")
    p.add_argument("--drift-revs", type=integer(2), default=DEFAULT_DRIFT_REVS, metavar="N",
                   help="even number of screw revolutions per period: the drift that keeps the axis sliding "
                        "(default: %(default)s)")
    p.add_argument("--seed", type=seed, default=0, metavar="N", help="seed of the multisine's phases (default: 0)")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return guarded(parser.prog, lambda: _measure_and_write(parser.prog, args), "; nothing written")


def _measure_and_write(prog: str, args: argparse.Namespace) -> int:
    axes = list(AXES) if args.axis == "both" else [args.axis]
    settings = Settings(args.amplitude, args.fmin, args.fmax, args.resolution, args.periods, args.settle,
                        args.drift_revs, args.seed)
    json_path, png_path = args.out / "frf.json", args.plot or args.out / "frf.png"
    started = time.perf_counter()
    if args.out.exists() and not args.out.is_dir():
        raise TwinError(f"--out {args.out}: exists and is not a directory")
    check_distinct_outputs({"--out (frf.json)": json_path, "--plot" if args.plot else "--out (frf.png)": png_path},
                           {"--model": args.model})
    for path in (json_path, png_path):
        check_output_path(path)
    report = measure(args.model, axes, settings)
    report["wall_time_s"] = time.perf_counter() - started
    try:
        write_json_atomic(json_path, report)
        write_atomic(png_path, plot_png(report))
    except OSError as exc:
        print(f"{prog}: error: cannot write {exc.filename or args.out} ({exc.strerror or exc})", file=sys.stderr)
        return EXIT_RUN_FAILED
    print(summary(report))
    for warning in warnings_of(report):
        print(f"{prog}: warning: {warning}", file=sys.stderr)
    print(f"wrote {json_path} and {png_path} ({time.perf_counter() - started:.1f} s)")
    return 0

if __name__ == "__main__":
    run_command(main)
