"""Build a controller by the name users select it with (``--controller``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial

from control.base import CompiledController
from control.cascade import CascadeAxis, CascadeGains
from control.open_loop import NAME as OPEN_LOOP_NAME
from control.params import ControlParams
from control.smc import SlidingModeAxis, gains_used


def _cascade(name: str, params: ControlParams, period_s: float, force_limits_N: Mapping[str, float],
             preset: str) -> CompiledController:
    return CompiledController(name, {
        axis: CascadeAxis(nom, CascadeGains.tuned(nom, params.cascade), period_s, force_limits_N[axis])
        for axis, nom in params.plant.items()})


def sliding_mode(name: str, params: ControlParams, period_s: float, force_limits_N: Mapping[str, float],
                 preset: str, *, adaptive: bool, compensated: bool,
                 raised_lambda: bool = False, adapt_mu: bool = True) -> CompiledController:
    """One of the paper's sliding-mode controllers (see control.smc); the drive limits are not
    used: the paper's laws have no anti-windup (the drive saturates)."""
    gains = params.presets[preset]
    return CompiledController(name, {
        axis: SlidingModeAxis(nom, gains[axis], params.smc, period_s, adaptive=adaptive, compensated=compensated,
                              raised_lambda=raised_lambda, readings=params.readings, adapt_mu=adapt_mu)
        for axis, nom in params.plant.items()})


Builder = Callable[[str, ControlParams, float, Mapping[str, float], str], CompiledController]

CONTROLLERS: dict[str, Builder] = {
    "asmc": partial(sliding_mode, adaptive=True, compensated=False),
    "asmcig": partial(sliding_mode, adaptive=True, compensated=False, raised_lambda=True),
    "smcu": partial(sliding_mode, adaptive=False, compensated=True),
    "asmcu": partial(sliding_mode, adaptive=True, compensated=True),
    "cascade": _cascade,
}
"""Controller name -> builder(name, params, period_s, force_limits_N, preset). The closed-loop
laws; the ``open-loop`` controller (control.open_loop, :data:`OPEN_LOOP`) is built from a current
profile instead (twin.sim.simulation.build_controller) and only runs alone."""

OPEN_LOOP = OPEN_LOOP_NAME
"""The open-loop controller's name (``--controller open-loop --excitation FILE.csv``)."""


def gains_of(name: str) -> frozenset[str]:
    """The Table 2/3 gains (params.toml keys) controller ``name`` uses (none for the cascade and the
    open loop)."""
    builder = CONTROLLERS.get(name)
    if not isinstance(builder, partial):
        return frozenset()
    return gains_used(builder.keywords["compensated"], builder.keywords.get("raised_lambda", False))


PAPER_CONTROLLERS = ("asmc", "asmcig", "smcu", "asmcu")
"""The controllers the paper compares (section V)."""


def make_controller(name: str, params: ControlParams, period_s: float,
                    force_limits_N: Mapping[str, float], preset: str = "sim") -> CompiledController:
    """Build controller ``name`` for the axes of ``params.plant``.

    Args:
        name: one of :data:`CONTROLLERS`.
        params: nominal plant, tunings, open constants, readings and gain presets.
        period_s: control period T [s].
        force_limits_N: axis name -> largest force the drive delivers [N].
        preset: which gain table the sliding-mode controllers use (``sim``: Table 2,
            ``experiment``: Table 3).

    Raises:
        KeyError: for an unknown controller or preset (the CLI only offers known ones).
    """
    return CONTROLLERS[name](name, params, period_s, force_limits_N, preset)
