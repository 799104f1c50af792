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

from control.base import AxisController, Controller, NominalAxis

NAME = "open-loop"
"""The name users select it by."""
TIME_TOLERANCE_PERIODS = 1e-6
"""A row reaches period k when its time is at most k*T + 1e-6*T."""


class OpenLoopAxis(AxisController):
    """One axis: the force that makes the drive apply the profile's current.

    Args:
        times_s: the profile's row times [s], strictly increasing from 0.
        currents_A: the current of each row [A].
        force_constant_N_per_A: the nominal Kmu the drive divides by [N/A].
        period_s: control period T [s].
    """

    signal_names = ("current_cmd_A",)

    def __init__(self, times_s: Sequence[float], currents_A: Sequence[float], force_constant_N_per_A: float,
                 period_s: float):
        if len(times_s) != len(currents_A) or not times_s:
            raise ValueError("an open-loop profile needs one current per time, and at least one row")
        self._times = [float(t) for t in times_s]
        self._currents = [float(i) for i in currents_A]
        self._kmu = float(force_constant_N_per_A)
        self._period = float(period_s)
        self.reset()

    def reset(self) -> None:
        self._k = 0
        self._row = 0

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        now = (self._k + TIME_TOLERANCE_PERIODS) * self._period
        times, row = self._times, self._row
        while row + 1 < len(times) and times[row + 1] <= now:
            row += 1
        self._row = row
        self._k += 1
        return self._kmu * self._currents[row]

    def signals(self) -> tuple[float, ...]:
        return (self._currents[self._row],)


def open_loop(times_s: Sequence[float], currents_A: Mapping[str, Sequence[float]],
              plant: Mapping[str, NominalAxis], period_s: float) -> Controller:
    """The open-loop controller of every axis of ``plant`` (nominal values: the drive's Kmu), from
    the profile's times and each axis's currents."""
    return Controller(NAME, {axis: OpenLoopAxis(times_s, currents_A[axis], nom.Kmu, period_s)
                             for axis, nom in plant.items()}, tracks_reference=False)
