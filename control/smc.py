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

import numpy as np

from control.adaptive_gain import adaptive_gain_step
from control.base import CompiledAxis, CompiledLaw, NominalAxis
from control.compensator import adaptive_mu_step, compensator_input, uncertainty_states, uncertainty_surface
from control.jit import jit, sign
from control.reference_model import ReferenceModel, model_step, self_compensated_step
from control.sliding_surface import psi, sliding_surface

REFERENCE_INPUTS = ("nominal", "literal", "own-error")
"""Readings of the reference model's input (see :class:`Readings`); the compiled law reads their index."""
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


@jit
def control_law(Je, Be, L, a_r, e, e_dot, s_bar, slope, b_gain, k_hat, x_dot):
    """Eq. (12): the sliding-mode force u_bar [N] and its nominal acceleration part a_c [m/s^2].

    Args:
        Je, Be, L: Table 1's nominal inertia [N s^2/m], damping [N s/m] and Coulomb force [N].
        a_r: reference acceleration [m/s^2].
        e, e_dot: tracking error [m] and rate [m/s].
        s_bar, slope: eq. (7)'s sliding variable [m/s] and A [1/s].
        b_gain: B = psi*gamma [1/s].
        k_hat: switching gain [1/s].
        x_dot: measured velocity [m/s].

    Returns:
        (u_bar, a_c) with ``u_bar = Je*a_c + Be*x_dot + L*sign(x_dot)``.
    """
    a_c = a_r + slope * e_dot + k_hat * s_bar + b_gain * e             # eq. (12)
    return Je * a_c + Be * x_dot + L * sign(x_dot), a_c                # eq. (12)


SMC_GAINS = np.dtype([
    ("lam", "f8"), ("k", "f8"), ("alpha", "f8"), ("gamma", "f8"), ("rho", "f8"), ("beta", "f8"), ("delta", "f8"),
    ("kbar", "f8"), ("e_max", "f8"), ("xi", "f8"), ("eps", "f8"), ("varpi", "f8"), ("zeta", "f8"),
    ("Je", "f8"), ("Be", "f8"), ("L", "f8"), ("period_s", "f8"),
    ("adaptive", "i8"), ("compensated", "i8"), ("adapt_mu", "i8"), ("reading", "i8"), ("switching_factor", "f8"),
    ("pos_from_vel", "f8"), ("pos_from_acc", "f8"), ("decay", "f8"), ("vel_from_acc", "f8"),
])
"""One axis's constants: the gains (lam is lambda, or lambda_ig for ASMCIG), the open constants,
Table 1, T, the switches, the reading (index in REFERENCE_INPUTS) and eq. (6)'s step coefficients."""
SMC_STATE = np.dtype([("k_hat", "f8"), ("mu", "f8"), ("xbar", "f8"), ("xbar_dot", "f8"), ("started", "i8")])
"""One axis's state: eq. (13)'s k_hat, eq. (21)'s mu, eq. (6)'s model (started: it has met the plant)."""
NOMINAL, LITERAL, OWN_ERROR = range(3)


@jit
def _own_error_acceleration(g, k_hat, x_r, v_r, a_r, xbar, xbar_dot):
    """a_c of eq. (12) with the reference model's own error (the ``own-error`` reading)."""
    e, e_dot = x_r - xbar, v_r - xbar_dot                                # eq. (4) on the model
    psi_value = psi(e, g.beta, g.kbar, g.e_max)                          # eq. (8)
    s_bar, slope = sliding_surface(e, e_dot, g.lam, g.gamma, psi_value)  # eq. (7)
    return control_law(g.Je, g.Be, g.L, a_r, e, e_dot, s_bar, slope, psi_value * g.gamma, k_hat, xbar_dot)[1]


