"""Slip detector core (ROS-free): the contact point's velocity over the floor, and when to fire.

Inputs are only what a real sole publishes: the IMU on the sole (specific force, angular
rate, the onboard attitude estimate; REP 145 frame x forward, y left, z up) and the strain
gauges on the bladder walls (axial gauges in heel-to-toe order), calibrated to the
ground-reaction wrench. It never sees the simulator.

Per IMU sample (issue 9; docs/detector.md):

1. **Input checks.** A gyro rate beyond any MEMS gyro's range (deg/s sent as rad/s), a
   specific force at rest far from g (g or mg sent as m/s^2) or pointing down (sensor mounted
   upside down) latch a fault: it is reported (``health()['fault']``, the node's
   /diagnostics at ERROR) and no slip is declared from then on.
2. **Attitude.** The IMU's own pitch estimate when it provides one, else the integrated gyro
   (its bias removed), minus the attitude error measured at the last foot-flat rest.
3. **Floor-frame acceleration** a_x = (R_y(pitch) f)_x of the IMU.
4. **Load and centre of pressure.** Each axial gauge is one bladder's air spring (eq. 3.11
   with a quarter of the sole's area): F_i = (N(e_i) - c0) / n; the normal force is
   c0 + sum F_i (equal to the old mean-strain load for equal strains) and the centre of
   pressure sum F_i x_i / sum F_i with the bladders' centres x_i along the sole.
5. **Stance** on the load (hysteresis).
6. **Contact point.** Heel or forefoot (metatarsal heads): the centre of pressure says which
   when it is clearly at one end, else the pitch sign (toes up: heel; toes down: forefoot).
7. **Contact-point velocity** v_c = v_IMU - (R_y(pitch) (omega x r))_x with r the IMU's
   position from the contact point (sole geometry parameters): a foot rolling about its heel
   or forefoot moves the IMU but not the contact. v_IMU is integrated from a_x in stance and
   starts at the rolling velocity at touchdown (v_c = 0).
8. **Foot-flat rest (ZUPT).** Gyro quiet and a_x near zero for ``rest_time``: the rest's mean
   specific force gives the attitude error (atan2 of its floor x and z components: bias plus
   tilt, g sin(error) is 0.17 m/s^2 per degree) and its mean rate the gyro bias, both used
   until the next rest; v_c = 0 there.
9. **Slides, with their direction.** In heel contact a forward slide: v_c rising above its
   running minimum (the touchdown velocity is unknown; nothing is decided on until
   ``impact_time`` after the impact's last |f| above ``impact_g``, taken on the specific force
   less what the rolling explains, alpha x r + omega x (omega x r), so that the foot turning
   onto its forefoot at foot flat is not taken for the impact), or a decelerating one: v_c
   falling for longer than the impact lasts
   (the heel landed sliding and is slowing); the minimum is that of v_c averaged over
   ``reference_time``. In forefoot contact a backward slide (push-off):
   v_c falling below its running maximum. A slide is declared (``slipping``) once its speed
   exceeds ``slide_speed``; it ends when its speed falls back below half that, at a rest or
   at the end of stance. While the foot turns about its own vertical axis (|omega_z| above
   ``turn_rate`` and above |omega_y|: a turn of the walk on the stance foot) nothing is
   decided, as in the impact: the IMU off the pivot moves by omega_z x r and its centripetal
   omega_z^2 r, which the sagittal v_c would integrate as a slide.
10. **Firing policy.** A declared slide is *dangerous* when it is projected to reach
    ``fire_speed`` (0.5 m/s) or ``fire_distance`` (10 cm) within ``horizon``: speed + max(0,
    acceleration along it) x horizon, or distance + speed x horizon + acceleration x
    horizon^2 / 2 (the acceleration is v_c's slope over ``accel_time``); not at toe off (the
    centre of pressure beyond ``toe_off_cop``: the foot is leaving). Confidence >= 0.5
    only on a dangerous slide, so the valve controller (min_confidence 0.5, plus its load
    and stance interlock) fires on dangerous slides only, never on a recovering micro-slip.

The reported slip velocity and distance are signed along the sole's x (forward +) and are
lower bounds (the speed at the slide's start is not observable from the IMU alone).

The per-sample step is one compiled function (``_imu_step``, ``_strain_step``; numba) that
both the streaming API (``SlipDetector.on_imu`` / ``on_strain``, used by the node) and the
batch path (``SlipDetector.run``, used by offline evaluation and the sweeps) call, so the
two give bit-identical estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from slipsole_common import schema
from slipsole_common.schema import param

G0 = 9.80665


class InputError(ValueError):
    """A sample the detector refuses (non-finite, out of order, wrong frame)."""


@njit(cache=True)
def _strain_load(c0, c1, c2, strain_axial):
    """Normal force from the mean axial wall strain, isothermal air spring (eq. 3.11)."""
    e = max(strain_axial, -0.95)
    x = 1.0 / (1.0 + e) - 1.0
    return c0 + c1 * x + c2 * x * x


@njit(cache=True)
def quaternion_pitch(w, x, y, z):
    """Pitch (rotation about y, REP 103 ZYX angles) of a unit quaternion; NaN stays NaN."""
    s = 2.0 * (w * y - z * x)
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return math.asin(s)


@njit(cache=True)
def quaternion_pitch_array(w, x, y, z):
    """``quaternion_pitch`` of arrays of quaternion components."""
    out = np.empty(w.shape[0])
    for i in range(w.shape[0]):
        out[i] = quaternion_pitch(w[i], x[i], y[i], z[i])
    return out


def has_orientation(covariance0):
    """Whether an Imu sample carries its own attitude estimate: ``orientation_covariance[0]``
    of -1 means "not provided" (Imu.msg, REP 145), so any value < 0 counts as none. A bool for
    one sample, a bool array for an array of them."""
    ok = np.asarray(covariance0, dtype=float) >= 0.0
    return bool(ok) if ok.ndim == 0 else ok


def axial_gauges(names) -> list:
    """Indices of the axial wall strain gauges (names ending in ``_axial``) among a WallStrain
    message's ``gauge_names``, in message order (heel first): each is one bladder's load, the
    shear gauges are unused."""
    return [i for i, n in enumerate(names) if n.endswith("_axial")]


@dataclass
class StrainLoadModel:
    """N = c0 + c1 x + c2 x^2 with x = 1/(1 + e) - 1, e the mean axial wall strain (N).

    Physics behind the form: isothermal air in bladders refilled at full height H and
    compressed to a gap H (1 + e) pushes with p_atm A (1/(1+e) - 1) (eq. 3.11); the walls add
    a small linear term. Defaults: the thesis sole (A = 0.02 m^2, p_atm = 101325 Pa) plus the
    sole's own weight; ``fit`` re-derives them from the wrench.
    """

    c0: float = param(4.9, unit="N", lo=-1e5, hi=1e5, desc="strain-to-load offset")
    c1: float = param(2026.5, unit="N", lo=0.0, hi=1e7, desc="strain-to-load linear coefficient")
    c2: float = param(0.0, unit="N", lo=-1e7, hi=1e7, desc="strain-to-load quadratic coefficient")

    def load(self, strain_axial: float) -> float:
        return float(_strain_load(self.c0, self.c1, self.c2, float(strain_axial)))

    @classmethod
    def fit(cls, strain_axial, normal_force) -> StrainLoadModel:
        """Least-squares calibration of the strain gauges to the wrench's normal force."""
        e = np.clip(np.asarray(strain_axial, float), -0.95, None)
        f = np.asarray(normal_force, float)
        ok = np.isfinite(e) & np.isfinite(f)
        if ok.sum() < 3:
            raise ValueError("strain calibration needs at least 3 finite samples")
        x = 1.0 / (1.0 + e[ok]) - 1.0
        A = np.column_stack([np.ones_like(x), x, x * x])
        c, *_ = np.linalg.lstsq(A, f[ok], rcond=None)
        return cls(float(c[0]), float(c[1]), float(c[2]))


