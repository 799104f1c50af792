"""Reference trajectories: the reconstructed paper trajectories and user CSV files.

A trajectory gives, per axis, position [m], velocity [m/s] and acceleration [m/s^2] as smooth
functions of time on ``[0, duration_s]``; past its end it holds the final position at rest.

The paper's Figs. 3-4 (reference positions and velocities) are not available, so the named
trajectories are a documented reconstruction (docs/model.md): both axes move, the motion is
smooth (continuous acceleration), each axis reverses at speed (friction changes sign at non-zero
acceleration), the peak speed is 100 mm/s (``nominal``) or 200 mm/s (``high-speed``, the same
path in half the time).
"""

from __future__ import annotations

import csv
import functools
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.errors import TrajectoryError
from twin.plant.feed_drive import AXES

Curve = Callable[[np.ndarray], np.ndarray]

CSV_MAX_SPACING_S = 0.01
"""Largest allowed time step between CSV samples [s]: a CSV is a sampled path (CNC
interpolators emit points every 1-4 ms), not a list of waypoints."""
CSV_MIN_SAMPLES = 6
"""Fewest CSV rows: the quintic spline that supplies missing derivatives needs six."""
FIT_KNOT_SPACING_S = 0.01
"""Knot spacing of the least-squares quintic spline fitted to CSV columns [s] (at least six
samples per knot interval): exact for smooth paths, it averages out rounding of the samples
(a path rounded to 1 um keeps its accelerations within a few percent instead of gaining
spikes ten times the true value, as an interpolating spline does)."""


