"""A run's time series as a table file: one row per control period, Parquet or CSV (pyarrow).

The columns are named as the Rerun entity paths of the scalar signals (twin.record.rerun_sink), so
that a plot made from the file and one made in the viewer name the same thing:

- ``sim_time_s``: the simulated time of the period (Rerun's timeline ``sim_time``; the rows call it
  ``time_s``);
- every recorded column under its own name: ``x1/ref/pos_m``, ``x1/meas/vel_m_s``, ``x1/error_m``,
  ``x1/force_cmd_N``, ``x1/current_A``, ``x1/ctrl/k_hat_1_s``, ... (twin.sim.rows): the values the
  metrics are computed from, bit for bit;
- derived, as Rerun shows them (twin.record.derived): ``energy/x1_J``, ``energy/x2_J``,
  ``energy/total_J`` (cumulative electrical energy, eqs. 27-30) and ``xy/contour_error_um`` (the
  signed first-order contour error, in um as its name says). Rerun's ``x1/error_um`` and
  ``x1/table_error_um`` are ``x1/error_m`` and ``x1/table_error_m`` in um: not repeated.

The file is streamed (a row group, or a CSV chunk, per 5000 periods: constant memory however long
the run), written by a thread of its own (pyarrow encodes without the GIL, on the other core),
under a staging name that is renamed into place when the run ends, whatever its status (the part
that ran), or removed if the file cannot be finished (twin.record.staging). A Parquet file carries
the run's description (``twin.run``, JSON) and status (``twin.status``) in its key-value metadata.
"""

from __future__ import annotations

import json
import os
import queue
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from twin.errors import ParameterError
from twin.plant.feed_drive import CONTROL_PERIOD_S
from twin.record.derived import BlockSignals, DerivedSignals
from twin.record.staging import StagedFile
from twin.sim.energy import ElectricalAxis
from twin.sim.rows import Sink

TIME_COLUMN = "sim_time_s"
FORMATS = {".parquet": "parquet", ".csv": "csv"}
"""File suffix -> format."""
EXTRA = "pip install 'feed-drive-twin[data]'"
"""What installs pyarrow (the ``data`` extra)."""
GROUP_ROWS = 5000
"""Rows written at once (a Parquet row group): 1 s of simulation, about 2.4 MB; small live blocks are
gathered up to it."""
_QUEUE_BLOCKS = 4
"""Blocks that may wait for the writing thread (bounded: a slow disk holds the loop back, not memory)."""


def derived_columns(axes: Sequence[str]) -> tuple[str, ...]:
    """The derived signals' columns of a run with ``axes``."""
    return (*(f"energy/{a}_J" for a in axes), "energy/total_J", "xy/contour_error_um")


def timeseries_columns(row_columns: Sequence[str], axes: Sequence[str]) -> tuple[str, ...]:
    """The time series' column names for rows with ``row_columns`` (twin.sim.rows.run_columns)."""
    return (TIME_COLUMN, *(c for c in row_columns if c != "time_s"), *derived_columns(axes))


def timeseries_block(block: np.ndarray, index: Mapping[str, int], derived: BlockSignals) -> np.ndarray:
    """The time series of one block of rows (``index``: row column -> position), columns x rows, in the
    order of :func:`timeseries_columns`: a copy, each column contiguous."""
    rows = [index["time_s"], *(i for name, i in index.items() if name != "time_s")]
    signals = [*derived.energy_J.values(), derived.total_energy_J, derived.contour_error_m * 1e6]
    return np.concatenate([block[:, rows].T, np.stack(signals)])


def timeseries_format(path: Path) -> str:
    """``"parquet"`` or ``"csv"`` by the suffix of ``path`` (/dev/null takes Parquet); checks that pyarrow
    is there (raises ParameterError naming the suffixes, or the extra)."""
    kind = "parquet" if os.path.realpath(path) == os.devnull else FORMATS.get(path.suffix.lower())
    if kind is None:
        raise ParameterError(f"{path}: a time series is written as {' or '.join(FORMATS)}, not "
                             f"'{path.suffix or 'no suffix'}'")
    try:
        import pyarrow  # noqa: F401 - only whether it is installed
    except ImportError:
        raise ParameterError(f"{path}: writing a time series needs pyarrow: {EXTRA}") from None
    return kind