@dataclass
class SoleGeometry:
    """Where the IMU and the two contact points sit in sole_link (origin at the heel end of
    the tread, x to the toe, z up; sagittal plane): the lever arms of v = omega x r."""

    imu_x: float = param(
        0.10,
        unit="m",
        lo=-0.5,
        hi=0.5,
        desc="IMU position along the sole (assumed: a sole IMU under the midfoot; set it to "
        "the build or the recording's declared mounting)",
    )
    imu_z: float = param(
        0.045,
        unit="m",
        lo=-0.2,
        hi=0.3,
        desc="IMU height above the tread: on the 40 mm bladders, as the simulated sole mounts "
        "it (foot.imu_z; was an assumed 15 mm, which left 3 cm of the heel rocker's lever arm "
        "uncompensated, docs/detector.md)",
    )
    heel_x: float = param(
        0.02,
        unit="m",
        lo=-0.1,
        hi=0.5,
        desc="heel contact point (8 % of a 25 cm sole, the heel-strike centre of pressure of "
        "docs/real-gait.md)",
    )
    forefoot_x: float = param(
        0.185,
        unit="m",
        lo=0.0,
        hi=0.5,
        desc="forefoot contact point, the metatarsal heads (74 % of a 25 cm sole; the pivots "
        "fitted on the real walks lie 15.5-19.6 cm apart, docs/real-gait.md)",
    )
    heel_z: float = param(0.0, unit="m", lo=-0.1, hi=0.1, desc="heel contact point's height")
    forefoot_z: float = param(
        0.025,
        unit="m",
        lo=-0.1,
        hi=0.1,
        desc="forefoot pivot's height: the metatarsophalangeal joints the forefoot rocker "
        "turns about (the real walks' forefoot pivots lie 2-3.6 cm above their heel "
        "pivots, docs/real-gait.md)",
    )
    lever_uncertainty: float = param(
        0.03,
        unit="m",
        lo=0.0,
        hi=0.2,
        desc="how far the real pivots may lie from these (the real walks' fitted pivots spread "
        "2-3 cm about the shoe's declared mounting, docs/real-gait.md): the speed rolling with "
        "that error explains, lever_uncertainty x |pitch-rate change|, is not counted as a slide",
    )
    cop_heel: float = param(
        0.4,
        unit="fraction",
        lo=0.0,
        hi=1.0,
        desc="centre of pressure behind this fraction of the sole (bladder i of n centred at "
        "(i + 1/2)/n): heel contact",
    )
    cop_forefoot: float = param(
        0.6,
        unit="fraction",
        lo=0.0,
        hi=1.0,
        desc="centre of pressure ahead of this fraction: forefoot contact (between: the pitch "
        "sign decides)",
    )
    toe_off_cop: float = param(
        0.85,
        unit="fraction",
        lo=0.0,
        hi=1.0,
        desc="no new slide is declared while the centre of pressure is beyond this: toe off, "
        "the foot leaves under a falling load (its swing starts there, docs/real-gait.md)",
    )
    flat_pitch: float = param(
        0.087,
        unit="rad",
        lo=0.0,
        hi=0.5,
        desc="|pitch| below this (5 deg) is foot flat: the contact choice is kept",
    )


@dataclass
class RestConfig:
    """Foot-flat rests (zero-velocity updates) and what they re-estimate."""

    rest_time: float = param(
        0.02,
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="still this long for a rest (the MS walk's foot flats are ~0.1 s, docs/real-gait.md)",
    )
    rest_gyro: float = param(
        0.3, unit="rad/s", lo=0.0, hi=20.0, desc="rest: every rate component below this"
    )
    rest_accel: float = param(
        0.35,
        unit="m/s^2",
        lo=0.0,
        hi=20.0,
        desc="rest: |a_x| below this, with the offset of the last rest removed, and a_x steady "
        "within this over the rest",
    )
    max_attitude_error: float = param(
        0.14,
        unit="rad",
        lo=0.0,
        hi=0.5,
        desc="largest attitude error a rest may correct (8 deg: mounting tilt of a few degrees "
        "plus the onboard estimate's error); before the first rest |a_x| up to g sin of it "
        "counts as still",
    )
    swing_time: float = param(
        0.0,
        unit="s",
        lo=0.0,
        hi=10.0,
        desc="the IMU velocity is integrated from a rest through the swing (ZUPT-aided, so v_c "
        "at touchdown is known) when the rest is at most this old (a swing lasts ~0.4 s)",
    )
    max_gyro_bias: float = param(
        0.05,
        unit="rad/s",
        lo=0.0,
        hi=1.0,
        desc="largest gyro bias a rest may correct (3 deg/s, MEMS zero-rate offset class)",
    )


@dataclass
class FiringPolicy:
    """When a slide is declared and when it is dangerous (fires the valves)."""

    slide_speed: float = param(
        0.05,
        unit="m/s",
        lo=0.0,
        hi=5.0,
        desc="a slide is declared once the contact point's speed exceeds this",
    )
    fire_speed: float = param(
        0.5,
        unit="m/s",
        lo=0.01,
        hi=5.0,
        desc="dangerous slip speed (Strandberg and Lanshammar 1981): fire when projected "
        "to reach it; the trade-off curve's threshold",
    )
    fire_distance: float = param(
        0.10,
        unit="m",
        lo=0.001,
        hi=1.0,
        desc="dangerous slip distance (Strandberg and Lanshammar 1981): fire when projected "
        "to reach it",
    )
    horizon: float = param(
        0.1,
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="projection horizon (slips that end in a fall pass 0.5 m/s within ~200 ms, "
        "Cham and Redfern)",
    )
    accel_time: float = param(
        0.03, unit="s", lo=0.0, hi=0.2, desc="window of the contact point's acceleration"
    )
    impact_time: float = param(
        0.06,
        unit="s",
        lo=0.0,
        hi=0.2,
        desc="no slide is declared, and no rest taken, until this long after the impact's last "
        "|f| above impact_g (the impact decelerates a shoe IMU at 30-110 m/s^2 in its first "
        "40 ms and rings after, docs/real-gait.md; 60 ms: measured on the real walks and the "
        "population, docs/detector.md)",
    )
    impact_g: float = param(
        2.0,
        unit="g",
        lo=1.0,
        hi=100.0,
        desc="|f| above this early in the stance is the impact still ringing: impact_time "
        "counts from its last sample (anchored on the IMU, not on the load's onset)",
    )
    impact_rolling: bool = param(
        True,
        desc="for the slide decision the impact's end is taken on the specific force less what "
        "the rolling about the contact point explains (alpha x r + omega x (omega x r), from "
        "the gyro and the geometry): the foot turning onto its forefoot at foot flat swings "
        "the IMU beyond 2 g ~90 ms after touchdown without an impact; rests keep the raw |f|",
    )
    impact_span: float = param(
        0.15, unit="s", lo=0.0, hi=1.0, desc="how long after touchdown an |f| peak is the impact"
    )
    reference_time: float = param(
        0.01,
        unit="s",
        lo=0.0,
        hi=0.06,
        desc="a forward heel slide's speed is counted from the running minimum of the contact "
        "velocity averaged over this long (the mean reaches back into the impact's last "
        "samples; a single ringing trough is not taken for the slide's start); 0: the "
        "instantaneous minimum (20 ms: more real-walk declarations, docs/detector.md)",
    )
    turn_rate: float = param(
        1.5,
        unit="rad/s",
        lo=0.0,
        hi=1000.0,
        desc="while the foot turns about its own vertical axis (sole z) faster than this and "
        "faster than it pitches, nothing is declared, a declared slide ends and the slide's "
        "reference starts again where the turn ends: the IMU, off the pivot, moves by "
        "omega_z x r (centripetal omega_z^2 r forward), which the sagittal contact velocity "
        "cannot tell from a slide (the real walks' three remaining firings were the MS walk's "
        "turns on the stance foot, up to 7.8 rad/s; docs/real-gait.md)",
    )
    fire_backward: bool = param(
        False,
        desc="a backward slide at push-off may fire the valves; off: it is declared (slip_state) "
        "but never dangerous. Falls come from slips at heel contact, with the weight coming "
        "onto the sliding foot (Redfern et al. 2001, Strandberg and Lanshammar 1981); at "
        "push-off the weight is leaving that foot. On the population 76 of 83 firings on "
        "steps not labelled dangerous were backward push-off slides (docs/detector.md)",
    )
    decel_accel: float = param(
        1.0,
        unit="m/s^2",
        lo=0.0,
        hi=50.0,
        desc="decelerating heel slide: the contact point slows faster than this ...",
    )
    decel_time: float = param(
        0.04, unit="s", lo=0.0, hi=1.0, desc="... for longer than this after the impact"
    )


