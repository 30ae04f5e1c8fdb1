"""Friction laws for surface A (M1 on M2) and surface B (M2 on the ground).

Coulomb with stiction follows the decision tree of Fig. 3.8 and the state rules of Table 3.1;
Stribeck and LuGre are the optional laws the thesis names as future work (ch. 3). Friction
opposes the relative sliding velocity: F_f = -mu F_N sgn(v) (errata).
"""

import math

from numba import njit

COULOMB = 0
STRIBECK = 1
LUGRE = 2
NAIVE = 3  # eq. 1.3 alone, no stick test: the drifting model of Fig. 3.9
FRICTION_LAWS = {"coulomb": COULOMB, "stribeck": STRIBECK, "lugre": LUGRE, "naive": NAIVE}


@njit(cache=True)
def sgn(v):
    """Sign with sgn(0) = 0."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def coulomb_friction_force(mu, N, v):
    """Eq. 1.1/1.3: F_f = -mu N sgn(v) (N), opposing the sliding velocity v."""
    return -mu * N * sgn(v)


@njit(cache=True)
def stribeck_coefficient(v, mu_s, mu_k, v_stribeck, exponent, viscous):
    """Stribeck curve: mu(v) = mu_k + (mu_s - mu_k) exp(-(|v|/v_s)^d) + c_v |v| (c_v in s/m)."""
    av = abs(v)
    mu = mu_k
    if v_stribeck > 0.0:
        mu += (mu_s - mu_k) * math.exp(-((av / v_stribeck) ** exponent))
    return mu + viscous * av


@njit(cache=True)
def kinetic_coefficient(law, v, mu_s, mu_k, v_stribeck, exponent, viscous):
    """The sliding coefficient of the selected law at sliding speed v."""
    if law == STRIBECK:
        return stribeck_coefficient(v, mu_s, mu_k, v_stribeck, exponent, viscous)
    return mu_k


@njit(cache=True)
def friction_decision(v, f_applied, N, mu_s, mu_k, eps):
    """Fig. 3.8: the friction force and lock state of one surface.

    |v| > eps: kinetic friction -mu_k N sgn(v). Otherwise the applied tangential force (spring,
    damping, external) is compared with mu_s N: below it the surface locks and friction
    cancels it exactly; above it the surface unlocks and kinetic friction opposes the force.
    Returns (F_f, locked).
    """
    if abs(v) > eps:
        return -mu_k * N * sgn(v), False
    if abs(f_applied) <= mu_s * N:
        return -f_applied, True
    return -mu_k * N * sgn(f_applied), False


@njit(cache=True)
def lugre_bristle_rate(v, z, sigma0, mu_s, mu_k, v_stribeck):
    """LuGre: dz/dt = v - sigma0 |v| z / g(v), g(v) = mu_k + (mu_s - mu_k) exp(-(v/v_s)^2).

    The bristle deflection z is in metres and sigma0 in 1/m: forces scale with the normal force.
    """
    g = mu_k + (mu_s - mu_k) * math.exp(-((v / v_stribeck) ** 2))
    return v - sigma0 * abs(v) * z / g


@njit(cache=True)
def lugre_friction_force(N, v, z, zdot, sigma0, sigma1, sigma2):
    """LuGre: F_f = -(sigma0 z + sigma1 dz/dt) N - sigma2 v (sigma2 in N s/m)."""
    return -(sigma0 * z + sigma1 * zdot) * N - sigma2 * v


@njit(cache=True)
def impact_cof_rise(N, rise, n_ref, n_scale):
    """COF rise under impact (thesis Fig. 4.15-4.16): rise (1 - exp(-max(0, N - N_ref) / N_c)).

    The thesis' dry rig (Fig. 4.15-4.16) shows the COF changing during large impacts but
    prints no numbers, so no size is measured; this is the named model extension (added to
    both mu_s and mu_k), zero when ``rise`` is 0 (the default; docs/plant.md).
    """
    if rise <= 0.0 or N <= n_ref:
        return 0.0
    return rise * (1.0 - math.exp(-(N - n_ref) / n_scale))
