"""Stance-phase gait scenario: one walking step on the two-mass sole plant, with slip truth.

A step starts at heel strike (t = 0) and lasts one stance phase. The walker is not simulated;
the step is a set of *prescribed* inputs for the plant (``plant.Setup``), drawn per step from
the ranges in :class:`GaitParams`:

* the vertical ground reaction force GRF_z(t) of a normal step (double hump with a
  heel-strike transient),
* the anterior-posterior (AP) shear demand F_x(t) = RCOF(t) * GRF_z(t) (braking, then
  propulsion),
* the horizontal and vertical heel velocities at heel strike,
* the foot pitch angle theta(t) and the foot rolling over its rockers (``foot.py``: the IMU's
  lever-arm motion about the contact, the heel-strike impact, the centre of pressure over the
  bladder walls), for the sensors (``meta['pitch']``, ``meta['imu_lever']``,
  ``meta['wall_strain_offset']``; ``run.scenario_pitch``); not plant inputs,
* the floor's static and kinetic coefficients of friction.

Mapping onto the plant (x forward, y up; ``plant.py``):

* M1 = ``effective_mass_share`` x body mass: the inertia the sliding sole drags along (leg
  and part of the trunk). M2 = the sole bottom (``SoleParams.masses.m2``). A smaller M1 also
  means a smaller impact when the bladders are emptied (measured, valves 5x the prototype
  flow, open at 0.15 s: peak normal force 1390 N with M1 = 17.5 kg, 2780 N with 70 kg).
* Vertical: fy1(t) = -(GRF_z(t) - (m1 + m2) g) + m1 y1_ref''(t) + b_walls gap_ref'(t).
  The first term is the load itself; the inertial and wall-damping terms are a feedforward:
  y1_ref(t) is the height of M1 when the bladders carry GRF_z(t) statically (inverted
  support curve of the sole) on top of the floor contact's static penetration. The air
  bladders are a nearly undamped spring: without the feedforward M1 rings on them at ~10 Hz
  and normal_ground departs from GRF_z by up to 330 N (measured: default sole, 70 kg,
  M1 = 20 kg, no touchdown velocity; 500 N with a 0.3 m/s touchdown). With it, the
  mid-range step follows GRF_z within 85 N in the first 10 ms (touchdown impact), within
  30 N up to 100 ms and within 16 N after.
* Horizontal: fx1(t) = F_x(t), the AP shear the leg applies to the foot in a normal step
  (forward in braking, backward in propulsion). While the sole sticks, friction_ground = -fx1
  (negative = posterior, braking), so a dry-floor step reproduces the profile's RCOF. Where
  the demand exceeds mu_s N the sole slips and accelerates under fx1 - mu_k N. The demand
  during a slip is the *unchanged* normal-gait demand: an unexpected slip, with no reactive
  (balance-recovery) response, which in people starts ~150-200 ms after slip onset (Cham and
  Redfern 2001, J Biomech 34(11): 1439-1445); the model's slips are representative up to
  about then (after it, e.g. the push-off shear drives open-loop backward slides).
* Heel strike: the plant cannot hold two inertias. The floor arrests the heel's forward
  velocity v_heel at contact; in a person that velocity belongs to the foot and shank
  (``foot_mass_share`` ~6.1 % of body mass, Winter 2009), not to the much larger effective
  mass M1 that a developed slip drags. The sole therefore lands with the momentum-equivalent
  velocity vx = v_heel * m_foot / (m1 + m2): the friction impulse, force and stopping time of
  the heel-strike micro-slip are those of the foot segment, its sliding distance is
  m_foot / (m1 + m2) times smaller. Set ``foot_mass_share`` equal to ``effective_mass_share``
  to land the sole with the full heel velocity instead. The vertical heel velocity is an
  annotation only (``meta``): its consequence, the heel-strike transient, is already in
  GRF_z; the plant's own touchdown speed of M1 follows from the profile and the bladder
  compliance and is recorded as ``meta['plant_touchdown_vy1']`` (measured over 500 default
  steps: -0.30 to -0.69 m/s, median -0.46 m/s, partly outside the drawn 0.1-0.5 m/s).

Calibration (measured with the defaults, default SoleParams, seed 0; batch script not part of
the package): 500 dry-floor steps: no slips, sole displacement median 3 mm, p95 6 mm, max
10 mm, touchdown sole speed 0.04-0.29 m/s, ground normal force within 8 % BW of GRF_z after
10 ms. 100 contaminated-floor steps: all slip (99 dangerous), onset 10-30 ms after heel
strike (median 18 ms; Iraqi et al. 2018: ~20 ms), onset to 0.5 m/s median 114 ms, p95
182 ms (3 of 100 never reach it), slide within 300 ms of onset 8-28 cm (median 17 cm), peak
slip speed median 0.86 m/s (0.41-1.43). The trade-off behind the choices: landing the sole
with the full heel velocity (foot_mass_share = effective_mass_share = 0.25) gives dry-floor
slides of up to 10 cm (p95 9 cm); an effective mass of 10 % makes contaminated slips reach
0.5 m/s ~50 ms after onset with 40 cm slides in 300 ms.

Literature the numbers are based on (no access to the sources while writing this: the values
are from memory of the papers; shapes are "approximate shape after" the cited data):

* Winter DA (2009) Biomechanics and Motor Control of Human Movement, 4th ed., Wiley: normal
  walking GRF (double hump ~1.1-1.2 BW / ~0.7-0.8 BW / ~1.1 BW; braking then propulsion
  shear peaks ~0.15-0.2 BW), segment masses (foot 1.45 %, shank 4.65 %, thigh 10 % of body
  mass).
* Perry J (1992) Gait Analysis: Normal and Pathological Function, SLACK: stance ~60-62 % of
  the gait cycle, foot flat ~15 % of stance, heel rise from ~50 % of stance.
* Whittle MW (1999) Gait & Posture 10(3): 264-275: the heel-strike transient, a spike in the
  first ~10-30 ms of stance.
* Redfern MS et al. (2001) Biomechanics of slips, Ergonomics 44(13): 1138-1166; Chang WR et
  al. (2011, as named in the project brief): the required COF peaks at ~0.17-0.25 shortly
  after heel strike; slips start when the demand exceeds the available friction; the heel
  decelerates after contact and, in a slip, re-accelerates forward.
* Lockhart TE, Woldstad JC, Smith JL (2003) Ergonomics 46(12): 1136-1160: heel contact
  velocities (horizontal ~0.2-1 m/s forward), slip distance and peak sliding heel velocity.
* Strandberg L, Lanshammar H (1981) J Occupational Accidents 3: 153-162, and Cham R,
  Redfern MS (2002) Safety Science 40: 559-576: dangerous slips exceed 0.5 m/s or 10 cm; in
  slips that end in falls the heel passes 0.5 m/s within ~200 ms.
* Iraqi A, Cham R, Redfern MS, Vidic NS, Beschorner KE (2018) J Biomech (Kinematics and
  kinetics of the shoe during human slips): slip start ~20 ms after heel contact, vertical
  GRF ~27 % BW and shoe-floor angle ~22 deg at slip start.
* Leamon TB, Li KW (1990) (microslip length and the perception of slipping): slides below
  ~3 cm are common in normal gait and not perceived.
* Mariani B et al. (2010) J Biomech 43(15): 2999-3006: foot pitch at heel strike ~15-25 deg
  (toes up), at toe-off ~55-70 deg (toes down), from foot-worn inertial sensors.
* Chang WR et al. (2001) The role of friction in the measurement of slipperiness, Ergonomics
  44(13): 1217-1232 (parts 1, 2): shoe-floor COF dry ~0.4-0.6, contaminated ~0.05-0.15.

Units: SI throughout (s, m, kg, N, rad). GRF values in the profile parameters are in body
weights (BW = body mass * g) and profile times are fractions of the stance duration.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator

from slipsole_common import schema
from slipsole_common.schema import param

from . import engine as E
from . import foot as F
from .foot import FootGeometry
from .params import ParameterError, SoleParams, load_yaml
from .plant import Plant, Result, Setup

Range = tuple[float, float]  # (low, high), drawn uniformly per step; low == high: fixed

GAIT_TRUTH_VERSION = 1


# ------------------------------------------------------------------ parameters
STANCE: dict[str, Any] = dict(lo=0.0, hi=1.0, lo_open=True, unit="stance fraction")


@dataclass
class VerticalGRF:
    """Vertical GRF of one step in body weights (BW) at fractions of stance.

    Approximate shape after Winter (2009) normal-cadence walking data: a heel-strike transient
    (Whittle 1999), a first peak (weight acceptance), a mid-stance valley and a second peak
    (push-off), then unloading to zero at toe-off. The curve is a monotone piecewise-cubic
    (PCHIP) interpolant through the knots, so the peaks and the valley are exactly the drawn
    values at exactly the drawn times. The mean over stance comes out at ~0.8-0.9 BW: one
    foot's stance impulse is BW x stride time / 2, i.e. the stance mean is BW / (2 x duty
    factor) ~0.81-0.83 BW, not 1 BW.
    """

    transient_peak: Range = param(
        (0.35, 0.55), unit="BW", lo=0.0, hi=5.0, desc="heel-strike transient (Whittle 1999)"
    )
    transient_time: Range = param(
        (0.025, 0.035),
        unit="stance fraction",
        lo=0.0,
        hi=0.2,
        lo_open=True,
        desc="time of the transient (~16-25 ms)",
    )
    transient_dip: float = param(
        0.92,
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="the shoulder after the transient, x transient_peak",
    )
    first_peak: Range = param(
        (1.10, 1.20),
        unit="BW",
        lo=0.0,
        hi=5.0,
        lo_open=True,
        desc="weight acceptance (Winter 2009)",
    )
    first_peak_time: Range = param((0.20, 0.25), **STANCE, desc="time of the first peak")
    valley: Range = param(
        (0.70, 0.80),
        unit="BW",
        lo=0.0,
        hi=5.0,
        lo_open=True,
        desc="mid-stance valley; below both peaks",
    )
    valley_time: Range = param((0.45, 0.52), **STANCE, desc="time of the valley")
    second_peak: Range = param(
        (1.05, 1.15), unit="BW", lo=0.0, hi=5.0, lo_open=True, desc="push-off"
    )
    second_peak_time: Range = param((0.75, 0.80), **STANCE, desc="time of the second peak")

    def cross_check(self, path: str):
        # the shoulder after the transient sits at 1.7 x its time and must precede the first peak
        if 1.7 * self.transient_time[1] >= self.first_peak_time[0]:
            raise ParameterError(
                f"{path}.transient_time",
                "1.7 x its high value must precede vertical.first_peak_time",
            )
        _check_order(
            [
                ("transient_time", self.transient_time),
                ("first_peak_time", self.first_peak_time),
                ("valley_time", self.valley_time),
                ("second_peak_time", self.second_peak_time),
            ],
            path,
        )
        if self.valley[1] >= min(self.first_peak[0], self.second_peak[0]):
            raise ParameterError(
                f"{path}.valley", "must stay below both peaks (vertical.first_peak, second_peak)"
            )
        if self.transient_peak[1] >= self.first_peak[0]:
            raise ParameterError(f"{path}.transient_peak", "must stay below vertical.first_peak")


@dataclass
class ShearProfile:
    """AP shear demand as a required-COF curve RCOF(s) = F_x / F_z (signed: + braking).

    Approximate shape after Redfern et al. (2001) and Winter (2009): RCOF rises from 0 at heel
    strike to the braking peak shortly after heel strike, falls through zero near mid-stance
    (braking-propulsion transition) to the propulsive peak in late stance and returns to 0 at
    toe-off. F_x = RCOF * GRF_z, so the braking shear peaks at ~0.15-0.2 BW (Winter 2009).
    """

    rcof_peak: Range = param(
        (0.17, 0.25), lo=0.0, hi=2.0, desc="braking RCOF peak (Redfern 2001; Chang 2011)"
    )
    rcof_peak_time: Range = param(
        (0.08, 0.14), **STANCE, desc="time of the braking peak (~50-90 ms after heel strike)"
    )
    braking_end: Range = param((0.48, 0.55), **STANCE, desc="the braking-to-propulsion crossing")
    propulsion_rcof_peak: Range = param(
        (0.18, 0.24), lo=0.0, hi=2.0, desc="|RCOF| at the propulsive peak"
    )
    propulsion_peak_time: Range = param((0.82, 0.88), **STANCE, desc="time of the propulsive peak")

    def cross_check(self, path: str):
        _check_order(
            [
                ("rcof_peak_time", self.rcof_peak_time),
                ("braking_end", self.braking_end),
                ("propulsion_peak_time", self.propulsion_peak_time),
            ],
            path,
        )


@dataclass
class HeelStrike:
    """Heel velocities at heel contact and the segment mass the floor arrests."""

    horizontal_velocity: Range = param(
        (0.2, 1.0),
        unit="m/s",
        lo=-5.0,
        hi=5.0,
        desc="forward heel velocity at contact (Lockhart et al. 2003)",
    )
    vertical_velocity: Range = param(
        (0.1, 0.5),
        unit="m/s",
        lo=0.0,
        hi=5.0,
        desc="downward; annotation only (see the module doc)",
    )
    foot_mass_share: Range = param(
        (0.061, 0.061),
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="fraction of body mass whose forward velocity the floor "
        "arrests at heel strike: foot 1.45 % + shank 4.65 % "
        "(Winter 2009). The sole lands with v_heel * m_foot / "
        "(m1 + m2); at most effective_mass_share",
    )


@dataclass
class FootPitch:
    """Foot pitch angle theta(t) (rad, + = toes up, rotation about the plant z axis).

    Approximate shape after Mariani et al. (2010) and Perry (1992): theta falls from the
    heel-strike angle to 0 at foot flat with a half-cosine (zero rate at both ends, peak
    rate ~pi/2 theta0 / t_flat ~ 200-350 deg/s), stays 0 until heel off, then falls
    quadratically to the toe-off angle (fastest at toe-off).
    """

    heel_strike: Range = param(
        (0.2618, 0.4363), unit="rad", lo=-math.pi / 2, hi=math.pi / 2, desc="15-25 deg toes up"
    )
    foot_flat_time: Range = param((0.12, 0.18), **STANCE, desc="foot flat (~15 %)")
    heel_off_time: Range = param((0.55, 0.65), **STANCE, desc="heel off")
    toe_off: Range = param(
        (-1.1345, -0.9599),
        unit="rad",
        lo=-math.pi / 2,
        hi=math.pi / 2,
        desc="-65 to -55 deg (toes down)",
    )

    def cross_check(self, path: str):
        _check_order(
            [("foot_flat_time", self.foot_flat_time), ("heel_off_time", self.heel_off_time)], path
        )


@dataclass
class Floor:
    """Shoe-floor friction; every draw of mu_k must be <= every draw of mu_s."""

    mu_s: Range = param((0.45, 0.60), lo=0.0, hi=10.0, desc="static COF")
    mu_k: Range = param((0.35, 0.45), lo=0.0, hi=10.0, desc="kinetic COF, high <= mu_s low")

    def cross_check(self, path: str):
        if self.mu_k[1] > self.mu_s[0]:
            raise ParameterError(
                f"{path}.mu_k",
                f"kinetic COF up to {self.mu_k[1]} could exceed the static COF from {self.mu_s[0]}",
            )


def dry_floor() -> Floor:
    """Dry floor: shoe-floor COF ~0.4-0.6 (Chang et al. 2001)."""
    return Floor(mu_s=(0.45, 0.60), mu_k=(0.35, 0.45))


def contaminated_floor() -> Floor:
    """Contaminated floor (water, soap, oil on smooth flooring): COF ~0.05-0.15."""
    return Floor(mu_s=(0.09, 0.15), mu_k=(0.05, 0.09))


POSITIVE = dict(lo=0.0, lo_open=True)


@dataclass
class TruthThresholds:
    """Ground-truth definitions applied by :func:`annotate_truth` (see its docstring)."""

    contact_force: float = param(
        20.0, unit="N", **POSITIVE, desc="the sole is on the floor while normal_ground exceeds it"
    )
    settle_distance: float = param(
        0.01, unit="m", **POSITIVE, desc="a slide must continue this far after onset to count"
    )
    speed_growth: float = param(
        0.02, unit="m/s", **POSITIVE, desc="the speed rise that makes a speed minimum an onset"
    )
    slip_distance: float = param(
        0.03, unit="m", **POSITIVE, desc="slip if the slide is longer (microslips < 3 cm)"
    )
    slip_speed: float = param(
        0.2, unit="m/s", **POSITIVE, desc="or if the accelerating slide gets faster than this"
    )
    dangerous_speed: float = param(
        0.5, unit="m/s", **POSITIVE, desc="dangerous slip speed (Strandberg and Lanshammar 1981)"
    )
    dangerous_distance: float = param(
        0.10, unit="m", **POSITIVE, desc="dangerous slip distance (Strandberg and Lanshammar 1981)"
    )
    window: float = param(
        0.3, unit="s", **POSITIVE, desc="slip distance is also reported this long after onset"
    )


FLOORS = ("dry", "contaminated")


@dataclass
class GaitParams:
    """One walker on one floor: the per-step variation ranges of a stance phase."""

    body_mass: Range = param(
        (70.0, 70.0),
        unit="kg",
        lo=0.0,
        hi=500.0,
        lo_open=True,
        desc="the walker (thesis, Fig. 3.10)",
    )
    effective_mass_share: Range = param(
        (0.20, 0.30),
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="M1 as a fraction of body mass: the inertia the "
        "slipping sole drags along. Calibrated so that "
        "open-loop slips on contaminated floors resemble "
        "measured ones (module doc); between the leg's "
        "share (16 %, Winter 2009) and a third of the body",
    )
    stance_time: Range = param(
        (0.60, 0.70),
        unit="s",
        lo=0.0,
        hi=5.0,
        lo_open=True,
        desc="stance duration, normal walking speed (Perry 1992)",
    )
    duty_factor: Range = param(
        (0.60, 0.62), lo=0.5, hi=1.0, lo_open=True, desc="stance / stride; annotation (stride time)"
    )
    vertical: VerticalGRF = field(default_factory=VerticalGRF)
    shear: ShearProfile = field(default_factory=ShearProfile)
    heel: HeelStrike = field(default_factory=HeelStrike)
    pitch: FootPitch = field(default_factory=FootPitch)
    foot: FootGeometry = field(default_factory=FootGeometry)
    floor: str = param(
        "dry", choices=FLOORS, desc="which floor build_gait_setup uses: dry | contaminated"
    )
    dry_floor: Floor = field(default_factory=dry_floor)
    contaminated_floor: Floor = field(default_factory=contaminated_floor)
    truth: TruthThresholds = field(default_factory=TruthThresholds)
    table_dt: float = param(
        0.001,
        unit="s",
        lo=0.0,
        hi=0.01,
        lo_open=True,
        desc="sampling of the force and pitch tables",
    )
    duration_fraction: float = param(
        1.0, lo=0.0, hi=1.0, lo_open=True, desc="simulate this fraction of the stance"
    )

    def validate(self, path: str = "gait") -> GaitParams:
        validate_gait(self, path)
        return self

    def cross_check(self, path: str):
        # the foot segment is part of the effective mass
        if self.heel.foot_mass_share[1] > self.effective_mass_share[0] + 1e-12:
            raise ParameterError(
                f"{path}.heel.foot_mass_share",
                f"high {self.heel.foot_mass_share[1]} exceeds the effective "
                f"mass share low {self.effective_mass_share[0]}",
            )


# ------------------------------------------------------------------ validation
def _check_number(v, path, lo=None, hi=None, lo_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(path, f"must be a finite number, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ParameterError(path, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ParameterError(path, f"must be <= {hi}, got {v}")


def validate_gait(g: GaitParams, path: str = "gait") -> None:
    """Refuse impossible gait parameters with a ParameterError naming the field."""
    schema.validate(g, path)


def _check_order(items, path):
    for (na, a), (nb, b) in zip(items, items[1:]):
        if a[1] >= b[0]:
            raise ParameterError(f"{path}.{nb}", f"low {b[0]} must come after {na} high {a[1]}")
    if items[-1][1][1] >= 1.0:
        raise ParameterError(f"{path}.{items[-1][0]}", "must be before the end of stance (1)")


# ------------------------------------------------------------------ dict / YAML loading
def gait_params_from_dict(d: dict | None, path: str = "gait") -> GaitParams:
    """GaitParams from a nested mapping (e.g. the ``gait`` section of a scenario YAML).

    Every field is optional (defaults above). A range field takes a number (fixed) or a
    ``[low, high]`` pair (uniform per step). Unknown fields and impossible values raise
    ParameterError naming the field, e.g. ``gait.dry_floor.mu_k``.
    """
    return schema.from_dict(GaitParams, d, path)


BATCH_KINDS = ("normal", "slip", "mixed")


def setup_from_scenario(
    sole: SoleParams, section: dict | None, duration, seed: int, path: str = "scenario.gait"
) -> Setup:
    """One step of a scenario file of type ``gait``: the section holds GaitParams fields and
    ``step`` (the step index: the same draw as step ``step`` of ``generate_steps(seed=seed)``).

    ``duration`` None: the drawn stance (times ``duration_fraction``). The sole pitch goes to
    ``meta['pitch']`` in the sensors' (ROS) convention: positive = toes down, so the gait's
    toes-up heel-strike angle is negated.
    """
    section = dict(section or {})
    step = section.pop("step", 0)
    if isinstance(step, bool) or not isinstance(step, int) or step < 0:
        raise ParameterError(f"{path}.step", f"must be a non-negative integer, got {step!r}")
    gait = gait_params_from_dict(section, path)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(step,)))
    setup = build_gait_setup(
        gait, sole, rng, floor=gait.floor, meta={"seed": seed, "step_index": step}
    )
    if duration is not None:
        setup.duration = float(duration)
    return setup


def load_gait_scenario(path) -> dict:
    """Read a gait scenario YAML: ``{gait: {...}, batch: {n, kind, seed, slip_fraction}}``.

    Returns ``{'gait': GaitParams, 'batch': {...}}``; the batch defaults are n=100,
    kind='mixed', seed=0, slip_fraction=0.5. Errors name the field (``gait.stance_time``,
    ``batch.kind``...).
    """
    doc = load_yaml(path)
    if isinstance(doc, dict) and isinstance(doc.get("scenario"), dict):
        # a scenario file of type gait: its gait and batch sections
        sc = doc["scenario"]
        gsec = dict(sc.get("gait") or {})
        gsec.pop("step", None)
        doc = {"gait": gsec, **({"batch": sc["batch"]} if "batch" in sc else {})}
    if not isinstance(doc, dict):
        raise ParameterError(str(path), "expected a mapping with a 'gait' section")
    unknown = set(doc) - {"gait", "batch"}
    if unknown:
        raise ParameterError(sorted(unknown)[0], "unknown section; known: batch, gait")
    if "gait" not in doc:
        raise ParameterError(str(path), "expected a top-level 'gait' mapping")
    gait = gait_params_from_dict(doc["gait"], "gait")
    batch = {"n": 100, "kind": "mixed", "seed": 0, "slip_fraction": 0.5}
    b = doc.get("batch") or {}
    if not isinstance(b, dict):
        raise ParameterError("batch", f"expected a mapping, got {type(b).__name__}")
    for key, value in b.items():
        if key not in batch:
            raise ParameterError(
                f"batch.{key}", f"unknown field; known: {', '.join(sorted(batch))}"
            )
        batch[key] = value
    if isinstance(batch["n"], bool) or not isinstance(batch["n"], int) or batch["n"] < 0:
        raise ParameterError("batch.n", f"must be a non-negative integer, got {batch['n']!r}")
    if batch["kind"] not in BATCH_KINDS:
        raise ParameterError(
            "batch.kind",
            f"unknown kind {batch['kind']!r}; expected one of {', '.join(BATCH_KINDS)}",
        )
    if isinstance(batch["seed"], bool) or not isinstance(batch["seed"], int) or batch["seed"] < 0:
        raise ParameterError("batch.seed", f"must be a non-negative integer, got {batch['seed']!r}")
    _check_number(batch["slip_fraction"], "batch.slip_fraction", 0.0, 1.0)
    return {"gait": gait, "batch": batch}


# ------------------------------------------------------------------ profiles
def _draw(r: Range, rng) -> float:
    lo, hi = r
    if hi <= lo or rng is None:
        return 0.5 * (lo + hi)
    return float(rng.uniform(lo, hi))


def grf_interpolant(draw: dict) -> PchipInterpolator:
    """GRF_z(s) in BW at stance fraction s from the drawn knot values (see VerticalGRF)."""
    tt, tp = draw["transient_time"], draw["transient_peak"]
    s = [
        0.0,
        tt,
        1.7 * tt,
        draw["first_peak_time"],
        draw["valley_time"],
        draw["second_peak_time"],
        1.0,
    ]
    f = [
        0.0,
        tp,
        draw["transient_dip"] * tp,
        draw["first_peak"],
        draw["valley"],
        draw["second_peak"],
        0.0,
    ]
    return PchipInterpolator(s, f)


def rcof_interpolant(draw: dict) -> PchipInterpolator:
    """Signed RCOF(s) (+ braking) at stance fraction s from the drawn knots (ShearProfile)."""
    s = [0.0, draw["rcof_peak_time"], draw["braking_end"], draw["propulsion_peak_time"], 1.0]
    r = [0.0, draw["rcof_peak"], 0.0, -draw["propulsion_rcof_peak"], 0.0]
    return PchipInterpolator(s, r)


def pitch_profile(s: np.ndarray, draw: dict) -> np.ndarray:
    """Foot pitch theta(s) in rad (FootPitch)."""
    th0, sff = draw["pitch_heel_strike"], draw["foot_flat_time"]
    sho, thto = draw["heel_off_time"], draw["pitch_toe_off"]
    out = np.zeros_like(s)
    a = s < sff
    out[a] = th0 * 0.5 * (1.0 + np.cos(np.pi * s[a] / sff))
    b = s > sho
    out[b] = thto * ((s[b] - sho) / (1.0 - sho)) ** 2
    return out


def draw_step(gait: GaitParams, rng, floor: str | None = None) -> dict:
    """Draw one step's values from the ranges (rng None: the mid-range values).

    The draw order is fixed, so a seeded Generator gives the same step every time.
    """
    floor = gait.floor if floor is None else floor
    if floor not in FLOORS:
        raise ParameterError(
            "floor", f"unknown floor {floor!r}; expected one of {', '.join(FLOORS)}"
        )
    v, sh, h, p = gait.vertical, gait.shear, gait.heel, gait.pitch
    d: dict[str, Any] = {}
    d["body_mass"] = _draw(gait.body_mass, rng)
    d["effective_mass_share"] = _draw(gait.effective_mass_share, rng)
    d["stance_time"] = _draw(gait.stance_time, rng)
    d["duty_factor"] = _draw(gait.duty_factor, rng)
    for name in (
        "transient_peak",
        "transient_time",
        "first_peak",
        "first_peak_time",
        "valley",
        "valley_time",
        "second_peak",
        "second_peak_time",
    ):
        d[name] = _draw(getattr(v, name), rng)
    d["transient_dip"] = v.transient_dip
    for name in (
        "rcof_peak",
        "rcof_peak_time",
        "braking_end",
        "propulsion_rcof_peak",
        "propulsion_peak_time",
    ):
        d[name] = _draw(getattr(sh, name), rng)
    d["heel_velocity_x"] = _draw(h.horizontal_velocity, rng)
    d["heel_velocity_y"] = -_draw(h.vertical_velocity, rng)  # plant y up: downward < 0
    d["foot_mass_share"] = _draw(h.foot_mass_share, rng)
    d["pitch_heel_strike"] = _draw(p.heel_strike, rng)
    d["foot_flat_time"] = _draw(p.foot_flat_time, rng)
    d["heel_off_time"] = _draw(p.heel_off_time, rng)
    d["pitch_toe_off"] = _draw(p.toe_off, rng)
    f = gait.dry_floor if floor == "dry" else gait.contaminated_floor
    d["floor"] = floor
    d["mu_s"] = _draw(f.mu_s, rng)
    d["mu_k"] = min(_draw(f.mu_k, rng), d["mu_s"])
    # drawn after the rest: adding them left every earlier draw of a seeded step unchanged
    ft = gait.foot
    d["heel_pivot_x"] = _draw(ft.heel_pivot_x, rng)
    d["forefoot_pivot_x"] = _draw(ft.forefoot_pivot_x, rng)
    d["toe_off_cop_x"] = _draw(ft.toe_off_cop_x, rng)
    d["impact_duration"] = _draw(ft.impact_duration, rng)
    d["imu_x"] = ft.imu_x
    d["imu_z"] = ft.imu_z
    return d


def step_profiles(draw: dict, gravity: float = 9.80665, dt: float = 0.001) -> dict:
    """Tables of one drawn step on a grid of spacing ~dt over the stance.

    Returns t (s), grf_z (N), shear (N, + = forward on the foot = braking demand), rcof (signed)
    and theta (rad).
    """
    T = draw["stance_time"]
    n = max(int(math.ceil(T / dt)), 8)
    t = np.linspace(0.0, T, n + 1)
    s = t / T
    bw = draw["body_mass"] * gravity
    fz = np.maximum(grf_interpolant(draw)(s), 0.0) * bw
    r = rcof_interpolant(draw)(s)
    return {
        "t": t,
        "s": s,
        "grf_z": fz,
        "shear": r * fz,
        "rcof": r,
        "theta": pitch_profile(s, draw),
        "body_weight": bw,
    }


# ------------------------------------------------------------------ plant mapping
_SUPPORT_CACHE: dict = {}


def _support_curve(sole: SoleParams):
    """(load, gap) of the sole's static vertical support, load increasing (cached)."""
    key = repr((sole.geometry, sole.walls, sole.air, sole.inner_contact))
    hit = _SUPPORT_CACHE.get(key)
    if hit is not None:
        return hit
    probe = copy.deepcopy(sole)
    plant = Plant(Setup(probe, 0.0))
    H = sole.geometry.bladder_height
    gaps = np.linspace(max(sole.geometry.min_gap, 0.02 * H), 1.2 * H, 600)
    load = np.array([plant.vertical_support(float(x)) for x in gaps])
    # keep the strictly decreasing part (support falls as the gap opens)
    order = np.argsort(load)
    load, gaps = load[order], gaps[order]
    keep = np.concatenate([[True], np.diff(load) > 0])
    curve = (load[keep], gaps[keep])
    if len(_SUPPORT_CACHE) > 32:
        _SUPPORT_CACHE.clear()
    _SUPPORT_CACHE[key] = curve
    return curve


