"""The compiled stepping kernel of the sole plant (numba, fixed-step RK4 with stick events).

Why numba: the plant node runs this core inside a 1 kHz closed loop and sweeps run thousands
of steps per case; a per-step Python call costs ~10-50 us, the compiled step ~1 us. The kernel
only composes the named physics functions of ``physics/`` (each is cited to its equation);
no physics lives here except the bookkeeping of the two-surface friction constraints
(Fig. 3.8 decision tree applied to surfaces A and B together, Table 3.1 state rules).

Integration: classical RK4 with step ``dt``. Friction modes (stuck / sliding and the sliding
direction) are decided at the start of each step and held for the step; a sliding surface
whose relative velocity falls below epsilon *or changes sign within the step* gets the stick
test at the next step start, so the test is never skipped when one step's velocity change
exceeds epsilon.
"""

import math

import numpy as np
from numba import njit

from .physics.air import (
    GAS_CONSTANT,
    LOHM_SONIC_RATIO,
    haaland_friction_factor,
    ideal_gas_pressure,
    iso6358_mass_flow,
    lohm_valve_flow,
    reynolds_number,
    tube_coefficient,
    valve_tube_flow_quartic,
)
from .physics.contact import CONTACT_MODELS, contact_force
from .physics.effects import (
    air_film_rate,
    initial_buckling_force,
    outer_wall_force,
    rig_damping,
    rig_stiffness,
    rig_support_acceleration,
    rubber_shear_coefficient,
    rubber_shear_rate,
)
from .physics.film import (
    F_CHAN,
    F_HSUP,
    F_SIGMA,
    FILM_PARAM_NAMES,
    N_FILM_PARAMS,
    asperity_load,
    film_drag_coefficient,
    film_implicit_step,
    film_load_share,
    film_separation_rate,
    film_thickness,
    sliding_friction_from_film,
    static_capacity_from_film,
    supply_separation,
)
from .physics.friction import (
    COULOMB,
    FRICTION_LAWS,
    LUGRE,
    NAIVE,
    STRIBECK,
    impact_cof_rise,
    kinetic_coefficient,
    lugre_bristle_rate,
    lugre_friction_force,
    sgn,
)
from .physics.walls import (
    contact_onset_damping_force,
    post_buckled_axial_stiffness,
    post_buckled_wall_force,
    second_moment_of_area,
    solid_spring_stiffness,
    transverse_beam_stiffness,
    wall_damping_coefficient,
)

# ------------------------------------------------------------------ layouts
PARAM_NAMES = [
    "m1",
    "m2",
    "single",
    "gx",
    "gy",
    "H",
    "n_bl",
    "A_bl",
    "min_gap",
    "wall_model",
    "n_walls",
    "k_pb",
    "k_tr",
    "k_solid",
    "k_tension",
    "u_collapse",
    "w_fillet",
    "b_ax",
    "b_tr",
    "walls_attached",
    "k_lin",
    "b_lin",
    "air_on",
    "T",
    "p_atm",
    "nu",
    "rho",
    "molar_mass",
    "valve_law",
    "R_valve",
    "n_valves",
    "flow_mult",
    "v_delay",
    "v_open_time",
    "tube_L",
    "tube_D",
    "tube_eps",
    "minor_K",
    "haaland_it",
    "iso_C",
    "iso_b",
    "refill_model",
    "refill_C",
    "refill_b",
    "refill_crack",
    "pump_p",
    "gc_model",
    "gc_K",
    "gc_n",
    "gc_cr",
    "gc_D",
    "ic_model",
    "ic_K",
    "ic_n",
    "ic_cr",
    "ic_D",
    "ic_gap",
    "gf_law",
    "gf_mus",
    "gf_muk",
    "gf_eps",
    "gf_vs",
    "gf_sexp",
    "gf_visc",
    "gf_s0",
    "gf_s1",
    "gf_s2",
    "if_law",
    "if_mus",
    "if_muk",
    "if_eps",
    "if_vs",
    "if_sexp",
    "if_visc",
    "if_s0",
    "if_s1",
    "if_s2",
    "dt",
    "drive_x",
    "drive_y",
    "trig_on",
    "trig_v",
    "trig_after",
    "trig_mask",
    "base_y",
    "gc_vmin",
    "ic_vmin",
    "gf_rise",
    "gf_rise_ref",
    "gf_rise_scale",
    "if_rise",
    "if_rise_ref",
    "if_rise_scale",
    # named model extensions (physics/effects.py), all off by default
    "ow_on",
    "ow_k",
    "ib_on",
    "ib_f",
    "ib_u",
    "rs_on",
    "rs_mu",
    "rs_tau",
    "af_on",
    "af_k",
    "af_tau",
    "rc_on",
    "rc_m",
    "rc_k",
    "rc_c",
    "w_donset",
    # the contaminant film under the sole (physics/film.py, docs/friction.md): off on a dry floor
    "fm_on",
    *["fm_" + n for n in FILM_PARAM_NAMES],
]
# Indices of the parameter vector, one constant per entry (numba freezes module-level ints
# into the compiled code); PARAM_NAMES lists the same names in the same order.
(
    P_M1,
    P_M2,
    P_SINGLE,
    P_GX,
    P_GY,
    P_H,
    P_N_BL,
    P_A_BL,
    P_MIN_GAP,
    P_WALL_MODEL,
    P_N_WALLS,
    P_K_PB,
    P_K_TR,
    P_K_SOLID,
    P_K_TENSION,
    P_U_COLLAPSE,
    P_W_FILLET,
    P_B_AX,
    P_B_TR,
    P_WALLS_ATTACHED,
    P_K_LIN,
    P_B_LIN,
    P_AIR_ON,
    P_T,
    P_P_ATM,
    P_NU,
    P_RHO,
    P_MOLAR_MASS,
    P_VALVE_LAW,
    P_R_VALVE,
    P_N_VALVES,
    P_FLOW_MULT,
    P_V_DELAY,
    P_V_OPEN_TIME,
    P_TUBE_L,
    P_TUBE_D,
    P_TUBE_EPS,
    P_MINOR_K,
    P_HAALAND_IT,
    P_ISO_C,
    P_ISO_B,
    P_REFILL_MODEL,
    P_REFILL_C,
    P_REFILL_B,
    P_REFILL_CRACK,
    P_PUMP_P,
    P_GC_MODEL,
    P_GC_K,
    P_GC_N,
    P_GC_CR,
    P_GC_D,
    P_IC_MODEL,
    P_IC_K,
    P_IC_N,
    P_IC_CR,
    P_IC_D,
    P_IC_GAP,
    P_GF_LAW,
    P_GF_MUS,
    P_GF_MUK,
    P_GF_EPS,
    P_GF_VS,
    P_GF_SEXP,
    P_GF_VISC,
    P_GF_S0,
    P_GF_S1,
    P_GF_S2,
    P_IF_LAW,
    P_IF_MUS,
    P_IF_MUK,
    P_IF_EPS,
    P_IF_VS,
    P_IF_SEXP,
    P_IF_VISC,
    P_IF_S0,
    P_IF_S1,
    P_IF_S2,
    P_DT,
    P_DRIVE_X,
    P_DRIVE_Y,
    P_TRIG_ON,
    P_TRIG_V,
    P_TRIG_AFTER,
    P_TRIG_MASK,
    P_BASE_Y,
    P_GC_VMIN,
    P_IC_VMIN,
    P_GF_RISE,
    P_GF_RISE_REF,
    P_GF_RISE_SCALE,
    P_IF_RISE,
    P_IF_RISE_REF,
    P_IF_RISE_SCALE,
    # named model extensions (physics/effects.py), all off by default
    P_OW_ON,
    P_OW_K,
    P_IB_ON,
    P_IB_F,
    P_IB_U,
    P_RS_ON,
    P_RS_MU,
    P_RS_TAU,
    P_AF_ON,
    P_AF_K,
    P_AF_TAU,
    P_RC_ON,
    P_RC_M,
    P_RC_K,
    P_RC_C,
    P_W_DONSET,
    P_FM_ON,
) = range(len(PARAM_NAMES) - N_FILM_PARAMS)
P_FM0 = P_FM_ON + 1  # the film vector (FILM_PARAM_NAMES order) is P[P_FM0 : P_FM1]
P_FM1 = P_FM0 + N_FILM_PARAMS
PI = {n: i for i, n in enumerate(PARAM_NAMES)}
N_PARAMS = len(PARAM_NAMES)

