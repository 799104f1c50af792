"""The paper's sliding-mode controllers: ASMC, ASMCIG, SMCU and ASMCU (sections III and V).

All four are one law with two switches (:class:`SlidingModeAxis`):

==========  ==================  ============  =====================================
controller  k_hat               compensator   lambda
==========  ==================  ============  =====================================
``asmc``    adaptive, eq. (13)  no            Table 2/3
``asmcig``  adaptive, eq. (13)  no            raised (``lambda_ig``)
``smcu``    fixed k             eqs. (14-22)  Table 2/3
``asmcu``   adaptive, eq. (13)  eqs. (14-22)  Table 2/3
==========  ==================  ============  =====================================

Control law, eq. (12)::

    u_bar = Je*(x_r_dd + A*e_dot + k_hat*s_bar + B*e) + Be*x_dot + L*sign(x_dot),   B = psi*gamma

and with the compensator ``u = u_bar + Je*v`` (v is an acceleration, eq. 20).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from control.adaptive_gain import adaptive_gain_step
from control.base import AxisController, NominalAxis
from control.compensator import adaptive_mu_step, compensator_input, uncertainty_states, uncertainty_surface
from control.ops import SCALAR, ScalarOps
from control.reference_model import ReferenceModel
from control.sliding_surface import psi, sliding_surface

REFERENCE_INPUTS = ("nominal", "literal", "own-error")
"""Readings of the reference model's input (see :class:`Readings`)."""
SWITCHING_FACTORS = (3.0, 1.0)
"""Readings of eq. (20)'s switching gain (see :func:`control.compensator.compensator_input`)."""


@dataclass(frozen=True)
class SMCGains:
    """One axis's row of Table 2 (simulation) or Table 3 (experiment).

    Attributes:
        lam: lambda, linear term of the sliding surface [1/s].
        k: fixed gain of SMCU and initial k_hat of ASMC, ASMCIG, ASMCU [1/s].
        alpha: slope of the uncertainty surface, eq. (18) [1/s].
        gamma: gain on psi in the surface, eq. (7) [1/s].
        rho: adaptation rate of mu, eq. (21) [1/s].
        beta: psi at zero error, eq. (8) [-].
        delta: boundary layer of eq. (22) [m/s].
        lam_ig: the raised lambda of ASMCIG [1/s].
    """

    lam: float = field(metadata={"key": "lambda"})
    k: float
    alpha: float
    gamma: float
    rho: float
    beta: float
    delta: float
    lam_ig: float = field(metadata={"key": "lambda_ig"})


@dataclass(frozen=True)
class SMCConstants:
    """The constants the paper leaves open; the same for all four controllers (params.toml says why).

    Attributes:
        kbar: variation rate of psi, eq. (8) [1/m].
        e_max: error beyond which psi saturates, eq. (8) [m].
        xi: adaptation rate of k_hat, eq. (13) [1/(m s)].
        eps: accuracy band of |s_bar|, eq. (13) [m/s].
        varpi: lowest k_hat, eq. (13) [1/s].
        zeta: growth rate of k_hat at varpi, eq. (13) [1/s^2].
    """

    kbar: float
    e_max: float
    xi: float
    eps: float
    varpi: float
    zeta: float


@dataclass(frozen=True)
class Readings:
    """The selectable readings of ambiguous places in the paper (see the reading notes).

    Attributes:
        reference_input: what drives the reference model of eq. (6).
            ``"nominal"`` (default): eq. (12) evaluated on the model itself,
            ``Je*a_c + Be*xbar_dot`` with ``a_c = x_r_dd + A*e_dot + k_hat*s_bar + B*e``, so
            ``xbar_dd = a_c`` and z measures only what the nominal model does not explain.
            ``"literal"``: the same u_bar as the plant, whose ``Be*x_dot + L*sign(x_dot)`` come
            from the measured plant (friction then ends up compensated twice).
            ``"own-error"``: eq. (12) evaluated entirely on the model, with its own error
            ``x_r - xbar`` (the model tracks the reference by itself, so z stays small, but
            z_dd then carries the plant's whole tracking dynamics; an ablation, not a default).
        switching_factor: eq. (20)'s switching gain in units of mu: 3 as printed, 1 as in the proof.
    """

    reference_input: str = field(default="nominal", metadata={"choices": REFERENCE_INPUTS})
    switching_factor: float = field(default=3.0, metadata={"choices": SWITCHING_FACTORS})