def _wall_damping(sole: SoleParams) -> float:
    P = E.pack_params(sole)
    if sole.walls.model == "post_buckled":
        return sole.geometry.n_inner_walls * P[E.P_B_AX]
    if sole.walls.model == "linear":
        return P[E.P_B_LIN]
    return 0.0


def build_gait_setup(
    gait: GaitParams,
    sole: SoleParams,
    rng,
    *,
    floor: str | None = None,
    name: str = "",
    meta: dict | None = None,
) -> Setup:
    """One stance phase on the plant with per-step random variation drawn from ``rng``.

    ``rng`` is a numpy Generator (None: the mid-range step). ``floor`` overrides
    ``gait.floor`` ('dry' | 'contaminated'). ``sole`` is copied; its M1 becomes the effective
    mass and its ground friction the drawn floor. The step's drawn values, the nominal
    tables and the truth thresholds are in ``setup.meta`` (see :func:`annotate_truth`).
    """
    if sole.masses.single_mass:
        raise ParameterError("sole.masses.single_mass", "the gait scenario needs both masses")
    gait.validate("gait")
    d = draw_step(gait, rng, floor)
    p = copy.deepcopy(sole)
    g = p.environment.gravity
    m2 = p.masses.m2
    m1 = d["effective_mass_share"] * d["body_mass"]
    p.masses.m1 = m1
    p.ground_friction.mu_s = d["mu_s"]
    p.ground_friction.mu_k = d["mu_k"]
    p.validate("sole")

    # fine grid for the feedforward derivatives, table every table_dt
    fine = step_profiles(d, g, gait.table_dt / 4.0)
    t = fine["t"]
    fz = fine["grf_z"]
    # M2 follows the floor contact's static penetration (~0.6 mm at 0.4 BW, ~1 mm at 1 BW).
    # The Hertz law K d^n has an infinite rate at zero load; the reference uses it offset by
    # a 20 N preload, (F + F0)^(1/n) - F0^(1/n), which keeps the M1 feedforward finite.
    c = p.ground_contact
    f0 = 20.0
    y2 = -(
        ((fz + f0) / c.stiffness) ** (1.0 / c.exponent) - (f0 / c.stiffness) ** (1.0 / c.exponent)
    )
    f_bl = fz - m2 * g  # load the bladders carry
    load, gaps = _support_curve(p)
    if f_bl.max() > load[-1]:
        raise ParameterError(
            "gait.body_mass",
            f"peak load {f_bl.max():.0f} N exceeds what "
            f"the sole's bladders carry ({load[-1]:.0f} N)",
        )
    gap = np.interp(f_bl, load, gaps)
    y1 = y2 + gap
    v1 = np.gradient(y1, t, edge_order=2)
    a1 = np.gradient(v1, t, edge_order=2)
    b = _wall_damping(p)
    fy1 = -(fz - (m1 + m2) * g) + m1 * a1 + b * np.gradient(gap, t)
    fx1 = fine["shear"]
    sel = np.arange(0, len(t), 4)
    if sel[-1] != len(t) - 1:
        sel = np.append(sel, len(t) - 1)
    zero = np.zeros(len(sel))
    forces = np.column_stack([t[sel], fx1[sel], fy1[sel], zero, zero])

    m_foot = d["foot_mass_share"] * d["body_mass"]
    vx = d["heel_velocity_x"] * min(1.0, m_foot / (m1 + m2))

    # the foot rolling over its rockers (foot.py): the IMU's motion relative to the contact
    # point, from the heel's arrival velocity relative to the plant's landing contact
    kin = F.imu_kinematics(
        t, d, d["imu_x"], d["imu_z"], v0=(d["heel_velocity_x"] - vx, d["heel_velocity_y"])
    )
    # the load's centre of pressure and each inner wall's strain offset from the mean wall:
    # wall i carries the share w_i of the load; its static strain is the sole's at n w_i
    # times the load (the support curve), the mean wall's that at the load itself
    s_fine = fine["s"]
    cop = F.cop_position(s_fine, d)
    nw = p.geometry.n_inner_walls
    shares = F.wall_load_shares(cop, F.wall_positions(p.geometry.sole_length, nw))
    H = p.geometry.bladder_height
    f_pos = np.maximum(f_bl, 0.0)
    gap_walls = np.interp(nw * shares * f_pos[:, None], load, gaps)
    strain_offset = (gap_walls - gap[:, None]) / H
    initial = {
        "vx1": vx,
        "vx2": vx,
        "vy1": float(v1[0]),
        "vy2": float(np.gradient(y2, t, edge_order=2)[0]),
        "y1": float(gap[0]),
        "y2": 0.0,
    }
    tab = {k: (v[sel] if isinstance(v, np.ndarray) else v) for k, v in fine.items()}
    info = dict(d)
    info.update(
        {
            "scenario": "gait",
            "truth_version": GAIT_TRUTH_VERSION,
            "kind": "slip" if d["floor"] == "contaminated" else "normal",
            "body_weight": tab["body_weight"],
            "effective_mass": m1,
            "foot_mass": m_foot,
            "stride_time": d["stance_time"] / d["duty_factor"],
            "plant_touchdown_vx": vx,
            "plant_touchdown_vy1": float(v1[0]),
            "truth": dataclasses.asdict(gait.truth),
            "tables": {
                "grf": np.column_stack([tab["t"], tab["grf_z"], tab["shear"]]),  # t, Fz, Fx (N)
                "rcof": np.column_stack([tab["t"], tab["rcof"]]),
                "pitch": np.column_stack([tab["t"], tab["theta"]]),  # t, theta (rad)
                # t, theta, omega, alpha, r_x, r_y, v_x, v_y, a_x, a_y: the IMU relative to
                # the contact point (floor frame, x forward, y up; rad, m, s)
                "imu": np.column_stack(
                    [t, kin["theta"], kin["omega"], kin["alpha"], kin["r"], kin["v"], kin["a"]]
                )[sel],
                "cop": np.column_stack([t, cop, shares])[sel],  # t, x_cop (m), wall shares
            },
            # the sensors' inputs (sensors.FootMotion, run.scenario_pitch): pitch in the
            # sensors' (ROS) convention, + = toes down; the IMU's acceleration relative to the
            # contact (floor frame); each inner wall's axial strain offset (m/m)
            "pitch": np.column_stack([tab["t"], -tab["theta"]]),
        }
    )
    if gait.foot.rolling:
        info["imu_lever"] = np.column_stack([t, kin["a"]])[sel]
        info["wall_strain_offset"] = np.column_stack([t, strain_offset])[sel]
    if meta:
        info.update(meta)
    return Setup(
        params=p,
        duration=d["stance_time"] * gait.duration_fraction,
        forces=forces,
        initial=initial,
        equilibrium=False,
        name=name or f"gait-{d['floor']}",
        meta=info,
    )