def series_table(columns: Sequence[str], arrays: Sequence[np.ndarray], info: Mapping | None = None):
    """A pyarrow Table of float64 columns (``info``: the run's description, kept as ``twin.run`` metadata)."""
    import pyarrow as pa

    metadata = {"twin.run": json.dumps(info, default=str)} if info is not None else None
    return pa.Table.from_arrays([pa.array(a, type=pa.float64()) for a in arrays], names=list(columns),
                                metadata=metadata)


class TimeseriesSink(Sink):
    """Writes every per-period signal of a run to a Parquet or CSV file (see the module docstring).

    A file that cannot be written (a full disk) stops being written and is removed; the run goes on
    and :attr:`errors` says what failed.

    Args:
        path: the file; its suffix (``.parquet``, ``.csv``) chooses the format.
        electrical: axis name -> the plant's parameters (twin.plant.feed_drive.AxisParams), for the energies.
        period_s: control period [s].
    """

    def __init__(self, path: str | Path, electrical: Mapping[str, ElectricalAxis],
                 period_s: float = CONTROL_PERIOD_S):
        self.file = StagedFile(path)
        self.path = self.file.final
        self.format = timeseries_format(self.path)
        self.derived = DerivedSignals(electrical, period_s)
        self.errors: list[str] = []

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        self.derived.reset()
        self.names = timeseries_columns(self.columns, self.derived.axes)
        self.errors, self._pending, self._writer, self._thread = [], [], None, None
        self._queue: queue.Queue = queue.Queue(maxsize=_QUEUE_BLOCKS)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = self._open_writer(info)
        except Exception as exc:       # pyarrow's own errors too: the run goes on without the file
            self._fail(exc)
            return
        self._thread = threading.Thread(target=self._drain, name="timeseries-writer", daemon=True)
        self._thread.start()

    def _open_writer(self, info: dict):
        import pyarrow.csv
        import pyarrow.parquet

        schema = series_table(self.names, [[]] * len(self.names), info).schema
        if self.format == "csv":
            return pyarrow.csv.CSVWriter(str(self.file.temp), schema.remove_metadata())
        # No dictionary: float signals rarely repeat, and trying costs a third of the writing time.
        return pyarrow.parquet.ParquetWriter(str(self.file.temp), schema, use_dictionary=False)

    def write(self, block: np.ndarray) -> None:
        if self.errors:
            return
        self._pending.append(timeseries_block(block, self.index, self.derived.of(block, self.index)))
        if sum(p.shape[1] for p in self._pending) >= GROUP_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            self._queue.put(np.concatenate(self._pending, axis=1) if len(self._pending) > 1 else self._pending[0])
            self._pending = []

    def _drain(self) -> None:
        """The writing thread: write each group until the end (None), or stop at the first error."""
        while (group := self._queue.get()) is not None:
            if self.errors:
                continue            # failed: keep taking the groups so that write() never blocks
            try:
                self._writer.write_table(series_table(self.names, group))
            except Exception as exc:
                self._fail(exc)

    def close(self, status: str) -> None:
        """Write the rest, then put the file in place (any status: the part that ran), or remove it."""
        if self._thread is not None:
            if not self.errors:
                self._flush()
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        if self.errors:                 # removed already; closing only lets go of the handle
            try:
                writer.close()
            except Exception:
                pass
            return
        try:
            if self.format == "parquet":
                writer.add_key_value_metadata({"twin.status": status})
            writer.close()
            self.file.commit()
        except Exception as exc:
            self._fail(exc)

    def _fail(self, exc: BaseException) -> None:
        """The file cannot be finished: remove it and say why."""
        self.file.discard()
        reason = " ".join(str(getattr(exc, "strerror", None) or exc).split()) or type(exc).__name__
        if self.file.disk_was_full:
            reason = f"no space left on the disk ({reason})"
        self.errors.append(f"time series {self.path}: {reason}; the file is removed")