@dataclass(frozen=True)
class Trajectory:
    """A reference for every axis.

    Attributes:
        name: trajectory name (a named trajectory or the CSV path).
        duration_s: end of the defined motion [s]; the reference holds its last point after it.
        position, velocity, acceleration: per axis, a vectorised function of time [s].
    """

    name: str
    duration_s: float
    position: tuple[Curve, ...]
    velocity: tuple[Curve, ...]
    acceleration: tuple[Curve, ...]

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t_s``, each shaped (axes, len(t_s))."""
        t_s = np.asarray(t_s, dtype=float)
        inside = t_s <= self.duration_s
        tc = np.clip(t_s, 0.0, self.duration_s)
        pos = np.array([f(tc) for f in self.position])
        vel = np.array([np.where(inside, f(tc), 0.0) for f in self.velocity])
        acc = np.array([np.where(inside, f(tc), 0.0) for f in self.acceleration])
        return pos, vel, acc

    def extent(self, step_s: float = 1e-3) -> list[tuple[float, float]]:
        """(min, max) position of each axis over the trajectory [m], sampled every ``step_s``."""
        n = max(2, math.ceil(self.duration_s / step_s) + 1)
        pos, _, _ = self.sample(np.linspace(0.0, self.duration_s, n))
        return [(float(p.min()), float(p.max())) for p in pos]


# -- named trajectories -------------------------------------------------------------------

V_NOM = 0.1
"""Peak speed of the nominal trajectory [m/s]."""


def _reversal(x: float, v: float, duration_s: float) -> tuple[float, float, float]:
    """Knot at the middle of a smooth reversal from +v to -v lasting ``duration_s``.

    The velocity follows ``v*cos(pi*tau/duration)``: at the middle it is 0, the acceleration is
    ``-pi*v/duration`` and the axis has gone ``v*duration/pi`` past ``x``.
    """
    return (x + v * duration_s / math.pi, 0.0, -math.pi * v / duration_s)


# Knots (t [s], (x [m], v [m/s], a [m/s^2])) of the nominal trajectory, per axis. Between knots
# the position is the quintic matching x, v, a at both ends (QuinticHermite), so the
# acceleration is continuous. Start and stop segments of 0.4 s reach 100 mm/s with a smooth
# (3*tau^2 - 2*tau^3) velocity ramp (0.375 m/s^2 peak); x1 reverses once in 0.8 s at its far end,
# x2 starts 0.2 s later and reverses twice in 0.4 s (0.785 m/s^2), so the tool traces a loop.
_NOMINAL_KNOTS: dict[str, list[tuple[float, tuple[float, float, float]]]] = {
    "x1": [
        (0.0, (0.0, 0.0, 0.0)),
        (0.4, (0.02, V_NOM, 0.0)),
        (0.8, (0.06, V_NOM, 0.0)),
        (1.2, _reversal(0.06, V_NOM, 0.8)),
        (1.6, (0.06, -V_NOM, 0.0)),
        (2.0, (0.02, -V_NOM, 0.0)),
        (2.4, (0.0, 0.0, 0.0)),
        (2.6, (0.0, 0.0, 0.0)),
    ],
    "x2": [
        (0.0, (0.0, 0.0, 0.0)),
        (0.2, (0.0, 0.0, 0.0)),
        (0.6, (0.02, V_NOM, 0.0)),
        (0.8, (0.04, V_NOM, 0.0)),
        (1.0, _reversal(0.04, V_NOM, 0.4)),
        (1.2, (0.04, -V_NOM, 0.0)),
        (1.8, (-0.02, -V_NOM, 0.0)),
        (2.0, _reversal(-0.02, -V_NOM, 0.4)),
        (2.2, (-0.02, V_NOM, 0.0)),
        (2.6, (0.0, 0.0, 0.0)),
    ],
}


class QuinticHermite:
    """The piecewise quintic through knots with given position, velocity and acceleration (what
    scipy's ``BPoly.from_derivatives`` builds; written out here because importing
    scipy.interpolate would double the start-up time of every run).

    On each segment ``[t_i, t_i+1]`` of length h, with ``s = (t - t_i)/h``, the position is
    ``sum(c_n s^n)``, n = 0..5, the quintic Hermite polynomial of the two knots' (x, v*h, a*h^2).
    Outside the knots the end segments continue.

    Args:
        t_s: knot times [s], increasing.
        derivatives: per knot, (x [m], v [m/s], a [m/s^2]).
        order: the derivative this curve evaluates (0 position, 1 velocity, 2 acceleration).
    """

    def __init__(self, t_s: np.ndarray, derivatives: Sequence[Sequence[float]], order: int = 0):
        self.t_s, self.order = np.asarray(t_s, dtype=float), order
        k = np.asarray(derivatives, dtype=float)
        h = np.diff(self.t_s)
        x0, v0, a0 = k[:-1, 0], k[:-1, 1] * h, k[:-1, 2] * h * h
        x1, v1, a1 = k[1:, 0], k[1:, 1] * h, k[1:, 2] * h * h
        dx = x1 - x0
        self._h = h
        self._coefficients = np.stack([                 # the quintic Hermite basis, per segment
            x0, v0, a0 / 2.0,
            10.0 * dx - 6.0 * v0 - 4.0 * v1 - (3.0 * a0 - a1) / 2.0,
            -15.0 * dx + 8.0 * v0 + 7.0 * v1 + (3.0 * a0 - 2.0 * a1) / 2.0,
            6.0 * dx - 3.0 * v0 - 3.0 * v1 - (a0 - a1) / 2.0,
        ], axis=1)

    def derivative(self, n: int = 1) -> QuinticHermite:
        """The same curve's n-th time derivative."""
        other = object.__new__(QuinticHermite)
        other.__dict__.update(self.__dict__, order=self.order + n)
        return other

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        segment = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, len(self._h) - 1)
        h = self._h[segment]
        s = (t - self.t_s[segment]) / h
        c = self._coefficients[segment]                 # c[..., n] multiplies s^n
        for _ in range(self.order):                     # d/ds: n*c_n s^(n-1)
            c = c[..., 1:] * np.arange(1, c.shape[-1])
        value = np.zeros_like(s)
        for n in range(c.shape[-1] - 1, -1, -1):        # Horner
            value = value * s + c[..., n]
        return value / h**self.order


