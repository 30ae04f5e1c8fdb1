"""Contaminant film between sole and floor: squeeze film, wedge lift, mixed lubrication.

The laws of docs/friction.md, each scalar and ``numba.njit`` like the other physics files:

* Reynolds' thin-film equation for a Newtonian contaminant of viscosity ``mu_f`` (Pa s):
  the squeeze film of a disc (Stefan 1874, Reynolds 1886) and of a rectangular pad (exact
  series), the load and drag of a fixed-incline slider (the tapered wedge), Couette shear;
* rough contact: the Greenwood-Williamson (1966) asperity pressure and real-area fraction for
  Gaussian summit heights, the Patir-Cheng (1978) average gap and pressure-flow factor;
* rubber friction's pressure dependence mu ~ p^(-n) (Schallamach 1952: n = 1/3 for one
  Hertzian contact, n = 0 for many asperities);
* the film model composed from them (state: the average gap h under the sole), with its
  parameters packed in one float vector (``FILM_PARAM_NAMES``), as the plant will pack them.

Units SI: m, s, N, Pa, Pa s. ``h`` is always a film thickness (> 0), ``d`` a separation of
the mean planes (may be negative: the rubber pressed into the floor's roughness).
"""

import math

import numpy as np
from numba import njit

# ------------------------------------------------------------------ contaminant viscosity


@njit(cache=True)
def glycerol_solution_viscosity(mass_fraction, temperature_c):
    """Cheng (2008) glycerol-water viscosity: mu = mu_g exp(ln(mu_w / mu_g) alpha) (Pa s), with
    mu_w = 1.790 exp((-1230 - T) T / (36100 + 360 T)), mu_g = 12100 exp((-1233 + T) T / (9900 + 70 T))
    (mPa s, T in C), alpha = 1 - c + a b c (1 - c) / (a c + b (1 - c)), a = 0.705 - 0.0017 T,
    b = (4.9 + 0.036 T) a^2.5 (c: glycerol mass fraction)."""
    T = temperature_c
    c = mass_fraction
    mu_w = 1.790 * math.exp((-1230.0 - T) * T / (36100.0 + 360.0 * T))
    mu_g = 12100.0 * math.exp((-1233.0 + T) * T / (9900.0 + 70.0 * T))
    a = 0.705 - 0.0017 * T
    b = (4.9 + 0.036 * T) * a**2.5
    den = a * c + b * (1.0 - c)
    alpha = 1.0 - c + (a * b * c * (1.0 - c) / den if den > 0.0 else 0.0)
    return 1e-3 * mu_g * math.exp(math.log(mu_w / mu_g) * alpha)


@njit(cache=True)
def arrhenius_viscosity(mu_ref, t_ref_c, t_c, activation_energy):
    """Arrhenius temperature law of a liquid's viscosity: mu = mu_ref exp(E_a/R (1/T - 1/T_ref)) (Pa s)."""
    R = 8.314462618
    return mu_ref * math.exp(
        activation_energy / R * (1.0 / (t_c + 273.15) - 1.0 / (t_ref_c + 273.15))
    )


# ------------------------------------------------------------------ Reynolds: squeeze films


@njit(cache=True)
def couette_shear_stress(mu_f, v, h):
    """Newton's law of viscosity for plane Couette flow: tau = mu_f v / h (Pa)."""
    if h <= 0.0:
        return math.inf
    return mu_f * v / h


@njit(cache=True)
def squeeze_film_load_disc(mu_f, radius, h, hdot):
    """Stefan/Reynolds squeeze film of a disc: W = -3 pi mu_f R^4 (dh/dt) / (2 h^3) (N)."""
    return -3.0 * math.pi * mu_f * radius**4 * hdot / (2.0 * h**3)


@njit(cache=True)
def squeeze_film_rate_disc(load, mu_f, radius, h):
    """Stefan/Reynolds squeeze film of a disc under load W: dh/dt = -2 W h^3 / (3 pi mu_f R^4)."""
    return -2.0 * load * h**3 / (3.0 * math.pi * mu_f * radius**4)