# continuous state
SX1, SY1, SVX1, SVY1, SX2, SY2, SVX2, SVY2 = 0, 1, 2, 3, 4, 5, 6, 7
SN0 = 8  # moles, 4 bladders (8..11)
SZA, SZB = 12, 13  # LuGre bristles
SZS = 14  # rubber-shear build-up z of surface B (effect rubber_shear)
SFF = 15  # air-film force under the sole, N (effect air_film)
SYB, SVYB = 16, 17  # rig support height and velocity (effect rig_compliance)
N_STATE = 18
MAX_BLADDERS = 4

# discrete state
DLOCK_A, DLOCK_B, DDIR_A, DDIR_B = 0, 1, 2, 3
DGC_ON, DGC_V0, DIC_ON, DIC_V0 = 4, 5, 6, 7
DVT0 = 8  # valve command time per bladder (8..11)
DVOPEN0 = 12  # valve command open flag (12..15)
DVFRAC0 = 16  # open fraction when the command arrived (16..19)
DFIRED, DFIRE_T = 20, 21
DPREV_X1, DPREV_X2 = 22, 23
DEV_IDX = 24
DSTEP = 25
DFCOEF0 = 26  # Haaland friction factor per bladder, carried between calls (26..29)
DPREV_V2 = 30  # |vx2| at the previous step start (locates the trigger's crossing)
DFILM = 31  # film separation d of the contaminant film (physics/film.py), m; 0 on a dry floor
DFILM_WA = 32  # what the asperities carry at that d, W_a(d), N (held with d through a substep)
DFILM_DRAG = 33  # the film's drag coefficient at that d, N s/m
N_DISC = 34

# recorded columns
OUT_NAMES = [
    "t",
    "x1",
    "y1",
    "vx1",
    "vy1",
    "x2",
    "y2",
    "vx2",
    "vy2",
    "n0",
    "n1",
    "n2",
    "n3",
    "ax1",
    "ay1",
    "ax2",
    "ay2",
    "normal_ground",
    "friction_ground",
    "normal_inner",
    "friction_inner",
    "wall_fx",
    "wall_fy",
    "air_force",
    "p0",
    "p1",
    "p2",
    "p3",
    "valve0",
    "valve1",
    "valve2",
    "valve3",
    "flow",
    "wall_u_axial",
    "wall_u_transverse",
    "drive_fx",
    "drive_fy",
    "locked_inner",
    "locked_ground",
    "reynolds",
    "ext_fx1",
    "ext_fy1",
    "gap",
    "inner_load",
    "film_thickness",  # average gap h(d) of the contaminant film, m (0: dry floor)
    "film_share",  # fraction of the ground normal force the contaminant carries (0: dry)
    "film_separation",  # mean-plane separation d of sole and floor roughness, m (0: dry)
]
OC = {n: i for i, n in enumerate(OUT_NAMES)}
N_OUT = len(OUT_NAMES)

WALL_MODELS = {"post_buckled": 0, "linear": 1, "off": 2}
VALVE_LAWS = {"lohm": 0, "iso6358": 1}
REFILL_MODELS = {"check_valve": 0, "pump": 1, "none": 2}


def pack_params(p, drive_x=False, drive_y=False, trigger=None):
    """SoleParams -> the flat float64 vector the kernel reads (derived stiffnesses included)."""
    from .physics.air import valve_resistance

    P = np.zeros(N_PARAMS)
    m, g, w, a, v, r = p.masses, p.geometry, p.walls, p.air, p.valves, p.refill
    P[P_M1] = m.m1
    P[P_M2] = m.m2
    P[P_SINGLE] = 1.0 if m.single_mass else 0.0
    th = math.radians(p.environment.slope_deg)
    P[P_GX] = -p.environment.gravity * math.sin(th)
    P[P_GY] = -p.environment.gravity * math.cos(th)
    P[P_H] = g.bladder_height
    P[P_N_BL] = g.n_bladders
    P[P_A_BL] = p.bladder_area()
    P[P_MIN_GAP] = g.min_gap
    P[P_WALL_MODEL] = WALL_MODELS[w.model]
    P[P_N_WALLS] = g.n_inner_walls
    I = second_moment_of_area(g.wall_width, g.wall_thickness)
    k_pb = post_buckled_axial_stiffness(w.youngs_modulus, I, g.bladder_height)
    k_tr = transverse_beam_stiffness(w.youngs_modulus, I, g.bladder_height)
    A_wall = g.wall_width * g.wall_thickness
    P[P_K_PB] = k_pb
    P[P_K_TR] = k_tr
    P[P_K_SOLID] = solid_spring_stiffness(
        w.youngs_modulus, A_wall, w.solid_length_fraction * g.bladder_height
    )
    P[P_K_TENSION] = solid_spring_stiffness(w.youngs_modulus, A_wall, g.bladder_height)
    P[P_U_COLLAPSE] = w.collapse_fraction * g.bladder_height
    P[P_W_FILLET] = w.transition_half_width
    m_damp = m.m1 if not m.single_mass else m.m2
    P[P_B_AX] = wall_damping_coefficient(w.damping_ratio, k_pb, m_damp)
    P[P_B_TR] = wall_damping_coefficient(w.damping_ratio, k_tr, m_damp)
    P[P_WALLS_ATTACHED] = 1.0 if w.attached else 0.0
    P[P_W_DONSET] = w.damping_onset
    P[P_K_LIN] = w.linear_stiffness
    P[P_B_LIN] = wall_damping_coefficient(w.damping_ratio, w.linear_stiffness, m_damp)
    P[P_AIR_ON] = 1.0 if a.enabled else 0.0
    P[P_T] = a.temperature
    P[P_P_ATM] = a.atmospheric_pressure
    P[P_NU] = a.kinematic_viscosity
    P[P_RHO] = a.density
    P[P_MOLAR_MASS] = a.molar_mass
    P[P_VALVE_LAW] = VALVE_LAWS[v.law]
    P[P_R_VALVE] = valve_resistance(v.lohms, v.units_constant, v.temperature_factor)
    P[P_N_VALVES] = v.valves_per_bladder
    P[P_FLOW_MULT] = v.flow_multiplier
    P[P_V_DELAY] = v.response_delay
    P[P_V_OPEN_TIME] = v.opening_time
    P[P_TUBE_L] = v.tube_length
    P[P_TUBE_D] = v.tube_diameter
    P[P_TUBE_EPS] = v.tube_roughness
    P[P_MINOR_K] = v.minor_loss_coefficient
    P[P_HAALAND_IT] = v.haaland_iterations
    P[P_ISO_C] = v.sonic_conductance
    P[P_ISO_B] = v.critical_pressure_ratio
    P[P_REFILL_MODEL] = REFILL_MODELS[r.model]
    P[P_REFILL_C] = r.sonic_conductance
    P[P_REFILL_B] = r.critical_pressure_ratio
    P[P_REFILL_CRACK] = r.cracking_pressure
    P[P_PUMP_P] = r.pump_pressure
    for pre, c in (("gc", p.ground_contact), ("ic", p.inner_contact)):
        P[PI[pre + "_model"]] = CONTACT_MODELS[c.model]
        P[PI[pre + "_K"]] = c.stiffness
        P[PI[pre + "_n"]] = c.exponent
        P[PI[pre + "_cr"]] = c.restitution
        P[PI[pre + "_D"]] = c.damping
        P[PI[pre + "_vmin"]] = c.min_approach_speed
    P[P_IC_GAP] = p.inner_engage_gap()
    for pre, f in (("gf", p.ground_friction), ("if", p.inner_friction)):
        P[PI[pre + "_law"]] = FRICTION_LAWS[f.law]
        P[PI[pre + "_mus"]] = f.mu_s
        P[PI[pre + "_muk"]] = f.mu_k
        P[PI[pre + "_eps"]] = f.epsilon
        P[PI[pre + "_vs"]] = f.stribeck_velocity
        P[PI[pre + "_sexp"]] = f.stribeck_exponent
        P[PI[pre + "_visc"]] = f.viscous
        P[PI[pre + "_s0"]] = f.lugre_sigma0
        P[PI[pre + "_s1"]] = f.lugre_sigma1
        P[PI[pre + "_s2"]] = f.lugre_sigma2
        P[PI[pre + "_rise"]] = f.impact_cof_rise
        P[PI[pre + "_rise_ref"]] = f.impact_cof_ref
        P[PI[pre + "_rise_scale"]] = f.impact_cof_scale
    P[P_DT] = p.integrator.dt
    P[P_DRIVE_X] = 1.0 if drive_x else 0.0
    P[P_DRIVE_Y] = 1.0 if drive_y else 0.0
    ow, ib, rs, af, rc = (
        p.outer_wall_stiffness,
        p.initial_buckling,
        p.rubber_shear,
        p.air_film,
        p.rig_compliance,
    )
    P[P_OW_ON] = 1.0 if ow.enabled else 0.0
    P[P_OW_K] = ow.stiffness
    P[P_IB_ON] = 1.0 if ib.enabled else 0.0
    P[P_IB_F] = ib.peak_force
    P[P_IB_U] = ib.peak_compression
    P[P_RS_ON] = 1.0 if rs.enabled else 0.0
    P[P_RS_MU] = rs.coefficient
    P[P_RS_TAU] = rs.time_constant
    P[P_AF_ON] = 1.0 if af.enabled else 0.0
    P[P_AF_K] = af.stiffness
    P[P_AF_TAU] = af.time_constant
    P[P_RC_ON] = 1.0 if rc.enabled else 0.0
    P[P_RC_M] = rc.mass
    P[P_RC_K] = rig_stiffness(rc.mass, rc.frequency)
    P[P_RC_C] = rig_damping(rc.mass, rc.frequency, rc.damping_ratio)
    if p.floor.wet:
        P[P_FM_ON] = 1.0
        P[P_FM0:P_FM1] = p.floor.film_parameters()
    if trigger is not None:
        P[P_TRIG_ON] = 1.0
        P[P_TRIG_V] = trigger[0]
        P[P_TRIG_AFTER] = trigger[1]
        P[P_TRIG_MASK] = trigger[2]
    return P


