"""What a run records, and the sinks that receive it.

The loop records one row per control period. Columns are named by entity-like paths with the
unit in the name (``x1/error_m``); the first column is ``time_s``. Rows are handed to the sinks
in blocks (numpy arrays, rows x columns) so that no sink has to hold a whole long run and
high-rate writers (Rerun, MCAP) can send columns at once.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

AXIS_COLUMNS = (
    "ref/pos_m", "ref/vel_m_s", "ref/acc_m_s2",   # reference x_r and its derivatives
    "meas/pos_m", "meas/vel_m_s",                # what the controller sees (encoder)
    "table/pos_m", "table/vel_m_s",              # true carriage motion at t_k
    "table/acc_m_s2",                            # its mean acceleration over the period [t_k, t_k+1]
    "error_m", "table_error_m",                  # e = x_r - x (measured, true), eq. (4)
    "force_cmd_N", "current_A",                  # controller output u and the applied current i_a
)
"""Per-axis columns, each prefixed with the axis name (``x1/ref/pos_m``)."""


def run_columns(axes: Sequence[str], controller_signals: Sequence[str]) -> tuple[str, ...]:
    """All columns of a run: time, the per-axis plant columns, then the controller's signals.

    ``controller_signals`` are already axis-prefixed (``x1/s_bar``); they go under ``ctrl/``
    (``x1/ctrl/s_bar``).
    """
    plant = [f"{axis}/{col}" for axis in axes for col in AXIS_COLUMNS]
    ctrl = [name.replace("/", "/ctrl/", 1) for name in controller_signals]
    return ("time_s", *plant, *ctrl)


class Sink(ABC):
    """Receives the rows of a run in blocks."""

    def open(self, columns: Sequence[str], info: dict) -> None:
        """Called once before the first block with the column names and the run's description."""
        self.columns = tuple(columns)
        self.index = {name: i for i, name in enumerate(self.columns)}

    @abstractmethod
    def write(self, block: np.ndarray) -> None:
        """Receive rows x columns of samples (a view that the loop reuses after the call)."""

    def write_snapshots(self, times_s: np.ndarray, qpos: np.ndarray) -> None:  # noqa: B027 - optional
        """Receive the plant's joint positions (rows x nq) at a lower rate, for 3D views and renders."""

    def write_frames(self, times_s: list[float], jpegs: list[bytes]) -> None:  # noqa: B027 - optional
        """Receive rendered camera frames (JPEG bytes) and their simulated times [s]."""

    def close(self, status: str) -> None:  # noqa: B027 - most sinks have nothing to finish
        """Called once at the end, also after a failure; ``status`` says how the run ended."""


class MemorySink(Sink):
    """Keeps every row in memory; for tests, scripts and short runs."""

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        self.info = info
        self._blocks: list[np.ndarray] = []

    def write(self, block: np.ndarray) -> None:
        self._blocks.append(block.copy())

    def table(self) -> np.ndarray:
        """All rows recorded so far, rows x columns."""
        if not self._blocks:
            return np.empty((0, len(self.columns)))
        if len(self._blocks) > 1:
            self._blocks = [np.concatenate(self._blocks)]
        return self._blocks[0]

    def __getitem__(self, name: str) -> np.ndarray:
        """One column over the whole run, by name."""
        return self.table()[:, self.index[name]]
