"""Control laws of the feed-drive twin. Nothing here imports the simulator."""

from control.base import AxisController, CompiledAxis, CompiledController, CompiledLaw, Controller, NominalAxis
from control.cascade import CascadeAxis, CascadeGains, CascadeTuning
from control.open_loop import OpenLoopAxis
from control.params import DEFAULT_PARAMS_FILE, ControlParams
from control.plugins import AxisLaw, AxisSetup, PluginError
from control.registry import CONTROLLERS, OPEN_LOOP, PAPER_CONTROLLERS, make_controller
from control.smc import Readings, SlidingModeAxis, SMCConstants, SMCGains

__all__ = [
    "CONTROLLERS",
    "DEFAULT_PARAMS_FILE",
    "OPEN_LOOP",
    "PAPER_CONTROLLERS",
    "AxisController",
    "AxisLaw",
    "AxisSetup",
    "CascadeAxis",
    "CascadeGains",
    "CascadeTuning",
    "CompiledAxis",
    "CompiledController",
    "CompiledLaw",
    "ControlParams",
    "Controller",
    "NominalAxis",
    "OpenLoopAxis",
    "PluginError",
    "Readings",
    "SMCConstants",
    "SMCGains",
    "SlidingModeAxis",
    "make_controller",
]