@njit(cache=True)
def squeeze_time_disc(load, mu_f, radius, h0, h1):
    """Time to squeeze a disc's film from h0 to h1 under a constant load (integral of the rate):
    t = 3 pi mu_f R^4 / (4 W) (1/h1^2 - 1/h0^2) (s)."""
    return 3.0 * math.pi * mu_f * radius**4 / (4.0 * load) * (1.0 / h1**2 - 1.0 / h0**2)


@njit(cache=True)
def rectangle_squeeze_factor(length, width):
    """Parallel rectangular plate a x b (a <= b) relative to the infinitely long strip:
    f = 1 - 192 a / (pi^5 b) sum_(n odd) tanh(n pi b / 2a) / n^5 (Poisson problem, exact)."""
    a = min(length, width)
    b = max(length, width)
    s = 0.0
    for k in range(12):
        n = 2.0 * k + 1.0
        s += math.tanh(n * math.pi * b / (2.0 * a)) / n**5
    return 1.0 - 192.0 * a / (math.pi**5 * b) * s


# f(1) = 0.4217, a square plate (the plain-Python series: no compilation at import)
SQUARE_SQUEEZE_FACTOR = rectangle_squeeze_factor.py_func(1.0, 1.0)


@njit(cache=True)
def squeeze_film_load_rectangle(mu_f, length, width, h, hdot):
    """Reynolds squeeze film of a parallel a x b plate (a <= b):
    W = -f(a/b) mu_f b a^3 (dh/dt) / h^3 (N); f = 1 for the infinitely long strip."""
    a = min(length, width)
    b = max(length, width)
    return -rectangle_squeeze_factor(a, b) * mu_f * b * a**3 * hdot / h**3


# ------------------------------------------------------------------ Reynolds: the wedge


@njit(cache=True)
def wedge_load_coefficient(K):
    """Fixed-incline slider load factor [ln(1+K) - 2K/(2+K)] / K^2 (K = inlet/outlet - 1);
    series K/12 - K^2/8 + 11 K^3/80 near K = 0 (parallel plates carry no load)."""
    if K <= 0.0:
        return 0.0
    if K < 1e-3:
        return K / 12.0 - K * K / 8.0 + 11.0 * K**3 / 80.0
    return (math.log(1.0 + K) - 2.0 * K / (2.0 + K)) / (K * K)


@njit(cache=True)
def wedge_friction_coefficient(K):
    """Fixed-incline slider drag factor on the flat runner [4 ln(1+K) - 6K/(2+K)] / K;
    1 at K = 0 (plain Couette), series 1 - K/2 + 7 K^2/12 near it."""
    if K <= 0.0:
        return 1.0
    if K < 1e-3:
        return 1.0 - K / 2.0 + 7.0 * K * K / 12.0
    return (4.0 * math.log(1.0 + K) - 6.0 * K / (2.0 + K)) / K


@njit(cache=True)
def hydrodynamic_lift(mu_f, v, length, width, h, K):
    """Load of an infinitely wide fixed-incline slider (Reynolds; outlet film h, inlet (1+K) h):
    W = 6 mu_f |v| B L^2 [ln(1+K) - 2K/(2+K)] / (K^2 h^2) (N)."""
    return 6.0 * mu_f * abs(v) * width * length * length * wedge_load_coefficient(K) / (h * h)


@njit(cache=True)
def slider_friction_force(mu_f, v, length, width, h, K):
    """Viscous drag of the fixed-incline slider on the flat runner (the floor; its reaction acts
    on the sole): F = mu_f |v| B L [4 ln(1+K) - 6K/(2+K)] / (K h) (N, magnitude)."""
    return mu_f * abs(v) * width * length * wedge_friction_coefficient(K) / h


@njit(cache=True)
def slider_peak_pressure(mu_f, v, length, h, K):
    """Peak film pressure of the fixed-incline slider: 3 mu_f |v| L K / (2 h^2 (1+K)(2+K)) (Pa)."""
    return 3.0 * mu_f * abs(v) * length * K / (2.0 * h * h * (1.0 + K) * (2.0 + K))


