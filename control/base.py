"""The controller interface every control law of the project implements.

A controller sees only references and measurements and returns force commands; it knows the
plant through the nominal Table 1 values (:class:`NominalAxis`), never through the simulator.
The paper's laws are decoupled per axis, so a two-axis :class:`Controller` is a set of
independent :class:`AxisController` objects, one per axis.

A law written in plain Python subclasses :class:`AxisController`; the loop calls it every period
(a few microseconds each). The built-in laws are compiled (:class:`CompiledLaw`, control.jit): the
whole control period then runs in machine code, and :class:`CompiledAxis` still offers them
through the same Python interface.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NominalAxis:
    """What a controller knows of its axis: the nominal plant of eq. (3), Table 1.

    Attributes:
        Je: equivalent inertia [N s^2/m].
        Be: equivalent viscous damping [N s/m].
        L: Coulomb friction force [N].
        Kmu: force constant [N/A] (the drive converts u to current with it).
    """

    Je: float
    Be: float
    L: float
    Kmu: float


class AxisController(ABC):
    """One axis of a controller, called once per control period.

    Subclasses set ``signal_names`` to the internal signals they expose to the recorder
    (e.g. the sliding variable), in the order :meth:`signals` returns them.
    """

    signal_names: tuple[str, ...] = ()

    @abstractmethod
    def reset(self) -> None:
        """Return every internal state to its initial value."""

    @abstractmethod
    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        """Compute the force command u [N] for one control period.

        Args:
            x_r, v_r, a_r: reference position [m], velocity [m/s], acceleration [m/s^2].
            x, v: measured position [m] and velocity [m/s].
        """

    def signals(self) -> tuple[float, ...]:
        """Internal signals of the last update, in the order of ``signal_names``."""
        return ()


class Controller:
    """A two-axis controller made of independent axis controllers.

    Args:
        name: the name users select it by (``--controller``).
        axes: axis name -> its controller, in axis order.
        tracks_reference: whether it closes a loop on the reference (the loop's following-error
            bound then stops a lost run).
    """

    def __init__(self, name: str, axes: Mapping[str, AxisController], tracks_reference: bool = True):
        self.name = name
        self.tracks_reference = tracks_reference
        """False for an open-loop controller: its "error" is a displacement, not a loop that is lost."""
        self.axes = dict(axes)
        self._laws = tuple(self.axes.values())
        self.signal_names = tuple(f"{axis}/{signal}" for axis, law in self.axes.items()
                                  for signal in law.signal_names)

    def reset(self) -> None:
        for law in self._laws:
            law.reset()

    def update(self, x_r: Sequence[float], v_r: Sequence[float], a_r: Sequence[float],
               x: Sequence[float], v: Sequence[float]) -> list[float]:
        """Force commands [N] of all axes; arguments are per-axis sequences (see AxisController)."""
        return [law.update(r, rv, ra, m, mv) for law, r, rv, ra, m, mv in zip(self._laws, x_r, v_r, a_r, x, v)]

    def signals(self) -> list[float]:
        """Internal signals of all axes, in the order of ``signal_names``."""
        return [s for law in self._laws for s in law.signals()]


@dataclass(frozen=True)
class CompiledLaw:
    """A control law compiled with :func:`control.jit.jit`: one scalar step per axis and period.

    ``step(g, st, data, x_r, v_r, a_r, x, v, out) -> u`` [N], with ``g`` the axis's gains record
    (dtype ``gains``, read only), ``st`` its state record (dtype ``state``, updated in place),
    ``data`` a 2-D float64 table shared by the axes (the open loop's profile; empty for the
    others), the reference and measurement as in :meth:`AxisController.update`, and ``out`` the
    slice of the period's row that receives the axis's signals, in ``signal_names`` order.

    Attributes:
        name: what the law is called in messages.
        step: the compiled step (a numba dispatcher).
        gains: numpy structured dtype of the per-axis constants.
        state: numpy structured dtype of the per-axis state.
    """

    name: str
    step: Callable
    gains: np.dtype
    state: np.dtype


def record(dtype: np.dtype, values: Mapping[str, float]) -> np.ndarray:
    """A one-element structured array of ``dtype`` holding ``values`` (every field named)."""
    missing = set(dtype.names) ^ set(values)
    if missing:
        raise ValueError(f"record fields {sorted(missing)} missing or unknown for {dtype.names}")
    out = np.zeros(1, dtype)
    for name, value in values.items():
        out[name] = value
    return out


class CompiledAxis(AxisController):
    """One axis of a compiled law, with its gains and state records.

    Args:
        law: the compiled law.
        gains: the gains record's values (every field of ``law.gains``).
        state: the initial state's values (every field of ``law.state``).
        signal_names: the signals ``law.step`` writes, in order.
        data: the table the law reads (shared by the axes of one controller), or None.
    """

    def __init__(self, law: CompiledLaw, gains: Mapping[str, float], state: Mapping[str, float],
                 signal_names: Sequence[str], data: np.ndarray | None = None):
        self.law = law
        self.gains = record(law.gains, gains)
        self.initial_state = record(law.state, state)
        self.state = self.initial_state.copy()
        self.data = np.zeros((0, 0)) if data is None else np.ascontiguousarray(data, dtype=float)
        self.signal_names = tuple(signal_names)
        self._out = np.zeros(len(self.signal_names))

    def reset(self) -> None:
        self.state[:] = self.initial_state

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        return self.law.step(self.gains[0], self.state[0], self.data, x_r, v_r, a_r, x, v, self._out)

    def signals(self) -> tuple[float, ...]:
        return tuple(self._out.tolist())


class CompiledController(Controller):
    """A controller whose axes are one compiled law: the loop runs its period in machine code.

    It is also a :class:`Controller` (its axes are :class:`CompiledAxis`), so it can be stepped
    from Python like any other.
    """

    def __init__(self, name: str, axes: Mapping[str, CompiledAxis], tracks_reference: bool = True):
        super().__init__(name, axes, tracks_reference)
        laws = {law.law for law in self._laws}
        widths = {len(law.signal_names) for law in self._laws}
        first = self._laws[0].data
        if len(laws) != 1 or len(widths) != 1 or not all(np.array_equal(law.data, first) for law in self._laws):
            raise ValueError("a compiled controller runs one law, with one signal count and one data table, "
                             "on every axis")
        self.law: CompiledLaw = laws.pop()
        self.data: np.ndarray = first

    def gains(self) -> np.ndarray:
        """The axes' gains records, shape (axes,)."""
        return np.concatenate([law.gains for law in self._laws])

    def initial_state(self) -> np.ndarray:
        """The axes' initial states, shape (axes,)."""
        return np.concatenate([law.initial_state for law in self._laws])
