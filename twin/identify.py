"""Identify the lumped parameters of eq. (3): from a simulated open-loop run, or from a drive's log.

What one does on a real machine to check a model: excite each axis with a known force
(current times Kmu), record the motion, and fit ``u = Je*xdd + Be*xd + L*sign(xd) + d`` by least
squares. On the twin's own exact signals (:func:`open_loop`, :func:`fit_eq3`) it checks that the
MJCF realises Table 1 through the dynamics. On a log (``python -m twin.identify LOG.csv --out
FITTED.xml``) it fits a user's machine and writes a copy of the base model with those values
(twin.plant.model_edit), with a report (docs/calibration.md).

From a log, per axis:

1. velocity and acceleration of the quantised encoder position by a Savitzky-Golay fit (a local
   cubic over ``window_s``, scipy.signal.savgol_filter); the force ``Kmu*i`` is smoothed by the
   same filter, so both sides of eq. (3) see the same linear filter;
2. the samples kept: moving faster than ``MOVING_SPEED_M_S`` and farther than half a window from a
   velocity reversal (where the Coulomb step is smeared by the filter);
3. least squares on ``[a, v, sign(v), 1] @ (Je, Be, L, d)``; each 95 % interval is the wider of
   least squares' (the residuals counted once per filter window, over which they are correlated)
   and a moving-block bootstrap's (blocks of ``BLOCK_S``). They are statistical: the filter's own
   bias (about 0.1-0.2 % on the twin's logs) is not in them. A parameter whose interval is wider than
   +-5 % is reported as not identified, and the fitted model keeps the base model's value for it.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from twin.cli import (
    Parser,
    check_distinct_outputs,
    check_output_path,
    guarded,
    integer,
    positive,
    write_atomic,
    write_json_atomic,
)
from twin.errors import LogError
from twin.plant.feed_drive import AXES, DEFAULT_MODEL, FeedDrive
from twin.plant.model_edit import check_fitted, fitted_xml
from twin.reference.trajectory import check_times, parse_csv_rows
from twin.sim.params import load_params
from twin.startup import run_command

MOVING_SPEED_M_S = 2e-3
"""Samples slower than this are left out of the fit (sticking, the instants of reversal)."""


@dataclass(frozen=True)
class OpenLoopRun:
    """Samples of an open-loop run at every physics step, arrays shaped (steps, axes)."""

    t_s: np.ndarray
    force_N: np.ndarray
    pos_m: np.ndarray
    vel_m_s: np.ndarray
    acc_m_s2: np.ndarray


def default_excitation(t_s: float) -> list[float]:
    """Two sines per axis [N]: velocities of +-0.1 m/s with frequent reversals, inside the travel."""
    w = 2.0 * math.pi
    return [260.0 * math.sin(w * 1.3 * t_s) + 90.0 * math.sin(w * 4.1 * t_s),
            300.0 * math.sin(w * 1.1 * t_s) + 110.0 * math.sin(w * 3.7 * t_s)]


def open_loop(plant: FeedDrive, force_N: Callable[[float], Sequence[float]], duration_s: float,
              force_constants_N_per_A: Sequence[float], disturbance_N: Sequence[float] = (0.0, 0.0)) -> OpenLoopRun:
    """Apply ``force_N(t)`` through the nominal force constants and record the table's motion.

    The acceleration is MuJoCo's ``qacc`` of each step (what an ideal accelerometer reads).
    """
    kmu = np.asarray(force_constants_N_per_A, dtype=float)
    plant.reset()
    plant.set_disturbance(disturbance_N)
    n = round(duration_s / plant.timestep_s)
    slide_dof = [plant.model.joint(a).dofadr[0] for a in AXES]
    t = np.arange(n) * plant.timestep_s
    u, x, xd, xdd = (np.empty((n, len(AXES))) for _ in range(4))
    for k in range(n):
        u[k] = force_N(t[k])
        plant.set_current(u[k] / kmu)
        x[k] = plant.table_positions()
        xd[k] = plant.table_velocities()
        plant.step(1)
        xdd[k] = plant.data.qacc[slide_dof]
    return OpenLoopRun(t, u, x, xd, xdd)


def fit_eq3(run: OpenLoopRun) -> dict[str, dict[str, float]]:
    """Least-squares Je [N s^2/m], Be [N s/m], L [N] per axis, and the fraction of samples used."""
    out = {}
    for i, axis in enumerate(AXES):
        xd = run.vel_m_s[:, i]
        moving = np.abs(xd) > MOVING_SPEED_M_S
        regressors = np.column_stack([run.acc_m_s2[moving, i], xd[moving], np.sign(xd[moving])])
        (je, be, coulomb), *_ = np.linalg.lstsq(regressors, run.force_N[moving, i], rcond=None)
        out[axis] = {"Je": float(je), "Be": float(be), "L": float(coulomb), "used": float(moving.mean())}
    return out


# -- identification from a drive's log ---------------------------------------------------

LOG_COLUMNS = ("t", "x1", "x2", "i1", "i2")
"""A log's columns: time [s], motor-encoder positions [m], applied currents [A]."""
MIN_DURATION_S = 1.0
MIN_SAMPLES = 1000
RATE_RANGE_HZ = (900.0, 11000.0)
"""Sampling rates accepted (1-10 kHz, as drives record); outside it the time is probably not in s."""
WINDOW_S = 0.01
"""Savitzky-Golay window [s]: 10 ms, 51 samples at 5 kHz (velocity noise of a 76 nm quantisation ~ 20 um/s)."""
MIN_WINDOW_SAMPLES = 7
"""The Savitzky-Golay cubic needs a few samples more than its four coefficients."""
BLOCK_S = 0.1
"""Bootstrap block length [s], many filter windows long."""
BOOTSTRAP_SAMPLES = 200
CLIPPED_FRACTION = 0.01
"""A current that sits exactly at its largest value in more than 1 % of the samples was clipped."""
MIN_MOVING_FRACTION = 0.2
"""At least 20 % of the samples must be moving (faster than MOVING_SPEED_M_S) and away from reversals."""
IDENTIFIED_REL = 0.05
"""A parameter whose 95 % interval is wider than +-5 % of its value is reported as not identified."""
PARAMETERS = ("Je", "Be", "L", "d")
UNITS = {"Je": "N s^2/m", "Be": "N s/m", "L": "N", "d": "N"}


