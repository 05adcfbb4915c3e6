"""First-order activation dynamics, eqs. (9)-(10)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def activation_rate(u, a, tau_act, tau_deact, a_min):
    """da/dt = (u - a) / tau(a, u), eq. (9), with tau of eq. (10).

    tau = tau_act (0.5 + 1.5 a) when u > a, tau_deact / (0.5 + 1.5 a) otherwise. The excitation
    is taken as max(u, a_min) so activation never decays below a_min.
    """
    ue = u if u > a_min else a_min
    if ue > a:
        tau = tau_act * (0.5 + 1.5 * a)
    else:
        tau = tau_deact / (0.5 + 1.5 * a)
    return (ue - a) / tau