# ------------------------------------------------------------------ rough surfaces


@njit(cache=True)
def composite_roughness(sigma_shoe, sigma_floor):
    """Composite RMS roughness of two surfaces: sigma = sqrt(sigma_1^2 + sigma_2^2) (m)."""
    return math.sqrt(sigma_shoe * sigma_shoe + sigma_floor * sigma_floor)


@njit(cache=True)
def film_parameter(h, sigma_shoe, sigma_floor):
    """Film parameter Lambda = h / sqrt(sigma_1^2 + sigma_2^2) (> 3: full film; < 1: boundary)."""
    return h / composite_roughness(sigma_shoe, sigma_floor)


@njit(cache=True)
def normal_pdf(x):
    """Standard normal density phi(x) = exp(-x^2/2) / sqrt(2 pi)."""
    return math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


@njit(cache=True)
def gaussian_height_integral_0(x):
    """Greenwood-Williamson F_0(x) = int_x^inf phi(s) ds = erfc(x / sqrt 2) / 2."""
    return 0.5 * math.erfc(x / math.sqrt(2.0))


@njit(cache=True)
def gaussian_height_integral_1(x):
    """Greenwood-Williamson F_1(x) = int_x^inf (s - x) phi(s) ds = phi(x) - x F_0(x)."""
    return normal_pdf(x) - x * gaussian_height_integral_0(x)


def _f32_table(lo, hi, n):
    """F_3/2 on a grid through the parabolic cylinder function (Gradshteyn-Ryzhik 3.462.1):
    int_0^inf u^n exp(-(u + x)^2 / 2) du = Gamma(n+1) exp(-x^2/4) D_(-n-1)(x)."""
    from scipy.special import gamma, pbdv

    x = np.linspace(lo, hi, n)
    d, _ = pbdv(-2.5, x)
    return np.ascontiguousarray(gamma(2.5) * np.exp(-0.25 * x * x) * d / math.sqrt(2.0 * math.pi))


_F32_LO = -10.0
_F32_HI = 10.0
_F32_N = 8001
_F32_STEP = (_F32_HI - _F32_LO) / (_F32_N - 1)
_F32 = _f32_table(_F32_LO, _F32_HI, _F32_N)


@njit(cache=True)
def gaussian_height_integral_32(x):
    """Greenwood-Williamson F_3/2(x) = int_x^inf (s - x)^(3/2) phi(s) ds (table, 2.5e-3 step;
    x < -10: (-x)^(3/2) (1 + 3 / (8 x^2)); x > 10: 0)."""
    if x >= _F32_HI:
        return 0.0
    if x <= _F32_LO:
        return (-x) ** 1.5 * (1.0 + 3.0 / (8.0 * x * x))
    s = (x - _F32_LO) / _F32_STEP
    i = int(s)
    if i >= _F32_N - 1:
        i = _F32_N - 2
    a = s - i
    return _F32[i] * (1.0 - a) + _F32[i + 1] * a


@njit(cache=True)
def greenwood_williamson_pressure(d, sigma, e_star, eta_beta_sigma, sigma_over_beta):
    """Greenwood-Williamson (1966) asperity pressure at mean-plane separation d:
    p = (4/3) (eta beta sigma) E* sqrt(sigma/beta) F_3/2(d/sigma) (Pa)."""
    return (
        4.0
        / 3.0
        * eta_beta_sigma
        * e_star
        * math.sqrt(sigma_over_beta)
        * gaussian_height_integral_32(d / sigma)
    )


@njit(cache=True)
def greenwood_williamson_area_fraction(d, sigma, eta_beta_sigma):
    """Greenwood-Williamson (1966) contact area fraction: A_r / A_n = pi (eta beta sigma) F_1(d/sigma)."""
    return math.pi * eta_beta_sigma * gaussian_height_integral_1(d / sigma)


@njit(cache=True)
def average_gap(d, sigma):
    """Patir-Cheng (1978) average gap of Gaussian heights at separation d:
    h_T = sigma [phi(d/sigma) + (d/sigma) Phi(d/sigma)] = sigma F_1(-d/sigma) (m)."""
    return sigma * gaussian_height_integral_1(-d / sigma)