# ------------------------------------------------------------------ helpers
@njit(cache=True)
def _interp_row(tab, t, col):
    """Piecewise-linear value of column col of table tab (rows: t, values...) at time t."""
    n = tab.shape[0]
    if n == 0:
        return 0.0
    if t <= tab[0, 0]:
        return tab[0, col]
    if t >= tab[n - 1, 0]:
        return tab[n - 1, col]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    t0 = tab[lo, 0]
    t1 = tab[hi, 0]
    if t1 <= t0:
        return tab[hi, col]
    a = (t - t0) / (t1 - t0)
    return tab[lo, col] * (1.0 - a) + tab[hi, col] * a


@njit(cache=True)
def _interp_forces(tab, t):
    """The four external-force columns of the force table at t (one search)."""
    n = tab.shape[0]
    if n == 0:
        return 0.0, 0.0, 0.0, 0.0
    if t <= tab[0, 0]:
        return tab[0, 1], tab[0, 2], tab[0, 3], tab[0, 4]
    if t >= tab[n - 1, 0]:
        return tab[n - 1, 1], tab[n - 1, 2], tab[n - 1, 3], tab[n - 1, 4]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    t0 = tab[lo, 0]
    t1 = tab[hi, 0]
    a = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
    b = 1.0 - a
    return (
        tab[lo, 1] * b + tab[hi, 1] * a,
        tab[lo, 2] * b + tab[hi, 2] * a,
        tab[lo, 3] * b + tab[hi, 3] * a,
        tab[lo, 4] * b + tab[hi, 4] * a,
    )


@njit(cache=True)
def _slope_row(tab, t, col):
    n = tab.shape[0]
    if n < 2 or t < tab[0, 0] or t >= tab[n - 1, 0]:
        return 0.0
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    dt = tab[hi, 0] - tab[lo, 0]
    if dt <= 0.0:
        return 0.0
    return (tab[hi, col] - tab[lo, col]) / dt


@njit(cache=True)
def valve_fraction(P, D, i, t):
    """Open fraction of bladder i's valves: solenoid dead time, then a linear stroke."""
    t0 = D[DVT0 + i]
    if t0 < 0.0:
        return 0.0
    delay = P[PI_V_DELAY]
    stroke = P[PI_V_OPEN_TIME]
    if stroke > 0.0:
        s = (t - t0 - delay) / stroke
    else:
        s = 1.0 if t - t0 >= delay else 0.0
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    f0 = D[DVFRAC0 + i]
    if D[DVOPEN0 + i] > 0.5:
        return f0 + (1.0 - f0) * s
    return f0 * (1.0 - s)


# constant indices captured by numba as compile-time globals
PI_V_DELAY = P_V_DELAY
PI_V_OPEN_TIME = P_V_OPEN_TIME


@njit(cache=True)
def _bladder_dn(P, n_i, gap, frac, fcoef, p_atm, T):
    """Molar rate of one bladder: outflow through its open valves, inflow through the refill."""
    A_bl = P[P_A_BL]
    V = A_bl * max(gap, P[P_MIN_GAP])
    p = ideal_gas_pressure(n_i, V, T)
    dn = 0.0
    q = 0.0
    if frac > 0.0 and p > p_atm:
        if P[P_VALVE_LAW] < 0.5:
            R = P[P_R_VALVE]
            D = P[P_TUBE_D]
            if P[P_TUBE_L] <= 0.0 and P[P_MINOR_K] <= 0.0:
                q = lohm_valve_flow(p, p_atm, R)
            else:
                A = 0.25 * math.pi * D * D
                a = tube_coefficient(fcoef, P[P_TUBE_L], P[P_RHO], D, A) + P[P_MINOR_K] * P[
                    P_RHO
                ] / (2.0 * A * A)
                q = valve_tube_flow_quartic(p, p_atm, R, a)
                if p >= LOHM_SONIC_RATIO * (p_atm + a * q * q):
                    q = p / R
            q *= frac * P[P_N_VALVES] * P[P_FLOW_MULT]
            dn -= p_atm * q / (GAS_CONSTANT * T)
        else:
            mdot = iso6358_mass_flow(p, p_atm, P[P_ISO_C], P[P_ISO_B], T)
            mdot *= frac * P[P_N_VALVES] * P[P_FLOW_MULT]
            dn -= mdot / P[P_MOLAR_MASS]
            q = mdot / P[P_RHO]
    rm = P[P_REFILL_MODEL]
    if rm < 0.5:
        if p < p_atm - P[P_REFILL_CRACK]:
            mdot = iso6358_mass_flow(p_atm, p, P[P_REFILL_C], P[P_REFILL_B], T)
            dn += mdot / P[P_MOLAR_MASS]
    elif rm < 1.5:
        ps = P[P_PUMP_P]
        if p < ps and frac <= 0.0:
            mdot = iso6358_mass_flow(ps, p, P[P_REFILL_C], P[P_REFILL_B], T)
            dn += mdot / P[P_MOLAR_MASS]
    return dn, p, q


@njit(cache=True)
def _friction_force_sliding(law, N, v, direction, mu_s, mu_k, vs, sexp, visc):
    mu = kinetic_coefficient(law, v, mu_s, mu_k, vs, sexp, visc)
    return -mu * N * direction


@njit(cache=True)
def _ground_normal_force(P, S, D):
    """(penetration, contact normal force) of the floor contact at state S (eq. 2.1-2.5, the
    same force ``evaluate`` computes)."""
    rig = P[P_RC_ON] > 0.5
    dB = P[P_BASE_Y] + (S[SYB] if rig else 0.0) - S[SY2]
    ddB = (S[SVYB] if rig else 0.0) - S[SVY2]
    v0B = max(D[DGC_V0] if D[DGC_ON] > 0.5 else ddB, P[P_GC_VMIN])
    NB = contact_force(
        int(P[P_GC_MODEL]), P[P_GC_K], P[P_GC_N], P[P_GC_CR], P[P_GC_D], dB, ddB, v0B
    )
    return dB, NB


