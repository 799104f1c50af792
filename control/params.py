"""The parameter set every controller is built from (loaded by twin.params from params.toml)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from control.base import NominalAxis
from control.cascade import CascadeTuning

DEFAULT_PARAMS_FILE = Path(__file__).resolve().parent / "params.toml"


@dataclass(frozen=True)
class ControlParams:
    """Everything the controllers know: the nominal plant and each controller's tuning.

    Attributes:
        plant: axis name -> nominal Table 1 values (``[plant.x1]``, ``[plant.x2]``).
        cascade: tuning of the industrial baseline (``[cascade]``).
    """

    plant: dict[str, NominalAxis]
    cascade: CascadeTuning = field(default_factory=CascadeTuning)