@dataclass
class InputChecks:
    """Frame and unit checks: a failed one latches a fault, reported and blocking firing."""

    gyro_limit: float = param(
        40.0,
        unit="rad/s",
        lo=1.0,
        hi=1000.0,
        desc="no MEMS gyro reads beyond this (+-2000 deg/s = 34.9 rad/s full scale): larger "
        "rates are deg/s sent as rad/s",
    )
    gyro_samples: int = param(
        1,
        unit="samples",
        lo=1,
        hi=1000,
        desc="samples beyond gyro_limit that latch the fault (one: a rad/s gyro saturates below)",
    )
    still_time: float = param(
        0.05, unit="s", lo=0.001, hi=10.0, desc="quiet gyro this long to check gravity"
    )
    gravity_low: float = param(
        0.8,
        unit="g",
        lo=0.0,
        hi=1.0,
        desc="at rest |f| below this: wrong accelerometer unit (g or a scale error)",
    )
    gravity_high: float = param(
        1.2,
        unit="g",
        lo=1.0,
        hi=1000.0,
        desc="at rest |f| above this: wrong accelerometer unit (mg, or a scale error)",
    )


@dataclass
class DetectorConfig:
    """The slip detector's configuration (the slip_detector node's parameters)."""

    body_mass: float = param(
        70.0,
        unit="kg",
        lo=1.0,
        hi=500.0,
        desc="the wearer; load thresholds are fractions of its weight",
    )
    gravity: float = param(G0, unit="m/s^2", lo=0.0, hi=100.0, desc="standard gravity")
    stance_on: float = param(0.15, unit="BW", lo=0.0, hi=2.0, desc="stance begins")
    stance_off: float = param(0.08, unit="BW", lo=0.0, hi=2.0, desc="stance ends")
    min_load: float = param(
        0.15, unit="BW", lo=0.0, hi=2.0, desc="no slip is declared on a lighter load"
    )
    max_dt: float = param(
        0.02,
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="a longer gap between IMU samples restarts the integration",
    )
    use_imu_orientation: bool = param(
        True, desc="use the IMU's own attitude estimate when it has one"
    )
    imu_frame: str = param("sole_imu_link", desc="frame_id the IMU must carry")
    strain_frame: str = param("sole_link", desc="frame_id the strain gauges must carry")
    strain_timeout: float = param(
        0.05, unit="s", lo=0.0, hi=10.0, desc="older strain than this -> load unknown, no detection"
    )
    load_model: StrainLoadModel = field(default_factory=StrainLoadModel)
    geometry: SoleGeometry = field(default_factory=SoleGeometry)
    rest: RestConfig = field(default_factory=RestConfig)
    policy: FiringPolicy = field(default_factory=FiringPolicy)
    checks: InputChecks = field(default_factory=InputChecks)

    @property
    def weight(self) -> float:
        return self.body_mass * self.gravity


@dataclass
class DetectorNodeConfig:
    """The slip_detector node's own parameters (besides :class:`DetectorConfig`)."""

    calibrate_from_wrench: bool = param(False, desc="fit the load model to ground_wrench at start")
    calibration_samples: int = param(
        300, unit="samples", lo=10, hi=100000, desc="samples for the start-up calibration"
    )
    strain_wait: int = param(
        3,
        unit="samples",
        lo=0,
        hi=100,
        desc="IMU samples held back waiting for strain of the same instant",
    )
    sole_frame: str = param("sole_link", desc="frame_id of the published slip state")
    input_timeout: float = param(
        0.1, unit="s", lo=0.001, hi=10.0, desc="node clock without IMU before diagnostics warn"
    )


@dataclass
class SlipEstimate:
    stamp: float
    slipping: bool
    confidence: float
    slip_velocity: float  # signed along the sole's x (forward +), a lower bound
    slip_distance: float  # signed, since onset
    onset_stamp: float  # NaN if not slipping
    in_stance: bool
    estimated_normal_force: float
    velocity: float  # contact-point velocity relative to the last rest / touchdown (diagnostic)
    accel_x: float  # floor-frame forward acceleration of the IMU, offset removed
    dangerous: bool = False  # the slide is projected to become dangerous (fires)
    contact: int = 0  # 0 heel, 1 forefoot
    cop: float = math.nan  # centre of pressure, fraction of the sole from the heel
    contact_accel: float = 0.0  # slope of velocity over accel_time
    fault: int = 0  # a latched input fault (FAULTS), 0 none
    imu_velocity: float = 0.0  # the IMU's own integrated forward velocity (diagnostic)


