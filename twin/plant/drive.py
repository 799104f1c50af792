"""The servo amplifier: from the controller's force command to the motor's armature current."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from control.jit import clip, jit
from twin.plant import period
from twin.plant.feed_drive import CONTROL_PERIOD_S, FeedDrive
from twin.plant.noise import SeededNoise
from twin.plant.profiles import DriveProfile


class Drive:
    """Current amplifier with a current limit and, per its profile, delay, lag, noise and ripple.

    The controller commands a force u [N]; the drive knows the nominal force constant Kmu
    (Table 1, eq. 3: u = Kmu*i_a) and sets ``i_a = u/Kmu``, clipped to the current limit. If the
    motor's real torque constant (the MJCF gear) differs from the nominal one, the force differs
    too, as on a real machine. Per period, in order (the compiled :func:`drive_currents`, which the
    control period calls):

    1. computation delay: the command applied is the one computed ``delay_steps`` periods ago;
    2. current loop: ``i += (1 - exp(-2 pi f_c T))*(i_cmd - i)`` (or ``i = i_cmd``);
    3. torque ripple and noise: ``i*(1 + r*sin(6*P*theta)) + n``, ``n ~ N(0, sigma^2)``;
    4. saturation at the current limit.

    Args:
        force_constants_N_per_A: nominal Kmu of each axis [N/A].
        current_limits_A: largest |i_a| of each axis [A] (the model's ctrlrange).
        profile: delay, current loop, noise, ripple (default: ideal).
        period_s: control period T [s].
        rng: seeded generator of the current noise (every variant of a batch sees the same noise,
            as a single run with the same seed does).
    """

    def __init__(self, force_constants_N_per_A: Sequence[float], current_limits_A: Sequence[float],
                 profile: DriveProfile | None = None, period_s: float = CONTROL_PERIOD_S,
                 rng: np.random.Generator | None = None):
        self.force_constants_N_per_A = tuple(force_constants_N_per_A)
        self.current_limits_A = tuple(current_limits_A)
        self.profile = profile = profile or DriveProfile()
        self.period_s = period_s
        self._lag_gain = (1.0 - math.exp(-2.0 * math.pi * profile.current_loop_hz * period_s)
                          if profile.current_loop_hz > 0.0 else None)
        perturbed = bool(profile.torque_ripple or profile.current_noise_A)
        self.noise = SeededNoise(rng if rng is not None else np.random.default_rng(0),
                                 profile.current_noise_A if perturbed else 0.0, len(self.force_constants_N_per_A))
        """The current noise [A] of each period and axis."""
        self._probe = None

    def reset(self) -> None:
        """Start the noise again from the seed (and forget the commands :meth:`apply` was given)."""
        self.noise.reset()
        self._probe = None

    def apply(self, force_N: Sequence[float], plant: FeedDrive) -> list[float]:
        """Set ``plant``'s currents from the force commands [N], as one period of the loop does; return
        them [A]. The loop runs the same compiled code (:func:`drive_currents`); this is for trying the
        drive by hand, with its own memory (delay, current loop) from call to call."""
        if self._probe is None:
            self._probe = period.standalone(plant, self.period_s, self.configure, len(force_N),
                                            self.profile.delay_steps)
        cfg, variant = self._probe
        variant["force_N"] = force_N
        drive_currents(cfg[0], plant.data.qpos, plant.data.ctrl, variant[0], self.noise.rows(1)[0])
        return variant["applied_A"][0].tolist()

    @property
    def force_limits_N(self) -> tuple[float, ...]:
        """Largest force the drive commands on each axis [N]."""
        return tuple(k * i for k, i in zip(self.force_constants_N_per_A, self.current_limits_A))

    def configure(self, cfg: np.ndarray) -> None:
        """Write the drive's constants into the period's configuration (twin.plant.period.config_dtype)."""
        p = self.profile
        cfg["force_constant_N_per_A"] = self.force_constants_N_per_A
        cfg["current_limit_A"] = self.current_limits_A
        # a current at the limit to round-off counts as held there (twin.sim.loop.SATURATION_LIMIT_S)
        cfg["saturation_limit_A"] = [limit * (1.0 - 1e-9) for limit in self.current_limits_A]
        cfg["delay_steps"] = p.delay_steps
        cfg["lagged"] = self._lag_gain is not None
        cfg["lag_gain"] = self._lag_gain or 0.0
        cfg["perturbed"] = bool(p.torque_ripple or p.current_noise_A)
        cfg["noisy"] = self.noise.active
        cfg["torque_ripple"] = p.torque_ripple
        cfg["electrical_per_rad"] = 6.0 * p.pole_pairs


@jit
def drive_currents(cfg, qpos, ctrl, v, noise):
    """The drive (twin.plant.drive.Drive) turns the commands ``v.force_N`` [N] into the currents it sets in
    ``ctrl`` and leaves in ``v.applied_A`` [A]; ``noise`` [A] per axis."""
    for k in range(cfg.rotor_qpos.shape[0]):
        force = v.force_N[k]
        if cfg.delay_steps > 0:           # the command computed delay_steps periods ago
            force, v.pending_N[v.head, k] = v.pending_N[v.head, k], force
        limit = cfg.current_limit_A[k]
        current = clip(force / cfg.force_constant_N_per_A[k], -limit, limit)
        if cfg.lagged:
            current = v.current_A[k] + cfg.lag_gain * (current - v.current_A[k])
        v.current_A[k] = current
        if cfg.perturbed:
            angle = qpos[cfg.rotor_qpos[k]]
            current = clip(current * (1.0 + cfg.torque_ripple * math.sin(cfg.electrical_per_rad * angle))
                           + (noise[k] if cfg.noisy else 0.0), -limit, limit)
        ctrl[cfg.ctrl[k]] = current
        v.applied_A[k] = current
    if cfg.delay_steps > 0:
        v.head = (v.head + 1) % cfg.delay_steps
