"""The uncertainty-dynamics compensator, eqs. (14)-(22) of the paper.

The uncertainty states are the difference between the plant and the reference model (eq. 14),
assumed to obey ``z_dd = q(z) + v`` with an unknown, bounded q (eqs. 15-16). A linear sliding
mode on ``s = alpha*z~ + z~_dot`` (eqs. 17-18, desired z_r and its derivatives all zero) with an
adaptive switching gain mu (eq. 21) cancels q (eqs. 19-20). Near the surface the sign function
is replaced by ``s/(|s| + delta)`` (eq. 22).

Units: z [m], z_dot [m/s], s [m/s], mu and v [m/s^2] (eqs. 15-20 are accelerations); the force
added to the plant input is ``Je*v`` (the paper writes u = u_bar + v).
"""

from __future__ import annotations

from control.jit import jit, sign


@jit
def uncertainty_states(x, x_dot, xbar, xbar_dot):
    """Eq. (14): z = x - xbar, z_dot = x_dot - xbar_dot (plant minus reference model)."""
    return x - xbar, x_dot - xbar_dot


@jit
def uncertainty_surface(z, z_dot, alpha):
    """Eqs. (17)-(18) with z_r = 0: s = alpha*z~ + z~_dot [m/s], z~ = z - z_r."""
    return alpha * z + z_dot


@jit
def smoothed_sign(s, delta):
    """Eq. (22): sign(s), replaced by s/(|s| + delta) inside the boundary layer |s| <= delta.

    As printed it jumps from 1/2 to 1 at |s| = delta; implemented as printed.
    """
    return s / (abs(s) + delta) if abs(s) <= delta else sign(s)


@jit
def compensator_input(z_dot, s, mu, alpha, delta, switching_factor):
    """Eq. (20) with z_r_dd = 0: ``v = -alpha*z~_dot - mu*sign(s) - 2*mu*s/|s|`` [m/s^2].

    ``s/|s|`` is sign(s) again, so the printed law switches with ``3*mu``
    (``switching_factor=3``, the default reading); the Lyapunov proof (eq. 26) uses ``mu``
    alone (``switching_factor=1``). Both signs go through eq. (22).
    """
    return -alpha * z_dot - switching_factor * mu * smoothed_sign(s, delta)    # eqs. (20), (22)


@jit
def adaptive_mu_step(mu, s, rho, period_s):
    """Eq. (21), ``mu_dot = rho*|s|``, over one control period: mu never decreases."""
    return mu + period_s * rho * abs(s)