def generate_steps(
    n: int,
    kind: str = "mixed",
    seed: int = 0,
    *,
    gait: GaitParams | None = None,
    sole: SoleParams | None = None,
    slip_fraction: float = 0.5,
):
    """Yield ``n`` independent steps (Setup) for batch runs.

    kind: 'normal' (the dry floor), 'slip' (the contaminated floor) or 'mixed' (contaminated
    with probability ``slip_fraction``). Step i draws from its own stream
    ``SeedSequence(seed, spawn_key=(i,))``, so it is the same whatever n is.
    """
    if kind not in BATCH_KINDS:
        raise ParameterError(
            "kind", f"unknown kind {kind!r}; expected one of {', '.join(BATCH_KINDS)}"
        )
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ParameterError("n", f"must be a non-negative integer, got {n!r}")
    _check_number(slip_fraction, "slip_fraction", 0.0, 1.0)
    gait = (gait or GaitParams()).validate("gait")
    sole = sole or SoleParams()
    for i in range(n):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
        if kind == "mixed":
            floor = "contaminated" if rng.random() < slip_fraction else "dry"
        else:
            floor = "dry" if kind == "normal" else "contaminated"
        yield build_gait_setup(
            gait,
            sole,
            rng,
            floor=floor,
            name=f"gait-{kind}-{seed}-{i}",
            meta={"seed": seed, "step_index": i, "batch_kind": kind},
        )