@njit(cache=True)
def separation_from_gap(h, sigma):
    """The mean-plane separation d whose average gap is h (inverse of ``average_gap``, Newton
    on dh_T/dd = Phi(d/sigma), safeguarded by bisection)."""
    if h >= 8.0 * sigma:
        return h  # h_T = d to within 1e-16 sigma there
    lo = -12.0 * sigma
    hi = h
    d = h - sigma * normal_pdf(h / sigma) if h > sigma else 0.5 * (lo + hi)
    for _ in range(60):
        f = average_gap(d, sigma) - h
        if f > 0.0:
            hi = d
        else:
            lo = d
        slope = 1.0 - gaussian_height_integral_0(d / sigma)  # Phi(d/sigma)
        step = f / slope if slope > 1e-300 else 0.0
        dn = d - step
        if not (lo < dn < hi):
            dn = 0.5 * (lo + hi)
        if abs(dn - d) <= 1e-12 * sigma:
            return dn
        d = dn
    return d


@njit(cache=True)
def patir_cheng_flow_factor(lam):
    """Patir-Cheng (1978) pressure-flow factor, isotropic roughness: phi_x = 1 - 0.9 exp(-0.56 Lambda)
    (fitted for Lambda > 0.5; held at its Lambda = 0.5 value below)."""
    lam = max(lam, 0.5)
    return 1.0 - 0.9 * math.exp(-0.56 * lam)


@njit(cache=True)
def rubber_pressure_coefficient(mu_ref, p, p_ref, exponent):
    """Rubber friction's load dependence mu = mu_ref (p / p_ref)^(-n) (Schallamach 1952: n = 1/3
    for one Hertzian contact; n = 0: Amontons, many asperities)."""
    if exponent == 0.0 or p <= 0.0 or p_ref <= 0.0:
        return mu_ref
    return mu_ref * (p / p_ref) ** (-exponent)


# ------------------------------------------------------------------ the composed film model
# State: d, the separation of the mean planes of sole and floor roughness (m); the film
# thickness (average gap, the fluid volume per land area) is h = average_gap(d, sigma).
# One float vector holds a floor-contaminant-footwear combination (floors.py packs it).
FILM_PARAM_NAMES = [
    "mu_f",  # contaminant viscosity, Pa s; <= 0: dry floor (Coulomb, no film)
    "sigma",  # composite RMS roughness of sole and floor, m
    "e_star",  # contact modulus of the outsole rubber E / (1 - nu^2), Pa
    "eta_beta_sigma",  # Greenwood-Williamson roughness product eta beta sigma (-)
    "sigma_over_beta",  # RMS roughness over asperity tip radius (-)
    "n_pads",  # number of identical contact pads (tread blocks, or 1 flat region)
    "pad_length",  # pad length along the slip, m
    "pad_width",  # pad width across the slip, m
    "inclination",  # pad angle to the floor, rad: wedge K = alpha L / h (0: flat pads, no lift)
    "h_supply",  # contaminant layer depth on the floor: the film's upper bound, m
    "mu_s_b",  # boundary (asperity) static coefficient with this contaminant
    "mu_k_b",  # boundary (asperity) kinetic coefficient with this contaminant
    "p_ref",  # nominal pressure at which mu_s_b, mu_k_b hold, Pa
    "pressure_exponent",  # n of mu ~ p^(-n); 0: pressure independent
    "flow_factor",  # 1: Patir-Cheng pressure-flow factor on, 0: smooth-film flow
    "channel_depth",  # flow thickness floor in units of sigma (valleys stay open), -
    "drainage_length",  # side of the square cells the squeeze film drains from, m
]
FI = {n: i for i, n in enumerate(FILM_PARAM_NAMES)}
N_FILM_PARAMS = len(FILM_PARAM_NAMES)
(
    F_MU,
    F_SIGMA,
    F_ESTAR,
    F_EBS,
    F_SOB,
    F_NPADS,
    F_LEN,
    F_WID,
    F_INCL,
    F_HSUP,
    F_MUS,
    F_MUK,
    F_PREF,
    F_PEXP,
    F_FLOW,
    F_CHAN,
    F_DRAIN,
) = range(N_FILM_PARAMS)