@njit(cache=True)
def _film_extra_coefficient(P, S, NB):
    """COF the named extensions add to the film's asperity contacts (impact_cof_rise,
    rubber_shear; both off by default)."""
    mu = impact_cof_rise(NB, P[P_GF_RISE], P[P_GF_RISE_REF], P[P_GF_RISE_SCALE])
    if P[P_RS_ON] > 0.5:
        mu += rubber_shear_coefficient(S[SZS], P[P_RS_MU])
    return mu


@njit(cache=True)
def film_set(P, D, d):
    """Put the film at separation d: D[DFILM] and what friction reads of it, the asperities'
    load W_a(d) and the drag coefficient (physics/film.py), held until the next film step."""
    fp = P[P_FM0:P_FM1]
    D[DFILM] = d
    D[DFILM_WA] = asperity_load(d, fp)
    D[DFILM_DRAG] = film_drag_coefficient(d, fp)


@njit(cache=True)
def _film_sliding_friction(P, S, D, NB, v):
    """Surface B sliding on a contaminated floor: mixed-lubrication friction magnitude at the
    film state (physics/film.py mixed_friction_force, F = mu_k,b min(W_a, N) + drag |v|) plus
    the extensions' COF on the asperities' share of the load (N)."""
    fp = P[P_FM0:P_FM1]
    f = sliding_friction_from_film(D[DFILM_WA], D[DFILM_DRAG], NB, v, fp)
    mu = _film_extra_coefficient(P, S, NB)
    if mu != 0.0:
        f += mu * min(NB, D[DFILM_WA])
    return f


@njit(cache=True)
def _film_static_capacity(P, S, D, NB):
    """Surface B's static limit on a contaminated floor: the asperities' share of the load only
    (a Newtonian film holds no shear at rest; physics/film.py static_friction_capacity) (N)."""
    fp = P[P_FM0:P_FM1]
    f = static_capacity_from_film(D[DFILM_WA], NB, fp)
    mu = _film_extra_coefficient(P, S, NB)
    if mu != 0.0:
        f += mu * min(NB, D[DFILM_WA])
    return f


FILM_MAX_CHANGE = 0.03  # largest film change per film substep, x max(h, channel_depth sigma)
FILM_MAX_SUBSTEPS = 128  # film substeps per integrator substep, at most


@njit(cache=True)
def _film_step(P, S, D, h):
    """Advance the film separation over a substep h after RK4 (operator splitting): backward
    Euler of the squeeze-lift-asperity balance under the substep's end normal force and
    sliding speed (film_implicit_step; stiff, unconditionally stable), in equal film substeps
    where the film moves fast: as many (up to FILM_MAX_SUBSTEPS) as keep the explicit change
    per substep within FILM_MAX_CHANGE of the film thickness (a fresh full film squeezes in
    microseconds; one backward Euler step over h would hold it too thick). Off the floor by
    more than the contaminant layer the floor re-wets: the film is the full layer again."""
    fp = P[P_FM0:P_FM1]
    dB, NB = _ground_normal_force(P, S, D)
    if dB <= 0.0:
        if -dB >= fp[F_HSUP]:  # lifted clear of the layer
            if D[DFILM] != supply_separation(fp):
                film_set(P, D, supply_separation(fp))
            return
        NB = 0.0  # within the layer: the film refills at the viscous rate
    N = max(NB, 0.0)
    v = S[SVX2]
    d = D[DFILM]
    scale = FILM_MAX_CHANGE * max(film_thickness(d, fp), fp[F_CHAN] * fp[F_SIGMA])
    n = int(math.ceil(abs(film_separation_rate(d, N, v, fp)) * h / scale))
    n = min(max(n, 1), FILM_MAX_SUBSTEPS)
    hf = h / n
    for _k in range(n):
        d = film_implicit_step(d, N, v, fp, hf)
    if d != D[DFILM]:
        film_set(P, D, d)


@njit(cache=True)
def vertical_effect_force(P, compression, attached):
    """Vertical force of the wall extensions on M1 (outer walls, initial buckling), N."""
    f = 0.0
    if P[P_OW_ON] > 0.5:
        f += outer_wall_force(compression, P[P_OW_K], attached)
    if P[P_IB_ON] > 0.5:
        f += initial_buckling_force(compression, P[P_IB_F], P[P_IB_U])
    return f