# ------------------------------------------------------------------ ground truth
def annotate_truth(result: Result, setup: Setup | None = None) -> dict:
    """Slip ground truth of one simulated step, from the plant's sole motion.

    All quantities refer to the sole bottom M2 relative to the floor (x forward): v = vx2,
    x = x2, stuck while ``locked_ground`` = 1, on the floor while normal_ground exceeds
    ``truth.contact_force``. Thresholds come from ``setup.meta['truth']`` (TruthThresholds).

    Sliding segments are the maximal runs of on-floor samples with locked_ground = 0. For each
    segment with forward motion, let t_peak be the time of its fastest forward speed and t_min
    the time of its slowest forward speed before t_peak (the first such sample).

    * Onset candidate: t_min, if the speed grows from there by at least ``speed_growth``
      (a re-slip after sticking: t_min is the unlock instant, v ~ 0; a heel-strike slip that
      never sticks: t_min is the instant from which the speed grows instead of decaying).
      The touchdown segment (the sole lands sliding) whose speed only decays has its
      candidate at touchdown (a decaying heel-strike slide).
    * Slip onset = the first candidate whose slide, from the candidate to the end of its
      segment (re-stick or lift-off), is longer than ``settle_distance`` (1 cm).
    * The step is a slip if that slide is longer than ``slip_distance`` (3 cm) or, for an
      accelerating slide, its peak speed exceeds ``slip_speed`` (0.2 m/s). It is dangerous if
      the slide is longer than ``dangerous_distance`` (10 cm) or, accelerating, faster than
      ``dangerous_speed`` (0.5 m/s). The speed criteria apply to accelerating slides only: a
      decaying heel-strike slide's top speed is the touchdown speed, not a slip speed.
    * t_05: the first instant at or after onset with v >= dangerous_speed (= onset if the sole
      is already that fast); time_to_05 = t_05 - onset.

    Returns a dict of plain floats / bools / str (NaN where undefined), times from heel strike.
    """
    setup = setup if setup is not None else result.setup
    th: dict[str, float] = dict(dataclasses.asdict(TruthThresholds()))
    th.update((setup.meta or {}).get("truth", {}))
    t = result["t"]
    v = result["vx2"]
    x = result["x2"]
    N = result["normal_ground"]
    locked = result["locked_ground"] > 0.5
    nan = float("nan")
    out: dict[str, Any] = {
        "slip": False,
        "dangerous": False,
        "severity": "none",
        "onset_kind": "none",
        "onset_time": nan,
        "t_05": nan,
        "time_to_05": nan,
        "peak_speed": nan,
        "peak_speed_time": nan,
        "slip_distance": nan,
        "slip_distance_window": nan,
        "slip_end_time": nan,
        "touchdown_speed": nan,
        "heel_strike_slide": 0.0,
        "first_stick_time": nan,
        "max_forward_displacement": 0.0,
        "max_backward_speed": 0.0,
        "backward_slide": 0.0,
    }
    if len(t) == 0:
        return out
    contact = N > th["contact_force"]
    if not contact.any():
        return out
    i_td = int(np.argmax(contact))
    out["touchdown_speed"] = float(v[i_td])
    out["max_forward_displacement"] = float(np.max(x[contact]) - x[i_td])
    sliding = contact & ~locked
    stuck_idx = np.flatnonzero(contact & locked)
    if len(stuck_idx):
        out["first_stick_time"] = float(t[stuck_idx[0]])
        first_stick = stuck_idx[0]
    else:
        first_stick = len(t)
    out["heel_strike_slide"] = float(x[min(first_stick, len(t) - 1)] - x[i_td])

    # backward sliding (e.g. at push-off)
    back = sliding & (v < 0)
    if back.any():
        out["max_backward_speed"] = float(-v[back].min())
    segs = _segments(sliding)
    back_slide = 0.0
    for a, b in segs:
        back_slide = max(back_slide, float(x[a] - x[a:b].min()))
    out["backward_slide"] = back_slide

    # forward runs: maximal runs of on-floor, unlocked samples moving forward
    runs = _segments(sliding & (v > 0.0))
    onset = None
    for a, b in runs:  # b exclusive
        ipk = a + int(np.argmax(v[a:b]))
        imin = a + int(np.argmin(v[a : ipk + 1]))
        growing = bool(v[ipk] - v[imin] >= th["speed_growth"])
        at_touchdown = a <= i_td + 1
        if growing:
            cand, kind = imin, ("heel-strike" if at_touchdown else "re-slip")
        elif at_touchdown:
            cand, kind = a, "heel-strike-decaying"
        else:
            continue
        if float(x[b - 1] - x[cand]) > th["settle_distance"]:
            onset = (cand, b - 1, kind, growing)
            break
    if onset is None:
        moved = out["max_forward_displacement"] > 1e-4 or back_slide > 1e-4
        out["severity"] = "micro" if moved else "none"
        return out
    i0, i1, kind, growing = onset
    ipk = i0 + int(np.argmax(v[i0 : i1 + 1]))
    dist = float(x[i1] - x[i0])
    peak = float(v[ipk])
    out.update(
        {
            "onset_kind": kind,
            "onset_time": float(t[i0]),
            "peak_speed": peak,
            "peak_speed_time": float(t[ipk]),
            "slip_distance": dist,
            "slip_end_time": float(t[i1]),
            "slip_distance_window": float(
                np.interp(min(t[i0] + th["window"], t[i1]), t, x) - x[i0]
            ),
        }
    )
    fast = np.flatnonzero(v[i0 : i1 + 1] >= th["dangerous_speed"])
    if len(fast):
        out["t_05"] = float(t[i0 + fast[0]])
        out["time_to_05"] = out["t_05"] - float(t[i0])
    slip = dist > th["slip_distance"] or (growing and peak > th["slip_speed"])
    dangerous = (growing and peak >= th["dangerous_speed"]) or dist >= th["dangerous_distance"]
    out["slip"] = bool(slip or dangerous)
    out["dangerous"] = bool(dangerous)
    out["severity"] = "dangerous" if dangerous else ("slip" if slip else "micro")
    return out


def _segments(mask: np.ndarray):
    """[start, stop) index pairs of the True runs of mask."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def load_gait_params(path) -> GaitParams:
    """GaitParams from the ``gait`` section of a scenario YAML file."""
    return load_gait_scenario(Path(path))["gait"]
