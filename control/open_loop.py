"""Open loop: the motor currents of a user's profile, whatever the measurement (``--controller open-loop``).

An engineer commissioning an axis drives it with a known current and watches it move. The drive
turns a force command u into the current u/Kmu with the nominal Kmu, so this controller returns
``Kmu * i(t_k)``: the drive then applies the profile's current (to round-off). The current of
period k is the last profile row with ``t <= k*T`` (a zero-order hold at the control period;
rows count from the period they reach within ``TIME_TOLERANCE_PERIODS`` of T, since printed times
are rounded). No gains; the reference and the measurement are ignored.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from control.base import CompiledAxis, CompiledController, CompiledLaw, NominalAxis
from control.jit import jit

NAME = "open-loop"
"""The name users select it by."""
TIME_TOLERANCE_PERIODS = 1e-6
"""A row reaches period k when its time is at most k*T + 1e-6*T."""


OPEN_LOOP_GAINS = np.dtype([("Kmu", "f8"), ("period_s", "f8"), ("column", "i8")])
"""One axis's constants: the nominal Kmu [N/A], T, and the column of its current in the profile table."""
OPEN_LOOP_STATE = np.dtype([("k", "i8"), ("row", "i8")])
"""The period counter and the profile row in force."""


@jit
def open_loop_step(g, st, data, x_r, v_r, a_r, x, v, out):
    """One period of the open loop on one axis: ``data`` is the profile, column 0 the times [s]."""
    now = (st.k + TIME_TOLERANCE_PERIODS) * g.period_s
    row = st.row
    while row + 1 < data.shape[0] and data[row + 1, 0] <= now:
        row += 1
    st.row = row
    st.k += 1
    out[0] = data[row, g.column]
    return g.Kmu * data[row, g.column]


OPEN_LOOP_LAW = CompiledLaw(NAME, open_loop_step, OPEN_LOOP_GAINS, OPEN_LOOP_STATE)


class OpenLoopAxis(CompiledAxis):
    """One axis: the force that makes the drive apply the profile's current.

    Args:
        profile: the profile table, rows of (time [s], one current per axis [A]); times strictly
            increasing from 0.
        column: this axis's column of ``profile`` (1 for the first axis).
        force_constant_N_per_A: the nominal Kmu the drive divides by [N/A].
        period_s: control period T [s].
    """

    def __init__(self, profile: np.ndarray, column: int, force_constant_N_per_A: float, period_s: float):
        if profile.ndim != 2 or profile.shape[0] < 1 or not 0 < column < profile.shape[1]:
            raise ValueError("an open-loop profile needs one current per time, and at least one row")
        super().__init__(OPEN_LOOP_LAW, dict(Kmu=force_constant_N_per_A, period_s=period_s, column=column),
                         dict(k=0, row=0), ("current_cmd_A",), profile)


def open_loop(times_s: Sequence[float], currents_A: Mapping[str, Sequence[float]],
              plant: Mapping[str, NominalAxis], period_s: float) -> CompiledController:
    """The open-loop controller of every axis of ``plant`` (nominal values: the drive's Kmu), from
    the profile's times and each axis's currents."""
    if any(len(currents_A[axis]) != len(times_s) for axis in plant) or not len(times_s):
        raise ValueError("an open-loop profile needs one current per time, and at least one row")
    profile = np.column_stack([np.asarray(times_s, dtype=float)] +
                              [np.asarray(currents_A[axis], dtype=float) for axis in plant])
    return CompiledController(NAME, {axis: OpenLoopAxis(profile, k + 1, nom.Kmu, period_s)
                                     for k, (axis, nom) in enumerate(plant.items())}, tracks_reference=False)