@njit(cache=True)
def evaluate(P, S, D, t, ftab, dtab, fcoef, mode, aux):
    """Forces and state derivative at (S, t) with friction modes held fixed.

    mode[0..3] = lockA, lockB, dirA, dirB. Writes the derivative into aux[0:N_STATE] and the
    force bookkeeping into aux[N_STATE:]; returns nothing.
    """
    single = P[P_SINGLE] > 0.5
    m1 = P[P_M1]
    m2 = P[P_M2]
    gx = P[P_GX]
    gy = P[P_GY]
    x1 = S[SX1]
    y1 = S[SY1]
    vx1 = S[SVX1]
    vy1 = S[SVY1]
    x2 = S[SX2]
    y2 = S[SY2]
    vx2 = S[SVX2]
    vy2 = S[SVY2]
    drive_x = P[P_DRIVE_X] > 0.5 and not single
    drive_y = P[P_DRIVE_Y] > 0.5 and not single
    if drive_x:
        x1 = _interp_row(dtab, t, 1)
        vx1 = _slope_row(dtab, t, 1)
    if drive_y:
        y1 = _interp_row(dtab, t, 2)
        vy1 = _slope_row(dtab, t, 2)
    efx1, efy1, efx2, efy2 = _interp_forces(ftab, t)

    # ground contact under M2 (eq. 2.1-2.5); the floor is the rig support when it is compliant
    rig = P[P_RC_ON] > 0.5
    yb = S[SYB] if rig else 0.0
    vyb = S[SVYB] if rig else 0.0
    dB = P[P_BASE_Y] + yb - y2
    ddB = vyb - vy2
    v0B = max(D[DGC_V0] if D[DGC_ON] > 0.5 else ddB, P[P_GC_VMIN])
    NB = contact_force(
        int(P[P_GC_MODEL]), P[P_GC_K], P[P_GC_N], P[P_GC_CR], P[P_GC_D], dB, ddB, v0B
    )
    gap = y1 - y2
    NA = 0.0
    fxw = 0.0
    fyw = 0.0
    u_ax = 0.0
    u_tr = 0.0
    fair = 0.0
    if not single:
        dA = P[P_IC_GAP] - gap
        ddA = -(vy1 - vy2)
        v0A = max(D[DIC_V0] if D[DIC_ON] > 0.5 else ddA, P[P_IC_VMIN])
        NA = contact_force(
            int(P[P_IC_MODEL]), P[P_IC_K], P[P_IC_N], P[P_IC_CR], P[P_IC_D], dA, ddA, v0A
        )
        wm = P[P_WALL_MODEL]
        attached = P[P_WALLS_ATTACHED] > 0.5
        H = P[P_H]
        if wm < 0.5:
            if attached or gap < H:
                fxw, fyw, u_ax, u_tr = post_buckled_wall_force(
                    x1 - x2,
                    gap,
                    vx1 - vx2,
                    vy1 - vy2,
                    H,
                    P[P_N_WALLS],
                    P[P_K_PB],
                    P[P_K_TR],
                    P[P_K_SOLID],
                    P[P_K_TENSION],
                    P[P_U_COLLAPSE],
                    P[P_W_FILLET],
                    P[P_B_AX],
                    P[P_B_TR],
                )
                if not attached:
                    if fyw < 0.0:
                        fyw = 0.0
                    fxw = 0.0
        elif wm < 1.5:
            u_ax = gap - H
            if attached:
                fyw = -P[P_K_LIN] * u_ax - P[P_B_LIN] * (vy1 - vy2)
            elif gap < H:
                # resting walls: the damping grows with the compression as the load lands
                fyw = -P[P_K_LIN] * u_ax + contact_onset_damping_force(
                    P[P_B_LIN], -u_ax, -(vy1 - vy2), P[P_W_DONSET]
                )
                if fyw < 0.0:
                    fyw = 0.0
        if wm < 1.5 and (attached or gap < H):
            fyw += vertical_effect_force(P, H - gap, attached)
        # air (eq. 3.11) in each bladder
        if P[P_AIR_ON] > 0.5:
            T = P[P_T]
            p_atm = P[P_P_ATM]
            A_bl = P[P_A_BL]
            V = A_bl * max(gap, P[P_MIN_GAP])
            nb = int(P[P_N_BL])
            for i in range(nb):
                p = ideal_gas_pressure(S[SN0 + i], V, T)
                fair += (p - p_atm) * A_bl
    # surface A carries the whole compressive load M1 puts on M2 (air, walls, collapse
    # contact): the foot stands on the bladder top; it slips when that load drops (Fig. 3.24)
    NfA = fair + fyw + NA
    if NfA < 0.0:
        NfA = 0.0
    # trapped-air film: carries load between sole and floor without friction
    film = 0.0
    if P[P_AF_ON] > 0.5:
        film = S[SFF] if S[SFF] > 0.0 else 0.0
    # non-friction horizontal / vertical forces
    Fx1 = fxw + efx1 + m1 * gx
    Fy1 = fyw + fair + NA + efy1 + m1 * gy
    Fx2 = -fxw + efx2 + m2 * gx
    Fy2 = -fyw - fair - NA + NB + film + efy2 + m2 * gy

    # friction: surface A (M1 on M2, normal NA) and B (M2 on ground, normal NB)
    lawA = int(P[P_IF_LAW])
    lawB = int(P[P_GF_LAW])
    lockA = mode[0] > 0.5 and NfA > 0.0 and not single
    lockB = mode[1] > 0.5 and NB > 0.0
    vrA = vx1 - vx2
    vrB = vx2
    fA = 0.0
    fB = 0.0
    dzA = 0.0
    dzB = 0.0
    # sliding / continuous laws first
    if not single and NfA > 0.0 and not lockA:
        if lawA == LUGRE:
            dzA = lugre_bristle_rate(vrA, S[SZA], P[P_IF_S0], P[P_IF_MUS], P[P_IF_MUK], P[P_IF_VS])
            fA = lugre_friction_force(NfA, vrA, S[SZA], dzA, P[P_IF_S0], P[P_IF_S1], P[P_IF_S2])
        elif lawA == NAIVE:
            fA = -P[P_IF_MUK] * NfA * sgn(vrA)
        else:
            riseA = impact_cof_rise(NfA, P[P_IF_RISE], P[P_IF_RISE_REF], P[P_IF_RISE_SCALE])
            fA = _friction_force_sliding(
                lawA,
                NfA,
                vrA,
                mode[2],
                P[P_IF_MUS] + riseA,
                P[P_IF_MUK] + riseA,
                P[P_IF_VS],
                P[P_IF_SEXP],
                P[P_IF_VISC],
            )
    if NB > 0.0 and not lockB:
        if P[P_FM_ON] > 0.5:
            fB = -_film_sliding_friction(P, S, D, NB, vrB) * mode[3]
        elif lawB == LUGRE:
            dzB = lugre_bristle_rate(vrB, S[SZB], P[P_GF_S0], P[P_GF_MUS], P[P_GF_MUK], P[P_GF_VS])
            fB = lugre_friction_force(NB, vrB, S[SZB], dzB, P[P_GF_S0], P[P_GF_S1], P[P_GF_S2])
        elif lawB == NAIVE:
            fB = -P[P_GF_MUK] * NB * sgn(vrB)
        else:
            riseB = impact_cof_rise(NB, P[P_GF_RISE], P[P_GF_RISE_REF], P[P_GF_RISE_SCALE])
            if P[P_RS_ON] > 0.5:
                riseB += rubber_shear_coefficient(S[SZS], P[P_RS_MU])
            fB = _friction_force_sliding(
                lawB,
                NB,
                vrB,
                mode[3],
                P[P_GF_MUS] + riseB,
                P[P_GF_MUK] + riseB,
                P[P_GF_VS],
                P[P_GF_SEXP],
                P[P_GF_VISC],
            )
    # constrained (stuck) surfaces: friction is whatever keeps the relative motion zero
    if single:
        if lockB:
            fB = -Fx2
        ax1 = 0.0
        ax2 = (Fx2 + fB) / m2
    elif drive_x:
        ax1 = 0.0  # piecewise-linear drive: zero acceleration between breakpoints
        if lockA and lockB:
            fA = -Fx1
            fB = -Fx2 + fA
            ax2 = 0.0
        elif lockA:
            ax2 = ax1
            fA = Fx2 + fB - m2 * ax2
        else:
            if lockB:
                fB = -(Fx2 - fA)
            ax2 = (Fx2 - fA + fB) / m2
    else:
        if lockA and lockB:
            fA = -Fx1
            fB = -Fx2 + fA
            ax1 = 0.0
            ax2 = 0.0
        elif lockA:
            a = (Fx1 + Fx2 + fB) / (m1 + m2)
            fA = m1 * a - Fx1
            ax1 = a
            ax2 = a
        elif lockB:
            fB = -(Fx2 - fA)
            ax1 = (Fx1 + fA) / m1
            ax2 = 0.0
        else:
            ax1 = (Fx1 + fA) / m1
            ax2 = (Fx2 - fA + fB) / m2
    if single:
        ay1 = 0.0
    else:
        ay1 = Fy1 / m1
    ay2 = Fy2 / m2
    drive_fx = 0.0
    drive_fy = 0.0
    if drive_x:
        drive_fx = m1 * ax1 - (Fx1 + fA)
    if drive_y:
        drive_fy = -Fy1  # static-drive reaction: the actuator force holding the prescribed path
        ay1 = 0.0
    # derivative
    aux[SX1] = 0.0 if (single or drive_x) else vx1
    aux[SY1] = 0.0 if (single or drive_y) else vy1
    aux[SVX1] = 0.0 if (single or drive_x) else ax1
    aux[SVY1] = 0.0 if (single or drive_y) else ay1
    aux[SX2] = vx2
    aux[SY2] = vy2
    aux[SVX2] = ax2
    aux[SVY2] = ay2
    nb = int(P[P_N_BL])
    qsum = 0.0
    for i in range(MAX_BLADDERS):
        aux[SN0 + i] = 0.0
    if not single and P[P_AIR_ON] > 0.5:
        T = P[P_T]
        p_atm = P[P_P_ATM]
        for i in range(nb):
            frac = valve_fraction(P, D, i, t)
            dn, p, q = _bladder_dn(P, S[SN0 + i], gap, frac, fcoef[i], p_atm, T)
            aux[SN0 + i] = dn
            aux[N_STATE + 16 + i] = p
            aux[N_STATE + 20 + i] = frac
            qsum += q
    aux[SZA] = dzA
    aux[SZB] = dzB
    aux[SZS] = 0.0
    aux[SFF] = 0.0
    aux[SYB] = 0.0
    aux[SVYB] = 0.0
    if P[P_RS_ON] > 0.5:
        aux[SZS] = rubber_shear_rate(S[SZS], NB > 0.0 and not lockB, P[P_RS_TAU])
    if P[P_AF_ON] > 0.5:
        aux[SFF] = air_film_rate(S[SFF], ddB, P[P_AF_K], P[P_AF_TAU], dB > 0.0)
    if rig:
        aux[SYB] = vyb
        aux[SVYB] = rig_support_acceleration(yb, vyb, NB + film, P[P_RC_M], P[P_RC_K], P[P_RC_C])
    aux[N_STATE + 29] = film
    b = N_STATE
    aux[b + 0] = NB
    aux[b + 1] = fB
    aux[b + 2] = NA
    aux[b + 3] = fA
    aux[b + 4] = fxw
    aux[b + 5] = fyw
    aux[b + 6] = fair
    aux[b + 7] = qsum
    aux[b + 8] = u_ax
    aux[b + 9] = u_tr
    aux[b + 10] = drive_fx
    aux[b + 11] = drive_fy
    aux[b + 12] = Fx1
    aux[b + 13] = Fx2
    aux[b + 14] = efx1
    aux[b + 15] = efy1
    aux[b + 28] = NfA
    aux[b + 24] = ax1
    aux[b + 25] = ay1
    aux[b + 26] = ax2
    aux[b + 27] = ay2


