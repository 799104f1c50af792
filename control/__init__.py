"""Control laws of the feed-drive twin. Nothing here imports the simulator."""

from control.base import AxisController, Controller, NominalAxis
from control.cascade import CascadeAxis, CascadeGains, CascadeTuning
from control.params import DEFAULT_PARAMS_FILE, ControlParams
from control.registry import CONTROLLERS, make_controller

__all__ = [
           "CONTROLLERS",
           "DEFAULT_PARAMS_FILE",
           "AxisController",
           "CascadeAxis",
           "CascadeGains",
           "CascadeTuning",
           "ControlParams",
           "Controller",
           "NominalAxis",
           "make_controller",
]