# --------------------------------------------------------------------- compiled step
# State vector (float64): NaN stands for "none yet".
(
    _S_T,
    _S_PITCH,  # integrated gyro pitch
    _S_POFF,  # attitude error of the last rest
    _S_GBIAS,  # gyro y bias of the last rest
    _S_NREST,  # rests seen
    _S_LOAD,
    _S_COP,
    _S_TSTRAIN,
    _S_STANCE,
    _S_TSTANCE,
    _S_VIMU,
    _S_VC,
    _S_VMIN,
    _S_TVMIN,
    _S_VMAX,
    _S_TVMAX,
    _S_CONTACT,
    _S_REST_T,
    _S_REST_N,
    _S_REST_FX,
    _S_REST_FZ,
    _S_REST_WY,
    _S_INREST,
    _S_SLIP,  # 0 none, +1 forward, -1 backward, +2 decelerating forward
    _S_ONSET,
    _S_DIST,
    _S_DANGER,
    _S_AXPREV,
    _S_DECEL_T,
    _S_VREF,  # running max of v_c since the impact ended (decelerating slides)
    _S_FAULT,
    _S_FAULT_VAL,
    _S_NGYRO,
    _S_Q_T,
    _S_Q_N,
    _S_Q_FN,
    _S_Q_FZ,
    _S_RING_I,
    _S_RING_N,
    _S_TREST,  # stamp of the last rest (NaN: none, or a gap since)
    _S_ABS,  # 1: v_c is absolute (integrated from a rest through the swing), 0: from touchdown
    _S_WMIN,  # pitch rate at the running minimum of v_c
    _S_WMAX,  # pitch rate at the running maximum of v_c
    _S_Q_LO,  # smallest |f| of the quiet window
    _S_Q_HI,  # largest |f| of the quiet window
    _S_REST_LO,  # smallest a_x of the rest window
    _S_REST_HI,  # largest a_x of the rest window
    _S_PUSH,  # 1 once this stance has been on its heel or at rest: forefoot contact is push-off
    _S_TIMPACT,  # the impact's last instant: stance start, or the last |f| above impact_g
    _S_WYPREV,  # the previous sample's pitch rate (bias removed), for the angular acceleration
    _S_TIMPACT_R,  # the impact's last instant on |f| less the rolling (impact_rolling)
) = range(51)
_RING = 64  # (stamp, v_c) pairs of the contact velocity, for its slope
_S_RING0 = 51
_N_STATE = _S_RING0 + 2 * _RING
# Configuration vector (float64)
(
    _C_W,
    _C_G,
    _C_STANCE_ON,
    _C_STANCE_OFF,
    _C_MIN_LOAD,
    _C_MAX_DT,
    _C_USE_ORI,
    _C_STRAIN_TIMEOUT,
    _C_C0,
    _C_C1,
    _C_C2,
    _C_IMU_X,
    _C_IMU_Z,
    _C_HEEL_X,
    _C_FORE_X,
    _C_HEEL_Z,
    _C_FORE_Z,
    _C_COP_HEEL,
    _C_COP_FORE,
    _C_FLAT_PITCH,
    _C_REST_T,
    _C_REST_G,
    _C_REST_A,
    _C_MAX_ATT,
    _C_MAX_GBIAS,
    _C_SLIDE_V,
    _C_FIRE_V,
    _C_FIRE_D,
    _C_HORIZON,
    _C_ACCEL_T,
    _C_IMPACT_T,
    _C_DECEL_A,
    _C_DECEL_T,
    _C_GYRO_LIM,
    _C_GYRO_N,
    _C_STILL_T,
    _C_G_LO,
    _C_G_HI,
    _C_SWING_T,
    _C_LEVER_UNC,
    _C_IMPACT_G,
    _C_IMPACT_SPAN,
    _C_TOE_OFF_COP,
    _C_REF_T,
    _C_IMPACT_ROLL,
    _C_TURN_RATE,
    _C_FIRE_BACK,
) = range(47)
# Output row, one per IMU sample
OUTPUT_FIELDS = (
    "stamp",
    "slipping",
    "confidence",
    "slip_velocity",
    "slip_distance",
    "onset_stamp",
    "in_stance",
    "estimated_normal_force",
    "velocity",
    "accel_x",
    "dangerous",
    "contact",
    "cop",
    "contact_accel",
    "fault",
    "imu_velocity",
)
# Return codes of the step functions
OK, IMU_NONFINITE, IMU_ORDER, STRAIN_NONFINITE, STRAIN_ORDER = 0, 1, 2, 3, 4
REASONS = {
    IMU_NONFINITE: "non-finite imu sample",
    IMU_ORDER: "out-of-order imu stamp",
    STRAIN_NONFINITE: "non-finite strain sample",
    STRAIN_ORDER: "out-of-order strain stamp",
}
# Latched input faults
FAULT_NONE, FAULT_GYRO_UNITS, FAULT_ACCEL_UNITS, FAULT_UPSIDE_DOWN = 0, 1, 2, 3
FAULTS = {
    FAULT_GYRO_UNITS: "gyro reads {:.1f} rad/s, beyond any MEMS gyro's range: deg/s sent as "
    "rad/s? (sensor_msgs/Imu angular_velocity is rad/s, REP 103); no slip is declared",
    FAULT_ACCEL_UNITS: "specific force at rest {:.3g} m/s^2, expected ~9.81: accelerometer "
    "in g or mg instead of m/s^2? (REP 103); no slip is declared",
    FAULT_UPSIDE_DOWN: "specific force at rest points down the IMU's z axis ({:.2f} m/s^2, "
    "REP 145 wants +9.81 up): IMU mounted upside down or frame wrong; no slip is declared",
}


def fault_message(code: int, value: float) -> str:
    """The diagnostics text of a latched input fault ('' for none)."""
    return FAULTS[code].format(value) if code in FAULTS else ""


def _pack_config(c: DetectorConfig) -> np.ndarray:
    lm, ge, r, p, k = c.load_model, c.geometry, c.rest, c.policy, c.checks
    return np.array(
        [
            c.weight,
            c.gravity,
            c.stance_on,
            c.stance_off,
            c.min_load,
            c.max_dt,
            1.0 if c.use_imu_orientation else 0.0,
            c.strain_timeout,
            lm.c0,
            lm.c1,
            lm.c2,
            ge.imu_x,
            ge.imu_z,
            ge.heel_x,
            ge.forefoot_x,
            ge.heel_z,
            ge.forefoot_z,
            ge.cop_heel,
            ge.cop_forefoot,
            ge.flat_pitch,
            r.rest_time,
            r.rest_gyro,
            r.rest_accel,
            r.max_attitude_error,
            r.max_gyro_bias,
            p.slide_speed,
            p.fire_speed,
            p.fire_distance,
            p.horizon,
            p.accel_time,
            p.impact_time,
            p.decel_accel,
            p.decel_time,
            k.gyro_limit,
            k.gyro_samples,
            k.still_time,
            k.gravity_low,
            k.gravity_high,
            r.swing_time,
            ge.lever_uncertainty,
            p.impact_g,
            p.impact_span,
            ge.toe_off_cop,
            p.reference_time,
            1.0 if p.impact_rolling else 0.0,
            p.turn_rate,
            1.0 if p.fire_backward else 0.0,
        ],
        dtype=np.float64,
    )


def _new_state(c: DetectorConfig | None = None) -> np.ndarray:
    s = np.zeros(_N_STATE, dtype=np.float64)
    for k in (
        _S_T,
        _S_LOAD,
        _S_COP,
        _S_TSTRAIN,
        _S_TVMIN,
        _S_TVMAX,
        _S_ONSET,
        _S_TSTANCE,
        _S_TREST,
    ):
        s[k] = math.nan
    return s


@njit(cache=True)
def _end_slip(s):
    s[_S_SLIP] = 0.0
    s[_S_ONSET] = math.nan
    s[_S_DIST] = 0.0
    s[_S_DANGER] = 0.0


@njit(cache=True)
def _ring_clear(s):
    s[_S_RING_I] = 0.0
    s[_S_RING_N] = 0.0


@njit(cache=True)
def _ring_push_slope(s, t, v, span):
    """Push (t, v); the slope of v from the newest sample at least ``span`` older (else the
    oldest kept) to now; 0 without history."""
    i = int(s[_S_RING_I])
    n = int(s[_S_RING_N])
    slope = 0.0
    found = False
    for k in range(n):  # newest first
        j = (i - 1 - k) % _RING
        tk = s[_S_RING0 + 2 * j]
        if t - tk >= span or k == n - 1:
            if t > tk:
                slope = (v - s[_S_RING0 + 2 * j + 1]) / (t - tk)
            found = True
        if found:
            break
    s[_S_RING0 + 2 * i] = t
    s[_S_RING0 + 2 * i + 1] = v
    s[_S_RING_I] = (i + 1) % _RING
    if n < _RING:
        s[_S_RING_N] = n + 1
    return slope


@njit(cache=True)
def _ring_mean(s, t, span):
    """Mean of the kept v over the last ``span`` (at least the newest sample); 0 if empty."""
    i = int(s[_S_RING_I])
    n = int(s[_S_RING_N])
    tot = 0.0
    m = 0
    for k in range(n):  # newest first
        j = (i - 1 - k) % _RING
        if k > 0 and t - s[_S_RING0 + 2 * j] > span:
            break
        tot += s[_S_RING0 + 2 * j + 1]
        m += 1
    return tot / m if m > 0 else 0.0