def _from_knots(name: str, knots: dict[str, list[tuple[float, tuple[float, float, float]]]],
                speed: float) -> Trajectory:
    """Quintic-Hermite trajectory through ``knots``, traversed ``speed`` times faster."""
    pos, vel, acc = [], [], []
    duration = 0.0
    for axis in AXES:
        t = np.array([k[0] for k in knots[axis]]) / speed
        p = QuinticHermite(t, [[x, v * speed, a * speed**2] for _, (x, v, a) in knots[axis]])
        pos.append(p)
        vel.append(p.derivative(1))
        acc.append(p.derivative(2))
        duration = max(duration, float(t[-1]))
    return Trajectory(name, duration, tuple(pos), tuple(vel), tuple(acc))


# Circle for the contouring test (ISO 230-4 style; the paper's stated future work). Both axes
# interpolate one circle of CIRCLE_RADIUS_M at CIRCLE_FEED_M_S, counter-clockwise, starting at the
# home position (0, 0), the bottom of the circle (centre (0, R)), tangentially along +x1. The
# feed ramps smoothly up and down along the circle itself (velocity 3 tau^2 - 2 tau^3 over
# CIRCLE_RAMP_S, acceleration continuous), so every point of the motion lies on the circle; the
# full revolution at constant feed starts where the ramp in ends (at CIRCLE_RAMP_S). At 100 mm/s on
# 25 mm the centripetal acceleration is 0.4 m/s^2, and each axis reverses at speed twice (the
# quadrant glitches of a circular test).
CIRCLE_RADIUS_M = 0.025
"""Radius of the contouring circle [m] (ISO 230-4 suggests 10 mm to 1 m)."""
CIRCLE_FEED_M_S = 0.1
"""Feed along the circle [m/s] (6 m/min, the nominal trajectory's peak speed)."""
CIRCLE_RAMP_S = 0.4
"""Duration of the feed ramp in and out [s] (as the nominal trajectory's start and stop)."""
CIRCLE_DWELL_S = 0.2
"""Rest at the end point [s] (as the nominal trajectory's)."""
CIRCLE_CENTRE_M = (0.0, CIRCLE_RADIUS_M)
"""Centre of the circle (x1, x2) [m]."""


