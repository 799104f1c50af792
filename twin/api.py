"""The twin from Python (a notebook, a script): build a configuration, run it, look at the result.

Everything here is also an attribute of the package, imported when first used (``import twin`` does
not load the simulator)::

    import twin

    cfg = twin.config(controller="asmcu", duration_s=0.5)
    result = twin.simulate(cfg)
    result.metric("max_abs_error_m", "x1")          # the metrics JSON's numbers, SI units
    result["x1/error_m"]                            # a signal over the run: a numpy array
    frame = result.to_pandas()                      # every signal, one row per control period
    sweep = twin.simulate_many(twin.variants(cfg, inertia=[0.9, 1.0, 1.1]))

The signals are named as in ``python -m twin.run --timeseries`` and in Rerun (twin.record.timeseries):
``sim_time_s``, ``x1/error_m``, ``x1/force_cmd_N``, ``x1/ctrl/k_hat_1_s``, ``energy/total_J``, ...
A bad configuration raises twin.errors.TwinError (its message names the problem); a run that
diverges comes back with ``status == "diverged"`` and what it simulated; Ctrl-C (a notebook's
interrupt) stops the run and raises KeyboardInterrupt. docs/api.md has the whole of it.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.errors import ParameterError
from twin.plant.feed_drive import CONTROL_PERIOD_S
from twin.record.derived import DerivedSignals
from twin.record.timeseries import EXTRA, series_table, timeseries_block, timeseries_columns
from twin.sim.batch import run_batch
from twin.sim.result import RunReport
from twin.sim.rows import Sink
from twin.sim.simulation import RunConfig, Setup, prepare, run

__all__ = ["Result", "RunConfig", "config", "simulate", "simulate_many", "variants"]

_PATHS = ("model", "params", "excitation")


def config(base: RunConfig | None = None, /, **fields) -> RunConfig:
    """A run's configuration (twin.sim.simulation.RunConfig): ``base`` (default: ASMCU in the paper's
    simulation) with ``fields`` changed.

    Friendlier than RunConfig itself: paths may be strings, ``disturbance_N`` one force for both axes,
    ``variation`` a mapping (``{"inertia": 1.1, "gain.k": 0.9}``). Nothing is loaded or checked until it runs.

    Example::

        cfg = twin.config(controller="asmc", duration_s=0.5, disturbance_N=10.0, variation={"inertia": 1.2})

    Raises:
        ParameterError: a field RunConfig does not have.
    """
    known = [f.name for f in dataclasses.fields(RunConfig)]
    unknown = [name for name in fields if name not in known]
    if unknown:
        raise ParameterError(f"RunConfig has no field {', '.join(map(repr, unknown))} (fields: {', '.join(known)})")
    for name in _PATHS:
        if isinstance(fields.get(name), str):
            fields[name] = Path(fields[name])
    if isinstance(fields.get("disturbance_N"), int | float):
        fields["disturbance_N"] = (float(fields["disturbance_N"]),) * 2
    elif fields.get("disturbance_N") is not None:
        fields["disturbance_N"] = tuple(fields["disturbance_N"])
    if isinstance(fields.get("variation"), Mapping):
        fields["variation"] = tuple(fields["variation"].items())
    return dataclasses.replace(base or RunConfig(), **fields)


def variants(base: RunConfig, grid: Mapping[str, Iterable[float]] | None = None,
             **factors: Iterable[float]) -> list[RunConfig]:
    """Every combination of the variations ``grid`` and ``factors`` (name -> values) on ``base``, the last
    name varying fastest: what :func:`simulate_many` runs as one batch. Names as in ``twin.sweep --vary``
    (``inertia``, ``carriage_mass``, ``rotor_inertia``, ``friction``, ``damping``, ``stiffness``,
    ``gain.<name>``, ``const.<name>``, ``disturbance_N``); names with a dot go in ``grid``.

    Example::

        configs = twin.variants(cfg, {"gain.k": [0.5, 1.0]}, inertia=[0.8, 0.9, 1.0, 1.1, 1.2])   # 10 configs
    """
    axes = {**(grid or {}), **factors}
    names = list(axes)
    own = dict(base.variation)
    return [dataclasses.replace(base, variation=tuple({**own, **dict(zip(names, map(float, values)))}.items()))
            for values in itertools.product(*axes.values())]


@dataclass(frozen=True)
class Result:
    """One run: how it ended, its metrics and (when kept) every signal over it.

    Attributes:
        config: what ran.
        report: the run's twin.sim.result.RunReport (``report.to_json()`` is the metrics JSON).
        series: signal name -> numpy array, one value per control period, in :attr:`columns` order; None
            when the run did not keep them (``simulate_many(..., series=False)``).

    Example::

        r = twin.simulate(controller="asmcu", duration_s=0.5)
        r.ok, r.metric("max_abs_error_m", "x1"), r["x1/error_m"].max(), r.to_pandas().describe()
    """

    config: RunConfig
    report: RunReport
    series: Mapping[str, np.ndarray] | None = dataclasses.field(default=None, repr=False)

    @property
    def status(self) -> str:
        """``"ok"``, ``"saturated"``, ``"diverged"`` (see twin.sim.result.RunReport)."""
        return self.report.status

    @property
    def ok(self) -> bool:
        return self.report.ok

    @property
    def message(self) -> str:
        """What went wrong (empty when ok)."""
        return self.report.message

    @property
    def metrics(self) -> dict[str, dict[str, float]]:
        """Axis name -> metric name -> value, as in the metrics JSON's ``axes``."""
        return self.report.to_json()["axes"]

    def metric(self, name: str, axis: str | None = None) -> float:
        """A metric by its JSON name, of an axis (``metric("max_abs_error_m", "x1")``) or the run's total
        (``metric("energy_electrical_J")``)."""
        return self.report.metric(name, axis)

    def to_json(self) -> dict:
        """The metrics JSON of ``python -m twin.run --metrics-json``."""
        return self.report.to_json()

    @property
    def columns(self) -> tuple[str, ...]:
        """The signals' names (``sim_time_s`` first)."""
        return tuple(self._series())

    def __getitem__(self, name: str) -> np.ndarray:
        """One signal over the run, by name (``result["x1/error_m"]``)."""
        series = self._series()
        if name not in series:
            raise KeyError(f"{name!r} is not a signal of this run (signals: {', '.join(series)})")
        return series[name]

    def to_arrow(self):
        """The signals as a pyarrow Table (needs pyarrow: the ``data`` extra); its metadata ``twin.run``
        is the run's description."""
        _require("pyarrow", "to_arrow")
        series = self._series()
        return series_table(list(series), list(series.values()), self.report.description)

    def to_pandas(self):
        """The signals as a pandas DataFrame, one row per control period (needs pandas: the ``data`` extra)."""
        pandas = _require("pandas", "to_pandas")
        return pandas.DataFrame(dict(self._series()), copy=False)

    def _series(self) -> Mapping[str, np.ndarray]:
        if self.series is None:
            raise ValueError("this result kept no signals: run it with series=True")
        return self.series


