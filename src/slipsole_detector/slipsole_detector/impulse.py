"""Friction-impulse analysis of one valve actuation (thesis eq. 1.1-1.5, 4.2-4.3, Fig. 4.15-4.18).

ROS-free core of the ``impulse_monitor`` node: plain Python + numpy, SI units
(s, N, kg, m, m/s). It sees only what a real sole publishes: the ground-reaction
wrench (normal force F_N, horizontal force F_h), optionally a rig's force plate
and load cell (fed in as the same two forces), and the detector's estimated slip
velocity. It never sees simulator ground truth and must never import slipsole_sim.

Conventions
-----------
* Friction is a magnitude here: F_f = mu F_N (eq. 1.3 without the sgn(v_x),
  which the errata restore as F_f = -mu F_N sgn(v)). The impulse of a signed
  friction trace is integrated as given (eq. 1.5).
* Integrals are trapezoid integrals of the piecewise-linear interpolant of the
  samples, so window limits that fall between samples are interpolated.
* Bad input (NaN/inf, mismatched lengths, non-increasing time, non-positive
  mass) raises ``ValueError`` naming the argument. Results that do not exist in
  the trace (no impact, never stops) are ``None`` or NaN, never an exception.

Definitions chosen (the thesis does not pin them down)
------------------------------------------------------
* Windows (eq. 4.3): with s = F_N - W and a hysteresis band h (default 5 % of W),
  the fall is confirmed at the first sample at/after the actuation with s < -h
  that stays s < 0 for ``min_dip`` s; t1 is the preceding downward crossing of
  s = 0 (clamped to the actuation time). The impact is confirmed at the first
  later sample with s > +h that stays s > 0 for ``min_pulse`` s; t2 is the
  preceding upward crossing of s = 0. The pulse ends at the first downward
  crossing of s = 0 after t2 after which s stays below +h for ``min_release``
  s; that crossing is t3. A confirmation needs the whole duration inside the
  trace.
* Baselines (eq. 4.3): 'thesis' integrates mu F_N itself (loss = mu int_t1^t2 F_N,
  gain = mu int_t2^t3 F_N); 'weight' integrates the friction relative to the
  weight-only friction mu W (loss = mu int_t1^t2 (W - F_N), gain =
  mu int_t2^t3 (F_N - W)). Both: net = gain - loss.
* Stopping: the first time at/after t_ref where |v| crosses below v_stop and
  stays below for ``hold`` s (interpolated crossing); distances are path
  lengths int |v| dt.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from slipsole_common import schema
from slipsole_common.jsonutil import jsonable as _jsonable
from slipsole_common.schema import ParameterError, param

__all__ = [
    "BASELINES",
    "DEFAULT_MIN_NORMAL",
    "D_CRIT",
    "V_CRIT",
    "FrictionImpulseMonitor",
    "ImpulseBalance",
    "ImpulseConfig",
    "ImpulseNodeConfig",
    "ImpulseReport",
    "ImpulseWindows",
    "SlipSeverity",
    "Stopping",
    "coefficient_of_friction",
    "friction_impulse",
    "impulse_windows",
    "net_momentum_change",
    "peak_slip_velocity",
    "required_cof",
    "slip_distance",
    "slip_onset",
    "slip_severity",
    "stopping_time_and_distance",
    "velocity_change",
]

#: N; below this normal force a force ratio is not computed (NaN). The thesis'
#: inverted eq. 4.2 divided by a near-zero load-cell force; the corrected
#: mu = F_f / F_N divides by F_N, which is near zero in the free fall.
DEFAULT_MIN_NORMAL = 10.0
#: m/s; dangerous slip velocity (Strandberg and Lanshammar).
V_CRIT = 0.5
#: m; dangerous slip distance (Strandberg and Lanshammar).
D_CRIT = 0.10
#: Eq. 4.3 baselines, see ``net_momentum_change``.
BASELINES = ("thesis", "weight")


# --------------------------------------------------------------------------
# validation and numerics helpers
# --------------------------------------------------------------------------


def _array(name, x, *, allow_scalar=False):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if a.ndim == 0 and allow_scalar:
        pass
    elif a.ndim != 1:
        raise ValueError(f"{name}: must be a 1-D array, got shape {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        raise ValueError(f"{name}: contains NaN or inf (first at index {i})")
    return a


def _time(name, t, min_len=2):
    a = _array(name, t)
    if a.size < min_len:
        raise ValueError(f"{name}: needs at least {min_len} samples, got {a.size}")
    bad = np.flatnonzero(np.diff(a) <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name}: must be strictly increasing, but {name}[{i + 1}] = "
            f"{a[i + 1]!r} <= {name}[{i}] = {a[i]!r}"
        )
    return a


def _same_length(tname, t, **arrays):
    for name, a in arrays.items():
        if a.ndim == 1 and a.size != t.size:
            raise ValueError(f"{name}: length {a.size} does not match {tname} length {t.size}")


def _scalar(name, x, *, positive=False, nonneg=False):
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a real number, got {x!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v!r}")
    if positive and v <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {v!r}")
    if nonneg and v < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {v!r}")
    return v


def _instant(name, x, t, default):
    """A time inside the trace t (default when x is None)."""
    if x is None:
        return float(default)
    v = _scalar(name, x)
    if not t[0] <= v <= t[-1]:
        raise ValueError(f"{name}: {v!r} is outside the trace [{t[0]!r}, {t[-1]!r}]")
    return v


def _span(t, t_from, t_to, names=("t_onset", "t_end")):
    a = _instant(names[0], t_from, t, t[0])
    b = _instant(names[1], t_to, t, t[-1])
    if b < a:
        raise ValueError(f"{names[1]}: {b!r} is before {names[0]} {a!r}")
    return a, b


def _integral(t, y, a, b):
    """Trapezoid integral of the linear interpolant of y(t) over [a, b], t[0] <= a <= b <= t[-1]."""
    if b <= a:
        return 0.0
    i = int(np.searchsorted(t, a, side="right"))
    j = int(np.searchsorted(t, b, side="left"))
    tt = np.concatenate(([a], t[i:j], [b]))
    yy = np.concatenate(([np.interp(a, t, y)], y[i:j], [np.interp(b, t, y)]))
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)))


def _crossing(t, s, j, level=0.0):
    """Time where the segment from sample j to j + 1 of s crosses level (linear)."""
    s0, s1 = s[j], s[j + 1]
    if s1 == s0:
        return float(t[j])
    return float(t[j] + (level - s0) / (s1 - s0) * (t[j + 1] - t[j]))


def _confirm(t, trigger, stay, start, duration):
    """First i >= start with trigger[i] and stay[k] for every t[i] <= t[k] <= t[i] + duration.

    The whole duration must lie inside the trace; None when no sample confirms.
    """
    cands = np.flatnonzero(trigger[start:]) + start
    k = 0
    while k < cands.size:
        i = int(cands[k])
        t_need = t[i] + duration
        if t_need > t[-1]:
            return None
        j = int(np.searchsorted(t, t_need, side="right"))
        bad = np.flatnonzero(~stay[i:j])
        if bad.size == 0:
            return i
        k = int(np.searchsorted(cands, i + int(bad[0]), side="right"))
    return None


def _finite_or_none(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# --------------------------------------------------------------------------
# force ratios: eq. 4.2 (corrected) and the required COF
# --------------------------------------------------------------------------


def _force_ratio(tangential, normal, min_normal, names):
    f = _array(names[0], tangential, allow_scalar=True)
    n = _array(names[1], normal, allow_scalar=True)
    if f.ndim == 1 and n.ndim == 1 and f.size != n.size:
        raise ValueError(f"{names[0]}: length {f.size} does not match {names[1]} length {n.size}")
    floor = _scalar("min_normal", min_normal, positive=True)
    f, n = np.broadcast_arrays(f, n)
    out = np.full(n.shape, np.nan)
    ok = n >= floor
    out[ok] = np.abs(f[ok]) / n[ok]
    return out if out.ndim else float(out)


def coefficient_of_friction(friction, normal, min_normal=DEFAULT_MIN_NORMAL):
    """Coefficient of friction mu = |F_f| / F_N, eq. 4.2 as corrected (printed inverted).

    ``friction`` and ``normal`` are arrays of equal length (or scalars, broadcast);
    NaN where F_N < ``min_normal`` (N), which avoids the divide-by-near-zero
    the thesis hit. While the sole slides this is the available (kinetic) COF.
    """
    return _force_ratio(friction, normal, min_normal, ("friction", "normal"))


def required_cof(horizontal, normal, min_normal=DEFAULT_MIN_NORMAL):
    """Required COF RCOF = |F_h| / F_N, the ratio needed to prevent slip (Fig. 4.16).

    ``horizontal`` may be a scalar demand: Fig. 4.16 compares RCOF with actuation,
    required_cof(F_h_steady, F_N(t)), with RCOF estimated without it,
    required_cof(F_h_steady, W). NaN where F_N < ``min_normal`` (N).
    """
    return _force_ratio(horizontal, normal, min_normal, ("horizontal", "normal"))


# --------------------------------------------------------------------------
# impulse and velocity change: eq. 1.2-1.5
# --------------------------------------------------------------------------


def friction_impulse(t, friction, t1=None, t2=None):
    """Friction impulse int_{t1}^{t2} F_f dt in N s (trapezoid), the left side of eq. 1.2/1.4.

    ``friction`` is signed as given; t1, t2 default to the trace ends and may fall
    between samples (interpolated).
    """
    t = _time("t", t)
    f = _array("friction", friction)
    _same_length("t", t, friction=f)
    a, b = _span(t, t1, t2, names=("t1", "t2"))
    return _integral(t, f, a, b)


def velocity_change(t, friction, mass, t1=None, t2=None):
    """Velocity change dv = (1 / M1) int_{t1}^{t2} F_f dt in m/s, eq. 1.5 (trapezoid)."""
    m = _scalar("mass", mass, positive=True)
    return friction_impulse(t, friction, t1, t2) / m


# --------------------------------------------------------------------------
# eq. 4.3 windows and the net momentum change
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ImpulseWindows:
    """Eq. 4.3 windows (s): loss over [t1, t2], gain over [t2, t3]; None where not found."""

    t_start: float
    t1: float | None
    t2: float | None
    t3: float | None
    t_peak: float | None
    peak_normal: float | None
    weight: float
    band: float

    @property
    def has_fall(self):
        return self.t1 is not None

    @property
    def has_impact(self):
        return self.t2 is not None

    @property
    def complete(self):
        return self.t1 is not None and self.t2 is not None and self.t3 is not None

    def to_dict(self):
        return _jsonable(asdict(self))


def impulse_windows(
    t,
    normal,
    weight,
    t_start=None,
    *,
    band=None,
    min_dip=0.005,
    min_pulse=0.005,
    min_release=0.005,
    t_end=None,
):
    """Locate the eq. 4.3 windows t1 (fall start), t2 (impact), t3 (end of first pulse) in F_N(t).

    With s = F_N - weight and hysteresis band h (``band`` N, default 5 % of the
    weight), searching from ``t_start`` (the actuation time; default the trace
    start) up to ``t_end`` (default the trace end):

    * fall: first sample with s < -h that keeps s < 0 for ``min_dip`` s;
      t1 = the preceding downward crossing of s = 0, clamped to >= t_start
      (t1 = t_start when F_N is already below the weight at actuation);
    * impact: first later sample with s > +h that keeps s > 0 for ``min_pulse``
      s; t2 = the preceding upward crossing of s = 0;
    * end of the first pulse: first downward crossing of s = 0 after t2 after
      which s stays below +h for ``min_release`` s; t3 = that crossing. A brief
      dip below the weight inside the pulse (shorter than ``min_release``)
      does not end it.

    Crossings are linearly interpolated; a confirmation needs its whole
    duration inside the trace. Missing phases give None fields, not errors.
    """
    t = _time("t", t)
    n = _array("normal", normal)
    _same_length("t", t, normal=n)
    w = _scalar("weight", weight, positive=True)
    h = 0.05 * w if band is None else _scalar("band", band, nonneg=True)
    d_dip = _scalar("min_dip", min_dip, nonneg=True)
    d_pulse = _scalar("min_pulse", min_pulse, nonneg=True)
    d_release = _scalar("min_release", min_release, nonneg=True)
    ts = _instant("t_start", t_start, t, t[0])
    if t_end is not None:
        te = _instant("t_end", t_end, t, t[-1])
        if te <= ts:
            raise ValueError(f"t_end: {te!r} must be after t_start {ts!r}")
        keep = int(np.searchsorted(t, te, side="right"))
        t, n = t[:keep], n[:keep]

    none = ImpulseWindows(ts, None, None, None, None, None, w, h)
    if t.size < 2:
        return none
    s = n - w
    eps = 1e-9 * w  # float round-off: a sample this close to the weight counts as on it
    i0 = int(np.searchsorted(t, ts, side="left"))  # first sample at/after t_start
    i_lo = max(int(np.searchsorted(t, ts, side="right")) - 1, 0)  # last sample at/before it

    i_fall = _confirm(t, s < -h, s < 0.0, i0, d_dip)
    if i_fall is None:
        return none
    above = np.flatnonzero(s[i_lo:i_fall] >= -eps)
    if above.size:
        t1 = max(ts, _crossing(t, s, i_lo + int(above[-1])))
    else:
        t1 = ts

    i_imp = _confirm(t, s > h, s > 0.0, i_fall + 1, d_pulse)
    if i_imp is None:
        return ImpulseWindows(ts, t1, None, None, None, None, w, h)
    j2 = i_fall + int(np.flatnonzero(s[i_fall:i_imp] <= eps)[-1])
    t2 = _crossing(t, s, j2)

    # candidates: first sample below the weight after a sample at/above it
    falls = np.zeros_like(s, dtype=bool)
    falls[1:] = (s[1:] < -eps) & (s[:-1] >= -eps)
    i_end = _confirm(t, falls, s < h, i_imp + 1, d_release)
    last = t.size if i_end is None else i_end
    k = j2 + 1 + int(np.argmax(n[j2 + 1 : last]))
    t_peak, peak = float(t[k]), float(n[k])
    t3 = None if i_end is None else _crossing(t, s, i_end - 1)
    return ImpulseWindows(ts, t1, t2, t3, t_peak, peak, w, h)


@dataclass(frozen=True)
class ImpulseBalance:
    """Eq. 4.3 balance: loss, gain (N s), net momentum (kg m/s) and velocity (m/s) change."""

    baseline: str
    loss: float | None
    gain: float | None
    net_momentum_change: float | None
    net_velocity_change: float | None
    mass: float
    weight: float
    windows: ImpulseWindows

    def to_dict(self):
        return _jsonable(asdict(self))


def net_momentum_change(t, normal, mu, mass, weight, windows=None, baseline="thesis"):
    """Net momentum change dp = int_{t2}^{t3} F_f dt - int_{t1}^{t2} F_f dt, F_f = mu F_N, eq. 4.3.

    Two baselines for what "friction lost / gained" means:

    * ``baseline='thesis'`` -- eq. 4.3 literally, integrals of mu F_N itself:
      loss = mu int_{t1}^{t2} F_N dt, gain = mu int_{t2}^{t3} F_N dt. This is what
      reproduces the thesis' 13.4 kg m/s (0.33 m/s) for the 40.6 kg drop mass.
    * ``baseline='weight'`` -- relative to the friction the weight alone would
      give (mu W): loss = mu int_{t1}^{t2} (W - F_N) dt (the friction deficit in
      the fall), gain = mu int_{t2}^{t3} (F_N - W) dt (the surplus in the pulse);
      net = mu int_{t1}^{t3} (F_N - W) dt. It is insensitive to where exactly
      t1, t2, t3 sit, since its integrand is zero there. With constant mu it
      equals mu times the vertical momentum change of the falling mass between
      t1 and t3.

    Both: net = gain - loss, net_velocity_change = net / mass. ``mu`` is a scalar
    or an array like ``normal``; ``windows`` come from ``impulse_windows``
    (computed from the trace start when None). A missing window gives None
    fields.
    """
    t = _time("t", t)
    n = _array("normal", normal)
    _same_length("t", t, normal=n)
    mu_a = _array("mu", mu, allow_scalar=True)
    _same_length("t", t, mu=mu_a)
    if np.any(mu_a < 0.0):
        raise ValueError("mu: must be >= 0")
    m = _scalar("mass", mass, positive=True)
    w = _scalar("weight", weight, positive=True)
    if baseline not in BASELINES:
        raise ValueError(f"baseline: must be one of {BASELINES}, got {baseline!r}")
    if windows is None:
        windows = impulse_windows(t, n, w)
    elif not isinstance(windows, ImpulseWindows):
        raise ValueError(f"windows: must be an ImpulseWindows, got {type(windows).__name__}")
    for name in ("t1", "t2", "t3"):
        value = getattr(windows, name)
        if value is not None and not t[0] <= value <= t[-1]:
            raise ValueError(
                f"windows: {name} = {value!r} is outside the trace [{t[0]!r}, {t[-1]!r}]"
            )

    if baseline == "thesis":
        y_loss = y_gain = mu_a * n
    else:
        y_gain = mu_a * (n - w)
        y_loss = -y_gain
    y_loss = np.broadcast_to(y_loss, t.shape)
    y_gain = np.broadcast_to(y_gain, t.shape)
    t1, t2, t3 = windows.t1, windows.t2, windows.t3
    loss = _integral(t, y_loss, t1, t2) if t1 is not None and t2 is not None else None
    gain = _integral(t, y_gain, t2, t3) if t2 is not None and t3 is not None else None
    net = gain - loss if loss is not None and gain is not None else None
    dv = net / m if net is not None else None
    return ImpulseBalance(baseline, loss, gain, net, dv, m, w, windows)


# --------------------------------------------------------------------------
# slip kinematics from the detector's velocity estimate
# --------------------------------------------------------------------------


class Stopping(NamedTuple):
    """Stopping time (s, from t_ref) and distance (m, path length); NaN if it never stops."""

    stopping_time: float
    stopping_distance: float


def stopping_time_and_distance(t, velocity, t_ref, v_stop=0.01, hold=0.02):
    """Time from t_ref until |v| < v_stop for good (held hold s), and int |v| dt over it.

    The stop instant is the interpolated crossing of |v| = ``v_stop`` (m/s)
    (t_ref itself if |v(t_ref)| < v_stop); every sample within ``hold`` s after
    it must stay below v_stop and the hold must fit in the trace. The distance
    is the path length int_{t_ref}^{t_stop} |v| dt. Never stopping within the
    trace gives (NaN, NaN). The stop is detected v_stop / deceleration after
    the true zero crossing (about 4 ms at 0.25 g with the default).
    """
    t = _time("t", t)
    v = _array("velocity", velocity)
    _same_length("t", t, velocity=v)
    tr = _instant("t_ref", t_ref, t, t[0])
    vs = _scalar("v_stop", v_stop, positive=True)
    hd = _scalar("hold", hold, nonneg=True)
    speed = np.abs(v)
    below = speed < vs
    i_ref = int(np.searchsorted(t, tr, side="left"))
    # candidate stops: the sample at/after t_ref if already below, then each fresh drop below
    starts = np.flatnonzero(below[i_ref:]) + i_ref
    if starts.size:
        fresh = np.ones(starts.size, dtype=bool)
        inner = starts > i_ref
        fresh[inner] = ~below[starts[inner] - 1]
        starts = starts[fresh]
    for k_start in starts:
        k = int(k_start)
        if k >= 1 and not below[k - 1]:
            tc = max(tr, _crossing(t, speed, k - 1, level=vs))
        else:
            tc = tr
        if tc + hd > t[-1]:
            break
        j = int(np.searchsorted(t, tc + hd, side="right"))
        if below[k:j].all():
            return Stopping(tc - tr, _integral(t, speed, tr, tc))
    return Stopping(math.nan, math.nan)


def peak_slip_velocity(t, velocity, t_onset=None, t_end=None):
    """Peak slip speed max |v| in m/s over [t_onset, t_end] (interpolated at the ends)."""
    t = _time("t", t)
    v = _array("velocity", velocity)
    _same_length("t", t, velocity=v)
    a, b = _span(t, t_onset, t_end)
    inside = np.abs(v[(t >= a) & (t <= b)])
    ends = np.abs(np.interp([a, b], t, v))
    return float(max(inside.max(initial=0.0), ends.max()))


def slip_distance(t, velocity, t_onset=None, t_end=None):
    """Slip distance int_{t_onset}^{t_end} |v| dt in m (path length, trapezoid)."""
    t = _time("t", t)
    v = _array("velocity", velocity)
    _same_length("t", t, velocity=v)
    a, b = _span(t, t_onset, t_end)
    return _integral(t, np.abs(v), a, b)


def slip_onset(t, velocity, t_actuation, v_onset=0.01):
    """Slip onset in s: the last upward crossing of |v| = v_onset at or before t_actuation.

    When |v| never rises through v_onset before t_actuation: the trace start if
    the slip was already under way there (|v(t[0])| >= v_onset), else t_actuation.
    """
    t = _time("t", t)
    v = _array("velocity", velocity)
    _same_length("t", t, velocity=v)
    ta = _instant("t_actuation", t_actuation, t, t[-1])
    vo = _scalar("v_onset", v_onset, positive=True)
    speed = np.abs(v)
    # segments j -> j + 1 that start at or before t_actuation and rise through v_onset
    stop = min(int(np.searchsorted(t, ta, side="right")), t.size - 1)
    rises = np.flatnonzero((speed[1 : stop + 1] >= vo) & (speed[:stop] < vo))
    for j in rises[::-1]:
        tc = _crossing(t, speed, int(j), level=vo)
        if tc <= ta:
            return tc
    return float(t[0]) if speed[0] >= vo else ta


@dataclass(frozen=True)
class SlipSeverity:
    """Slip severity after Strandberg and Lanshammar: dangerous above 0.5 m/s or beyond 10 cm."""

    dangerous: bool
    too_fast: bool
    too_far: bool
    reasons: tuple[str, ...]
    peak_velocity: float
    distance: float
    v_crit: float
    d_crit: float


def slip_severity(peak_velocity, distance, v_crit=V_CRIT, d_crit=D_CRIT):
    """Dangerous slip: |peak velocity| > v_crit (0.5 m/s) or distance > d_crit (0.10 m)."""
    pv = abs(_scalar("peak_velocity", peak_velocity))
    d = _scalar("distance", distance, nonneg=True)
    vc = _scalar("v_crit", v_crit, positive=True)
    dc = _scalar("d_crit", d_crit, positive=True)
    too_fast = pv > vc
    too_far = d > dc
    reasons = []
    if too_fast:
        reasons.append(f"peak slip velocity {pv:.3f} m/s > {vc:g} m/s")
    if too_far:
        reasons.append(f"slip distance {d:.3f} m > {dc:g} m")
    return SlipSeverity(too_fast or too_far, too_fast, too_far, tuple(reasons), pv, d, vc, dc)


# --------------------------------------------------------------------------
# incremental accumulator for the impulse_monitor node
# --------------------------------------------------------------------------


@dataclass
class ImpulseReport:
    """Per-actuation friction-impulse report (SI; NaN where not measurable, stamps in s)."""

    actuation_stamp: float
    impact_stamp: float | None
    cof_peak: float
    required_cof_peak: float
    impulse_loss: float
    impulse_gain: float
    net_momentum_change: float
    net_velocity_change: float
    stopping_time: float
    stopping_distance: float
    peak_slip_velocity: float
    slip_distance: float
    dangerous: bool
    detail: str
    baseline: str
    weight: float | None
    weight_estimated: bool
    fall_stamp: float | None
    pulse_end_stamp: float | None
    slip_onset_stamp: float | None
    stop_reference_stamp: float | None
    severity_reasons: tuple[str, ...]

    def to_dict(self):
        """JSON-safe dict (NaN -> None)."""
        return _jsonable(asdict(self))


_NAN = math.nan
_STOP_REFERENCES = ("onset", "actuation", "impact")


@dataclass
class ImpulseConfig:
    """The friction-impulse analysis (the impulse_monitor node's parameters, and evaluate's).

    ``report_delay`` is the report window's end after the actuation: 0.6 s covers the
    prototype's 400 ms deflation (thesis R2), the impact and the stop after it (R5: 23-31 ms)
    within one stance (0.6-0.7 s), so the live node reports before the step ends; evaluate
    uses the same value, so its reports are the live graph's.
    """

    mass: float = param(
        70.0, unit="kg", lo=0.1, hi=1000.0, desc="mass whose velocity change is reported (eq. 1.5)"
    )
    mu: float = param(0.25, lo=0.0, hi=5.0, desc="friction coefficient for F_f = mu F_N")
    weight: float = param(
        0.0,
        unit="N",
        lo=0.0,
        hi=20000.0,
        desc="body weight for eq. 4.3; 0 = median F_N over pre_window before the actuation",
    )
    baseline: str = param(
        "thesis",
        choices=BASELINES,
        desc="eq. 4.3 baseline: 'thesis' (mu F_N) or 'weight' (mu (F_N - W))",
    )
    report_delay: float = param(
        0.6,
        unit="s",
        lo=0.01,
        hi=30.0,
        desc="after the actuation: the report window ends (and the "
        "report is computed) at min(t_a + report_delay, next "
        "actuation)",
    )
    pre_window: float = param(
        0.3, unit="s", lo=0.001, hi=30.0, desc="data before the actuation kept in the window"
    )
    band: float = param(
        -1.0,
        unit="N",
        lo=-1.0,
        hi=20000.0,
        desc="hysteresis band around the weight; -1 = 5 % of it",
    )
    min_dip: float = param(
        0.005, unit="s", lo=0.0, hi=1.0, desc="a fall below the weight must last this long"
    )
    min_pulse: float = param(
        0.005, unit="s", lo=0.0, hi=1.0, desc="an impact pulse must last this long"
    )
    min_release: float = param(
        0.005, unit="s", lo=0.0, hi=1.0, desc="the end of the pulse must last this long"
    )
    min_normal: float = param(
        DEFAULT_MIN_NORMAL, unit="N", lo=1e-6, hi=10000.0, desc="no force ratio below this F_N"
    )
    v_stop: float = param(
        0.01, unit="m/s", lo=1e-6, hi=10.0, desc="slip speed below which the sole has stopped"
    )
    hold: float = param(0.02, unit="s", lo=0.0, hi=10.0, desc="the stop must hold this long")
    stop_reference: str = param(
        "onset",
        choices=_STOP_REFERENCES,
        desc="stopping time and distance are measured from this event",
    )
    v_crit: float = param(
        V_CRIT,
        unit="m/s",
        lo=1e-6,
        hi=100.0,
        desc="dangerous peak slip velocity (Strandberg and Lanshammar)",
    )
    d_crit: float = param(
        D_CRIT,
        unit="m",
        lo=1e-6,
        hi=100.0,
        desc="dangerous slip distance (Strandberg and Lanshammar)",
    )
    max_history: float = param(
        60.0, unit="s", lo=1.0, hi=3600.0, desc="samples kept (>= pre_window + report_delay)"
    )

    def cross_check(self, path: str):
        if self.max_history < self.pre_window + self.report_delay:
            name = f"{path}.max_history" if path else "max_history"
            raise ParameterError(name, "must be >= pre_window + report_delay")


@dataclass
class ImpulseNodeConfig:
    """The impulse_monitor node's own parameters (besides :class:`ImpulseConfig`)."""

    use_rig_sensors: bool = param(False, desc="F_N from force_plate, F_h from load_cell (rigs)")
    sole_frame: str = param(
        "sole_link", desc="required frame_id of ground_wrench and slip_state; '' accepts any"
    )
    sensor_qos: str = param(
        "sensor_data",
        choices=("sensor_data", "reliable"),
        desc="wrench/force_plate/load_cell QoS: 'sensor_data' (best effort, "
        "depth 5) or 'reliable' (depth 1000, for replay and tests "
        "with a reliable publisher)",
    )
    report_timeout: float = param(
        1.0,
        unit="s",
        lo=0.01,
        hi=600.0,
        desc="steady clock: stalled input after which a pending "
        "report is computed with the data there is",
    )
    diagnostics_period: float = param(
        1.0, unit="s", lo=0.05, hi=60.0, desc="/diagnostics period (steady clock)"
    )
    warn_hold: float = param(
        1.0,
        unit="s",
        lo=0.0,
        hi=600.0,
        desc="steady clock: diagnostics stay WARN this long after a skipped sample",
    )


