"""Controllers from outside the package (docs/controllers.md, "Your own controller").

A plug-in is a class named by a spec string, which is all a run's configuration keeps (configs are
pickled to worker processes, so every process resolves the spec itself):

- ``MODULE:CLASS``: a class of an importable module (``mypackage.laws:PD``);
- ``path/to/file.py:CLASS``: a class of a Python file, loaded from the file;
- ``NAME``: an installed package's entry point in the group :data:`ENTRY_POINT_GROUP`
  (``[project.entry-points."feed_drive_twin.controllers"] my-pd = "mypackage.laws:PD"``).

The class is one axis's law (the paper's laws are decoupled per axis; the loop calls the axes one
after the other within a period). It implements :class:`AxisLaw`:

- it is built once per axis and run, ``Class(axis, **parameters)``, with ``axis`` an
  :class:`AxisSetup` (the axis's name, its nominal Table 1 values, the control period, the drive's
  force limit) and the declared ``parameters`` (class attribute: name -> default value, SI units);
- ``update(t_s, x_r, v_r, a_r, x, v)`` is called every control period with the time, the reference
  and the measurement (SI units) and returns the force command u [N] of its axis, one real number;
- ``signal_names`` (class attribute) and ``signals()`` expose internal signals to the recorders;
- ``reset()`` is optional: without it, the law is built afresh for every run.

Nothing here imports the simulator: errors are :class:`PluginError` (a ValueError) with a one-line
message; the twin turns them into its own one-line errors.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.metadata
import importlib.util
import inspect
import math
import numbers
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import ClassVar, Protocol, runtime_checkable

from control.base import AxisController, Controller, NominalAxis

USER_CODE_ERRORS = (Exception, SystemExit, GeneratorExit)
"""What a user's module, constructor or law may raise of its own doing, each named in one line (a
KeyboardInterrupt while it loads may be a real Ctrl-C, and stays one)."""

ENTRY_POINT_GROUP = "feed_drive_twin.controllers"
"""The entry-point group whose names an installed package's controllers are selected by."""

FILE_MODULE_PREFIX = "feed_drive_twin_plugin_"
"""The start of the module name a plug-in file is imported under."""
UPDATE_ARGUMENTS = ("t_s", "x_r", "v_r", "a_r", "x", "v")
"""What :meth:`AxisLaw.update` receives, in order."""


class PluginError(ValueError):
    """A plug-in that cannot be found, loaded or built, or that breaks the protocol (one line)."""


@dataclass(frozen=True)
class AxisSetup:
    """What a plug-in's law is built with, for one axis.

    Attributes:
        axis: the axis's name (``x1``, ``x2``).
        nominal: the nominal plant of eq. (3), Table 1 (the parameter file's ``[plant.<axis>]``).
        period_s: the control period T [s]: ``update`` is called every T, at t_s = k*T.
        force_limit_N: the largest force the drive delivers [N] (a larger command saturates).
    """

    axis: str
    nominal: NominalAxis
    period_s: float
    force_limit_N: float


