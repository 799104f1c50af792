"""What the controller measures: the rotary encoder on the motor shaft.

The paper measures position with the rotary encoder, i.e. the rotor angle times p/(2*pi); the
true carriage position differs from it by the screw coupling (and, in a real machine, by the
screw's compliance). A sensor returns per-axis positions [m] and velocities [m/s].
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from control.ops import SCALAR, ScalarOps
from twin.noise import GaussianStream
from twin.plant import FeedDrive
from twin.profiles import SensingProfile


class Sensor(ABC):
    """Turns the plant state into the measurement a controller sees."""

    def reset(self) -> None:  # noqa: B027 - a memoryless sensor has nothing to forget
        """Forget any history (filters, previous samples)."""

    @abstractmethod
    def measure(self, plant: FeedDrive) -> tuple[list[float], list[float]]:
        """Measured positions [m] and velocities [m/s] of every axis."""


class Encoder(Sensor):
    """The rotary encoder: exact (the ideal profile) or quantizing with jitter, velocity from the
    shaft or by backward difference, optionally low-pass filtered.

    Position: ``floor(x/q + n)*q`` with the table-side resolution ``q = p/counts`` and the
    jitter ``n ~ N(0, noise_counts^2)``. Velocity: ``(x_k - x_{k-1})/T`` (0 at the first
    sample), then optionally ``y += (1 - exp(-2 pi f T))*(v - y)``.

    Args:
        profile: the sensing profile (counts, jitter, velocity method, filter).
        leads_m: screw lead of each axis [m].
        period_s: control period T [s].
        rng: seeded generator of the jitter.
        ops: ``SCALAR`` for one simulation, ``ARRAY`` for a batch (control.ops); the jitter is
            the same for every variant of a batch, as in a single run with the same seed.
    """

    def __init__(self, profile: SensingProfile, leads_m: Sequence[float], period_s: float, rng: np.random.Generator,
                 ops: ScalarOps = SCALAR):
        if profile.velocity not in ("shaft", "difference"):
            raise ValueError(f"velocity must be 'shaft' or 'difference', got {profile.velocity!r}")
        self.profile = profile
        self.resolution_m = [lead / profile.counts_per_rev for lead in leads_m] if profile.counts_per_rev else None
        self.period_s = period_s
        self._rng = rng
        self._alpha = (1.0 - math.exp(-2.0 * math.pi * profile.velocity_filter_hz * period_s)
                       if profile.velocity_filter_hz > 0.0 else None)
        self._axes = len(leads_m)
        self.ops = ops
        self.reset()

    def reset(self) -> None:
        self._jitter = GaussianStream(self._rng, self.profile.noise_counts, self._axes)
        self._previous: list[float] | None = None
        self._velocity = [0.0] * self._axes

    def measure(self, plant: FeedDrive) -> tuple[list[float], list[float]]:
        pos = plant.encoder_positions()
        if self.resolution_m is not None:
            jitter = self._jitter.row() if self.profile.noise_counts > 0.0 else (0.0,) * self._axes
            floor = self.ops.floor
            pos = [floor(x / q + n) * q for x, q, n in zip(pos, self.resolution_m, jitter)]
        if self.profile.velocity == "shaft":
            raw = plant.encoder_velocities()
        elif self._previous is None:
            raw = [0.0] * self._axes
        else:
            raw = [(x - x0) / self.period_s for x, x0 in zip(pos, self._previous)]
        self._previous = pos
        a = self._alpha
        self._velocity = raw if a is None else [y + a * (v - y) for y, v in zip(self._velocity, raw)]
        return pos, self._velocity