_D = ImpulseConfig()


class FrictionImpulseMonitor:
    """Incremental eq. 4.3 / eq. 1.5 accumulator: feed wrench, velocity, actuations; get reports.

    Per-sample API for the ROS node (stamps in s, forces in N, velocity in m/s):
    ``add_wrench``, ``add_velocity``, ``mark_actuation``; each returns True if
    the sample was kept. Non-finite samples are skipped and counted; a stamp not
    after the previous one of its stream is rejected and counted
    (``rejected``). ``report(k)`` recomputes actuation k with the batch
    functions of this module on the samples in [t_a - pre_window,
    min(next actuation, t_a + horizon)); ``horizon`` is ``ImpulseConfig.report_delay``
    (the defaults of the keyword arguments are those of :class:`ImpulseConfig`).

    Report definitions: weight = ``weight`` or the median F_N over the
    pre-window before the actuation (samples above ``min_normal`` only); impulse
    fields from ``net_momentum_change`` with F_f = mu F_N; cof_peak = max
    coefficient_of_friction(F_h, F_N) over the
    first impact pulse [t2, t3] (to the window end if t3 is missing);
    required_cof_peak = max required_cof(F_h, F_N) over the whole report window;
    slip onset from ``slip_onset`` with v_onset = v_stop; stopping time and
    distance from ``stopping_time_and_distance`` measured from
    ``stop_reference`` ('onset', 'actuation' or 'impact'); peak slip velocity
    and slip distance from the onset to the window end; dangerous from
    ``slip_severity`` (False with a note when no velocity is available).
    """

    def __init__(
        self,
        mass,
        mu,
        weight=None,
        *,
        baseline=_D.baseline,
        min_normal=_D.min_normal,
        pre_window=_D.pre_window,
        horizon=_D.report_delay,
        band=None,
        min_dip=_D.min_dip,
        min_pulse=_D.min_pulse,
        min_release=_D.min_release,
        v_stop=_D.v_stop,
        hold=_D.hold,
        stop_reference=_D.stop_reference,
        v_crit=_D.v_crit,
        d_crit=_D.d_crit,
        max_history=_D.max_history,
    ):
        self.mass = _scalar("mass", mass, positive=True)
        self.mu = _scalar("mu", mu, nonneg=True)
        self.weight = None if weight is None else _scalar("weight", weight, positive=True)
        if baseline not in BASELINES:
            raise ValueError(f"baseline: must be one of {BASELINES}, got {baseline!r}")
        if stop_reference not in _STOP_REFERENCES:
            raise ValueError(
                f"stop_reference: must be one of {_STOP_REFERENCES}, got {stop_reference!r}"
            )
        self.baseline = baseline
        self.stop_reference = stop_reference
        self.min_normal = _scalar("min_normal", min_normal, positive=True)
        self.pre_window = _scalar("pre_window", pre_window, positive=True)
        self.horizon = _scalar("horizon", horizon, positive=True)
        self.band = None if band is None else _scalar("band", band, nonneg=True)
        self.min_dip = _scalar("min_dip", min_dip, nonneg=True)
        self.min_pulse = _scalar("min_pulse", min_pulse, nonneg=True)
        self.min_release = _scalar("min_release", min_release, nonneg=True)
        self.v_stop = _scalar("v_stop", v_stop, positive=True)
        self.hold = _scalar("hold", hold, nonneg=True)
        self.v_crit = _scalar("v_crit", v_crit, positive=True)
        self.d_crit = _scalar("d_crit", d_crit, positive=True)
        self.max_history = _scalar("max_history", max_history, positive=True)
        if self.max_history < self.pre_window + self.horizon:
            raise ValueError("max_history: must be >= pre_window + horizon")
        self._tw, self._fn, self._fh = [], [], []
        self._tv, self._v = [], []
        self._acts = []
        self._cache = {}
        self._arrays = {}  # id(list) -> (length, first item, arrays) for _slice
        self._counts = {"wrench": 0, "velocity": 0, "actuation": 0}
        self._rejected = {
            "nan_wrench": 0,
            "out_of_order_wrench": 0,
            "nan_velocity": 0,
            "out_of_order_velocity": 0,
            "nan_actuation": 0,
            "out_of_order_actuation": 0,
        }

    @classmethod
    def from_config(cls, cfg: ImpulseConfig) -> FrictionImpulseMonitor:
        """The monitor of an :class:`ImpulseConfig` (weight 0 = estimated, band < 0 = 5 %)."""
        schema.validate(cfg)
        return cls(
            cfg.mass,
            cfg.mu,
            cfg.weight if cfg.weight > 0.0 else None,
            baseline=cfg.baseline,
            min_normal=cfg.min_normal,
            pre_window=cfg.pre_window,
            horizon=cfg.report_delay,
            band=None if cfg.band < 0.0 else cfg.band,
            min_dip=cfg.min_dip,
            min_pulse=cfg.min_pulse,
            min_release=cfg.min_release,
            v_stop=cfg.v_stop,
            hold=cfg.hold,
            stop_reference=cfg.stop_reference,
            v_crit=cfg.v_crit,
            d_crit=cfg.d_crit,
            max_history=cfg.max_history,
        )

    # ---------------------------------------------------------------- input
    @staticmethod
    def _finite(*values):
        try:
            return all(math.isfinite(float(x)) for x in values)
        except (TypeError, ValueError):
            return False

    def add_wrench(self, stamp, f_normal, f_horizontal):
        """Add one ground-reaction sample (s, N, N); False if skipped (NaN) or out of order."""
        if not self._finite(stamp, f_normal, f_horizontal):
            self._rejected["nan_wrench"] += 1
            return False
        stamp = float(stamp)
        if self._tw and stamp <= self._tw[-1]:
            self._rejected["out_of_order_wrench"] += 1
            return False
        self._tw.append(stamp)
        self._fn.append(float(f_normal))
        self._fh.append(float(f_horizontal))
        self._counts["wrench"] += 1
        self._maybe_prune()
        return True

    def add_velocity(self, stamp, v):
        """Add one detector slip-velocity estimate (s, m/s); False if NaN or out of order."""
        if not self._finite(stamp, v):
            self._rejected["nan_velocity"] += 1
            return False
        stamp = float(stamp)
        if self._tv and stamp <= self._tv[-1]:
            self._rejected["out_of_order_velocity"] += 1
            return False
        self._tv.append(stamp)
        self._v.append(float(v))
        self._counts["velocity"] += 1
        return True

    def mark_actuation(self, stamp):
        """Record a valve actuation (s); False if NaN or not after the previous actuation."""
        if not self._finite(stamp):
            self._rejected["nan_actuation"] += 1
            return False
        stamp = float(stamp)
        if self._acts and stamp <= self._acts[-1]:
            self._rejected["out_of_order_actuation"] += 1
            return False
        self._acts.append(stamp)
        self._counts["actuation"] += 1
        if len(self._acts) >= 2:
            self._cache.pop(len(self._acts) - 2, None)  # its window may have shrunk
        return True

    def _add_batch(self, stream, stamps, columns, times, lists):
        t = np.asarray(stamps, dtype=float).reshape(-1)
        cols = [np.asarray(c, dtype=float).reshape(-1) for c in columns]
        finite = np.isfinite(t)
        for c in cols:
            finite &= np.isfinite(c)
        self._rejected[f"nan_{stream}"] += int((~finite).sum())
        tf = t[finite]
        # a sample is kept if after every kept sample before it: with the running maximum of
        # the finite stamps (a rejected stamp never exceeds it) that is one vector operation
        prev = np.maximum.accumulate(np.concatenate(([times[-1] if times else -np.inf], tf)))
        keep = tf > prev[:-1]
        self._rejected[f"out_of_order_{stream}"] += int((~keep).sum())
        times.extend(tf[keep].tolist())
        for lst, c in zip(lists, cols):
            lst.extend(c[finite][keep].tolist())
        self._counts[stream] += int(keep.sum())
        return int(keep.sum())

    def add_wrench_batch(self, stamps, f_normal, f_horizontal):
        """``add_wrench`` for whole arrays (the same checks and counts); the number kept.

        For offline evaluation: the history is not pruned (the whole bag is in memory).
        """
        return self._add_batch(
            "wrench", stamps, (f_normal, f_horizontal), self._tw, (self._fn, self._fh)
        )

    def add_velocity_batch(self, stamps, v):
        """``add_velocity`` for whole arrays (the same checks and counts); the number kept."""
        return self._add_batch("velocity", stamps, (v,), self._tv, (self._v,))

    # ------------------------------------------------------------- counters
    @property
    def rejected(self):
        """Counts of skipped (NaN) and rejected (out-of-order) samples per stream."""
        return dict(self._rejected)

    @property
    def nan_count(self):
        """Number of samples skipped because a field was NaN or inf (all streams)."""
        return sum(v for k, v in self._rejected.items() if k.startswith("nan_"))

    @property
    def out_of_order_count(self):
        """Number of samples rejected because their stamp was not after the previous one."""
        return sum(v for k, v in self._rejected.items() if k.startswith("out_of_order_"))

    @property
    def actuations(self):
        return list(self._acts)

    # -------------------------------------------------------------- history
    def _maybe_prune(self):
        if len(self._tw) < 4096 or len(self._tw) % 1024:
            return
        cut = self._tw[-1] - self.max_history
        if self._tw[0] >= cut:
            return
        for k, ta in enumerate(self._acts):  # windows that would lose data are closed by now
            if k not in self._cache and ta - self.pre_window < cut:
                self._cache[k] = self._compute(k)
        for times, columns in ((self._tw, (self._fn, self._fh)), (self._tv, (self._v,))):
            m = int(np.searchsorted(times, cut, side="left"))
            if m:
                del times[:m]
                for col in columns:
                    del col[:m]

    # -------------------------------------------------------------- reports
    def _window(self, k):
        ta = self._acts[k]
        hi = ta + self.horizon
        if k + 1 < len(self._acts):
            hi = min(hi, self._acts[k + 1])
        return ta - self.pre_window, hi

    def _slice(self, times, columns, lo, hi):
        """Samples with lo <= t < hi. The lists are turned into arrays once per change of
        their length (not once per report: a long bag has many actuations)."""
        key = id(times)
        cached = self._arrays.get(key)
        if cached is None or cached[0] != len(times) or cached[1] != times[:1]:
            cached = (
                len(times),
                times[:1],
                np.asarray(times, dtype=float),
                tuple(np.asarray(c, dtype=float) for c in columns),
            )
            self._arrays[key] = cached
        t, cols = cached[2], cached[3]
        i, j = np.searchsorted(t, lo, side="left"), np.searchsorted(t, hi, side="left")
        return (t[i:j],) + tuple(c[i:j] for c in cols)

    def report(self, k=-1):
        """ImpulseReport for actuation k (default the latest); None if none was marked."""
        if not self._acts:
            return None
        if k < 0:
            k += len(self._acts)
        if not 0 <= k < len(self._acts):
            raise ValueError(f"k: no actuation {k} (have {len(self._acts)})")
        if k in self._cache:
            return self._cache[k]
        return self._compute(k)

    def reports(self):
        return [self.report(k) for k in range(len(self._acts))]

    def _compute(self, k):
        ta = self._acts[k]
        lo, hi = self._window(k)
        tw, fn, fh = self._slice(self._tw, (self._fn, self._fh), lo, hi)
        tv, v = self._slice(self._tv, (self._v,), lo, hi)
        notes = []

        weight, estimated = self.weight, False
        if weight is None:
            # loaded samples only: before an early actuation the window reaches into the
            # swing (F_N = 0), whose samples are no estimate of the weight
            stance = fn[(tw < ta) & (fn > self.min_normal)]
            if stance.size:
                weight, estimated = float(np.median(stance)), True
                notes.append(f"weight {weight:.1f} N estimated from {stance.size} stance samples")
            else:
                notes.append("no pre-actuation stance samples to estimate the weight")

        windows = balance = None
        cof_pk = rcof_pk = _NAN
        if tw.size >= 2:
            rcof = required_cof(fh, fn, self.min_normal)
            if np.isfinite(rcof).any():
                rcof_pk = float(np.nanmax(rcof))
        if tw.size >= 2 and weight is not None and tw[-1] > ta:
            start = max(ta, float(tw[0]))
            windows = impulse_windows(
                tw,
                fn,
                weight,
                start,
                band=self.band,
                min_dip=self.min_dip,
                min_pulse=self.min_pulse,
                min_release=self.min_release,
            )
            balance = net_momentum_change(
                tw, fn, self.mu, self.mass, weight, windows, self.baseline
            )
            if windows.t2 is not None:
                t3 = windows.t3 if windows.t3 is not None else float(tw[-1])
                pulse = (tw >= windows.t2) & (tw <= t3)
                cof = coefficient_of_friction(fh[pulse], fn[pulse], self.min_normal)
                if np.isfinite(cof).any():
                    cof_pk = float(np.nanmax(cof))
            if windows.t1 is None:
                notes.append("no fall below the weight after the actuation")
            elif windows.t2 is None:
                notes.append("no impact found (missing impact)")
            elif windows.t3 is None:
                notes.append("impact pulse did not end within the window")
        elif tw.size < 2:
            notes.append("fewer than 2 wrench samples in the window")

        onset = t_ref = None
        stop = Stopping(_NAN, _NAN)
        pk_v = dist = _NAN
        dangerous, reasons = False, ()
        if tv.size >= 2 and tv[0] <= ta:
            onset = slip_onset(tv, v, min(ta, float(tv[-1])), v_onset=self.v_stop)
            if self.stop_reference == "onset":
                t_ref = onset
            elif self.stop_reference == "actuation":
                t_ref = ta
            else:
                t_ref = windows.t2 if windows is not None else None
            if t_ref is not None and tv[0] <= t_ref <= tv[-1]:
                stop = stopping_time_and_distance(tv, v, t_ref, self.v_stop, self.hold)
            pk_v = peak_slip_velocity(tv, v, onset, float(tv[-1]))
            dist = slip_distance(tv, v, onset, float(tv[-1]))
            sev = slip_severity(pk_v, dist, self.v_crit, self.d_crit)
            dangerous, reasons = sev.dangerous, sev.reasons
            if math.isnan(stop.stopping_time):
                notes.append("slip did not stop within the window")
            notes.extend(reasons)
        else:
            notes.append("no velocity estimate covering the actuation; severity unknown")

        def field(name):
            if balance is None:
                return _NAN
            x = getattr(balance, name)
            return _NAN if x is None else float(x)

        return ImpulseReport(
            actuation_stamp=ta,
            impact_stamp=None if windows is None else windows.t2,
            cof_peak=cof_pk,
            required_cof_peak=rcof_pk,
            impulse_loss=field("loss"),
            impulse_gain=field("gain"),
            net_momentum_change=field("net_momentum_change"),
            net_velocity_change=field("net_velocity_change"),
            stopping_time=float(stop.stopping_time),
            stopping_distance=float(stop.stopping_distance),
            peak_slip_velocity=float(pk_v),
            slip_distance=float(dist),
            dangerous=bool(dangerous),
            detail="; ".join(notes),
            baseline=self.baseline,
            weight=weight,
            weight_estimated=estimated,
            fall_stamp=None if windows is None else windows.t1,
            pulse_end_stamp=None if windows is None else windows.t3,
            slip_onset_stamp=onset,
            stop_reference_stamp=t_ref,
            severity_reasons=tuple(reasons),
        )

    def summary(self):
        """Whole-run summary as a JSON-serialisable dict (NaN -> None)."""
        reps = self.reports()
        nets = [r.net_velocity_change for r in reps if math.isfinite(r.net_velocity_change)]
        return _jsonable(
            {
                "mass": self.mass,
                "mu": self.mu,
                "weight": self.weight,
                "baseline": self.baseline,
                "stop_reference": self.stop_reference,
                "samples": dict(self._counts),
                "rejected": dict(self._rejected),
                "nan_count": self.nan_count,
                "out_of_order_count": self.out_of_order_count,
                "actuations": len(reps),
                "impacts": sum(r.impact_stamp is not None for r in reps),
                "dangerous": sum(r.dangerous for r in reps),
                "mean_net_velocity_change": (sum(nets) / len(nets)) if nets else None,
                "reports": [r.to_dict() for r in reps],
            }
        )