@njit(cache=True)
def _reset_velocity(s, stamp, v_roll):
    """v_c = 0: the IMU moves at the rolling velocity only (touchdown, a rest, a gap)."""
    s[_S_VIMU] = v_roll
    s[_S_VC] = 0.0
    s[_S_VMIN] = 0.0
    s[_S_TVMIN] = stamp
    s[_S_VMAX] = 0.0
    s[_S_TVMAX] = stamp
    s[_S_VREF] = 0.0
    s[_S_DECEL_T] = 0.0
    _ring_clear(s)


@njit(cache=True)
def _strain_step(s, c, stamp, axial):
    """One strain sample (the axial gauges, heel first) -> load and centre of pressure."""
    n = axial.shape[0]
    if not math.isfinite(stamp) or n == 0:
        return STRAIN_NONFINITE
    for k in range(n):
        if not math.isfinite(axial[k]):
            return STRAIN_NONFINITE
    if not math.isnan(s[_S_TSTRAIN]) and stamp <= s[_S_TSTRAIN]:
        return STRAIN_ORDER
    s[_S_TSTRAIN] = stamp
    c0 = c[_C_C0]
    tot = 0.0
    mom = 0.0
    pos = 0.0
    for k in range(n):
        fk = (_strain_load(c0, c[_C_C1], c[_C_C2], axial[k]) - c0) / n  # one bladder, eq. 3.11
        tot += fk
        xk = (k + 0.5) / n
        if fk > 0.0:
            mom += fk * xk
            pos += fk
    s[_S_LOAD] = c0 + tot
    s[_S_COP] = mom / pos if pos > 0.0 and n > 1 else math.nan
    return OK


@njit(cache=True)
def _rolling_velocity(c, contact, wy, pitch):
    """Floor-frame forward velocity of the IMU when the foot rolls about its contact point:
    (R_y(pitch) (omega x r))_x, r = IMU - contact in sole_link (sagittal: omega = (0, wy, 0))."""
    rx = c[_C_IMU_X] - (c[_C_HEEL_X] if contact == 0 else c[_C_FORE_X])
    rz = c[_C_IMU_Z] - (c[_C_HEEL_Z] if contact == 0 else c[_C_FORE_Z])
    vx = wy * rz  # (omega x r)_x
    vz = -wy * rx  # (omega x r)_z
    return math.cos(pitch) * vx + math.sin(pitch) * vz


@njit(cache=True)
def _impact_force(c, contact, ax_b, az_b, wy, alpha):
    """The specific force (x, z in the IMU's sole-aligned frame) less what the foot turning
    about its contact point explains: f - (alpha x r + omega x (omega x r)), omega = (0, wy, 0),
    alpha = (0, alpha, 0), r = IMU - contact in sole_link (sagittal); the impact test's input
    (``policy.impact_rolling``)."""
    rx = c[_C_IMU_X] - (c[_C_HEEL_X] if contact == 0 else c[_C_FORE_X])
    rz = c[_C_IMU_Z] - (c[_C_HEEL_Z] if contact == 0 else c[_C_FORE_Z])
    return ax_b - (alpha * rz - wy * wy * rx), az_b - (-alpha * rx - wy * wy * rz)


@njit(cache=True)
def _checks(s, c, dt, ax_b, ay_b, az_b, wx, wy, wz):
    """Unit and frame checks (module doc, step 1); latch s[_S_FAULT]."""
    if s[_S_FAULT] != 0.0:
        return
    wmax = max(abs(wx), abs(wy), abs(wz))
    if wmax > c[_C_GYRO_LIM]:
        s[_S_NGYRO] += 1.0
        if s[_S_NGYRO] >= c[_C_GYRO_N]:
            s[_S_FAULT] = FAULT_GYRO_UNITS
            s[_S_FAULT_VAL] = wmax
            return
    fn_now = math.sqrt(ax_b * ax_b + ay_b * ay_b + az_b * az_b)
    if s[_S_Q_N] > 0.0 and (
        max(s[_S_Q_HI], fn_now) - min(s[_S_Q_LO], fn_now) > 0.05 * max(s[_S_Q_LO], 1e-3)
    ):
        wmax = math.inf  # |f| varies by more than 5 %: the sensor moves, not a rest
    if wmax < c[_C_REST_G]:
        if s[_S_Q_N] == 0.0:
            s[_S_Q_LO] = fn_now
            s[_S_Q_HI] = fn_now
        s[_S_Q_LO] = min(s[_S_Q_LO], fn_now)
        s[_S_Q_HI] = max(s[_S_Q_HI], fn_now)
        s[_S_Q_T] += dt
        s[_S_Q_N] += 1.0
        s[_S_Q_FN] += fn_now
        s[_S_Q_FZ] += az_b
        if s[_S_Q_T] >= c[_C_STILL_T] and s[_S_Q_N] >= 3.0:
            fn = s[_S_Q_FN] / s[_S_Q_N]
            fz = s[_S_Q_FZ] / s[_S_Q_N]
            g = c[_C_G]
            if fz < -0.5 * g:
                s[_S_FAULT] = FAULT_UPSIDE_DOWN
                s[_S_FAULT_VAL] = fz
            elif fn < c[_C_G_LO] * g or fn > c[_C_G_HI] * g:
                s[_S_FAULT] = FAULT_ACCEL_UNITS
                s[_S_FAULT_VAL] = fn
            s[_S_Q_T] = 0.0
            s[_S_Q_N] = 0.0
            s[_S_Q_FN] = 0.0
            s[_S_Q_FZ] = 0.0
    else:
        s[_S_Q_T] = 0.0
        s[_S_Q_N] = 0.0
        s[_S_Q_FN] = 0.0
        s[_S_Q_FZ] = 0.0