@dataclass(frozen=True)
class DriveLog:
    """A drive's log of both axes, shifted to start at t = 0."""

    path: Path
    sha256: str
    t_s: np.ndarray
    pos_m: np.ndarray       # (samples, axes): motor-encoder positions
    current_A: np.ndarray   # (samples, axes): applied currents

    @property
    def rate_hz(self) -> float:
        return 1.0 / float(np.median(np.diff(self.t_s)))


def load_log(path: str | Path, plant: FeedDrive) -> DriveLog:
    """Read and check a log ``t,x1,x2,i1,i2`` (raises LogError with one line)."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise LogError(f"{path}: not a regular file (a log is a CSV file)")
    header, data, lines = parse_csv_rows(path, "log", ",".join(LOG_COLUMNS), LogError)
    if sorted(header) != sorted(LOG_COLUMNS):
        raise LogError(f"{path}: columns {','.join(header)}; a log has exactly {','.join(LOG_COLUMNS)} "
                       "(s, m at the motor encoder, A)")
    if len(data) < MIN_SAMPLES:
        raise LogError(f"{path}: {len(data)} samples; a log needs at least {MIN_SAMPLES}")
    col = {name: data[:, k] for k, name in enumerate(header)}
    t = col["t"] - col["t"][0]
    dt = check_times(path, t, lines, LogError)
    rate = 1.0 / float(np.median(dt))
    if not RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]:
        raise LogError(f"{path}: sampled at {rate:.4g} Hz; a drive's log is 1-10 kHz (is the time in seconds?)")
    if dt.max() > 1.5 * float(np.median(dt)):
        k = int(np.argmax(dt))
        raise LogError(f"{path}: a gap of {dt[k] * 1e3:.3g} ms at line {lines[k + 1]} in a log sampled every "
                       f"{1e3 / rate:.3g} ms (samples lost?)")
    if t[-1] < MIN_DURATION_S:
        raise LogError(f"{path}: {t[-1]:.3g} s long; a log needs at least {MIN_DURATION_S:g} s")
    pos = np.column_stack([col[f"x{k + 1}"] for k in range(len(AXES))])
    current = np.column_stack([col[f"i{k + 1}"] for k in range(len(AXES))])
    for k, p in enumerate(plant.params):
        span = pos[:, k].max() - pos[:, k].min()
        if span > p.travel_m[1] - p.travel_m[0]:
            raise LogError(f"{path}: x{k + 1} spans {span:.4g}, more than the travel of "
                           f"{p.travel_m[1] - p.travel_m[0]:g} m (are the positions in m?)")
        biggest = float(np.abs(current[:, k]).max())
        if biggest == 0.0:
            raise LogError(f"{path}: i{k + 1} is zero throughout: the log has no current to fit the axis against")
        if biggest > p.current_limit_A * (1.0 + 1e-6):
            raise LogError(f"{path}: i{k + 1} reaches {biggest:.4g}, beyond the drive's limit of "
                           f"{p.current_limit_A:g} A (are the currents in A?)")
        at_peak = np.count_nonzero(np.abs(current[:, k]) == biggest)
        if biggest > 0.0 and at_peak > CLIPPED_FRACTION * len(t):
            raise LogError(f"{path}: i{k + 1} sits at {biggest:g} A in {100.0 * at_peak / len(t):.1f} % of the "
                           "samples: the current was clipped, and the force is not known there")
    return DriveLog(path, hashlib.sha256(path.read_bytes()).hexdigest(), t, pos, current)


@dataclass(frozen=True)
class AxisFit:
    """The least-squares fit of eq. (3) to one axis of a log.

    Attributes:
        values: Je [N s^2/m], Be [N s/m], L [N], d [N] (a constant force).
        ci95: each parameter's 95 % interval (moving-block bootstrap).
        identified: whether each parameter's interval is within +-IDENTIFIED_REL of its value.
        residual_rms_N: rms of the force residual over the samples used [N].
        r2: fraction of the force's variance the fit explains.
        used_fraction: fraction of the samples used (moving, away from reversals).
    """

    values: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    identified: dict[str, bool]
    residual_rms_N: float
    r2: float
    used_fraction: float


def derivatives(t_s: np.ndarray, pos_m: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Velocity [m/s] and acceleration [m/s^2] by a Savitzky-Golay cubic over ``window_s``; the window [samples]."""
    dt = float(np.median(np.diff(t_s)))
    window = 2 * round(window_s / dt / 2) + 1
    if not MIN_WINDOW_SAMPLES <= window <= len(t_s) // 10:
        raise LogError(f"a window of {window_s * 1e3:.4g} ms is {window} samples at {1 / dt:.4g} Hz; it must be "
                       f"{MIN_WINDOW_SAMPLES} to {len(t_s) // 10} samples (a tenth of the log)")
    return (savgol_filter(pos_m, window, 3, deriv=1, delta=dt), savgol_filter(pos_m, window, 3, deriv=2, delta=dt),
            window)


