"""The controller interface every control law of the project implements.

A controller sees only references and measurements and returns force commands; it knows the
plant through the nominal Table 1 values (:class:`NominalAxis`), never through the simulator.
The paper's laws are decoupled per axis, so a two-axis :class:`Controller` is a set of
independent :class:`AxisController` objects, one per axis.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass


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