N_AUX = N_STATE + 30


@njit(cache=True)
def _update_friction_factors(P, S, D, t, fcoef):
    """Haaland factor per bladder from the current flow (eq. 3.16), iterated on Re; held per step."""
    if P[P_VALVE_LAW] > 0.5 or P[P_TUBE_L] <= 0.0:
        return
    nb = int(P[P_N_BL])
    gap = S[SY1] - S[SY2]
    T = P[P_T]
    p_atm = P[P_P_ATM]
    Dt = P[P_TUBE_D]
    A = 0.25 * math.pi * Dt * Dt
    R = P[P_R_VALVE]
    rel = P[P_TUBE_EPS] / Dt
    V = P[P_A_BL] * max(gap, P[P_MIN_GAP])
    for i in range(nb):
        if valve_fraction(P, D, i, t) <= 0.0:
            continue
        p = ideal_gas_pressure(S[SN0 + i], V, T)
        if p <= p_atm:
            continue
        # cold start: the full fixed-point passes; warm (previous step's f): one pass per step
        warm = fcoef[i] > 0.0
        f = fcoef[i] if warm else 0.03
        for _ in range(1 if warm else int(P[P_HAALAND_IT])):
            a = tube_coefficient(f, P[P_TUBE_L], P[P_RHO], Dt, A) + P[P_MINOR_K] * P[P_RHO] / (
                2.0 * A * A
            )
            q = valve_tube_flow_quartic(p, p_atm, R, a)
            f = haaland_friction_factor(reynolds_number(q / A, Dt, P[P_NU]), rel)
        fcoef[i] = f


@njit(cache=True)
def _decide_modes(P, S, D, t, ftab, dtab, fcoef, mode, aux):
    """Fig. 3.8 for surfaces A and B together: lock candidates that the static limit can hold."""
    single = P[P_SINGLE] > 0.5
    lawA = int(P[P_IF_LAW])
    lawB = int(P[P_GF_LAW])
    vrA = S[SVX1] - S[SVX2]
    vrB = S[SVX2]
    # candidates: already locked, slower than epsilon, or sliding direction reversed in the step
    candA = False
    candB = False
    if (not single) and (lawA == COULOMB or lawA == STRIBECK):
        candA = D[DLOCK_A] > 0.5 or abs(vrA) <= P[P_IF_EPS] or vrA * D[DDIR_A] < 0.0
    if lawB == COULOMB or lawB == STRIBECK:
        candB = D[DLOCK_B] > 0.5 or abs(vrB) <= P[P_GF_EPS] or vrB * D[DDIR_B] < 0.0
    mode[0] = 1.0 if candA else 0.0
    mode[1] = 1.0 if candB else 0.0
    mode[2] = sgn(vrA)
    mode[3] = sgn(vrB)
    if P[P_DRIVE_X] > 0.5 and not single and mode[0] > 0.5 and mode[1] > 0.5:
        if abs(S[SVX1]) > P[P_GF_EPS]:
            mode[1] = 0.0  # a moving drive cannot have both surfaces stuck: B slides
    valid = False
    for _ in range(3):
        evaluate(P, S, D, t, ftab, dtab, fcoef, mode, aux)
        valid = True
        if mode[0] < 0.5 and mode[1] < 0.5:
            break
        NB = aux[N_STATE + 0]
        fB = aux[N_STATE + 1]
        NA = aux[N_STATE + 28]
        fA = aux[N_STATE + 3]
        excessA = 0.0
        excessB = 0.0
        if mode[0] > 0.5:
            muA = P[P_IF_MUS] + impact_cof_rise(
                NA, P[P_IF_RISE], P[P_IF_RISE_REF], P[P_IF_RISE_SCALE]
            )
            excessA = abs(fA) - muA * NA if NA > 0.0 else 1.0
        if mode[1] > 0.5 and P[P_FM_ON] > 0.5:
            excessB = abs(fB) - _film_static_capacity(P, S, D, NB) if NB > 0.0 else 1.0
        elif mode[1] > 0.5:
            muB = P[P_GF_MUS] + impact_cof_rise(
                NB, P[P_GF_RISE], P[P_GF_RISE_REF], P[P_GF_RISE_SCALE]
            )
            if P[P_RS_ON] > 0.5:
                muB += rubber_shear_coefficient(S[SZS], P[P_RS_MU])
            excessB = abs(fB) - muB * NB if NB > 0.0 else 1.0
        if excessA <= 0.0 and excessB <= 0.0:
            break
        valid = False
        # release the surface that violates its static limit most
        if excessA > excessB:
            mode[0] = 0.0
            if abs(vrA) <= P[P_IF_EPS] or vrA * D[DDIR_A] < 0.0:
                mode[2] = -sgn(fA) if fA != 0.0 else sgn(vrA)
        else:
            mode[1] = 0.0
            if abs(vrB) <= P[P_GF_EPS] or vrB * D[DDIR_B] < 0.0:
                mode[3] = -sgn(fB) if fB != 0.0 else sgn(vrB)
    # Table 3.1: lock-in holds the previous step's positions and equalises velocities
    if mode[1] > 0.5:
        if D[DLOCK_B] < 0.5:
            S[SX2] = D[DPREV_X2]
            valid = False
        if S[SVX2] != 0.0:
            S[SVX2] = 0.0
            valid = False
    if mode[0] > 0.5:
        if P[P_DRIVE_X] > 0.5:
            if S[SVX2] != S[SVX1]:
                S[SVX2] = S[SVX1]  # the driven M1 carries M2 along
                valid = False
        else:
            if D[DLOCK_A] < 0.5:
                S[SX1] = D[DPREV_X1] - D[DPREV_X2] + S[SX2]
                valid = False
            if S[SVX1] != S[SVX2]:
                S[SVX1] = S[SVX2]
                valid = False
    D[DLOCK_A] = mode[0]
    D[DLOCK_B] = mode[1]
    D[DDIR_A] = mode[2]
    D[DDIR_B] = mode[3]
    return valid


@njit(cache=True)
def _apply_events(P, D, S, t, events):
    """Scheduled valve commands (rows: t, bladder mask, open) whose time has come."""
    k = int(D[DEV_IDX])
    dt = P[P_DT]
    # a command due within the coming step starts at its own time, not at a step boundary
    # (the valve's open fraction is a function of the time since the command)
    while k < events.shape[0] and events[k, 0] < t + dt - 1e-12:
        _command(P, D, int(events[k, 1]), events[k, 2] > 0.5, max(events[k, 0], t))
        k += 1
    D[DEV_IDX] = k


@njit(cache=True)
def _command(P, D, mask, open_, t):
    nb = int(P[P_N_BL])
    for i in range(nb):
        if (mask >> i) & 1:
            frac = valve_fraction(P, D, i, t)
            D[DVT0 + i] = t
            D[DVOPEN0 + i] = 1.0 if open_ else 0.0
            D[DVFRAC0 + i] = frac