def circle_arc(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length [m], feed [m/s] and tangential acceleration [m/s^2] along the circle at ``t_s``.

    Ramp in over CIRCLE_RAMP_S, one revolution at CIRCLE_FEED_M_S, ramp out, then rest.
    """
    f, tr = CIRCLE_FEED_M_S, CIRCLE_RAMP_S
    t_full = 2.0 * math.pi * CIRCLE_RADIUS_M / f         # one revolution at constant feed
    t = np.asarray(t_s, dtype=float)
    tau_in = np.clip(t / tr, 0.0, 1.0)
    tau_out = np.clip((t - tr - t_full) / tr, 0.0, 1.0)
    cruise = np.clip(t - tr, 0.0, t_full)
    s = f * tr * (tau_in**3 - tau_in**4 / 2) + f * cruise + f * tr * (tau_out - tau_out**3 + tau_out**4 / 2)
    v = f * (3 * tau_in**2 - 2 * tau_in**3) - f * (3 * tau_out**2 - 2 * tau_out**3)
    a = f / tr * (6 * tau_in * (1 - tau_in) - 6 * tau_out * (1 - tau_out))
    return s, v, a


def _circle() -> Trajectory:
    r, (cx, cy) = CIRCLE_RADIUS_M, CIRCLE_CENTRE_M

    def angle(t):
        return circle_arc(t)[0] / r - math.pi / 2

    def vel(t, i):
        _, v, _ = circle_arc(t)
        th = angle(t)
        return (-np.sin(th), np.cos(th))[i] * v

    def acc(t, i):
        _, v, a = circle_arc(t)
        th = angle(t)
        return (-np.cos(th) * v**2 / r - np.sin(th) * a, -np.sin(th) * v**2 / r + np.cos(th) * a)[i]

    duration = 2 * CIRCLE_RAMP_S + 2.0 * math.pi * r / CIRCLE_FEED_M_S + CIRCLE_DWELL_S
    return Trajectory("circle", duration,
                      (lambda t: cx + r * np.cos(angle(t)), lambda t: cy + r * np.sin(angle(t))),
                      (lambda t: vel(t, 0), lambda t: vel(t, 1)), (lambda t: acc(t, 0), lambda t: acc(t, 1)))


NAMED: dict[str, Callable[[], Trajectory]] = {
    "nominal": lambda: _from_knots("nominal", _NOMINAL_KNOTS, 1.0),
    "high-speed": lambda: _from_knots("high-speed", _NOMINAL_KNOTS, 2.0),
    "circle": _circle,
}
"""Named trajectories: ``nominal`` (100 mm/s, 2.6 s), ``high-speed`` (200 mm/s, 1.3 s, same path) and
``circle`` (25 mm radius at 100 mm/s, 2.57 s: the contouring test)."""


# -- CSV --------------------------------------------------------------------------------

def parse_csv_rows(path: Path, what: str = "trajectory", header_hint: str = "t,x1,x2",
                   error: type[Exception] = TrajectoryError) -> tuple[list[str], np.ndarray, list[int]]:
    """Header, values (rows x columns) and the file line number of each row of a numeric CSV.

    Raises ``error`` with one line for an unreadable or empty file, a row of the wrong length, a
    value that is not a number, NaN or Inf; ``what`` and ``header_hint`` name the file's kind and
    expected header in those messages (twin.reference.excitation reads its current profiles with it).
    """
    try:
        text = path.read_text(encoding="utf-8-sig")   # tolerate the byte-order mark spreadsheets write
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise error(f"{path}: cannot read {what} file ({reason})") from None
    rows = [(n, r) for n, r in enumerate(csv.reader(text.splitlines()), start=1)
            if r and (r[0].strip() or any(c.strip() for c in r))]      # blank lines: skipped
    if not rows:
        raise error(f"{path}: empty {what} file (expected a header {header_hint})")
    header = [c.strip() for c in rows[0][1]]
    body = [r for _, r in rows[1:]]
    lines = [n for n, _ in rows[1:]]
    for lineno, row in zip(lines, body):
        if len(row) != len(header):
            raise error(f"{path}: line {lineno} has {len(row)} values, the header has {len(header)}")
    try:
        data = np.array(body, dtype=float).reshape(len(body), len(header))   # in C: a million rows in 0.3 s
    except ValueError:
        data = None
    bad = np.ones(len(body), bool) if data is None else ~np.isfinite(data).all(axis=1)
    for k in np.flatnonzero(bad):       # name the first bad line, as the row-by-row reading would
        try:
            values = [float(c) for c in body[k]]
        except ValueError:
            raise error(f"{path}: line {lines[k]} has a value that is not a number: {','.join(body[k])}") from None
        bad_values = [(h, v) for h, v in zip(header, values) if not math.isfinite(v)]
        if bad_values:
            raise error(f"{path}: line {lines[k]}: {bad_values[0][0]} is {bad_values[0][1]} "
                        "(NaN and Inf are not allowed)")
    return header, data, lines


def check_times(path: Path, t: np.ndarray, lines: Sequence[int],
                error: type[Exception] = TrajectoryError) -> np.ndarray:
    """Refuse a CSV time column that does not start at 0 or is not strictly increasing (raises
    ``error`` with the file line); return its steps [s]."""
    if t[0] != 0.0:
        raise error(f"{path}: time must start at 0 s (line {lines[0]}), it starts at {t[0]:g} s")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        k = int(np.argmax(dt <= 0.0))
        after = "repeated" if dt[k] == 0.0 else f"after {t[k]:g} s"
        raise error(f"{path}: time is not strictly increasing at line {lines[k + 1]} (t = {t[k + 1]:g} s {after})")
    return dt


def smooth_fit(t: np.ndarray, y: np.ndarray):
    """Least-squares quintic spline of samples ``y(t)`` (k=5) with knots every
    max(FIT_KNOT_SPACING_S, 6 sample spacings), as scipy's ``make_lsq_spline`` fits it.

    The fit solves the normal equations of the sparse B-spline design matrix (scipy.sparse): its
    cost grows with the number of samples (0.7 s for a million), where ``make_lsq_spline``'s QR grows
    with their square (3 minutes for a million). The coefficients agree to 1e-14: the B-spline
    basis keeps the normal equations well conditioned.
    """
    from scipy.interpolate import BSpline  # only CSV trajectories need scipy (0.4 s to import)
    from scipy.sparse.linalg import spsolve

    spacing = max(FIT_KNOT_SPACING_S, 6.0 * float(np.max(np.diff(t))))
    intervals = max(1, round((t[-1] - t[0]) / spacing))
    inner = np.linspace(t[0], t[-1], intervals + 1)[1:-1]
    knots = np.r_[[t[0]] * 6, inner, [t[-1]] * 6]
    design = BSpline.design_matrix(t, knots, 5)
    with warnings.catch_warnings():             # a singular system is our error, not scipy's warning line
        warnings.simplefilter("ignore")
        coefficients = spsolve((design.T @ design).tocsc(), design.T @ y)
    if not np.all(np.isfinite(coefficients)):
        raise ValueError("the least-squares problem is singular")
    return BSpline(knots, coefficients, 5)


def load_csv(path: str | Path) -> Trajectory:
    """Load a trajectory from CSV columns ``t,x1,x2`` [s, m], optionally ``v1,v2,a1,a2``.

    Every column is represented by a smooth fit (:func:`smooth_fit`); missing velocities and
    accelerations are the derivatives of the fit of the positions (or of the given velocities).

    Raises:
        TrajectoryError: unreadable or empty file, missing or unknown columns, non-numeric,
            NaN or Inf values, time not starting at 0 or not strictly increasing, fewer than
            ``CSV_MIN_SAMPLES`` rows, or samples more than ``CSV_MAX_SPACING_S`` apart.
    """
    path = Path(path)
    header, data, lines = parse_csv_rows(path)
    allowed = ["t", *AXES, "v1", "v2", "a1", "a2"]
    for col in header:
        if col not in allowed:
            raise TrajectoryError(f"{path}: unknown column '{col}' (allowed: {','.join(allowed)})")
    if len(set(header)) != len(header):
        raise TrajectoryError(f"{path}: a column name appears twice in the header")
    for col in ("t", *AXES):
        if col not in header:
            raise TrajectoryError(f"{path}: missing column '{col}' (need t,x1,x2)")
    if len(data) < CSV_MIN_SAMPLES:
        raise TrajectoryError(f"{path}: {len(data)} samples; a trajectory needs at least {CSV_MIN_SAMPLES}")
    col = {name: data[:, i] for i, name in enumerate(header)}
    t = col["t"]
    dt = check_times(path, t, lines)
    if dt.max() > CSV_MAX_SPACING_S * (1.0 + 1e-9):   # tolerate rounding in printed times
        k = int(np.argmax(dt))
        raise TrajectoryError(f"{path}: samples {dt[k]:g} s apart at t = {t[k]:g} s; at most "
                              f"{CSV_MAX_SPACING_S:g} s is allowed (too coarse to follow)")

    pos, vel, acc = [], [], []
    try:
        for i, axis in enumerate(AXES, start=1):
            p = smooth_fit(t, col[axis])
            v = smooth_fit(t, col[f"v{i}"]) if f"v{i}" in col else p.derivative(1)
            a = smooth_fit(t, col[f"a{i}"]) if f"a{i}" in col else v.derivative(1)
            pos.append(p)
            vel.append(v)
            acc.append(a)
    except (ValueError, np.linalg.LinAlgError) as exc:    # scipy cannot fit these samples
        reason = " ".join(str(exc).split())
        raise TrajectoryError(f"{path}: cannot fit a smooth path to the samples ({reason})") from None
    trajectory = Trajectory(str(path), float(t[-1]), tuple(pos), tuple(vel), tuple(acc))
    extent = trajectory.extent()
    if not all(math.isfinite(v) for pair in extent for v in pair):
        raise TrajectoryError(f"{path}: the fitted path is not finite (values too large)")
    return trajectory


def get_trajectory(spec: str) -> Trajectory:
    """A named trajectory, or a CSV file: ``spec`` ends in ``.csv`` or names a file that exists."""
    if spec in NAMED:
        return NAMED[spec]()
    if spec.lower().endswith(".csv") or Path(spec).exists():
        return load_csv(spec)
    raise TrajectoryError(f"unknown trajectory '{spec}' (named: {', '.join(NAMED)}; or a FILE.csv)")


@functools.lru_cache(maxsize=4)
def _feasibility_grid(trajectory: Trajectory, step_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, velocities and accelerations every ``step_s`` (cached: a sweep checks many plants
    against one trajectory)."""
    n = max(2, math.ceil(trajectory.duration_s / step_s) + 1)
    t = np.linspace(0.0, trajectory.duration_s, n)
    _, vel, acc = trajectory.sample(t)
    return t, vel, acc


def check_feasible(trajectory: Trajectory, axes, disturbance_N: Sequence[float], step_s: float = 1e-3) -> None:
    """Raise :class:`TrajectoryError` if an axis would need more force than its drive delivers.

    The force eq. (3) asks for, ``Je*a + Be*v + L*sign(v) + d``, with the plant's own lumped
    parameters (``axes``: twin.plant.feed_drive.AxisParams), against the drive's ``Kmu * current limit``.
    """
    t, vel, acc = _feasibility_grid(trajectory, step_s)
    for i, (p, d) in enumerate(zip(axes, disturbance_N)):
        force = np.abs(p.Je * acc[i] + p.Be * vel[i] + p.L * np.sign(vel[i]) + d)
        k = int(np.argmax(force))
        if force[k] > p.force_limit_N:
            raise TrajectoryError(f"{trajectory.name}: axis {p.name} needs {force[k]:.4g} N at t = {t[k]:.3f} s "
                                  f"(Je*a + Be*v + L*sign(v) + d), beyond the {p.force_limit_N:.0f} N "
                                  "its drive delivers")


def check_within_travel(trajectory: Trajectory, travel_m: Sequence[tuple[float, float]]) -> None:
    """Raise :class:`TrajectoryError` if the trajectory leaves an axis's travel [m]."""
    for axis, (lo, hi), (tmin, tmax) in zip(AXES, travel_m, trajectory.extent()):
        if tmin < lo or tmax > hi:
            raise TrajectoryError(f"{trajectory.name}: axis {axis} goes to [{tmin * 1e3:.3f}, {tmax * 1e3:.3f}] mm, "
                                  f"beyond its travel [{lo * 1e3:.1f}, {hi * 1e3:.1f}] mm")


START_TOLERANCE_M = 1e-6
"""How far a reference may start from where the axes rest at the start (their home) [m]."""


def check_starts_at(trajectory: Trajectory, home_m: Sequence[float]) -> None:
    """Raise :class:`TrajectoryError` if the reference does not start where the axes are: a machine would
    have to jump there, and every controller here would show that jump as its first error."""
    start = trajectory.sample(np.zeros(1))[0][:, 0]
    far = [(axis, x, h) for axis, x, h in zip(AXES, start, home_m) if not abs(x - h) <= START_TOLERANCE_M]
    if far:
        where = ", ".join(f"{axis} at {x * 1e3:.4g} mm (home {h * 1e3:.4g} mm)" for axis, x, h in far)
        raise TrajectoryError(f"{trajectory.name}: the reference starts away from where the axes are: {where}; "
                              f"start it at home (within {START_TOLERANCE_M * 1e6:g} um), or add the move there")


def hold(name: str, positions_m: Sequence[float], duration_s: float) -> Trajectory:
    """A reference at rest at ``positions_m`` (one per axis) for ``duration_s`` (and after)."""
    def constant(x: float) -> Curve:
        return lambda t: np.full(np.shape(t), x, dtype=float)
    return Trajectory(name, float(duration_s), tuple(constant(float(x)) for x in positions_m),
                      tuple(constant(0.0) for _ in positions_m), tuple(constant(0.0) for _ in positions_m))
