"""A PD controller with model feedforward, as a plug-in of the feed-drive twin.

Run it with ``python -m twin.run --controller examples/pd_feedforward.py:PDFeedforward``; the protocol it
implements is in docs/controllers.md ("Your own controller"). It imports nothing of the twin: the
loop gives it what it needs.

Per axis, with e = x_r - x and the nominal plant of Table 1 (Je, Be, L):

    u = Je*a_r + Be*v_r + L*sign(v_r)  +  kp*e + kd*(v_r - v)

the feedforward supplies the force the reference motion needs, the PD corrects what is left; kp and kd
place the error dynamics Je*e'' + (Be + kd)*e' + kp*e = 0 at ``bandwidth_hz`` with ``damping_ratio``.
"""

from __future__ import annotations

import math
from typing import ClassVar


class PDFeedforward:
    """One axis's PD with feedforward (built once per axis and run)."""

    parameters: ClassVar[dict[str, float]] = {"bandwidth_hz": 30.0, "damping_ratio": 1.0}
    """Declared parameters: name -> default value (SI units, or the unit in the name)."""
    signal_names: ClassVar[tuple[str, ...]] = ("feedforward_N", "feedback_N")
    """The internal signals the recordings show, per axis (``x1/feedforward_N``, ...)."""

    def __init__(self, axis, bandwidth_hz: float, damping_ratio: float):
        # axis: control.AxisSetup (axis name, nominal Table 1 values, control period, force limit)
        self.nominal = axis.nominal
        self.force_limit_N = axis.force_limit_N
        w = 2.0 * math.pi * bandwidth_hz
        self.kp = self.nominal.Je * w * w
        self.kd = max(0.0, 2.0 * damping_ratio * w * self.nominal.Je - self.nominal.Be)
        self._signals = (0.0, 0.0)

    def update(self, t_s: float, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        n = self.nominal
        feedforward = n.Je * a_r + n.Be * v_r + n.L * math.copysign(1.0, v_r) * (v_r != 0.0)
        feedback = self.kp * (x_r - x) + self.kd * (v_r - v)
        self._signals = (feedforward, feedback)
        # the drive saturates anyway; clipping here keeps the recorded command what the drive can give
        return min(max(feedforward + feedback, -self.force_limit_N), self.force_limit_N)

    def signals(self) -> tuple[float, float]:
        return self._signals