@njit(cache=True)
def land_area(fp):
    """Nominal contact (land) area of the pads: n B L (m^2)."""
    return fp[F_NPADS] * fp[F_LEN] * fp[F_WID]


@njit(cache=True)
def film_thickness(d, fp):
    """The film thickness (average gap, Patir-Cheng) at separation d (m)."""
    return average_gap(d, fp[F_SIGMA])


@njit(cache=True)
def supply_separation(fp):
    """The separation at which the film fills the contaminant layer, h(d) = h_supply (m)."""
    return separation_from_gap(fp[F_HSUP], fp[F_SIGMA])


@njit(cache=True)
def asperity_load(d, fp):
    """Load the asperities carry at separation d: W_a = A_land p_GW(d) (Greenwood-Williamson) (N)."""
    return land_area(fp) * greenwood_williamson_pressure(
        d, fp[F_SIGMA], fp[F_ESTAR], fp[F_EBS], fp[F_SOB]
    )


@njit(cache=True)
def pad_convergence(inclination, length, h):
    """Convergence of a pad inclined by alpha over its length L at outlet film h: K = alpha L / h."""
    if inclination <= 0.0:
        return 0.0
    return inclination * length / h


@njit(cache=True)
def lift_film_thickness(d, fp):
    """The wedge's outlet film: h(d), held at channel_depth x sigma once the asperities touch (m)."""
    h = film_thickness(d, fp)
    hm = fp[F_CHAN] * fp[F_SIGMA]
    return max(hm, h)


@njit(cache=True)
def film_lift(d, v, fp):
    """Hydrodynamic lift of all pads at sliding speed v: n x the slider load at the outlet film (N)."""
    if fp[F_INCL] <= 0.0:
        return 0.0  # flat pads: parallel plates carry no load (wedge_load_coefficient(0) = 0)
    h = lift_film_thickness(d, fp)
    K = pad_convergence(fp[F_INCL], fp[F_LEN], h)
    return fp[F_NPADS] * hydrodynamic_lift(fp[F_MU], v, fp[F_LEN], fp[F_WID], h, K)


@njit(cache=True)
def film_peak_pressure(d, v, fp):
    """Peak hydrodynamic pressure of the wedge at the outlet film (slider_peak_pressure) (Pa)."""
    h = lift_film_thickness(d, fp)
    K = pad_convergence(fp[F_INCL], fp[F_LEN], h)
    return slider_peak_pressure(fp[F_MU], v, fp[F_LEN], h, K)


@njit(cache=True)
def flow_conductance(d, fp):
    """phi_x d^3 of the averaged Reynolds pressure flow (Patir-Cheng 1978), d and phi_x held at
    channel_depth x sigma below it (the valleys drain the film until the contact percolates) (m^3)."""
    sigma = fp[F_SIGMA]
    dm = fp[F_CHAN] * sigma
    d = max(d, dm)
    q = d * d * d
    if fp[F_FLOW] > 0.5:
        q *= patir_cheng_flow_factor(d / sigma)
    return q


@njit(cache=True)
def squeeze_coefficient(fp):
    """C0 of the land's squeeze film, W_sq = C0 (-dh/dt) / (phi_x d^3): the land drains in square
    cells of side l (rectangle squeeze, a = b = l), A_land / l^2 of them: f(1) mu_f A_land l^2 (N s m)."""
    ell = fp[F_DRAIN]
    return SQUARE_SQUEEZE_FACTOR * fp[F_MU] * land_area(fp) * ell * ell


