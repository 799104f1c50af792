"""The servo amplifier: from the controller's force command to the motor's armature current."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from control.ops import SCALAR, ScalarOps
from twin.noise import GaussianStream
from twin.plant import FeedDrive
from twin.profiles import DriveProfile


class Drive:
    """Current amplifier with a current limit and, per its profile, delay, lag, noise and ripple.

    The controller commands a force u [N]; the drive knows the nominal force constant Kmu
    (Table 1, eq. 3: u = Kmu*i_a) and sets ``i_a = u/Kmu``, clipped to the current limit. If the
    motor's real torque constant (the MJCF gear) differs from the nominal one, the force differs
    too, as on a real machine. Per period, in order:

    1. computation delay: the command applied is the one computed ``delay_steps`` periods ago;
    2. current loop: ``i += (1 - exp(-2 pi f_c T))*(i_cmd - i)`` (or ``i = i_cmd``);
    3. torque ripple and noise: ``i*(1 + r*sin(6*P*theta)) + n``, ``n ~ N(0, sigma^2)``;
    4. saturation at the current limit.

    Args:
        force_constants_N_per_A: nominal Kmu of each axis [N/A].
        current_limits_A: largest |i_a| of each axis [A] (the model's ctrlrange).
        profile: delay, current loop, noise, ripple (default: ideal).
        period_s: control period T [s].
        rng: seeded generator of the current noise (needed if the profile has noise).
        ops: ``SCALAR`` for one simulation, ``ARRAY`` for a batch (control.ops); the noise is
            the same for every variant of a batch, as in a single run with the same seed.
    """

    def __init__(self, force_constants_N_per_A: Sequence[float], current_limits_A: Sequence[float],
                 profile: DriveProfile | None = None, period_s: float = 2e-4,
                 rng: np.random.Generator | None = None, ops: ScalarOps = SCALAR):
        self.force_constants_N_per_A = tuple(force_constants_N_per_A)
        self.current_limits_A = tuple(current_limits_A)
        profile = profile or DriveProfile()
        self.profile = profile
        self.period_s = period_s
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._lag = (1.0 - math.exp(-2.0 * math.pi * profile.current_loop_hz * period_s)
                     if profile.current_loop_hz > 0.0 else None)
        self._electrical = 6.0 * profile.pole_pairs
        self.ops = ops
        self.reset()

    def reset(self) -> None:
        n = len(self.force_constants_N_per_A)
        self._pending = deque([[0.0] * n] * self.profile.delay_steps)
        self._current = [0.0] * n
        self._noise = GaussianStream(self._rng, self.profile.current_noise_A, n)

    @property
    def force_limits_N(self) -> tuple[float, ...]:
        """Largest force the drive commands on each axis [N]."""
        return tuple(k * i for k, i in zip(self.force_constants_N_per_A, self.current_limits_A))

    def apply(self, force_N: Sequence[float], plant: FeedDrive) -> list[float]:
        """Set the plant's currents for this period from the force commands [N]; return them [A]."""
        if self._pending:
            self._pending.append(force_N)
            force_N = self._pending.popleft()
        limits, clip = self.current_limits_A, self.ops.clip
        command = [clip(u / k, -lim, lim) for u, k, lim in zip(force_N, self.force_constants_N_per_A, limits)]
        if self._lag is not None:
            command = [i + self._lag * (c - i) for i, c in zip(self._current, command)]
        self._current = command
        p = self.profile
        if p.torque_ripple or p.current_noise_A:
            noise = self._noise.row() if p.current_noise_A else (0.0,) * len(command)
            angles = plant.rotor_angles()
            sin = self.ops.sin
            applied = [clip(i * (1.0 + p.torque_ripple * sin(self._electrical * a)) + n, -lim, lim)
                       for i, a, n, lim in zip(command, angles, noise, limits)]
        else:
            applied = command
        plant.set_current(applied)
        return applied
