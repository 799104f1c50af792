"""What the controller measures: the rotary encoder on the motor shaft.

The paper measures position with the rotary encoder, i.e. the rotor angle times p/(2*pi); the
true carriage position differs from it by the screw coupling (and, in a real machine, by the
screw's compliance). The measurement is a compiled function (:func:`measure`) that the control period calls;
the class holds its model and draws its noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from control.jit import jit
from twin.plant import period
from twin.plant.feed_drive import REST_VELOCITY_M_S, FeedDrive
from twin.plant.noise import SeededNoise
from twin.plant.profiles import SensingProfile


class Encoder:
    """The rotary encoder: exact (the ideal profile) or quantizing with jitter, velocity from the
    shaft or by backward difference, optionally low-pass filtered.

    Position: ``floor(x/q + n)*q`` with the table-side resolution ``q = p/counts`` and the
    jitter ``n ~ N(0, noise_counts^2)``. Velocity: the shaft's (read as exactly 0 below
    twin.plant.feed_drive.REST_VELOCITY_M_S), or ``(x_k - x_{k-1})/T`` (0 at the first sample); then
    optionally ``y += (1 - exp(-2 pi f T))*(v - y)``.

    Args:
        profile: the sensing profile (counts, jitter, velocity method, filter).
        leads_m: screw lead of each axis [m].
        period_s: control period T [s].
        rng: seeded generator of the jitter (every variant of a batch sees the same jitter, as a
            single run with the same seed does).
    """

    def __init__(self, profile: SensingProfile, leads_m: Sequence[float], period_s: float, rng: np.random.Generator):
        if profile.velocity not in ("shaft", "difference"):
            raise ValueError(f"velocity must be 'shaft' or 'difference', got {profile.velocity!r}")
        self.profile = profile
        self.leads_m = tuple(leads_m)
        self.resolution_m = [lead / profile.counts_per_rev for lead in leads_m] if profile.counts_per_rev else None
        self.period_s = period_s
        self._filter_gain = (1.0 - math.exp(-2.0 * math.pi * profile.velocity_filter_hz * period_s)
                             if profile.velocity_filter_hz > 0.0 else None)
        jittered = self.resolution_m is not None and profile.noise_counts > 0.0
        self.noise = SeededNoise(rng, profile.noise_counts if jittered else 0.0, len(self.leads_m))
        """The jitter [counts] of each period and axis."""
        self._probe = None

    def reset(self) -> None:
        """Start the jitter again from the seed (and forget the samples :meth:`measure` took)."""
        self.noise.reset()
        self._probe = None

    def measure(self, plant: FeedDrive) -> tuple[list[float], list[float]]:
        """Measured positions [m] and velocities [m/s] of ``plant``'s axes, as one period of the loop
        measures them. The loop runs the same compiled code (:func:`measure`); this is for trying
        the encoder by hand, with its own memory (previous sample, filter) from call to call."""
        if self._probe is None:
            self._probe = period.standalone(plant, self.period_s, self.configure, len(self.leads_m))
        cfg, variant = self._probe
        measure(cfg[0], plant.data.qpos, plant.data.qvel, variant[0], self.noise.rows(1)[0])
        return variant["previous_m"][0].tolist(), variant["velocity_m_s"][0].tolist()

    def configure(self, cfg: np.ndarray) -> None:
        """Write the encoder's constants into the period's configuration (twin.plant.period.config_dtype)."""
        cfg["meters_per_rad"] = [lead / (2.0 * math.pi) for lead in self.leads_m]
        cfg["quantize"] = self.resolution_m is not None
        cfg["resolution_m"] = self.resolution_m or 1.0
        cfg["jitter"] = self.noise.active
        cfg["shaft_velocity"] = self.profile.velocity == "shaft"
        cfg["filtered"] = self._filter_gain is not None
        cfg["filter_gain"] = self._filter_gain or 0.0


@jit
def measure(cfg, qpos, qvel, v, jitter):
    """The encoder (twin.plant.sensors.Encoder) reads the state: ``v.previous_m`` and ``v.velocity_m_s``
    become this period's measured positions [m] and velocities [m/s]; ``jitter`` [counts] per axis."""
    for k in range(cfg.rotor_qpos.shape[0]):
        x = qpos[cfg.rotor_qpos[k]] * cfg.meters_per_rad[k]
        if cfg.quantize:
            x = np.floor(x / cfg.resolution_m[k] + (jitter[k] if cfg.jitter else 0.0)) * cfg.resolution_m[k]
        if cfg.shaft_velocity:
            raw = qvel[cfg.rotor_dof[k]] * cfg.meters_per_rad[k]
            raw = raw if abs(raw) >= REST_VELOCITY_M_S else 0.0
        elif not v.sampled:
            raw = 0.0
        else:
            raw = (x - v.previous_m[k]) / cfg.period_s
        v.previous_m[k] = x
        if cfg.filtered:
            raw = v.velocity_m_s[k] + cfg.filter_gain * (raw - v.velocity_m_s[k])
        v.velocity_m_s[k] = raw
    v.sampled = 1