@jit
def sliding_mode_step(g, st, data, x_r, v_r, a_r, x, v, out):
    """One period of ASMC / ASMCIG / SMCU / ASMCU on one axis (the CompiledLaw step; see the module docstring)."""
    e, e_dot = x_r - x, v_r - v                                          # eq. (4)
    psi_value = psi(e, g.beta, g.kbar, g.e_max)                          # eq. (8)
    s_bar, slope = sliding_surface(e, e_dot, g.lam, g.gamma, psi_value)  # eq. (7)
    u_bar, a_c = control_law(g.Je, g.Be, g.L, a_r, e, e_dot, s_bar, slope, psi_value * g.gamma, st.k_hat, v)  # (12)
    k_hat = st.k_hat
    if g.adaptive:
        st.k_hat = adaptive_gain_step(k_hat, s_bar, g.period_s, g.xi, g.eps, g.varpi, g.zeta)  # eq. (13)
    out[0], out[1], out[2], out[3] = s_bar, psi_value, k_hat, u_bar
    if not g.compensated:
        return u_bar

    if not st.started:                   # the reference model starts where the plant is
        st.xbar, st.xbar_dot, st.started = x, v, 1
    xbar, xbar_dot, mu = st.xbar, st.xbar_dot, st.mu
    z, z_dot = uncertainty_states(x, v, xbar, xbar_dot)                  # eq. (14)
    s = uncertainty_surface(z, z_dot, g.alpha)                           # eqs. (17)-(18)
    v_comp = compensator_input(z_dot, s, mu, g.alpha, g.delta, g.switching_factor)  # eqs. (20), (22)
    if g.adapt_mu:
        st.mu = adaptive_mu_step(mu, s, g.rho, g.period_s)               # eq. (21)
    if g.reading == LITERAL:
        st.xbar, st.xbar_dot = model_step(xbar, xbar_dot, u_bar, g.Je, g.pos_from_vel, g.pos_from_acc,
                                          g.decay, g.vel_from_acc)       # eq. (6)
    elif g.reading == NOMINAL:
        st.xbar, st.xbar_dot = self_compensated_step(xbar, xbar_dot, a_c, g.period_s)  # eq. (6)
    else:
        a_own = _own_error_acceleration(g, st.k_hat, x_r, v_r, a_r, xbar, xbar_dot)
        st.xbar, st.xbar_dot = self_compensated_step(xbar, xbar_dot, a_own, g.period_s)  # eq. (6)
    out[4], out[5], out[6], out[7], out[8], out[9], out[10] = xbar, xbar_dot, z, z_dot, s, mu, v_comp
    return u_bar + g.Je * v_comp                                         # u = u_bar + Je*v


SLIDING_MODE = CompiledLaw("sliding mode", sliding_mode_step, SMC_GAINS, SMC_STATE)


class SlidingModeAxis(CompiledAxis):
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
    """

    def __init__(self, nominal: NominalAxis, gains: SMCGains, constants: SMCConstants, period_s: float,
                 adaptive: bool, compensated: bool, raised_lambda: bool = False, readings: Readings = Readings(),
                 adapt_mu: bool = True):
        if readings.reference_input not in REFERENCE_INPUTS:
            raise ValueError(f"reference_input must be one of {REFERENCE_INPUTS}, got {readings.reference_input!r}")
        if readings.switching_factor not in SWITCHING_FACTORS:
            raise ValueError(f"switching_factor must be one of {SWITCHING_FACTORS}, got {readings.switching_factor!r}")
        model = ReferenceModel(nominal.Je, nominal.Be, period_s)
        pos_from_vel, pos_from_acc, decay, vel_from_acc = model.coefficients
        values = dict(
            lam=gains.lam_ig if raised_lambda else gains.lam, k=gains.k, alpha=gains.alpha, gamma=gains.gamma,
            rho=gains.rho, beta=gains.beta, delta=gains.delta, kbar=constants.kbar, e_max=constants.e_max,
            xi=constants.xi, eps=constants.eps, varpi=constants.varpi, zeta=constants.zeta,
            Je=nominal.Je, Be=nominal.Be, L=nominal.L, period_s=period_s, adaptive=adaptive, compensated=compensated,
            adapt_mu=adapt_mu, reading=REFERENCE_INPUTS.index(readings.reference_input),
            switching_factor=readings.switching_factor, pos_from_vel=pos_from_vel, pos_from_acc=pos_from_acc,
            decay=decay, vel_from_acc=vel_from_acc)
        names = ["s_bar_m_s", "psi", "k_hat_1_s", "u_bar_N"]
        if compensated:
            names += ["xbar_m", "xbar_dot_m_s", "z_m", "z_dot_m_s", "s_m_s", "mu_m_s2", "v_m_s2"]
        # mu(0) = 0 (Fig. 12); k_hat starts at Table 2/3's k
        super().__init__(SLIDING_MODE, values, dict(k_hat=gains.k, mu=0.0, xbar=0.0, xbar_dot=0.0, started=0), names)
        self.nominal, self.constants, self.readings = nominal, constants, readings

    # The state, by name (for tests and for users stepping the law by hand).
    k_hat = property(lambda self: float(self.state["k_hat"][0]),
                     lambda self, value: self.state.__setitem__("k_hat", value))
    mu = property(lambda self: float(self.state["mu"][0]))
    xbar = property(lambda self: float(self.state["xbar"][0]) if self.state["started"][0] else None)
    xbar_dot = property(lambda self: float(self.state["xbar_dot"][0]) if self.state["started"][0] else None)