@njit(cache=True)
def film_separation_rate(d, load, v, fp):
    """dd/dt under the sole: the squeeze film carries what asperities and lift do not,
    N = W_a(d) + W_lift + C0 (-dh/dt) / (phi_x d^3), dh/dt = Phi(d/sigma) dd/dt, and the film
    stays within the contaminant layer (m/s)."""
    if fp[F_MU] <= 0.0:
        return 0.0
    excess = load - asperity_load(d, fp) - film_lift(d, v, fp)
    hdot = -excess * flow_conductance(d, fp) / squeeze_coefficient(fp)
    if hdot > 0.0 and film_thickness(d, fp) >= fp[F_HSUP]:
        return 0.0
    dhdd = 1.0 - gaussian_height_integral_0(d / fp[F_SIGMA])  # Phi(d/sigma)
    dhdd = max(dhdd, 1e-300)
    return hdot / dhdd


@njit(cache=True)
def film_rate(d, load, v, fp):
    """dh/dt of the film thickness (average gap) under the sole (film_separation_rate) (m/s)."""
    return film_separation_rate(d, load, v, fp) * (
        1.0 - gaussian_height_integral_0(d / fp[F_SIGMA])
    )


@njit(cache=True)
def asperity_share(d, load, fp):
    """The part of the normal load the asperities carry, min(W_a(d), N): the fluid cannot pull
    the surfaces together (cavitation, p >= 0); dry floor: all of N (N)."""
    if load <= 0.0:
        return 0.0
    if fp[F_MU] <= 0.0:
        return load
    w = asperity_load(d, fp)
    return min(load, w)


@njit(cache=True)
def film_load_share(d, load, fp):
    """Fraction of the normal load the contaminant carries, 1 - min(W_a, N) / N (0 on a dry floor)."""
    if load <= 0.0:
        return 0.0
    return 1.0 - asperity_share(d, load, fp) / load


@njit(cache=True)
def boundary_coefficient(w_asp, mu_ref, fp):
    """The asperities' coefficient at their nominal pressure W_a / A_land (rubber_pressure_coefficient)."""
    return rubber_pressure_coefficient(mu_ref, w_asp / land_area(fp), fp[F_PREF], fp[F_PEXP])


@njit(cache=True)
def film_drag_coefficient(d, fp):
    """Viscous drag of the film per unit sliding speed: the slider drag at the wet part's mean
    gap, on the wet part (fraction Phi(Lambda), mean gap h / Phi): n F_slider(h, |v| = 1) Phi^2
    (N s/m)."""
    if fp[F_MU] <= 0.0:
        return 0.0
    h = film_thickness(d, fp)
    K = pad_convergence(fp[F_INCL], fp[F_LEN], h)
    wet = 1.0 - gaussian_height_integral_0(d / fp[F_SIGMA])
    return (
        fp[F_NPADS] * slider_friction_force(fp[F_MU], 1.0, fp[F_LEN], fp[F_WID], h, K) * wet * wet
    )


@njit(cache=True)
def film_shear_force(d, v, fp):
    """Viscous drag of the film at sliding speed v: film_drag_coefficient x |v| (Couette-type
    shear, linear in the speed at a given film) (N)."""
    return film_drag_coefficient(d, fp) * abs(v)


@njit(cache=True)
def sliding_friction_from_film(w_asp, drag, load, v, fp):
    """Sliding friction magnitude at a film whose asperities carry up to w_asp and whose drag
    coefficient is ``drag``: F = mu_k,b(p_a) min(W_a, N) + drag |v|; dry floor: mu_k N (N)."""
    if load <= 0.0:
        return 0.0
    w = min(load, w_asp) if fp[F_MU] > 0.0 else load
    return boundary_coefficient(w, fp[F_MUK], fp) * w + drag * abs(v)


@njit(cache=True)
def static_capacity_from_film(w_asp, load, fp):
    """Static friction limit at a film whose asperities carry up to w_asp: mu_s,b(p_a) min(W_a, N)
    (a Newtonian film holds no shear at rest); dry floor: mu_s N (N)."""
    if load <= 0.0:
        return 0.0
    w = min(load, w_asp) if fp[F_MU] > 0.0 else load
    return boundary_coefficient(w, fp[F_MUS], fp) * w


