"""The adaptive switching gain, eq. (13) of the paper (after Plestan et al., 2010).

``k_hat_dot = xi*|s_bar|*sign(|s_bar| - eps)`` while ``k_hat > varpi``, else ``zeta``: the gain
grows while the sliding variable is outside the accuracy band eps and shrinks inside it, so it
stays at the smallest value that holds the required accuracy.
"""

from __future__ import annotations

from control.jit import jit, sign


@jit
def adaptive_gain_rate(k_hat, s_bar, xi, eps, varpi, zeta):
    """Eq. (13): dk_hat/dt [1/s^2].

    Args:
        k_hat: current gain [1/s].
        s_bar: sliding variable [m/s].
        xi: adaptation rate [1/(m s)].
        eps: accuracy band of |s_bar| [m/s].
        varpi: lowest gain [1/s].
        zeta: rate at which a gain at or below varpi grows back [1/s^2].
    """
    return xi * abs(s_bar) * sign(abs(s_bar) - eps) if k_hat > varpi else zeta   # eq. (13)


@jit
def adaptive_gain_step(k_hat, s_bar, period_s, xi, eps, varpi, zeta):
    """Eq. (13) integrated over one control period (forward Euler).

    In continuous time k_hat cannot fall below varpi (at varpi its rate becomes zeta > 0); the
    discrete step keeps that invariant by not stepping below varpi.
    """
    stepped = k_hat + period_s * adaptive_gain_rate(k_hat, s_bar, xi, eps, varpi, zeta)
    return (stepped if stepped > varpi else varpi) if k_hat > varpi else stepped
