"""What the controller measures: the rotary encoder on the motor shaft.

The paper measures position with the rotary encoder, i.e. the rotor angle times p/(2*pi); the
true carriage position differs from it by the screw coupling (and, in a real machine, by the
screw's compliance). A sensor returns per-axis positions [m] and velocities [m/s].
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from twin.plant import FeedDrive


class Sensor(ABC):
    """Turns the plant state into the measurement a controller sees."""

    def reset(self) -> None:  # noqa: B027 - a memoryless sensor has nothing to forget
        """Forget any history (filters, previous samples)."""

    @abstractmethod
    def measure(self, plant: FeedDrive) -> tuple[list[float], list[float]]:
        """Measured positions [m] and velocities [m/s] of every axis."""


class IdealEncoder(Sensor):
    """Exact encoder position and shaft velocity (the paper's simulation: ideal measurement)."""

    def measure(self, plant: FeedDrive) -> tuple[list[float], list[float]]:
        return plant.encoder_positions(), plant.encoder_velocities()