@njit(cache=True)
def _imu_step(s, c, stamp, ax_b, ay_b, az_b, wx, wy, wz, pitch, has_pitch, out):
    """One IMU sample through steps 1-10 of the module doc; fills ``out``; a return code."""
    if (
        not math.isfinite(stamp)
        or not math.isfinite(ax_b)
        or not math.isfinite(ay_b)
        or not math.isfinite(az_b)
        or not math.isfinite(wx)
        or not math.isfinite(wy)
        or not math.isfinite(wz)
        or (has_pitch and not math.isfinite(pitch))
    ):
        return IMU_NONFINITE
    t_prev = s[_S_T]
    if not math.isnan(t_prev) and stamp <= t_prev:
        return IMU_ORDER
    dt = 0.0 if math.isnan(t_prev) else stamp - t_prev
    gap = dt > c[_C_MAX_DT]
    if gap:  # a gap: the integral no longer means anything
        _end_slip(s)
        s[_S_REST_T] = 0.0
        s[_S_INREST] = 0.0
        s[_S_TREST] = math.nan
        dt = 0.0
    s[_S_T] = stamp
    # 1 input checks
    _checks(s, c, dt, ax_b, ay_b, az_b, wx, wy, wz)
    fault = s[_S_FAULT] != 0.0
    # 2-3 attitude (rest-corrected) and floor-frame forward acceleration
    wy_c = wy - s[_S_GBIAS]
    s[_S_PITCH] += wy_c * dt
    raw = pitch if (has_pitch and c[_C_USE_ORI] != 0.0) else s[_S_PITCH]
    cr, sr = math.cos(raw), math.sin(raw)
    fx_raw = cr * ax_b + sr * az_b  # (R_y(raw) f)_x
    fz_raw = -sr * ax_b + cr * az_b
    th = raw - s[_S_POFF]
    cp, sp = math.cos(th), math.sin(th)
    ax = cp * ax_b + sp * az_b
    # 4-5 load and stance
    load = s[_S_LOAD]
    if math.isnan(s[_S_TSTRAIN]) or stamp - s[_S_TSTRAIN] > c[_C_STRAIN_TIMEOUT]:
        load = math.nan
    W = c[_C_W]
    finite_load = math.isfinite(load)
    cop = s[_S_COP] if finite_load else math.nan
    # 6 contact point
    contact = int(s[_S_CONTACT])
    if math.isfinite(cop) and cop < c[_C_COP_HEEL]:
        contact = 0
    elif math.isfinite(cop) and cop > c[_C_COP_FORE]:
        contact = 1
    elif th < -c[_C_FLAT_PITCH]:
        contact = 0
    elif th > c[_C_FLAT_PITCH]:
        contact = 1
    v_roll = _rolling_velocity(c, contact, wy_c, th)
    if not finite_load and s[_S_STANCE] != 0.0:
        # no fresh strain: the load is unknown, so is the stance; declare nothing
        s[_S_STANCE] = 0.0
        _end_slip(s)
    if finite_load:
        if s[_S_STANCE] == 0.0 and load > c[_C_STANCE_ON] * W:
            s[_S_STANCE] = 1.0
            s[_S_TSTANCE] = stamp
            s[_S_TIMPACT] = stamp
            s[_S_TIMPACT_R] = stamp
            s[_S_PUSH] = 0.0
            s[_S_REST_T] = 0.0
            s[_S_INREST] = 0.0
            contact = 0 if th <= c[_C_FLAT_PITCH] else 1
            if math.isfinite(cop) and cop > c[_C_COP_FORE]:
                contact = 1
            v_roll = _rolling_velocity(c, contact, wy_c, th)
            tr = s[_S_TREST]
            if math.isfinite(tr) and stamp - tr <= c[_C_SWING_T]:
                # integrated from the last rest through the swing: v_c at touchdown is known
                v_keep = s[_S_VIMU]
                _reset_velocity(s, stamp, v_roll)
                s[_S_VIMU] = v_keep
                s[_S_VC] = v_keep - v_roll
                s[_S_ABS] = 1.0
            else:
                _reset_velocity(s, stamp, v_roll)
                s[_S_ABS] = 0.0
            _end_slip(s)
        elif s[_S_STANCE] != 0.0 and load < c[_C_STANCE_OFF] * W:
            s[_S_STANCE] = 0.0
            _end_slip(s)
    stance = s[_S_STANCE] != 0.0
    if stance and stamp - s[_S_TSTANCE] <= c[_C_IMPACT_SPAN]:
        g2 = (c[_C_IMPACT_G] * c[_C_G]) ** 2
        if ax_b * ax_b + ay_b * ay_b + az_b * az_b > g2:
            s[_S_TIMPACT] = stamp  # the IMU still rings from the impact
        # the same on what the rolling about the contact point does not explain (alpha x r
        # + omega x (omega x r), r the IMU from the contact, sagittal): a foot turning onto
        # its forefoot at foot flat swings the IMU by more than 2 g without an impact
        alpha = (wy_c - s[_S_WYPREV]) / dt if dt > 0.0 else 0.0
        fxi, fzi = _impact_force(c, contact, ax_b, az_b, wy_c, alpha)
        if fxi * fxi + ay_b * ay_b + fzi * fzi > g2:
            s[_S_TIMPACT_R] = stamp
    s[_S_WYPREV] = wy_c
    if gap and stance:
        _reset_velocity(s, stamp, v_roll)
    if stance and contact != int(s[_S_CONTACT]):
        # the foot rolls onto its other contact: the running extremes start again
        s[_S_VMIN] = s[_S_VC]
        s[_S_TVMIN] = stamp
        s[_S_VMAX] = s[_S_VC]
        s[_S_TVMAX] = stamp
        s[_S_DECEL_T] = 0.0
    s[_S_CONTACT] = contact
    # 7 contact-point velocity
    a_c = 0.0
    v_ref = 0.0
    if not stance and dt > 0.0:  # the swing, integrated from the last rest (if recent)
        if math.isfinite(s[_S_TREST]) and stamp - s[_S_TREST] <= c[_C_SWING_T]:
            s[_S_VIMU] += 0.5 * (ax + s[_S_AXPREV]) * dt
        else:
            s[_S_TREST] = math.nan
    if stance:
        if dt > 0.0:
            s[_S_VIMU] += 0.5 * (ax + s[_S_AXPREV]) * dt
        s[_S_VC] = s[_S_VIMU] - v_roll
        a_c = _ring_push_slope(s, stamp, s[_S_VC], c[_C_ACCEL_T])
        v_ref = _ring_mean(s, stamp, c[_C_REF_T])
        # 8 foot-flat rest
        lim = c[_C_REST_A] if s[_S_NREST] > 0.0 else c[_C_G] * math.sin(c[_C_MAX_ATT])
        wmax = max(abs(wx), abs(wy_c), abs(wz))
        settled = stamp - s[_S_TIMPACT] >= c[_C_IMPACT_T]
        steady = s[_S_REST_N] == 0.0 or (
            max(s[_S_REST_HI], ax) - min(s[_S_REST_LO], ax) < c[_C_REST_A]
        )
        if wmax < c[_C_REST_G] and abs(ax) < lim and settled and steady:
            if s[_S_REST_N] == 0.0:
                s[_S_REST_FX] = 0.0
                s[_S_REST_FZ] = 0.0
                s[_S_REST_WY] = 0.0
                s[_S_REST_LO] = ax
                s[_S_REST_HI] = ax
            s[_S_REST_LO] = min(s[_S_REST_LO], ax)
            s[_S_REST_HI] = max(s[_S_REST_HI], ax)
            s[_S_REST_T] += dt
            s[_S_REST_N] += 1.0
            s[_S_REST_FX] += fx_raw
            s[_S_REST_FZ] += fz_raw
            s[_S_REST_WY] += wy
        else:
            s[_S_REST_T] = 0.0
            s[_S_REST_N] = 0.0
            s[_S_INREST] = 0.0
        if s[_S_REST_T] >= c[_C_REST_T] and s[_S_REST_N] >= 2.0:
            if s[_S_INREST] == 0.0:
                s[_S_NREST] += 1.0
                s[_S_INREST] = 1.0
            m = c[_C_MAX_ATT]
            err = math.atan2(s[_S_REST_FX], s[_S_REST_FZ])
            s[_S_POFF] = min(max(err, -m), m)
            gb = s[_S_REST_WY] / s[_S_REST_N]
            mb = c[_C_MAX_GBIAS]
            s[_S_GBIAS] = min(max(gb, -mb), mb)
            _reset_velocity(s, stamp, v_roll)
            _end_slip(s)
            s[_S_TREST] = stamp
            s[_S_ABS] = 1.0
            a_c = 0.0
    s[_S_AXPREV] = ax
    vc = s[_S_VC]
    # 9 slides, with their direction
    t_imp = s[_S_TIMPACT_R] if c[_C_IMPACT_ROLL] != 0.0 else s[_S_TIMPACT]
    # the foot turning about its vertical axis (a turn of the walk on the stance foot): judged
    # like the impact, the reference follows v_c until the turn ends; v_c is no longer absolute
    turning = abs(wz) > c[_C_TURN_RATE] and abs(wz) > abs(wy_c)
    if turning and stance:
        s[_S_ABS] = 0.0
    after_impact = stance and stamp - t_imp >= c[_C_IMPACT_T] and not turning
    absolute = s[_S_ABS] != 0.0
    if stance:
        if absolute:  # onset = the last instant the contact point stood or moved the other way
            if vc <= 0.0:
                s[_S_TVMIN] = stamp
            if vc >= 0.0:
                s[_S_TVMAX] = stamp
        else:
            if v_ref < s[_S_VMIN]:
                s[_S_VMIN] = v_ref
                s[_S_TVMIN] = stamp
                s[_S_WMIN] = wy_c
            if vc > s[_S_VMAX]:
                s[_S_VMAX] = vc
                s[_S_TVMAX] = stamp
                s[_S_WMAX] = wy_c
            if not after_impact:  # the impact: the reference is where it ends
                s[_S_VMIN] = vc
                s[_S_TVMIN] = stamp
                s[_S_VMAX] = vc
                s[_S_TVMAX] = stamp
                s[_S_WMIN] = wy_c
                s[_S_WMAX] = wy_c
                s[_S_VREF] = vc
                s[_S_DECEL_T] = 0.0
            else:
                if vc > s[_S_VREF]:
                    s[_S_VREF] = vc
                if a_c < -c[_C_DECEL_A] and contact == 0:
                    s[_S_DECEL_T] += dt
                else:
                    s[_S_DECEL_T] = 0.0
    if stance and after_impact and (contact == 0 or s[_S_INREST] != 0.0):
        s[_S_PUSH] = 1.0
    push_off = s[_S_PUSH] != 0.0
    slide_v = c[_C_SLIDE_V]
    unc = c[_C_LEVER_UNC]
    ok_load = finite_load and load >= c[_C_MIN_LOAD] * W
    toe_off = math.isfinite(cop) and cop > c[_C_TOE_OFF_COP]
    if s[_S_SLIP] == 0.0 and after_impact and ok_load and not fault and not toe_off:
        if absolute:
            if contact == 0 and vc > slide_v:
                s[_S_SLIP] = 1.0 if a_c >= 0.0 else 2.0
                s[_S_ONSET] = s[_S_TVMIN]
            elif contact == 1 and push_off and vc < -slide_v:
                s[_S_SLIP] = -1.0
                s[_S_ONSET] = s[_S_TVMAX]
        elif contact == 0 and vc - s[_S_VMIN] - unc * abs(wy_c - s[_S_WMIN]) > slide_v and a_c > 0:
            s[_S_SLIP] = 1.0
            s[_S_ONSET] = s[_S_TVMIN]
        elif (
            contact == 1
            and push_off
            and s[_S_VMAX] - vc - unc * abs(wy_c - s[_S_WMAX]) > slide_v
            and a_c < 0
        ):
            s[_S_SLIP] = -1.0
            s[_S_ONSET] = s[_S_TVMAX]
        elif contact == 0 and s[_S_DECEL_T] >= c[_C_DECEL_T] and s[_S_VREF] - vc > slide_v:
            s[_S_SLIP] = 2.0
            s[_S_ONSET] = s[_S_TSTANCE]
        if s[_S_SLIP] != 0.0:
            s[_S_DIST] = 0.0
            s[_S_DANGER] = 0.0
    kind = s[_S_SLIP]
    u = 0.0  # the slide's speed along its direction (a lower bound without a known touchdown)
    a_along = 0.0
    if absolute:
        if kind > 0.0:
            u = vc
            a_along = a_c
        elif kind < 0.0:
            u = -vc
            a_along = -a_c
    elif kind == 1.0:
        u = vc - s[_S_VMIN] - unc * abs(wy_c - s[_S_WMIN])
        a_along = a_c
    elif kind == -1.0:
        u = s[_S_VMAX] - vc - unc * abs(wy_c - s[_S_WMAX])
        a_along = -a_c
    elif kind == 2.0:
        u = s[_S_VREF] - vc  # the speed it has lost since the impact: its speed was >= u
    if kind == 2.0 and contact != 0:
        u = 0.0  # a decelerating heel slide ends when the foot is off its heel
    if kind != 0.0 and (u < 0.5 * slide_v or not stance or fault):
        _end_slip(s)  # recovered (or nothing to judge on)
        kind = 0.0
    slipping = kind != 0.0
    v_proj = 0.0
    if slipping:
        s[_S_DIST] += u * dt
        H = c[_C_HORIZON]
        ap = max(a_along, 0.0)
        v_proj = u + ap * H
        d_proj = s[_S_DIST] + u * H + 0.5 * ap * H * H
        if kind == 2.0 and not absolute:
            v_proj = u  # decelerating from an unknown speed: only what it has shown
            d_proj = s[_S_DIST]
        backward_held = kind == -1.0 and c[_C_FIRE_BACK] == 0.0
        if (v_proj >= c[_C_FIRE_V] or d_proj >= c[_C_FIRE_D]) and not toe_off and not backward_held:
            s[_S_DANGER] = 1.0
    danger = slipping and s[_S_DANGER] != 0.0
    conf = 0.0
    if danger:
        conf = min(1.0, 0.5 + 0.25 * v_proj / c[_C_FIRE_V])
    elif slipping:
        conf = min(0.49, 0.49 * v_proj / c[_C_FIRE_V])
    sign = -1.0 if kind == -1.0 else 1.0
    out[0] = stamp
    out[1] = 1.0 if slipping else 0.0
    out[2] = conf
    out[3] = sign * u if slipping else 0.0
    out[4] = sign * s[_S_DIST] if slipping else 0.0
    out[5] = s[_S_ONSET] if slipping else math.nan
    out[6] = 1.0 if stance else 0.0
    out[7] = load if finite_load else math.nan
    out[8] = vc if stance else 0.0
    out[9] = ax
    out[10] = 1.0 if danger else 0.0
    out[11] = float(contact)
    out[12] = cop
    out[13] = a_c
    out[14] = s[_S_FAULT]
    out[15] = s[_S_VIMU] if stance else 0.0
    return OK


