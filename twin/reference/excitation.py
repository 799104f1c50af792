"""Open-loop excitation: a user's motor-current profile, ``--controller open-loop --excitation FILE.csv``.

The file has a header and the columns ``t,i1,i2`` (any order): time [s] and the armature current
of each axis [A], as an engineer commissioning a real axis applies it through the drive. The
currents are a zero-order hold at the control period T: the current of period k (from t = k*T
to (k+1)*T) is the one of the last row with ``t <= k*T`` (times printed with rounding count from
the period they reach within 1e-6 T); control.open_loop applies them. The last row's time ends
the excitation (the default run duration); its currents are held if ``--duration`` runs longer,
so a profile that should release the axis ends with a row of zeros.

Refused with one line naming the file, the line and the problem (twin.errors.ExcitationError):
an unreadable or empty file, a missing, unknown or repeated column, a row of the wrong length, a
value that is not a number, NaN or Inf, fewer than two rows, time not starting at 0, repeated or
decreasing, a last time before one control period, and a current beyond the axis's limit (the
motor's ctrlrange).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control.open_loop import TIME_TOLERANCE_PERIODS
from twin.errors import ExcitationError
from twin.plant.feed_drive import AXES, CONTROL_PERIOD_S
from twin.reference.trajectory import check_times, parse_csv_rows

MAX_EXCITATION_S = 3600.0
"""Longest excitation [s]: an hour of 5 kHz periods is 18 million rows of currents held in memory."""

CURRENT_COLUMNS = tuple(f"i{k + 1}" for k in range(len(AXES)))
"""The current columns, one per axis in axis order (``i1`` drives ``x1``)."""
COLUMNS = ("t", *CURRENT_COLUMNS)
"""Every column an excitation file has."""


@dataclass(frozen=True)
class Excitation:
    """A current profile per axis, as loaded from its file.

    Attributes:
        path: the file it was read from.
        sha256: the file's hash (the run's metrics name it).
        t_s: the rows' times [s], strictly increasing from 0.
        currents_A: the rows' currents, shaped (rows, axes) [A].
    """

    path: Path
    sha256: str
    t_s: np.ndarray
    currents_A: np.ndarray

    @property
    def duration_s(self) -> float:
        """The last row's time [s]: where the excitation ends."""
        return float(self.t_s[-1])

    def per_period(self, n_periods: int, period_s: float) -> np.ndarray:
        """The current of each control period 0..n_periods-1, shaped (n_periods, axes) [A]:
        the zero-order hold of the rows at t_k = k*T."""
        t = np.arange(n_periods) * period_s + TIME_TOLERANCE_PERIODS * period_s
        rows = np.searchsorted(self.t_s, t, side="right") - 1
        return self.currents_A[np.maximum(rows, 0)]


def load_excitation(path: str | Path, current_limits_A: Sequence[float]) -> Excitation:
    """Load and check an excitation file against the axes' current limits [A] (raises ExcitationError)."""
    path = Path(path)
    header, data, lines = parse_csv_rows(path, "excitation", ",".join(COLUMNS), ExcitationError)
    for name in header:
        if name not in COLUMNS:
            raise ExcitationError(f"{path}: unknown column '{name}' (an excitation has the columns "
                                  f"{','.join(COLUMNS)})")
    if len(set(header)) != len(header):
        raise ExcitationError(f"{path}: a column name appears twice in the header")
    for name in COLUMNS:
        if name not in header:
            raise ExcitationError(f"{path}: missing column '{name}' (need {','.join(COLUMNS)}: time in s, "
                                  "motor currents in A)")
    if len(data) < 2:
        raise ExcitationError(f"{path}: {len(data)} row{'' if len(data) == 1 else 's'}; an excitation needs at "
                              "least two (the last row's time ends it)")
    col = {name: data[:, i] for i, name in enumerate(header)}
    t = col["t"]
    check_times(path, t, lines, ExcitationError)
    if t[-1] > MAX_EXCITATION_S:
        raise ExcitationError(f"{path}: the excitation lasts {t[-1]:g} s; at most {MAX_EXCITATION_S:g} s "
                              "(is the time in seconds?)")
    currents = np.column_stack([col[name] for name in CURRENT_COLUMNS])
    for k, (name, limit) in enumerate(zip(CURRENT_COLUMNS, current_limits_A)):
        over = np.abs(currents[:, k]) > limit
        if over.any():
            row = int(np.argmax(over))
            raise ExcitationError(f"{path}: line {lines[row]}: {name} = {currents[row, k]:g} A is beyond the current "
                                  f"limit of axis {AXES[k]} (+-{limit:g} A, the model's ctrlrange)")
    if t[-1] < CONTROL_PERIOD_S * (1.0 - TIME_TOLERANCE_PERIODS):
        raise ExcitationError(f"{path}: the excitation ends at {t[-1]:g} s, before one control period "
                              f"({CONTROL_PERIOD_S * 1e3:g} ms)")
    return Excitation(path, hashlib.sha256(path.read_bytes()).hexdigest(), t.copy(), currents)