def fit_axis(t_s: np.ndarray, pos_m: np.ndarray, force_N: np.ndarray, window_s: float = WINDOW_S,
             seed: int = 0, where: str = "axis") -> AxisFit:
    """Fit ``force = Je*a + Be*v + L*sign(v) + d`` to one axis of a log (raises LogError when it cannot)."""
    v, a, window = derivatives(t_s, pos_m, window_s)
    force = savgol_filter(force_N, window, 3)
    reversal = np.zeros(len(v), dtype=bool)
    for k in np.flatnonzero(np.diff(np.sign(v)) != 0):
        reversal[max(0, k - window // 2):k + window // 2 + 2] = True
    keep = (np.abs(v) > MOVING_SPEED_M_S) & ~reversal
    keep[:window] = keep[-window:] = False          # the filter's edges
    used = float(keep.mean())
    if used < MIN_MOVING_FRACTION:
        raise LogError(f"{where} barely moves: {100 * used:.0f} % of the samples are faster than "
                       f"{MOVING_SPEED_M_S * 1e3:g} mm/s away from reversals (at least "
                       f"{100 * MIN_MOVING_FRACTION:.0f} % needed); excite it more")
    X, y = np.column_stack([a, v, np.sign(v), np.ones_like(v)])[keep], force[keep]
    values, *_ = np.linalg.lstsq(X, y, rcond=None)
    residual = y - X @ values
    half = np.maximum(_ols_half_width(X, residual, window), _bootstrap_half_width(X, y, keep, t_s, window, seed))
    if all(values[k] + half[k] < 0.0 for k in (0, 1)):      # Je and Be surely negative: a sign, not the excitation
        raise LogError(f"{where}: the fit gives a negative inertia and damping (Je {values[0]:.4g} N s^2/m, Be "
                       f"{values[1]:.4g} N s/m): is the sign of the current or of the position reversed?")
    names = PARAMETERS
    return AxisFit(values={n: float(x) for n, x in zip(names, values)},
                   ci95={n: (float(x - h), float(x + h)) for n, x, h in zip(names, values, half)},
                   identified={n: bool(h <= IDENTIFIED_REL * (max(abs(x), abs(values[2])) if n == "d" else x))
                               for n, x, h in zip(names, values, half)},   # d against L: it may be 0
                   residual_rms_N=float(np.sqrt(np.mean(residual ** 2))),
                   r2=float(1.0 - np.var(residual) / np.var(y)), used_fraction=used)


def _ols_half_width(X: np.ndarray, residual: np.ndarray, window: int) -> np.ndarray:
    """1.96 standard errors of least squares, the residuals counted once per filter window (they are
    correlated over it); infinite for a parameter the regressors cannot tell apart from the others
    (a log that moves one way only cannot separate L from d, one at constant speed not Je)."""
    norms = np.linalg.norm(X, axis=0)
    gram = (X / norms).T @ (X / norms)
    if norms.min() == 0.0 or np.linalg.eigvalsh(gram).min() < 1e-9:
        return np.full(X.shape[1], np.inf)
    return 1.96 * np.sqrt(np.diag(np.linalg.inv(gram)) * residual.var() * window) / norms


def _bootstrap_half_width(X: np.ndarray, y: np.ndarray, keep: np.ndarray, t_s: np.ndarray, window: int,
                          seed: int) -> np.ndarray:
    """Half the 95 % range of the fit over moving-block bootstrap resamples of the log."""
    rng = np.random.default_rng(seed)
    index = np.flatnonzero(keep)                      # the rows of X and y, in the log's samples
    block = max(window, round(BLOCK_S / float(np.median(np.diff(t_s)))))
    position = np.full(len(keep), -1)
    position[index] = np.arange(len(index))
    starts = np.arange(0, len(keep) - block)
    draws = []
    for _ in range(BOOTSTRAP_SAMPLES):
        rows = position[(rng.choice(starts, len(keep) // block)[:, None] + np.arange(block)).ravel()]
        rows = rows[rows >= 0]
        draws.append(np.linalg.lstsq(X[rows], y[rows], rcond=None)[0])
    lo, hi = np.percentile(np.array(draws), [2.5, 97.5], axis=0)
    return (hi - lo) / 2.0


def identify_log(log: DriveLog, plant: FeedDrive, window_s: float = WINDOW_S, seed: int = 0) -> dict[str, AxisFit]:
    """Each axis's fit, the force from the base model's Kmu (the motor's torque constant, known)."""
    return {axis: fit_axis(log.t_s, log.pos_m[:, k], p.Kmu * log.current_A[:, k], window_s, seed,
                           where=f"{log.path}: {axis}")
            for k, (axis, p) in enumerate(zip(AXES, plant.params))}


def fitted_values(fits: dict[str, AxisFit], plant: FeedDrive) -> dict[str, list[float]]:
    """Je, Be, L per axis for the fitted model: a parameter not identified keeps the base model's value."""
    return {name: [fit.values[name] if fit.identified[name] else getattr(p, name)
                   for fit, p in zip(fits.values(), plant.params)] for name in ("Je", "Be", "L")}


def report_of(log: DriveLog, plant: FeedDrive, fits: dict[str, AxisFit], out: Path | None, window_s: float,
              nominal: dict) -> dict:
    """The JSON report: the log, the models, and per axis each parameter with its interval and references."""
    axes = {}
    for (axis, fit), p in zip(fits.items(), plant.params):
        row = {}
        for name in PARAMETERS:
            row[name] = {"value": fit.values[name], "ci95": list(fit.ci95[name]), "identified": fit.identified[name],
                         "unit": UNITS[name]}
            if name != "d":
                row[name]["base_model"] = getattr(p, name)
                row[name]["table_1"] = getattr(nominal[axis], name)
        axes[axis] = {**row, "residual_rms_N": fit.residual_rms_N, "r2": fit.r2, "used_fraction": fit.used_fraction}
    return {"log": {"path": str(log.path), "sha256": log.sha256, "samples": len(log.t_s), "rate_hz": log.rate_hz,
                    "duration_s": float(log.t_s[-1])},
            "base_model": {"path": str(plant.path), "sha256": plant.sha256},
            "fitted_model": None if out is None else str(out), "window_s": window_s, "axes": axes}


def report_text(report: dict) -> str:
    """The report as a table, with a line for each parameter the log does not identify."""
    lines = [f"log {report['log']['path']}: {report['log']['samples']} samples at {report['log']['rate_hz']:.0f} Hz, "
             f"{report['log']['duration_s']:.2f} s; base model {report['base_model']['path']}",
             f"{'axis':<5}{'parameter':<16}{'fitted':>12}{'95 % interval':>26}{'base model':>12}{'Table 1':>10}"]
    notes = []
    for axis, row in report["axes"].items():
        for name in PARAMETERS:
            r = row[name]
            label = f"{name} [{r['unit']}]"
            lo, hi = r["ci95"]
            refs = f"{r['base_model']:>12.4g}{r['table_1']:>10.4g}" if name != "d" else ""
            lines.append(f"{axis:<5}{label:<16}{r['value']:>12.5g}{f'[{lo:.5g}, {hi:.5g}]':>26}{refs}")
            if not r["identified"]:
                notes.append(f"{axis}: the log does not excite {name} enough to identify it (95 % interval "
                             f"[{lo:.4g}, {hi:.4g}] {r['unit']}); the fitted model keeps the base model's value")
        lines.append(f"{axis:<5}residual rms {row['residual_rms_N']:.3g} N, R^2 {row['r2']:.5f}, "
                     f"{100 * row['used_fraction']:.0f} % of the samples used")
    return "\n".join(lines + notes)


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.identify",
               description="Fit Je, Be, L of eq. (3) per axis to a drive's log and write the fitted model.")
    p.add_argument("log", type=Path, metavar="LOG.csv",
                   help="columns t,x1,x2,i1,i2: time [s], motor-encoder positions [m], applied currents [A], 1-10 kHz")
    p.add_argument("--out", type=Path, required=True, metavar="FITTED.xml",
                   help="the fitted model: a copy of the base model with the fitted values (run it with --model)")
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL, metavar="BASE.xml",
                   help="the base model: its Kmu turns current into force, its rotor/table split is kept "
                        "(default: the shipped model)")
    p.add_argument("--report", type=Path, default=None, metavar="FILE.json",
                   help="the JSON report (default: FITTED.json beside the fitted model)")
    p.add_argument("--window-ms", type=positive("ms"), default=WINDOW_S * 1e3, metavar="MS",
                   help="Savitzky-Golay window of the velocity and acceleration estimate (default: %(default)g)")
    p.add_argument("--seed", type=integer(0), default=0, help="seed of the bootstrap intervals (default: 0)")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return guarded(parser.prog, lambda: _identify_and_write(args))


def _identify_and_write(args: argparse.Namespace) -> int:
    report_path = args.report or args.out.with_suffix(".json")
    check_distinct_outputs({"--out": args.out, "--report": report_path}, {"LOG.csv": args.log, "--model": args.model})
    for path in (args.out, report_path):
        check_output_path(path)
    plant = FeedDrive(args.model)
    log = load_log(args.log, plant)
    fits = identify_log(log, plant, args.window_ms * 1e-3, args.seed)
    values = fitted_values(fits, plant)
    report = report_of(log, plant, fits, args.out, args.window_ms * 1e-3, load_params().plant)
    header = (f"<!--\n  Fitted by python -m twin.identify to {log.path.name} (sha256 {log.sha256[:12]}) from "
              f"{plant.path.name}: the\n  lumped values per axis (Je [N s^2/m], Be [N s/m], L [N]) "
              + ", ".join(f"{a} {v[0]:.6g} / {v[1]:.6g} / {v[2]:.6g}" for a, v in
                          zip(AXES, zip(values["Je"], values["Be"], values["L"])))
              + ".\n  Masses, inertias, damping and friction are the base model's scaled per axis, keeping its "
              "rotor/table split\n  (twin/plant/model_edit.py); the report is "
              f"{report_path.name}. The base model's derivation comments are not repeated.\n-->\n")
    text = fitted_xml(plant, values["Je"], values["Be"], values["L"], header)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=args.out.parent, prefix=".fitted.") as tmp:   # beside it: assets resolve
        trial = Path(tmp) / "model.xml"
        trial.write_text(text)
        check_fitted(trial, values["Je"], values["Be"], values["L"])                   # before anything is written
    write_atomic(args.out, text)
    write_json_atomic(report_path, report)
    print(report_text(report))
    print(f"wrote {args.out} and {report_path}")
    return 0

if __name__ == "__main__":
    run_command(main)