def gains_used(compensated: bool, raised_lambda: bool) -> frozenset[str]:
    """The Table 2/3 gains (params.toml keys) a variant of the law reads: k (fixed, or k_hat's start),
    gamma, beta, lambda or lambda_ig, and the compensator's alpha, rho, delta."""
    used = {"k", "gamma", "beta", "lambda_ig" if raised_lambda else "lambda"}
    return frozenset(used | ({"alpha", "rho", "delta"} if compensated else set()))


def control_law(nominal: NominalAxis, a_r, e, e_dot, s_bar, slope, b_gain, k_hat, x_dot, ops=SCALAR):
    """Eq. (12): the sliding-mode force u_bar [N] and its nominal acceleration part a_c [m/s^2].

    Args:
        nominal: Table 1 values (Je, Be, L).
        a_r: reference acceleration [m/s^2].
        e, e_dot: tracking error [m] and rate [m/s].
        s_bar, slope: eq. (7)'s sliding variable [m/s] and A [1/s].
        b_gain: B = psi*gamma [1/s].
        k_hat: switching gain [1/s].
        x_dot: measured velocity [m/s].

    Returns:
        (u_bar, a_c) with ``u_bar = Je*a_c + Be*x_dot + L*sign(x_dot)``.
    """
    a_c = a_r + slope * e_dot + k_hat * s_bar + b_gain * e                            # eq. (12)
    return nominal.Je * a_c + nominal.Be * x_dot + nominal.L * ops.sign(x_dot), a_c    # eq. (12)