@njit(cache=True)
def _run(
    s, c, imu_t, accel, gyro, pitch, has_pitch, strain_t, strain, out, imu_code, strain_code
):  # has_pitch: one flag per IMU sample
    """Whole time-ordered streams through the same steps; a strain sample goes before an
    IMU sample of the same stamp (as the node holds the IMU back)."""
    j = 0
    ns = strain_t.shape[0]
    for i in range(imu_t.shape[0]):
        t = imu_t[i]
        while j < ns and strain_t[j] <= t:
            strain_code[j] = _strain_step(s, c, strain_t[j], strain[j])
            j += 1
        imu_code[i] = _imu_step(
            s,
            c,
            t,
            accel[i, 0],
            accel[i, 1],
            accel[i, 2],
            gyro[i, 0],
            gyro[i, 1],
            gyro[i, 2],
            pitch[i],
            has_pitch[i],
            out[i],
        )
    while j < ns:
        strain_code[j] = _strain_step(s, c, strain_t[j], strain[j])
        j += 1


_WARM = False


def _warm_up(c, n_state):
    """Load (or compile) the compiled steps once per process, before the first real sample:
    a node must not stall on its first IMU message while samples queue up."""
    global _WARM
    if _WARM:
        return
    s = np.zeros(n_state)
    out = np.empty(len(OUTPUT_FIELDS))
    _strain_step(s, c, 0.0, np.zeros(1))
    _imu_step(s, c, 0.0, 0.0, 0.0, 9.8, 0.0, 0.0, 0.0, 0.0, True, out)
    z = np.zeros(1)
    _run(
        s,
        c,
        z + 1.0,
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        z,
        np.zeros(1, np.bool_),
        z + 1.0,
        np.zeros((1, 1)),
        np.empty((1, len(OUTPUT_FIELDS))),
        np.zeros(1, np.int64),
        np.zeros(1, np.int64),
    )
    quaternion_pitch(1.0, 0.0, 0.0, 0.0)
    _WARM = True


