"""Signals the recordings show that the rows do not hold, computed once per block for every
recorder of a run: each axis's cumulative electrical energy (eqs. 27-30) and the tool's
first-order contour error."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from twin.reference.contour import first_order_contour_error_m
from twin.sim.energy import ElectricalAxis, electrical_power_W


@dataclass(frozen=True)
class BlockSignals:
    """The derived signals of one block of rows (one value per row)."""

    energy_J: Mapping[str, np.ndarray]
    """Axis name -> cumulative electrical energy since the run's start [J]."""
    total_energy_J: np.ndarray
    contour_error_m: np.ndarray
    """Signed first-order contour error of the first two axes [m]."""


class DerivedSignals:
    """The derived signals of a run's blocks; the recorders of one run share one, so each block's
    are computed once whichever recorder asks first.

    Args:
        electrical: axis name -> the plant's parameters for the energy model.
        period_s: control period [s] (the energy's integration step).
    """

    def __init__(self, electrical: Mapping[str, ElectricalAxis], period_s: float):
        self.electrical, self.period_s = dict(electrical), period_s
        self.axes = tuple(electrical)
        self.reset()

    def reset(self) -> None:
        """A new run: the energies start again from 0."""
        self._energy = dict.fromkeys(self.axes, 0.0)
        self._last: tuple[np.ndarray, BlockSignals] | None = None

    def of(self, block: np.ndarray, index: Mapping[str, int]) -> BlockSignals:
        """The signals of ``block`` (rows x columns, ``index``: column name -> position); the blocks must
        come in the run's order, each asked for any number of times."""
        if self._last is not None and self._last[0] is block:
            return self._last[1]
        energy, total = {}, np.zeros(len(block))
        for axis in self.axes:
            power = electrical_power_W(self.electrical[axis], block[:, index[f"{axis}/current_A"]],
                                       block[:, index[f"{axis}/table/vel_m_s"]])
            energy[axis] = self._energy[axis] + np.cumsum(power) * self.period_s
            self._energy[axis] = float(energy[axis][-1]) if len(block) else self._energy[axis]
            total += energy[axis]
        signals = BlockSignals(energy, total, _contour_error_m(block, index, self.axes))
        self._last = (block, signals)
        return signals


def _contour_error_m(block: np.ndarray, index: Mapping[str, int], axes: Sequence[str]) -> np.ndarray:
    error = np.stack([block[:, index[f"{a}/table_error_m"]] for a in axes[:2]], axis=1)
    velocity = np.stack([block[:, index[f"{a}/ref/vel_m_s"]] for a in axes[:2]], axis=1)
    return first_order_contour_error_m(error, velocity)