class SlidingModeAxis(AxisController):
    """One axis of ASMC / ASMCIG / SMCU / ASMCU.

    Args:
        nominal: Table 1 values of the axis.
        gains: the axis's row of Table 2 or 3.
        constants: the open constants.
        period_s: control period T [s].
        adaptive: k_hat follows eq. (13) (else it stays at gains.k).
        compensated: add the uncertainty compensator, eqs. (6), (14)-(22).
        raised_lambda: use gains.lam_ig instead of gains.lam (ASMCIG).
        readings: the selectable readings.
        adapt_mu: integrate eq. (21) (False freezes mu at 0: an ablation of the switching term).
        ops: the maths of the signals: ``SCALAR`` for one simulation (floats), ``ARRAY`` for a
            batch (each signal, and any gain, an array with one element per variant).
    """

    def __init__(self, nominal: NominalAxis, gains: SMCGains, constants: SMCConstants, period_s: float,
                 adaptive: bool, compensated: bool, raised_lambda: bool = False, readings: Readings = Readings(),
                 adapt_mu: bool = True, ops: ScalarOps = SCALAR):
        if readings.reference_input not in REFERENCE_INPUTS:
            raise ValueError(f"reference_input must be one of {REFERENCE_INPUTS}, got {readings.reference_input!r}")
        if readings.switching_factor not in SWITCHING_FACTORS:
            raise ValueError(f"switching_factor must be one of {SWITCHING_FACTORS}, got {readings.switching_factor!r}")
        self.nominal, self.gains, self.constants = nominal, gains, constants
        self.period_s = period_s
        self.adaptive, self.compensated = adaptive, compensated
        self.lam = gains.lam_ig if raised_lambda else gains.lam
        self.readings = readings
        self._reading = readings.reference_input
        self.adapt_mu = adapt_mu
        self.ops = ops
        self.model = ReferenceModel(nominal.Je, nominal.Be, period_s)
        names = ["s_bar_m_s", "psi", "k_hat_1_s", "u_bar_N"]
        if compensated:
            names += ["xbar_m", "xbar_dot_m_s", "z_m", "z_dot_m_s", "s_m_s", "mu_m_s2", "v_m_s2"]
        self.signal_names = tuple(names)
        self.reset()

    def reset(self) -> None:
        self.k_hat = self.gains.k
        self.mu = 0.0                    # mu(0) = 0 (Fig. 12)
        self.xbar = self.xbar_dot = None  # the reference model starts where the plant is
        self._signals: tuple[float, ...] = (0.0,) * len(self.signal_names)

    def update(self, x_r: float, v_r: float, a_r: float, x: float, v: float) -> float:
        g, c, n, T, ops = self.gains, self.constants, self.nominal, self.period_s, self.ops
        e, e_dot = x_r - x, v_r - v                                            # eq. (4)
        psi_value = psi(e, g.beta, c.kbar, c.e_max, ops)                       # eq. (8)
        s_bar, slope = sliding_surface(e, e_dot, self.lam, g.gamma, psi_value)  # eq. (7)
        u_bar, a_c = control_law(n, a_r, e, e_dot, s_bar, slope, psi_value * g.gamma, self.k_hat, v, ops)  # eq. (12)
        k_hat = self.k_hat
        if self.adaptive:
            self.k_hat = adaptive_gain_step(k_hat, s_bar, T, c.xi, c.eps, c.varpi, c.zeta, ops)  # eq. (13)
        if not self.compensated:
            self._signals = (s_bar, psi_value, k_hat, u_bar)
            return u_bar

        if self.xbar is None:
            self.xbar, self.xbar_dot = x, v
        xbar, xbar_dot, mu = self.xbar, self.xbar_dot, self.mu
        z, z_dot = uncertainty_states(x, v, xbar, xbar_dot)                    # eq. (14)
        s = uncertainty_surface(z, z_dot, g.alpha)                             # eqs. (17)-(18)
        v_comp = compensator_input(z_dot, s, mu, g.alpha, g.delta, self.readings.switching_factor, ops)  # (20), (22)
        if self.adapt_mu:
            self.mu = adaptive_mu_step(mu, s, g.rho, T, ops)                   # eq. (21)
        if self._reading == "literal":
            self.xbar, self.xbar_dot = self.model.step(xbar, xbar_dot, u_bar)                   # eq. (6)
        elif self._reading == "nominal":
            self.xbar, self.xbar_dot = self.model.step_self_compensated(xbar, xbar_dot, a_c)    # eq. (6)
        else:
            self.xbar, self.xbar_dot = self.model.step_self_compensated(
                xbar, xbar_dot, self._own_error_acceleration(x_r, v_r, a_r, xbar, xbar_dot))     # eq. (6)
        self._signals = (s_bar, psi_value, k_hat, u_bar, xbar, xbar_dot, z, z_dot, s, mu, v_comp)
        return u_bar + n.Je * v_comp                                           # u = u_bar + Je*v

    def _own_error_acceleration(self, x_r, v_r, a_r, xbar, xbar_dot):
        """a_c of eq. (12) with the reference model's own error (the ``own-error`` reading)."""
        g, c, ops = self.gains, self.constants, self.ops
        e, e_dot = x_r - xbar, v_r - xbar_dot                                  # eq. (4) on the model
        psi_value = psi(e, g.beta, c.kbar, c.e_max, ops)                       # eq. (8)
        s_bar, slope = sliding_surface(e, e_dot, self.lam, g.gamma, psi_value)  # eq. (7)
        return control_law(self.nominal, a_r, e, e_dot, s_bar, slope, psi_value * g.gamma, self.k_hat, xbar_dot,
                           ops)[1]

    def signals(self) -> tuple[float, ...]:
        return self._signals