@njit(cache=True)
def mixed_friction_force(d, load, v, fp):
    """Sliding friction magnitude: boundary friction on the asperities' load plus the film's
    shear, F = mu_k,b(p_a) min(W_a, N) + F_film; dry floor: mu_k N (Coulomb) (N)."""
    if load <= 0.0:
        return 0.0
    w_asp = asperity_load(d, fp) if fp[F_MU] > 0.0 else load
    return sliding_friction_from_film(w_asp, film_drag_coefficient(d, fp), load, v, fp)


@njit(cache=True)
def static_friction_capacity(d, load, fp):
    """Largest friction a stuck sole holds: mu_s,b(p_a) min(W_a, N), a Newtonian film carries no
    shear at rest; dry floor: mu_s N (N)."""
    if load <= 0.0:
        return 0.0
    w_asp = asperity_load(d, fp) if fp[F_MU] > 0.0 else load
    return static_capacity_from_film(w_asp, load, fp)


@njit(cache=True)
def steady_separation(load, v, fp):
    """The separation at which asperities and lift carry the load, N = W_a(d) + W_lift(d, v)
    (the squeeze has run out), by bisection; the supply's if even that carries it (m)."""
    if fp[F_MU] <= 0.0:
        return 0.0
    hi = supply_separation(fp)
    if asperity_load(hi, fp) + film_lift(hi, v, fp) >= load:
        return hi
    lo = -100.0 * fp[F_SIGMA]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if asperity_load(mid, fp) + film_lift(mid, v, fp) > load:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-9 * fp[F_SIGMA]:
            break
    return 0.5 * (lo + hi)


@njit(cache=True)
def mixed_friction_coefficient(load, v, fp):
    """Steady sliding coefficient F / N at the steady film (mixed lubrication: film shear when
    Lambda >> 3, boundary friction as Lambda -> 0); dry floor: mu_k."""
    if load <= 0.0:
        return 0.0
    if fp[F_MU] <= 0.0:
        return fp[F_MUK]
    d = steady_separation(load, v, fp)
    return mixed_friction_force(d, load, v, fp) / load


@njit(cache=True)
def film_implicit_step(d0, load, v, fp, dt):
    """Backward Euler step of the film, d = d0 + dt f(d) with f = film_separation_rate (stiff in
    deep asperity contact): g(d) = d - d0 - dt f(d) = 0 by a Newton step on a finite-difference
    slope from d0, then secant steps, bisection whenever an iterate leaves the bracket
    [-100 sigma, supply separation] (m)."""
    if fp[F_MU] <= 0.0 or dt <= 0.0:
        return d0
    sigma = fp[F_SIGMA]
    a = -100.0 * sigma
    b = supply_separation(fp)
    d0 = min(d0, b)
    tol = 1e-9 * sigma
    g = -dt * film_separation_rate(d0, load, v, fp)  # g(d0); g increases with d
    if abs(g) < tol:
        return d0
    if g > 0.0:
        b = d0  # the film thins
    else:
        if b - d0 - dt * film_separation_rate(b, load, v, fp) <= 0.0:
            return b  # it refills up to the layer within the step
        a = d0
    step = 1e-6 * sigma
    slope = (step - dt * film_separation_rate(d0 + step, load, v, fp) - g) / step
    d = d0
    for _ in range(100):
        dn = d - g / slope if slope > 0.0 else 0.5 * (a + b)
        if not (a < dn < b):
            dn = 0.5 * (a + b)
        if abs(dn - d) < tol:
            return dn
        gn = dn - d0 - dt * film_separation_rate(dn, load, v, fp)
        if abs(gn) < tol:
            return dn
        if gn > 0.0:
            b = dn
        else:
            a = dn
        slope = (gn - g) / (dn - d)
        d = dn
        g = gn
    return d


@njit(cache=True)
def squeeze_out_time(load, v, fp, share, t_max, dt):
    """Time after a constant load N lands on the full contaminant layer until the fluid carries
    less than ``share`` of it (film_implicit_step at step dt); t_max if it never does (s)."""
    d = supply_separation(fp)
    t = 0.0
    while t < t_max:
        d = film_implicit_step(d, load, v, fp, dt)
        t += dt
        if film_load_share(d, load, fp) < share:
            return t
    return t_max
