"""Build a controller by the name users select it with (``--controller``): a built-in law, an
installed package's controller or a class named MODULE:CLASS or FILE.py:CLASS (control.plugins)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from functools import partial

from control import plugins
from control.base import CompiledController, Controller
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


def is_plugin(name: str) -> bool:
    """Whether controller ``name`` comes from outside the package (a law in Python: it runs alone, not in
    a batch of compiled variants)."""
    return name not in CONTROLLERS and name != OPEN_LOOP


def controller_names() -> list[str]:
    """The closed-loop controllers selectable by name: the built-in ones, then the installed ones (a
    built-in name wins over an installed one)."""
    return [*CONTROLLERS, *(name for name in sorted(plugins.installed()) if name not in CONTROLLERS)]


def controller_option(open_loop: bool = True) -> Callable[[str], str]:
    """argparse type of ``--controller``: a name of :func:`controller_names` (or :data:`OPEN_LOOP`, if
    ``open_loop``), or a plug-in spec, imported and checked here so that a bad one is one line."""
    def parse(text: str) -> str:
        if text in CONTROLLERS or (open_loop and text == OPEN_LOOP):
            return text
        if text == OPEN_LOOP:
            raise argparse.ArgumentTypeError(f"invalid choice: '{OPEN_LOOP}' (it runs alone, in python -m twin.run)")
        try:
            plugins.load(text)
        except plugins.PluginError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text
    return parse


def controller_help() -> str:
    """What ``--help`` says ``--controller`` takes."""
    return (f"{', '.join(controller_names())}; or your own: MODULE:CLASS, path/to/file.py:CLASS, or a name an "
            f"installed package declares in the entry-point group {plugins.ENTRY_POINT_GROUP} "
            "(docs/controllers.md)")


def make_controller(name: str, params: ControlParams, period_s: float,
                    force_limits_N: Mapping[str, float], preset: str = "sim") -> Controller:
    """Build controller ``name`` for the axes of ``params.plant``.

    Args:
        name: one of :data:`CONTROLLERS` (compiled), or a plug-in (control.plugins: a law in Python).
        params: nominal plant, tunings, open constants, readings and gain presets.
        period_s: control period T [s].
        force_limits_N: axis name -> largest force the drive delivers [N].
        preset: which gain table the sliding-mode controllers use (``sim``: Table 2,
            ``experiment``: Table 3).

    Raises:
        KeyError: for an unknown preset (the CLI only offers known ones).
        control.plugins.PluginError: for a plug-in that is unknown, cannot be loaded or built.
    """
    if is_plugin(name):
        return plugins.build(name, params.plant, period_s, force_limits_N, params.plugin)
    # [plugin] is for plug-ins only: a sweep of a built-in law beside a plug-in shares one parameter file
    return CONTROLLERS[name](name, params, period_s, force_limits_N, preset)