@runtime_checkable
class AxisLaw(Protocol):
    """The protocol of a plug-in controller's class (one axis; see the module's docstring).

    Attributes:
        parameters: name -> default value (SI units in the name, e.g. ``kp_N_m``), given to the
            constructor as keyword arguments and recorded with the run. Optional.
        signal_names: the internal signals :meth:`signals` returns, in order (recorded per axis as
            ``<axis>/<name>``). Optional.
    """

    parameters: ClassVar[Mapping[str, float]]
    signal_names: ClassVar[tuple[str, ...]]

    def __init__(self, axis: AxisSetup, **parameters: float) -> None: ...

    def update(self, t_s: float, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        """The force command u [N] of this period, from the time t_s [s], the reference position x_r [m],
        velocity v_r [m/s] and acceleration a_r [m/s^2], the measured position x [m] and velocity v [m/s]."""
        ...

    def signals(self) -> Sequence[float]:
        """The internal signals of the last update, in ``signal_names`` order (optional without signals)."""
        ...


@dataclass(frozen=True)
class Plugin:
    """A plug-in class found from its spec, checked against the protocol.

    Attributes:
        spec: the spec it was selected by (the controller's name in metrics and recordings).
        cls: the class.
        parameters: its declared parameters and their values.
        signal_names: its declared signals.
        source: where it came from: its module, its file and the file's sha256 (when it has one).
    """

    spec: str
    cls: type
    parameters: Mapping[str, float]
    signal_names: tuple[str, ...]
    source: Mapping[str, str]

    def describe(self) -> dict:
        """The plug-in as recorded with a run (metrics JSON, MCAP and Rerun metadata)."""
        return {"spec": self.spec, "class": self.cls.__qualname__, **self.source,
                "parameters": dict(self.parameters), "signals": list(self.signal_names)}

    def build(self, axis: AxisSetup):
        """A new law for ``axis`` (raises PluginError if the constructor raises)."""
        try:
            return self.cls(axis, **self.parameters)
        except USER_CODE_ERRORS as exc:    # a user's constructor may raise anything: name it in one line
            raise PluginError(f"{self.spec}: building the law of axis {axis.axis} raised {_error(exc)}") from None


def installed() -> dict[str, importlib.metadata.EntryPoint]:
    """The controllers installed packages declare (entry-point name -> entry point)."""
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def is_spec(name: str) -> bool:
    """Whether ``name`` names a class directly (``MODULE:CLASS``, ``FILE.py:CLASS``) rather than an entry point."""
    return ":" in name


@cache
def load(spec: str) -> Plugin:
    """The plug-in ``spec`` names, imported once per process (raises PluginError in one line)."""
    if is_spec(spec):
        where, _, name = spec.rpartition(":")
        if not where or not name:
            raise PluginError(f"'{spec}': a controller class is named MODULE:CLASS or path/to/file.py:CLASS")
        module = _file_module(spec, Path(where)) if _is_path(where) else _import(spec, where)
        if not hasattr(module, name):
            raise PluginError(f"{spec}: {where} has no class '{name}'")
        cls = getattr(module, name)
    else:
        entry = installed().get(spec)
        if entry is None:
            raise PluginError(f"unknown controller '{spec}' (a controller is one of the built-in or installed "
                              "names, MODULE:CLASS or path/to/file.py:CLASS)")
        try:
            cls = entry.load()
        except USER_CODE_ERRORS as exc:    # the installed package's import may raise anything
            raise PluginError(f"{spec}: loading the entry point {entry.value} raised {_error(exc)}") from None
    return _checked(spec, cls)


def _is_path(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def _import(spec: str, module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise PluginError(f"{spec}: no module named '{exc.name or module}'") from None
    except USER_CODE_ERRORS as exc:        # the module's own code raised while importing
        raise PluginError(f"{spec}: importing {module} raised {_error(exc)}") from None


def _file_module(spec: str, path: Path):
    """The module of a plug-in file, imported under a name of its own (two files may share a stem)."""
    if not path.is_file():
        raise PluginError(f"{spec}: {path}: " + ("is not a file" if path.exists() else "no such file"))
    path = path.resolve()
    name = f"{FILE_MODULE_PREFIX}{path.stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    module_spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module      # dataclasses and pickling look the module up by name
    try:
        module_spec.loader.exec_module(module)
    except USER_CODE_ERRORS as exc:        # the file's own code (or a syntax error) raised while loading
        del sys.modules[name]
        raise PluginError(f"{spec}: loading {path} raised {_error(exc)}") from None
    return module


def _checked(spec: str, cls) -> Plugin:
    """``cls`` as a Plugin, if it is a class that implements the protocol (raises PluginError)."""
    if not inspect.isclass(cls) or not callable(getattr(cls, "update", None)):
        what = "a class without update()" if inspect.isclass(cls) else f"a {type(cls).__name__}"
        raise PluginError(f"{spec}: is {what}, not a controller class (a class with update"
                          f"({', '.join(UPDATE_ARGUMENTS)}) -> force in N; docs/controllers.md)")
    if issubclass(cls, AxisController):
        raise PluginError(f"{spec}: is a control.AxisController, whose update has no time argument; a plug-in's "
                          f"update takes ({', '.join(UPDATE_ARGUMENTS)}) (docs/controllers.md)")
    try:
        inspect.signature(cls.update).bind(None, *UPDATE_ARGUMENTS)
    except (TypeError, ValueError):
        raise PluginError(f"{spec}: update must take ({', '.join(UPDATE_ARGUMENTS)}), its signature is "
                          f"{_signature(cls.update)}") from None
    parameters = getattr(cls, "parameters", {})
    if not isinstance(parameters, Mapping) or not all(
            isinstance(k, str) and k.isidentifier() and _is_real(v) for k, v in parameters.items()):
        raise PluginError(f"{spec}: parameters must map names to numbers, got {parameters!r}")
    signal_names = getattr(cls, "signal_names", ())
    if isinstance(signal_names, str) or not isinstance(signal_names, Sequence) or not all(
            isinstance(s, str) and s and "/" not in s for s in signal_names):
        raise PluginError(f"{spec}: signal_names must be a tuple of names (without '/'), got {signal_names!r}")
    if signal_names and not callable(getattr(cls, "signals", None)):
        raise PluginError(f"{spec}: declares signal_names but has no signals() method")
    return Plugin(spec, cls, {k: float(v) for k, v in parameters.items()}, tuple(signal_names), _source(cls))


def _source(cls: type) -> dict[str, str]:
    """The class's module (unless loaded from a file, under a name of ours), file and the file's sha256."""
    module = {} if cls.__module__.startswith(FILE_MODULE_PREFIX) else {"module": cls.__module__}
    try:
        path = Path(inspect.getfile(cls))
        return {**module, "file": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    except (TypeError, OSError):    # a class defined in no file (built at run time)
        return module


def _signature(function) -> str:
    try:
        return str(inspect.signature(function))
    except (TypeError, ValueError):
        return "unknown"


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _error(exc: BaseException) -> str:
    """An exception in one line: its type and its message (first line)."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _force(value) -> float:
    """A law's return value as a force [N]: one real number (a NaN or Inf is the loop's to catch)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        shape = getattr(value, "shape", None)
        what = f"an array of shape {shape}" if shape is not None else f"a {type(value).__name__}"
        raise PluginError(f"update returned {what}, not one number (the force of its axis in N)")
    return float(value)


class PluginAxis(AxisController):
    """One axis of a plug-in, as the loop runs it: the law and its time.

    A failure of the law inside a run (it raises, or returns something that is not a number) is not
    raised into the loop: the command becomes NaN, which stops the run at that period as a divergence
    (its rows so far recorded, its metrics kept), and :attr:`failure` says what happened.
    """

    def __init__(self, plugin: Plugin, setup: AxisSetup):
        self.plugin, self.setup = plugin, setup
        self.law = plugin.build(setup)
        self.signal_names = plugin.signal_names
        self.error: Exception | None = None
        """What the law raised (or returned instead of a force) in the last run, if it failed."""
        self._failed_at_s = 0.0
        self._nan_signals = (math.nan,) * len(self.signal_names)
        self._signals = self._nan_signals
        self._period = 0
        self._used = False

    def reset(self) -> None:
        if callable(getattr(self.law, "reset", None)):
            self.law.reset()
        elif self._used:            # no reset(): a fresh law has the initial state
            self.law = self.plugin.build(self.setup)
        self._used, self._period, self.error = False, 0, None

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        t_s = self._period * self.setup.period_s
        self._period += 1
        self._used = True
        if self.error is not None:
            return math.nan
        try:
            u = _force(self.law.update(t_s, x_r, v_r, a_r, x, v))
            self._signals = self._read_signals()
        except BaseException as exc:    # a user's law may raise anything, sys.exit() too: stop the run, name
            # it, keep the rows (the loop defers the signals while it runs: a KeyboardInterrupt here is the law's)
            self.error, self._failed_at_s = exc, t_s
            self._signals = self._nan_signals
            return math.nan
        return u

    @property
    def failure(self) -> str:
        """The law's failure in the last run, in one line naming the plug-in, or empty."""
        if self.error is None:
            return ""
        return (f"{self.plugin.spec} failed in update at t = {self._failed_at_s:.4f} s (axis {self.setup.axis}): "
                f"{_error(self.error)}")

    def _read_signals(self) -> tuple[float, ...]:
        if not self.signal_names:
            return ()
        values = tuple(float(s) for s in self.law.signals())
        if len(values) != len(self.signal_names):
            raise PluginError(f"signals() returned {len(values)} values for {len(self.signal_names)} signal_names")
        return values

    def signals(self) -> tuple[float, ...]:
        return self._signals


class PluginController(Controller):
    """A plug-in's law on every axis; :attr:`failure` is the first axis's failure in the last run, if any."""

    def __init__(self, plugin: Plugin, axes: Mapping[str, PluginAxis]):
        super().__init__(plugin.spec, axes)
        self.plugin = plugin

    @property
    def failure(self) -> str:
        return next((law.failure for law in self._laws if law.failure), "")

    def check(self, home_m: Sequence[float]) -> None:
        """Call every axis's law once, at rest at ``home_m`` [m], and raise PluginError if it returns
        something that is not a force or signals that do not match its ``signal_names``: a law that
        breaks the protocol is refused before anything runs. A law that raises here is left to the run,
        which stops there and names the error."""
        for law, x in zip(self._laws, home_m):
            law.update(x, 0.0, 0.0, x, 0.0)
            if isinstance(law.error, PluginError):
                raise PluginError(f"{self.plugin.spec}: axis {law.setup.axis}: {law.error}")
        self.reset()


def build(spec: str, nominal: Mapping[str, NominalAxis], period_s: float,
          force_limits_N: Mapping[str, float], parameters: Mapping[str, float] | None = None) -> PluginController:
    """The plug-in ``spec`` on the axes of ``nominal``, with ``parameters`` (a parameter file's ``[plugin]``)
    in place of its declared defaults (raises PluginError, also for a name it does not declare)."""
    plugin = load(spec)
    if parameters:
        unknown = sorted(set(parameters) - set(plugin.parameters))
        if unknown:
            declared = ", ".join(plugin.parameters) or "none"
            raise PluginError(f"{spec}: [plugin] {', '.join(unknown)} is not one of its parameters (it declares "
                              f"{declared})")
        plugin = dataclasses.replace(plugin, parameters={**plugin.parameters, **parameters})
    return PluginController(plugin, {axis: PluginAxis(plugin, AxisSetup(axis, nom, period_s, force_limits_N[axis]))
                                     for axis, nom in nominal.items()})