@njit(cache=True)
def _record(P, S, D, t, ftab, dtab, fcoef, mode, aux, out, row):
    """Write one row from the state and the forces ``aux`` already evaluated at (S, t)."""
    b = N_STATE
    out[row, 0] = t
    for j in range(8):
        out[row, 1 + j] = S[j]
    if P[P_DRIVE_X] > 0.5 and P[P_SINGLE] < 0.5:
        out[row, 1] = _interp_row(dtab, t, 1)
        out[row, 3] = _slope_row(dtab, t, 1)
    if P[P_DRIVE_Y] > 0.5 and P[P_SINGLE] < 0.5:
        out[row, 2] = _interp_row(dtab, t, 2)
        out[row, 4] = _slope_row(dtab, t, 2)
    for i in range(4):
        out[row, 9 + i] = S[SN0 + i]
    out[row, 13] = aux[b + 24]
    out[row, 14] = aux[b + 25]
    out[row, 15] = aux[b + 26]
    out[row, 16] = aux[b + 27]
    out[row, 17] = aux[b + 0] + aux[b + 29]  # what the floor carries: contact + air film
    out[row, 18] = aux[b + 1]
    out[row, 19] = aux[b + 2]
    out[row, 20] = aux[b + 3]
    out[row, 21] = aux[b + 4]
    out[row, 22] = aux[b + 5]
    out[row, 23] = aux[b + 6]
    gap = out[row, 2] - S[SY2]
    T = P[P_T]
    V = P[P_A_BL] * max(gap, P[P_MIN_GAP])
    for i in range(4):
        if i < int(P[P_N_BL]) and P[P_AIR_ON] > 0.5 and P[P_SINGLE] < 0.5:
            out[row, 24 + i] = ideal_gas_pressure(S[SN0 + i], V, T)
        else:
            out[row, 24 + i] = P[P_P_ATM]
        out[row, 28 + i] = valve_fraction(P, D, i, t)
    out[row, 32] = aux[b + 7]
    out[row, 33] = aux[b + 8]
    out[row, 34] = aux[b + 9]
    out[row, 35] = aux[b + 10]
    out[row, 36] = aux[b + 11]
    out[row, 37] = D[DLOCK_A]
    out[row, 38] = D[DLOCK_B]
    Dt = P[P_TUBE_D]
    if Dt > 0.0 and aux[b + 7] > 0.0:
        nv = P[P_N_VALVES] * int(P[P_N_BL])
        A = 0.25 * math.pi * Dt * Dt
        out[row, 39] = reynolds_number(aux[b + 7] / max(nv, 1.0) / A, Dt, P[P_NU])
    else:
        out[row, 39] = 0.0
    out[row, 40] = aux[b + 14]
    out[row, 41] = aux[b + 15]
    out[row, 42] = gap
    out[row, 43] = aux[b + 28]
    if P[P_FM_ON] > 0.5:
        fp = P[P_FM0:P_FM1]
        out[row, 44] = film_thickness(D[DFILM], fp)
        out[row, 45] = film_load_share(D[DFILM], aux[b + 0], fp)
        out[row, 46] = D[DFILM]
    else:
        out[row, 44] = 0.0
        out[row, 45] = 0.0
        out[row, 46] = 0.0


@njit(cache=True)
def _hysteresis_factor(model, cr):
    """Coefficient c of the hysteresis term c K delta^n delta-dot / delta-dot^(-) (2.4, 2.5)."""
    if model == 3:
        return 8.0 * (1.0 - cr) / (5.0 * cr)
    if model == 4:
        return (1.0 - cr * cr) / cr
    return 0.0


@njit(cache=True)
def _substeps(P, S, D, dt):
    """Substeps that keep RK4 accurate through stiff contact: omega h <= 0.5, (b/m) h <= 2.

    (RK4 is stable to |lambda h| ~ 2.8 on both axes; at b h / m = 2 its damping factor is
    0.33 against the exact 0.14 per step, which only affects modes that decay within a step.)
    """
    single = P[P_SINGLE] > 0.5
    m = P[P_M2]
    if not single and P[P_M1] < m:
        m = P[P_M1]
    k = 0.0
    b = 0.0
    rig = P[P_RC_ON] > 0.5
    # look ahead: the penetration a contact reaches by the end of the step at its current
    # approach speed, so a contact that starts within the step is resolved from its onset
    dB = P[P_BASE_Y] + (S[SYB] if rig else 0.0) - S[SY2]
    dB += max((S[SVYB] if rig else 0.0) - S[SVY2], 0.0) * dt
    if P[P_AF_ON] > 0.5:
        k += P[P_AF_K]
    if dB > 0.0:
        K = P[P_GC_K]
        n = P[P_GC_N]
        k += n * K * dB ** (n - 1.0) if n != 1.0 else K
        v0 = max(D[DGC_V0], P[P_GC_VMIN])
        b += K * dB**n * _hysteresis_factor(P[P_GC_MODEL], P[P_GC_CR]) / v0 + P[P_GC_D]
    if not single:
        gap = S[SY1] - S[SY2]
        dA = P[P_IC_GAP] - gap + max(S[SVY2] - S[SVY1], 0.0) * dt
        if dA > 0.0:
            K = P[P_IC_K]
            n = P[P_IC_N]
            k += n * K * dA ** (n - 1.0) if n != 1.0 else K
            v0 = max(D[DIC_V0], P[P_IC_VMIN])
            b += K * dA**n * _hysteresis_factor(P[P_IC_MODEL], P[P_IC_CR]) / v0 + P[P_IC_D]
        if P[P_WALL_MODEL] < 0.5:
            if P[P_H] - gap > P[P_U_COLLAPSE] - P[P_W_FILLET]:
                k += P[P_N_WALLS] * P[P_K_SOLID]
        if P[P_AIR_ON] > 0.5:
            g = max(gap, P[P_MIN_GAP])
            V = P[P_A_BL] * g
            for i in range(int(P[P_N_BL])):
                k += ideal_gas_pressure(S[SN0 + i], V, P[P_T]) * P[P_A_BL] / g
    w = math.sqrt(k / m)
    n1 = w * dt / 0.5
    n2 = 0.5 * (b / m) * dt
    n_sub = int(math.ceil(max(n1, n2, 1.0)))
    if n_sub > 400:
        n_sub = 400
    return n_sub


