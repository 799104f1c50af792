"""What a run gives back: one typed result, from which the metrics JSON is written.

``RunReport.to_json()`` is the metrics JSON (``--metrics-json``), key for key as documented in
docs/model.md: the run's description (controller, scenario, model and parameter file with their
hashes, ...), ``status``, ``message``, ``simulated_s``, the energies summed over the axes, and
``axes``: per axis, the metrics of :class:`AxisMetrics` (SI units, the unit in every name).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from twin.errors import Terminated
from twin.plant.feed_drive import CONTROL_PERIOD_S


@dataclass(frozen=True)
class AxisMetrics:
    """One axis's metrics over a run (twin.sim.metrics.MetricsSink); e is the measured tracking
    error (encoder), the table's the true one (carriage)."""

    max_abs_error_m: float
    max_abs_error_time_s: float
    mean_abs_error_m: float
    rms_error_m: float
    table_max_abs_error_m: float
    table_mean_abs_error_m: float
    table_rms_error_m: float
    input_std_N: float
    """Standard deviation of the force command u (chattering)."""
    max_abs_current_A: float
    energy_motion_J: float
    """Eq. (31): what the reference motion itself needs."""
    energy_electrical_J: float
    """Eqs. (27)-(30), signed (regeneration counted)."""
    energy_no_regen_J: float
    """The same with the braking power discarded."""
    saturated_fraction: float
    """Fraction of the periods whose current was at the drive's limit."""
    force_shortfall_rms_N: float
    """RMS of the force commanded minus the force the motor gave (Kmu of the model times the current):
    what saturation (and a Kmu the controller has wrong) withheld."""


ENERGY_KINDS = ("motion", "electrical", "no_regen")
SATURATED_FRACTION_LIMIT = 0.05
"""A run whose current was at the drive's limit in more than 5 % of its periods on an axis is not a
controlled run (a loop chattering between +-limit, or one asking more than the drive has): its
status is ``saturated``, its metrics still written. Below that, the CLI warns."""


@dataclass(frozen=True)
class RunReport:
    """How a run ended and what it measured.

    Attributes:
        description: what ran (twin.sim.simulation.describe_run: controller, scenario, trajectory,
            duration, seed, variation, model and params with their hashes, ...).
        status: ``"ok"``, ``"saturated"`` (it ran to the end with the current at the drive's limit too
            often: SATURATED_FRACTION_LIMIT), ``"diverged"`` or ``"interrupted"``.
        message: what went wrong (empty when ok).
        periods: control periods completed and recorded.
        signal: the signal that interrupted the run, if any (with a status other than ``"interrupted"``,
            one that came as the run finished: the run is whole, the command still ends as interrupted).
        axes: axis name -> its metrics.
        series: the recorded columns over the run (name -> array), when the run kept them.
    """

    description: Mapping
    status: str
    message: str
    periods: int
    signal: str | None
    axes: Mapping[str, AxisMetrics]
    series: Mapping[str, np.ndarray] | None = field(default=None, compare=False, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def raise_if_interrupted(self) -> None:
        """Raise the signal that interrupted this run (KeyboardInterrupt, or Terminated for SIGTERM), for
        callers that run a simulation as one step of their own work: the loop takes the signal to end
        the run cleanly, and the caller must not carry on as if nothing had happened."""
        if self.signal is not None:     # also one that came as the run finished: the caller stops all the same
            raise Terminated() if self.signal == "SIGTERM" else KeyboardInterrupt()

    @property
    def simulated_s(self) -> float:
        return self.periods * CONTROL_PERIOD_S

    def energy_J(self, kind: str) -> float:
        """An energy summed over the axes [J]: ``kind`` is one of ENERGY_KINDS."""
        return sum(getattr(m, f"energy_{kind}_J") for m in self.axes.values())

    def metric(self, name: str, axis: str | None = None) -> float:
        """A metric by its JSON name: an axis's (``metric("max_abs_error_m", "x1")``), or a run's total
        (``metric("energy_electrical_J")``, ``metric("simulated_s")``)."""
        if axis is not None:
            return getattr(self.axes[axis], name)
        if name == "simulated_s":
            return self.simulated_s
        kind = name.removeprefix("energy_").removesuffix("_J")
        if name.startswith("energy_") and kind in ENERGY_KINDS:
            return self.energy_J(kind)
        raise KeyError(f"{name!r} is not a run's total metric")

    def to_json(self) -> dict:
        """The metrics JSON (a dict of plain numbers and strings)."""
        return {**self.description, "status": self.status, "message": self.message, "simulated_s": self.simulated_s,
                **{f"energy_{kind}_J": self.energy_J(kind) for kind in ENERGY_KINDS},
                "axes": {axis: dataclasses.asdict(m) for axis, m in self.axes.items()}}


def report_of(description: Mapping, result, metrics) -> RunReport:
    """The RunReport of a run described by ``description`` that ended as ``result``
    (twin.sim.loop.RunResult), from its metrics (twin.sim.metrics.MetricsSink)."""
    axes = {axis: AxisMetrics(**values) for axis, values in metrics.result().items()}
    status, message = result.status, result.message
    worst = max(axes, key=lambda a: axes[a].saturated_fraction)
    if status == "ok" and axes[worst].saturated_fraction > SATURATED_FRACTION_LIMIT:
        status = "saturated"
        message = (f"the current of axis {list(axes).index(worst) + 1} was at the drive's limit in "
                   f"{axes[worst].saturated_fraction * 100:.1f} % of the periods (more than "
                   f"{SATURATED_FRACTION_LIMIT * 100:g} %): the force it asked for was not delivered "
                   f"(RMS shortfall {axes[worst].force_shortfall_rms_N:.3g} N)")
    return RunReport(description, status, message, result.steps, result.signal, axes)
