"""Measurement and drive profiles: what separates the paper's simulation from its experiment.

``ideal`` is the paper's simulation (exact encoder angle and shaft speed, the command applied
at once, the exact current). ``realistic`` is its experiment as the twin models it: the
17-bit rotary encoder (76.29 nm at the table with the 10 mm lead), velocity by backward
difference of the quantized position at the control period (the paper: "calculated by means of
numerical differentiation of the measured position"), and a servo amplifier whose current
follows the command through a current loop, with sensor noise and torque ripple; a computation
delay of one period is available (``--delay-steps 1``) but not the default. Every random source
is drawn from the run's seed.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SensingProfile:
    """How the controller's measurement is made.

    Attributes:
        counts_per_rev: encoder counts per motor revolution, or 0 for an exact (unquantized) angle.
        noise_counts: standard deviation of the encoder's position jitter before quantization
            [counts] (interpolation error of an optical encoder; seeded).
        velocity: ``"shaft"`` (the exact shaft speed) or ``"difference"`` (backward difference of
            the measured position at the control period).
        velocity_filter_hz: corner of a first-order low-pass on the differentiated velocity that
            the controller sees, or 0 for none.
    """

    counts_per_rev: int = 0
    noise_counts: float = 0.0
    velocity: str = "shaft"
    velocity_filter_hz: float = 0.0


@dataclass(frozen=True)
class DriveProfile:
    """How the force command becomes the motor current.

    Attributes:
        delay_steps: control periods between the sample a command is computed from and the
            period it is applied in (1: computed from sample k, applied at k+1).
        current_loop_hz: bandwidth of the drive's current loop (first-order lag), or 0 for an
            instantaneous current.
        current_noise_A: standard deviation of the current error (current-sensor noise, PWM
            ripple), white at the control period [A] (seeded).
        torque_ripple: relative amplitude of the motor's 6th-harmonic torque ripple (per electrical
            revolution), applied as a current error proportional to the current [-].
        pole_pairs: motor pole pairs (electrical angle = pole_pairs * rotor angle).
    """

    delay_steps: int = 0
    current_loop_hz: float = 0.0
    current_noise_A: float = 0.0
    torque_ripple: float = 0.0
    pole_pairs: int = 4


@dataclass(frozen=True)
class Profile:
    """A named pair of sensing and drive profiles."""

    name: str
    sensing: SensingProfile
    drive: DriveProfile


PROFILES: dict[str, Profile] = {p.name: p for p in (
    Profile("ideal", SensingProfile(), DriveProfile()),
    Profile("realistic",
            SensingProfile(counts_per_rev=2**17,          # the paper's 76.29 nm = 10 mm / 2^17
                           noise_counts=0.3,              # a third of a count of interpolation jitter
                           velocity="difference",         # numerical differentiation, as in the paper
                           velocity_filter_hz=0.0),       # the paper mentions no filter
            # The paper's controller runs on a PC that writes u_k as soon as it is computed from
            # sample k, a few microseconds after the sample: no whole period of delay (the
            # zero-order hold already costs half a period). --delay-steps 1 gives the
            # "computed from sample k, applied at k+1" drive (docs/realism.md: it takes phase
            # margin that lambda = 2000 does not have).
            DriveProfile(delay_steps=0,
                         current_loop_hz=2000.0,          # a typical servo amplifier's current loop
                         current_noise_A=0.02,            # ~0.2 % of the 10 A range
                         torque_ripple=0.01,              # 1 % 6th-harmonic ripple: a good PMSM
                         pole_pairs=4)),
)}
"""Profile name -> profile."""