@njit(cache=True)
def _rk4(P, S, D, t, h, ftab, dtab, fcoef, mode, k1, k2, k3, k4, S2, have_k1):
    if not have_k1:
        evaluate(P, S, D, t, ftab, dtab, fcoef, mode, k1)
    for j in range(N_STATE):
        S2[j] = S[j] + 0.5 * h * k1[j]
    evaluate(P, S2, D, t + 0.5 * h, ftab, dtab, fcoef, mode, k2)
    for j in range(N_STATE):
        S2[j] = S[j] + 0.5 * h * k2[j]
    evaluate(P, S2, D, t + 0.5 * h, ftab, dtab, fcoef, mode, k3)
    for j in range(N_STATE):
        S2[j] = S[j] + h * k3[j]
    evaluate(P, S2, D, t + h, ftab, dtab, fcoef, mode, k4)
    for j in range(N_STATE):
        S[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    for i in range(MAX_BLADDERS):
        if S[SN0 + i] < 0.0:
            S[SN0 + i] = 0.0
    if S[SFF] < 0.0:
        S[SFF] = 0.0
    if S[SZS] < 0.0:
        S[SZS] = 0.0


@njit(cache=True)
def _peak_on_interval(v0, v1, a0, a1, h, s0):
    """Largest value on [s0, 1] of the cubic Hermite interpolant of v over a step of length h
    (end values v0, v1, end slopes a0, a1): the running maximum of a speed between samples."""
    # v(s) = h00 v0 + h10 h a0 + h01 v1 + h11 h a1; v'(s) = A s^2 + B s + C
    m0 = h * a0
    m1 = h * a1
    A = 3.0 * (2.0 * v0 + m0 - 2.0 * v1 + m1)
    B = 2.0 * (-3.0 * v0 - 2.0 * m0 + 3.0 * v1 - m1)
    C = m0
    best = v1
    sv = 1.0 - s0
    vs0 = (
        v0 * (1 - 3 * s0 * s0 + 2 * s0**3)
        + m0 * (s0 - 2 * s0 * s0 + s0**3)
        + v1 * (3 * s0 * s0 - 2 * s0**3)
        + m1 * (s0**3 - s0 * s0)
    )
    if vs0 > best:
        best = vs0
    roots = np.empty(2)
    nr = 0
    if abs(A) > 1e-300:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            q = math.sqrt(disc)
            roots[0] = (-B - q) / (2.0 * A)
            roots[1] = (-B + q) / (2.0 * A)
            nr = 2
    elif abs(B) > 1e-300:
        roots[0] = -C / B
        nr = 1
    for j in range(nr):
        r = roots[j]
        if s0 < r < 1.0:
            vr = (
                v0 * (1 - 3 * r * r + 2 * r**3)
                + m0 * (r - 2 * r * r + r**3)
                + v1 * (3 * r * r - 2 * r**3)
                + m1 * (r**3 - r * r)
            )
            if vr > best:
                best = vr
    if sv < 0.0:
        return v1
    return best


@njit(cache=True)
def _contact_bookkeeping(P, S, D, pre, ka, kb, h):
    """Approach speed delta-dot^(-) of eq. 2.4-2.5: the largest approach speed of this contact.

    Between the samples of a (sub)step the speed is the cubic Hermite interpolant of its end
    values and slopes (``pre``: penetration and approach speed at the start; ``ka``, ``kb``:
    the derivatives at its start and end), so neither the speed at onset (located on the
    step by the penetration's zero crossing) nor a peak inside the step depends on where the
    step boundaries fall.
    """
    rig = P[P_RC_ON] > 0.5
    dB = P[P_BASE_Y] + (S[SYB] if rig else 0.0) - S[SY2]
    if dB > 0.0:
        v = (S[SVYB] if rig else 0.0) - S[SVY2]
        if h > 0.0:
            a0 = (ka[SVYB] if rig else 0.0) - ka[SVY2]
            a1 = (kb[SVYB] if rig else 0.0) - kb[SVY2]
            d0 = pre[0]
            s0 = 0.0
            if D[DGC_ON] < 0.5 and d0 < 0.0:
                s0 = -d0 / (dB - d0)  # onset inside the step
            v = _peak_on_interval(pre[1], v, a0, a1, h, s0)
        if D[DGC_ON] < 0.5:
            D[DGC_ON] = 1.0
            D[DGC_V0] = v
        elif v > D[DGC_V0]:
            D[DGC_V0] = v
    else:
        D[DGC_ON] = 0.0
    if P[P_SINGLE] < 0.5:
        dA = P[P_IC_GAP] - (S[SY1] - S[SY2])
        if dA > 0.0:
            v = -(S[SVY1] - S[SVY2])
            if h > 0.0:
                a0 = ka[SVY2] - ka[SVY1]
                a1 = kb[SVY2] - kb[SVY1]
                d0 = pre[2]
                s0 = 0.0
                if D[DIC_ON] < 0.5 and d0 < 0.0:
                    s0 = -d0 / (dA - d0)
                v = _peak_on_interval(pre[3], v, a0, a1, h, s0)
            if D[DIC_ON] < 0.5:
                D[DIC_ON] = 1.0
                D[DIC_V0] = v
            elif v > D[DIC_V0]:
                D[DIC_V0] = v
        else:
            D[DIC_ON] = 0.0


@njit(cache=True)
def _contact_pre(P, S, pre):
    """Penetrations and approach speeds of the two contacts at the start of a (sub)step."""
    rig = P[P_RC_ON] > 0.5
    pre[0] = P[P_BASE_Y] + (S[SYB] if rig else 0.0) - S[SY2]
    pre[1] = (S[SVYB] if rig else 0.0) - S[SVY2]
    pre[2] = P[P_IC_GAP] - (S[SY1] - S[SY2])
    pre[3] = -(S[SVY1] - S[SVY2])


@njit(cache=True)
def _next_breakpoint(ftab, dtab, t0, t1):
    """The first breakpoint of the force or drive table strictly inside (t0, t1), else t1."""
    tb = t1
    for tab in (ftab, dtab):
        n = tab.shape[0]
        if n == 0 or tab[n - 1, 0] <= t0 or tab[0, 0] >= tb:
            continue
        lo = 0
        hi = n - 1
        while hi - lo > 1:  # last row with time <= t0
            mid = (lo + hi) // 2
            if tab[mid, 0] <= t0:
                lo = mid
            else:
                hi = mid
        for j in range(lo, n):
            tj = tab[j, 0]
            if tj > t0 + 1e-13:
                if tj < tb - 1e-13:
                    tb = tj
                break
    return tb


@njit(cache=True)
def _sync_drive(P, S, dtab, t):
    if P[P_SINGLE] > 0.5:
        return
    if P[P_DRIVE_X] > 0.5:
        S[SX1] = _interp_row(dtab, t, 1)
        S[SVX1] = _slope_row(dtab, t, 1)
    if P[P_DRIVE_Y] > 0.5:
        S[SY1] = _interp_row(dtab, t, 2)
        S[SVY1] = _slope_row(dtab, t, 2)


@njit(cache=True)
def run(P, S, D, t, t_end, ftab, dtab, events, rec_every, out, row0):
    """Advance the plant from t to t_end (in place); record every rec_every steps into out.

    Returns (t, rows_written). Valve commands given between calls take effect at once.
    """
    dt = P[P_DT]
    # time is derived from the global step count, so chunked calls reproduce one long call
    n_steps = int(math.floor(t_end / dt + 1e-9)) - int(D[DSTEP])
    fcoef = D[DFCOEF0 : DFCOEF0 + MAX_BLADDERS]  # a view: the warm start survives chunking
    mode = np.zeros(4)
    k1 = np.zeros(N_AUX)
    k2 = np.zeros(N_AUX)
    k3 = np.zeros(N_AUX)
    k4 = np.zeros(N_AUX)
    S2 = np.empty(N_STATE)
    pre = np.zeros(4)
    film = P[P_FM_ON] > 0.5
    row = row0
    max_rows = out.shape[0]
    for _step in range(n_steps):
        t = D[DSTEP] * dt
        _sync_drive(P, S, dtab, t)
        _apply_events(P, D, S, t, events)
        # trigger: fire when the sole has slowed to the chosen slip speed (scenario-level)
        if P[P_TRIG_ON] > 0.5 and D[DFIRED] < 0.5 and t >= P[P_TRIG_AFTER]:
            if abs(S[SVX2]) <= P[P_TRIG_V]:
                # the crossing of the slip speed, located on the last step (linear in |v|)
                tf = t
                vp = D[DPREV_V2]
                if D[DSTEP] > 0 and vp > P[P_TRIG_V] and t - dt >= P[P_TRIG_AFTER]:
                    tf = t - dt * (P[P_TRIG_V] - abs(S[SVX2])) / (vp - abs(S[SVX2]))
                _command(P, D, int(P[P_TRIG_MASK]), True, tf)
                D[DFIRED] = 1.0
                D[DFIRE_T] = tf
        D[DPREV_V2] = abs(S[SVX2])
        _update_friction_factors(P, S, D, t, fcoef)
        valid = _decide_modes(P, S, D, t, ftab, dtab, fcoef, mode, k1)
        D[DPREV_X1] = S[SX1]
        D[DPREV_X2] = S[SX2]
        if not valid:
            evaluate(P, S, D, t, ftab, dtab, fcoef, mode, k1)
        if D[DSTEP] % rec_every == 0 and row < max_rows:
            _record(P, S, D, t, ftab, dtab, fcoef, mode, k1, out, row)
            row += 1
        n_sub = _substeps(P, S, D, dt)
        h = dt / n_sub
        # substeps end on the input tables' breakpoints inside the step: RK4 needs smooth
        # inputs within a substep (a released load, a drive's turning point)
        t_seg = t
        t_stop = t + dt
        first = True
        while t_seg < t_stop - 1e-13:
            tb = _next_breakpoint(ftab, dtab, t_seg, t_stop)
            n = int(math.ceil((tb - t_seg) / h - 1e-9))
            if n < 1:
                n = 1
            hh = (tb - t_seg) / n
            for sub in range(n):
                _contact_pre(P, S, pre)
                _rk4(
                    P,
                    S,
                    D,
                    t_seg + sub * hh,
                    hh,
                    ftab,
                    dtab,
                    fcoef,
                    mode,
                    k1,
                    k2,
                    k3,
                    k4,
                    S2,
                    first,
                )
                first = False
                # k4 is the derivative at the RK4 end-point estimate S + h k3: the end slope
                _contact_bookkeeping(P, S, D, pre, k1, k4, hh)
                if film:
                    _film_step(P, S, D, hh)
            t_seg = tb
        D[DSTEP] += 1
    return D[DSTEP] * dt, row - row0