def _require(module: str, what: str):
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(f"Result.{what}() needs {module}: {EXTRA}") from None


def simulate(base: RunConfig | None = None, /, *, series: bool = True, **fields) -> Result:
    """Run one configuration: ``base`` (default: ASMCU in the paper's simulation) with ``fields`` changed
    as :func:`config` does.

    Args:
        series: keep every signal (about 400 bytes per control period: 240 MB for a 120 s run).

    Example::

        r = twin.simulate(controller="asmc", duration_s=0.5)
        print(r.status, r.metric("max_abs_error_m", "x1") * 1e6, "um")

    Raises:
        TwinError: the configuration cannot run (its message names the file, key or value).
        KeyboardInterrupt: Ctrl-C or SIGTERM during the run.
    """
    cfg = config(base, **fields)
    setup = prepare(cfg)
    signals = _Signals(setup) if series else None
    report = run(setup, [signals] if signals else [])
    report.raise_if_interrupted()
    return Result(cfg, report, signals.series() if signals else None)


def simulate_many(configs: Sequence[RunConfig], *, series: bool = False, threads: int = 0,
                  progress: Callable[[int], None] | None = None) -> list[Result]:
    """Run many configurations, batched (twin.sim.batch.run_batch): those that differ only in their
    variation step together on all cores, each giving bit for bit what it gives alone.

    Args:
        configs: the runs (e.g. :func:`variants`); results come back in their order.
        series: keep every run's signals (memory: see :func:`simulate`).
        threads: threads stepping the physics (0: all cores).
        progress: called with the number of runs finished so far.

    Example::

        runs = twin.simulate_many([twin.config(controller=c, duration_s=0.5) for c in ("asmc", "asmcu")])
        {r.config.controller: r.metric("max_abs_error_m", "x1") for r in runs}

    Raises:
        TwinError: naming the first configuration that cannot run.
        KeyboardInterrupt: Ctrl-C or SIGTERM during the runs.
    """
    groups: dict[RunConfig, list[int]] = {}
    for i, cfg in enumerate(configs):
        groups.setdefault(dataclasses.replace(cfg, variation=()), []).append(i)
    results: list[Result | None] = [None] * len(configs)
    for base, members in groups.items():
        done = sum(r is not None for r in results)
        counted = (lambda n, done=done: progress(done + n)) if progress else None
        for i, result in zip(members, _batch(base, [configs[i] for i in members], series, threads, counted)):
            results[i] = result
    return results


def _batch(base: RunConfig, configs: list[RunConfig], series: bool, threads: int,
           progress: Callable[[int], None] | None) -> list[Result]:
    """The results of variants of ``base``, run as one batch."""
    kept: list[_Signals] = []
    if series:      # the base's plant: the energies need the axes' KE, Z and Pf, which no variation changes
        shared = prepare(base)
        kept = [_Signals(shared) for _ in configs]
    reports = run_batch(configs, threads, sinks=lambda k: kept[k:k + 1], progress=progress)
    for report in reports:
        report.raise_if_interrupted()
    return [Result(cfg, report, kept[k].series() if series else None)
            for k, (cfg, report) in enumerate(zip(configs, reports))]


class _Signals(Sink):
    """Every signal of a run, named and derived as in the time-series file, in one array sized for the
    whole run (its pages taken as the run fills them: a run that stops early costs what it ran)."""

    def __init__(self, setup: Setup):
        self.derived = DerivedSignals({p.name: p for p in setup.plant.params}, CONTROL_PERIOD_S)
        self.periods = round(setup.duration_s / CONTROL_PERIOD_S)

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        self.derived.reset()
        self.names = timeseries_columns(self.columns, self.derived.axes)
        self._data, self._rows = np.empty((len(self.names), self.periods)), 0

    def write(self, block: np.ndarray) -> None:
        end = self._rows + len(block)
        self._data[:, self._rows:end] = timeseries_block(block, self.index, self.derived.of(block, self.index))
        self._rows = end

    def series(self) -> dict[str, np.ndarray]:
        """Signal name -> its values over the periods that ran."""
        return dict(zip(self.names, self._data[:, :self._rows]))