class SlipDetector:
    """Streaming detector: feed strain and IMU samples in time order, get one estimate per IMU sample.

    ``cfg`` is read when the detector is made; after changing it (the node re-fits the load
    model from the wrench) call ``refresh_config``; a replaced ``cfg.load_model`` is noticed.
    """

    def __init__(self, config: DetectorConfig | None = None):
        self.cfg = schema.validate(config or DetectorConfig())
        self.rejected: dict[str, int] = {}
        self.last_rejection = ""
        self._out = np.empty(len(OUTPUT_FIELDS))
        self.refresh_config()
        self.reset()
        _warm_up(self._c, _N_STATE)

    def refresh_config(self):
        self._c = _pack_config(self.cfg)
        self._lm = self.cfg.load_model

    def reset(self):
        self._s = _new_state(self.cfg)

    def _config(self) -> np.ndarray:
        if self.cfg.load_model is not self._lm:
            self.refresh_config()
        return self._c

    # ---------------------------------------------------------------- input checks
    def _count(self, reason: str, n: int = 1):
        self.rejected[reason] = self.rejected.get(reason, 0) + n
        self.last_rejection = reason

    def count_wrong_frame(self, stream: str, frame_id: str, n: int = 1) -> str:
        """Count n samples of ``stream`` ('imu' or 'strain') refused for their frame id; the
        reason (for batch callers that drop such samples before ``run``)."""
        expected = self.cfg.imu_frame if stream == "imu" else self.cfg.strain_frame
        reason = f"{stream} frame {frame_id!r}, expected {expected!r}"
        self._count(reason, n)
        return reason

    def _reject(self, reason: str):
        self._count(reason)
        raise InputError(reason)

    def on_strain(self, stamp: float, axial_strains, frame_id: str | None = None) -> None:
        """Wall strain gauges (mean of the axial gauges) -> load estimate."""
        if frame_id is not None and frame_id != self.cfg.strain_frame:
            raise InputError(self.count_wrong_frame("strain", frame_id))
        vals = np.ascontiguousarray(axial_strains, dtype=np.float64).reshape(-1)
        try:
            stamp = float(stamp)
        except (TypeError, ValueError):
            self._reject(REASONS[STRAIN_NONFINITE])
        code = _strain_step(self._s, self._config(), stamp, vals)
        if code != OK:
            self._reject(REASONS[code])

    def on_imu(
        self, stamp: float, accel, gyro, pitch: float | None = None, frame_id: str | None = None
    ) -> SlipEstimate:
        """One IMU sample (specific force m/s^2, angular rate rad/s, optional pitch rad)."""
        if frame_id is not None and frame_id != self.cfg.imu_frame:
            raise InputError(self.count_wrong_frame("imu", frame_id))
        try:
            ax, ay, az = (float(x) for x in accel)
            wx, wy, wz = (float(x) for x in gyro)
            stamp = float(stamp)
            p = 0.0 if pitch is None else float(pitch)
        except (TypeError, ValueError):
            self._reject(REASONS[IMU_NONFINITE])
        o = self._out
        code = _imu_step(
            self._s, self._config(), stamp, ax, ay, az, wx, wy, wz, p, pitch is not None, o
        )
        if code != OK:
            self._reject(REASONS[code])
        return SlipEstimate(
            float(o[0]),
            bool(o[1]),
            float(o[2]),
            float(o[3]),
            float(o[4]),
            float(o[5]),
            bool(o[6]),
            float(o[7]),
            float(o[8]),
            float(o[9]),
            bool(o[10]),
            int(o[11]),
            float(o[12]),
            float(o[13]),
            int(o[14]),
            float(o[15]),
        )

    def run(
        self, imu_t, accel, gyro, pitch=None, strain_t=(), strain_axial=(), has_pitch=None
    ) -> dict:
        """Whole streams (time-ordered arrays) through the same compiled step as ``on_imu``.

        ``accel``, ``gyro``: (n, 3); ``pitch``: (n,) or None (integrate the gyro), NaN
        where a sample has no orientation when ``has_pitch`` (n, bool) says which have one;
        ``strain_axial``: (m, k) axial gauges per strain sample (the mean is used). Returns
        the OUTPUT_FIELDS as arrays (one row per IMU sample; refused samples are NaN and
        marked False in ``accepted``), plus ``strain_accepted``; refusals are counted in
        ``rejected`` as by the streaming API.
        """
        imu_t = np.ascontiguousarray(imu_t, dtype=np.float64).reshape(-1)
        n = imu_t.shape[0]
        accel = np.ascontiguousarray(accel, dtype=np.float64).reshape(n, 3)
        gyro = np.ascontiguousarray(gyro, dtype=np.float64).reshape(n, 3)
        if pitch is None:
            pitch, has_pitch = np.zeros(n), np.zeros(n, dtype=np.bool_)
        else:
            pitch = np.ascontiguousarray(pitch, dtype=np.float64).reshape(n)
            has_pitch = (
                np.ones(n, dtype=np.bool_)
                if has_pitch is None
                else np.ascontiguousarray(has_pitch, dtype=np.bool_).reshape(n)
            )
        strain_t = np.ascontiguousarray(strain_t, dtype=np.float64).reshape(-1)
        m = strain_t.shape[0]
        strain = np.asarray(strain_axial, dtype=np.float64)
        strain = np.ascontiguousarray(strain.reshape(m, -1) if m else np.zeros((0, 1)))
        out = np.full((n, len(OUTPUT_FIELDS)), np.nan)
        ic = np.zeros(n, dtype=np.int64)
        sc = np.zeros(m, dtype=np.int64)
        _run(
            self._s,
            self._config(),
            imu_t,
            accel,
            gyro,
            pitch,
            has_pitch,
            strain_t,
            strain,
            out,
            ic,
            sc,
        )
        for codes in (sc, ic):
            bad = codes[codes != OK]
            for code in np.unique(bad):
                self._count(REASONS[int(code)], int(np.count_nonzero(bad == code)))
        res = {k: out[:, i] for i, k in enumerate(OUTPUT_FIELDS)}
        res["accepted"] = ic == OK
        res["strain_accepted"] = sc == OK
        return res

    @property
    def fault(self) -> str:
        """The latched input fault (units, frame), '' for none: no slip is declared while set."""
        return fault_message(int(self._s[_S_FAULT]), float(self._s[_S_FAULT_VAL]))

    def health(self) -> dict:
        return {
            "rejected": dict(self.rejected),
            "last_rejection": self.last_rejection,
            "in_stance": bool(self._s[_S_STANCE]),
            "slipping": bool(self._s[_S_SLIP]),
            "fault": self.fault,
            "rests": int(self._s[_S_NREST]),
            "attitude_error_rad": float(self._s[_S_POFF]),
            "gyro_bias_rad_s": float(self._s[_S_GBIAS]),
        }


def run_batch(detector: SlipDetector, imu_t, accel, gyro, pitch, strain_t, strain_axial):
    """Feed whole streams (time-ordered arrays) through a detector; merge by time.

    Returns a dict of arrays (the OUTPUT_FIELDS), one per IMU sample.
    The same compiled per-sample step as the node: offline evaluation and the live graph
    agree. Raises InputError on the first refused sample, as the streaming API would.
    """
    res = detector.run(imu_t, accel, gyro, pitch, strain_t, strain_axial)
    if not (res["accepted"].all() and res["strain_accepted"].all()):
        raise InputError(detector.last_rejection)
    out = {k: res[k] for k in OUTPUT_FIELDS}
    return out
