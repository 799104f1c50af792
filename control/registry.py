"""Build a controller by the name users select it with (``--controller``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from control.base import Controller
from control.cascade import CascadeAxis, CascadeGains
from control.params import ControlParams


def _cascade(params: ControlParams, period_s: float, force_limits_N: Mapping[str, float]) -> Controller:
    return Controller("cascade", {
        axis: CascadeAxis(nom, CascadeGains.tuned(nom, params.cascade), period_s, force_limits_N[axis])
        for axis, nom in params.plant.items()})


CONTROLLERS: dict[str, Callable[[ControlParams, float, Mapping[str, float]], Controller]] = {
    "cascade": _cascade,
}
"""Controller name -> builder(params, period_s, force_limits_N)."""


def make_controller(name: str, params: ControlParams, period_s: float,
                    force_limits_N: Mapping[str, float]) -> Controller:
    """Build controller ``name`` for the axes of ``params.plant``.

    Args:
        name: one of :data:`CONTROLLERS`.
        params: nominal plant and tunings.
        period_s: control period T [s].
        force_limits_N: axis name -> largest force the drive delivers [N].

    Raises:
        KeyError: for an unknown name (the CLI only offers known ones).
    """
    return CONTROLLERS[name](params, period_s, force_limits_N)
