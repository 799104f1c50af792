"""The parameter set every controller is built from (loaded by twin.sim.params from params.toml)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from control.base import NominalAxis
from control.cascade import CascadeTuning
from control.smc import Readings, SMCConstants, SMCGains

DEFAULT_PARAMS_FILE = Path(__file__).resolve().parent / "params.toml"


@dataclass(frozen=True)
class ControlParams:
    """Everything the controllers know: the nominal plant and each controller's tuning.

    Attributes:
        plant: axis name -> nominal Table 1 values (``[plant.x1]``, ``[plant.x2]``).
        cascade: tuning of the industrial baseline (``[cascade]``).
        smc: the open constants of the sliding-mode controllers (``[smc]``).
        readings: the selectable readings of the paper (``[smc]``).
        presets: preset name -> axis name -> Table 2/3 gains (``[preset.sim.x1]``, ...).
        plugin: values of a plug-in controller's declared parameters (``[plugin]``, control.plugins),
            replacing its defaults; empty for the built-in controllers.
    """

    plant: dict[str, NominalAxis]
    cascade: CascadeTuning = field(default_factory=CascadeTuning)
    smc: SMCConstants | None = None
    readings: Readings = field(default_factory=Readings)
    presets: dict[str, dict[str, SMCGains]] = field(default_factory=dict)
    plugin: dict[str, float] = field(default_factory=dict)
