"""Sensor models: what the sole's and the rigs' sensors report, sampled from the plant's truth.

ROS-free core. The plant records truth rows (``engine.OUT_NAMES``) every
``integrator.record_interval``; each sensor resamples that truth on its own clock and adds what a
real device adds. For sensor ``s`` with spec ``(rate, delay, cutoff_hz, filter_order, bias,
noise_std, quantization)`` the sample stamped ``t_k = k / rate`` (absolute grid, k integer) is::

    u_k = truth_s(t_k - delay)            # truth linearly interpolated between recorded rows
                                          # (held at the first row before the first row)
    y_k = butterworth_s(u_0 .. u_k)       # causal low-pass on the sensor's own samples, state
                                          # kept, started at steady state on the first sample
    v_k = Q(y_k + bias + noise_std * n_k) # n_k ~ N(0, 1), one PCG64 stream per sensor;
                                          # Q rounds to the quantization step (0 = off)

A sample falls due once the truth reaches its stamp (``t_k <= t`` of the newest row), so its
value depends only on the truth, never on how the rows were chunked: ``SensorBank.update`` fed
row by row, in chunks, or ``sample_all`` on a whole ``Result`` give bit-identical samples
(``sample_all`` *is* one ``SensorBank.update_streams`` call).

Frames (REP 103 / REP 145). The plant is sagittal: plant x forward (along the floor), plant y up
(normal to the floor). ROS frames here are x forward, y left, z up, so plant y -> ROS z. The IMU
is on the sole (M2); its frame is the floor frame rotated by the sole pitch ``theta(t)`` about the
IMU y axis (right-hand rule: positive pitch turns +x towards -z, i.e. toe down). It reports
specific force ``f = R_y(theta)^T (a - g_vec)`` (at rest on a level floor: +9.80665 m/s^2 on z;
pitched by theta: x reads -g sin(theta), z reads g cos(theta)) and angular rate
``(0, dtheta/dt, 0)``. ``g_vec`` includes the floor slope ``environment.slope_deg`` exactly as the
plant applies it. Wrench, force plate and load cell report in the floor frame (not pitched).

Sensors, their fields and units:

=============  ==========================================  ================================
name           fields                                      truth
=============  ==========================================  ================================
imu_accel      accel_x, accel_y, accel_z (m/s^2)           ax2, ay2, gravity, pitch
imu_gyro       gyro_x, gyro_y, gyro_z (rad/s)              pitch rate
strain         wall<i>_axial, wall<i>_shear (m/m)          wall_u_axial / H, wall_u_transverse / H
wrench         force_x/y/z (N), torque_x/y/z (N m)         friction_ground, 0, normal_ground, 0..
pressure       p<i> (Pa, absolute)                         p0 .. p<n_bladders-1>
force_plate    force_x, force_y, force_z (N)               friction_ground, 0, normal_ground
load_cell      force_x, force_z (N)                        drive_fx, drive_fy
imu_orientation pitch (rad)                                pitch (the IMU's onboard AHRS)
=============  ==========================================  ================================

``imu_orientation`` is the attitude estimate a real sole's IMU computes on board (sensor
fusion running through the swing phase, which the stance-only plant does not simulate); it
goes into ``sensor_msgs/Imu.orientation``.

``H`` is ``geometry.bladder_height`` (the wall length); there are ``geometry.n_inner_walls``
walls (all walls deform alike in the lumped plant, but each gauge has its own noise). The wrench
and the plate report the force of the ground on the sole (ground reaction force).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy import signal

from slipsole_common import schema
from slipsole_common.schema import param

from .engine import OUT_NAMES
from .params import ParameterError, SoleParams, load_yaml, ros_parameters_section, unflatten

# fixed order: noise streams are spawned in this order, so enabling or disabling one sensor
# never changes another sensor's noise
SENSOR_NAMES = (
    "imu_accel",
    "imu_gyro",
    "strain",
    "wrench",
    "pressure",
    "force_plate",
    "load_cell",
    "imu_orientation",
)

STANDARD_GRAVITY = 9.80665  # m/s^2, for datasheet g and dps conversions


def butterworth_enbw(cutoff_hz: float, order: int) -> float:
    """Equivalent noise bandwidth (Hz) of an n-th order Butterworth: fc x / sin(x), x = pi/2n."""
    x = math.pi / (2 * order)
    return cutoff_hz * x / math.sin(x)


def noise_std_from_density(
    density: float, rate: float, cutoff_hz: float = 0.0, order: int = 2
) -> float:
    """Per-sample noise std from a datasheet noise density (unit/sqrt(Hz)): density sqrt(ENBW).

    ENBW is the Butterworth noise bandwidth of the cutoff, or rate/2 (Nyquist) without a filter.
    """
    bw = rate / 2.0 if cutoff_hz <= 0 else min(butterworth_enbw(cutoff_hz, order), rate / 2.0)
    return density * math.sqrt(bw)


# ---------------------------------------------------------------------------- specification
@dataclass
class SensorSpec:
    """One sensor's acquisition: rate (Hz), noise std, bias, pure delay (s), low-pass, ADC step.

    ``noise_std``, ``bias`` and ``quantization`` are in the sensor's units; each is one number for
    all channels or a list with one entry per channel. ``cutoff_hz`` 0 = no filter; otherwise a
    Butterworth low-pass of ``filter_order`` 1 or 2 below the Nyquist frequency rate/2
    (scipy.signal.butter, i.e. the bilinear map: its sampled step response equals the analog
    one started half a sample earlier).
    """

    enabled: bool = param(True, desc="the sensor reports (false: no stream)")
    rate: float = param(
        1000.0,
        unit="Hz",
        lo=0.0,
        hi=1e6,
        lo_open=True,
        desc="sample rate; samples are stamped k / rate",
    )
    noise_std: float | list[float] = param(
        0.0,
        unit="sensor unit",
        lo=0.0,
        desc="std of white noise per sample; one number or one per channel",
    )
    bias: float | list[float] = param(
        0.0, unit="sensor unit", desc="constant offset; one number or one per channel"
    )
    delay: float = param(
        0.0, unit="s", lo=0.0, hi=10.0, desc="pure delay: the sample at t shows truth at t - delay"
    )
    cutoff_hz: float = param(
        0.0, unit="Hz", lo=0.0, desc="Butterworth low-pass cutoff, below rate / 2; 0 = no filter"
    )
    filter_order: int = param(2, choices=(1, 2), desc="order of the Butterworth low-pass")
    quantization: float | list[float] = param(
        0.0, unit="sensor unit", lo=0.0, desc="ADC step; 0 = none; one number or one per channel"
    )

    def cross_check(self, path: str):
        if self.cutoff_hz > 0 and self.cutoff_hz >= self.rate / 2.0:
            raise ParameterError(
                f"{path}.cutoff_hz",
                f"must be below the Nyquist frequency "
                f"rate/2 = {self.rate / 2.0:g} Hz, got {self.cutoff_hz!r}",
            )


# Defaults. Datasheet numbers are typical values of the device class named, quoted from memory of
# the manufacturers' published datasheets (no datasheet is stored in this repository: check them
# before relying on a number). Bias defaults to 0 (offsets calibrated out at rest).
# Noise std per sample = noise density x sqrt(equivalent noise bandwidth of the filter).
_IMU_RATE = 1000.0  # Hz, MEMS IMU output data rate used for the sole
_IMU_CUTOFF = 200.0  # Hz, on-chip digital low-pass (MPU-6500 class offers ~184-250 Hz settings)
# InvenSense MPU-6500 class: accelerometer noise density 300 ug/sqrt(Hz), +-16 g range, 16 bit
_ACCEL_DENSITY = 300e-6 * STANDARD_GRAVITY  # (m/s^2)/sqrt(Hz)
_ACCEL_LSB = 16.0 * STANDARD_GRAVITY / 32768.0  # m/s^2 per count (4.79e-3)
# MPU-6500 class: gyroscope rate noise density 0.01 dps/sqrt(Hz), +-2000 dps range, 16 bit
_GYRO_DENSITY = math.radians(0.01)  # (rad/s)/sqrt(Hz)
_GYRO_LSB = math.radians(2000.0 / 32768.0)  # rad/s per count (1.07e-3)


def _imu_accel_spec() -> SensorSpec:
    return SensorSpec(
        rate=_IMU_RATE,
        cutoff_hz=_IMU_CUTOFF,
        filter_order=2,
        noise_std=noise_std_from_density(_ACCEL_DENSITY, _IMU_RATE, _IMU_CUTOFF, 2),
        quantization=_ACCEL_LSB,
    )  # noise 0.0438 m/s^2 per sample


def _imu_gyro_spec() -> SensorSpec:
    return SensorSpec(
        rate=_IMU_RATE,
        cutoff_hz=_IMU_CUTOFF,
        filter_order=2,
        noise_std=noise_std_from_density(_GYRO_DENSITY, _IMU_RATE, _IMU_CUTOFF, 2),
        quantization=_GYRO_LSB,
    )  # noise 2.60e-3 rad/s per sample


def _strain_spec() -> SensorSpec:
    # 350 ohm foil gauge (GF 2.0) in a quarter bridge at 2.5 V excitation (1.25 uV per
    # microstrain) read by a 24-bit delta-sigma bridge ADC (ADS1220 class) at 1 kSPS: about
    # 1-2 microstrain rms; 2e-6 taken. Not clipped: a foil gauge's range is only a few
    # percent, far below the silicone walls' collapse; treat large readings as a stretchable gauge.
    return SensorSpec(rate=1000.0, noise_std=2e-6)


def _wrench_spec() -> SensorSpec:
    # ATI Mini45-class 6-axis F/T cell (SI-580-20 calibration): resolution 1/4 N on forces,
    # ~1/188 N m on torques, taken as the noise std; 1 kHz output, no extra filter.
    return SensorSpec(rate=1000.0, noise_std=[0.25, 0.25, 0.25, 0.0053, 0.0053, 0.0053])


def _pressure_spec() -> SensorSpec:
    # 0-800 kPa absolute amplified MEMS pressure sensor (Honeywell ABP class), 14-bit digital
    # output over 10-90 % of the counts: 800 kPa / 13107 counts = 61 Pa per count; noise ~1 count.
    return SensorSpec(rate=1000.0, noise_std=61.0, quantization=800e3 / 13107.0)


def _force_plate_spec() -> SensorSpec:
    # AMTI OR6-7-class plate with its amplifier sampled at 1 kHz; noise of order 0.25 N on the
    # shear forces and 0.5 N on the vertical force. Rig-only: disabled unless a rig enables it.
    return SensorSpec(enabled=False, rate=1000.0, noise_std=[0.25, 0.25, 0.5])


def _load_cell_spec() -> SensorSpec:
    # rig actuator load cell (2 kN-class S-beam with bridge amplifier, ~0.025 % FS noise = 0.5 N)
    # at 1 kHz. Rig-only: disabled unless a rig enables it.
    return SensorSpec(enabled=False, rate=1000.0, noise_std=0.5)


def _imu_orientation_spec() -> SensorSpec:
    # onboard AHRS (BNO08x / ICM-20948 DMP class) game rotation vector at 1 kHz: short-term
    # pitch noise of a few tenths of a degree; 0.005 rad (0.29 deg) taken, no bias.
    return SensorSpec(rate=_IMU_RATE, noise_std=0.005)


@dataclass
class SensorSuite:
    """One SensorSpec per sensor (names in SENSOR_NAMES); defaults documented above."""

    imu_accel: SensorSpec = field(default_factory=_imu_accel_spec)
    imu_gyro: SensorSpec = field(default_factory=_imu_gyro_spec)
    strain: SensorSpec = field(default_factory=_strain_spec)
    wrench: SensorSpec = field(default_factory=_wrench_spec)
    pressure: SensorSpec = field(default_factory=_pressure_spec)
    force_plate: SensorSpec = field(default_factory=_force_plate_spec)
    load_cell: SensorSpec = field(default_factory=_load_cell_spec)
    imu_orientation: SensorSpec = field(default_factory=_imu_orientation_spec)

    def validate(self, prefix: str = "sensors") -> SensorSuite:
        validate_suite(self, prefix)
        return self

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def ideal(cls, rate: float = 1000.0) -> SensorSuite:
        """Every sensor enabled at ``rate`` with no noise, bias, delay, filter or quantization."""
        return cls(**{n: SensorSpec(rate=rate) for n in SENSOR_NAMES})


def _finite_number(v) -> bool:
    return (
        isinstance(v, (int, float, np.integer, np.floating))
        and not isinstance(v, bool)
        and math.isfinite(v)
    )


def _per_channel(value, path: str, n_channels: int | None, nonneg: bool) -> np.ndarray:
    """Validate a number-or-list field; returns it as an array (length n_channels if known)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        items = list(value)
        if n_channels is not None and len(items) != n_channels:
            raise ParameterError(
                path,
                f"has {len(items)} entries; the sensor has {n_channels} "
                "channels (give one number or one per channel)",
            )
    else:
        items = [value]
    for i, v in enumerate(items):
        sub = (
            path
            if len(items) == 1 and not isinstance(value, (list, tuple, np.ndarray))
            else f"{path}[{i}]"
        )
        if not _finite_number(v):
            raise ParameterError(sub, f"must be a finite number, got {v!r}")
        if nonneg and v < 0:
            raise ParameterError(sub, f"must be >= 0, got {v!r}")
    arr = np.asarray(items, dtype=float)
    if n_channels is not None and arr.size == 1:
        arr = np.full(n_channels, arr[0])
    return arr


def validate_spec(spec: SensorSpec, path: str, n_channels: int | None = None) -> None:
    """Refuse a malformed sensor spec with a ParameterError naming the field (the schema's
    checks, plus the channel count of per-channel lists when ``n_channels`` is known)."""
    if not isinstance(spec, SensorSpec):
        raise ParameterError(path, f"expected a SensorSpec, got {type(spec).__name__}")
    schema.validate(spec, path)
    for name in ("noise_std", "bias", "quantization"):
        _per_channel(getattr(spec, name), f"{path}.{name}", n_channels, nonneg=name != "bias")


def validate_suite(suite: SensorSuite, prefix: str = "sensors") -> None:
    if not isinstance(suite, SensorSuite):
        raise ParameterError(prefix, f"expected a SensorSuite, got {type(suite).__name__}")
    schema.validate(suite, prefix)


def sensor_suite_from_dict(data: Mapping | None, path: str = "sensors") -> SensorSuite:
    """Defaults overlaid with ``{sensor: {field: value}}`` (or dotted ROS-style keys)."""
    if data and not isinstance(data, Mapping):
        raise ParameterError(path, f"expected a mapping, got {type(data).__name__}")
    return schema.from_dict(SensorSuite, dict(data or {}), path)


def load_sensor_suite(path) -> SensorSuite:
    """Load from YAML: ``{sensors: {...}}`` or a ROS params file with ``sensors.*`` keys."""
    doc = ros_parameters_section(load_yaml(path))
    if isinstance(doc, dict) and any(k.startswith("sensors.") for k in doc):
        doc = unflatten(doc)
    if not isinstance(doc, dict) or "sensors" not in doc:
        raise ParameterError(f"{path}", "expected a top-level 'sensors' mapping")
    return sensor_suite_from_dict(doc["sensors"], "sensors")


# ---------------------------------------------------------------------------- pitch profile
class PitchProfile:
    """Sole pitch angle theta(t) (rad, about the IMU y axis) and its rate (rad/s).

    Build from a callable ``theta(t)`` (should accept numpy arrays; the rate is then a central
    difference with step ``h``), a pair ``(theta, theta_dot)`` of callables, or a table of rows
    ``[t, theta]`` (linear interpolation, held past the ends; the rate is the slope of the
    segment, 0 outside, the right segment at a knot) so the gyro integrates back to the angle.
    """

    def __init__(self, angle: Callable, rate: Callable):
        self._angle = angle
        self._rate = rate

    def angle(self, t: np.ndarray) -> np.ndarray:
        return _call_vectorised(self._angle, t, "pitch")

    def rate(self, t: np.ndarray) -> np.ndarray:
        return _call_vectorised(self._rate, t, "pitch rate")

    @classmethod
    def from_table(cls, table) -> PitchProfile:
        a = np.asarray(table, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 1:
            raise ParameterError("pitch", f"table must have rows [t, theta], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError("pitch", "table has non-finite values")
        if np.any(np.diff(a[:, 0]) <= 0):
            raise ParameterError("pitch", "table times must be strictly increasing")
        tt, th = a[:, 0].copy(), a[:, 1].copy()
        slope = np.diff(th) / np.diff(tt) if len(tt) > 1 else np.zeros(0)

        def rate(t):
            t = np.asarray(t, dtype=float)
            i = np.searchsorted(tt, t, side="right") - 1
            inside = (i >= 0) & (i < len(slope))
            out = np.zeros(t.shape)
            out[inside] = slope[i[inside]]
            return out

        return cls(lambda t: np.interp(t, tt, th), rate)

    @classmethod
    def from_callable(cls, theta: Callable, h: float = 1e-5) -> PitchProfile:
        def rate(t):
            t = np.asarray(t, dtype=float)
            return (
                _call_vectorised(theta, t + h, "pitch") - _call_vectorised(theta, t - h, "pitch")
            ) / (2.0 * h)

        return cls(theta, rate)


def _table(a, what: str, min_cols: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[1] < min_cols or a.shape[0] < 1:
        raise ParameterError(what, f"table must have rows [t, ...], got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(what, "table has non-finite values")
    if np.any(np.diff(a[:, 0]) <= 0):
        raise ParameterError(what, "table times must be strictly increasing")
    return a


class FootMotion(PitchProfile):
    """The rolling foot as the sole's sensors see it (gait.py, foot.py).

    The sole pitch (as PitchProfile) plus, optionally, ``lever``: rows ``[t, a_x, a_y]``, the
    IMU's acceleration relative to the contact point in the floor frame (m/s^2, plant x
    forward, y up: the tangential, centripetal and impact terms of foot.imu_kinematics),
    added to the contact's acceleration (ax2, ay2) before the rotation into the IMU frame; and
    ``strain_offset``: rows ``[t, d_0 .. d_{n-1}]``, each inner wall's axial strain offset from
    the lumped plant's (the load following the centre of pressure), added to wall i's axial
    gauge. Both interpolate linearly and hold their end rows past the ends.
    """

    def __init__(self, angle: Callable, rate: Callable, lever=None, strain_offset=None):
        super().__init__(angle, rate)
        self._lever = None if lever is None else _table(lever, "imu_lever", 3)
        self._strain = None if strain_offset is None else _table(strain_offset, "strain", 1)

    @classmethod
    def from_tables(cls, pitch, lever=None, strain_offset=None) -> FootMotion:
        base = PitchProfile.from_table(pitch)
        return cls(base._angle, base._rate, lever, strain_offset)

    def lever_accel(self, t: np.ndarray) -> np.ndarray:
        """(n, 2) floor-frame acceleration of the IMU relative to the contact (m/s^2)."""
        t = np.asarray(t, dtype=float)
        if self._lever is None:
            return np.zeros((t.shape[0], 2))
        a = self._lever
        return np.column_stack([np.interp(t, a[:, 0], a[:, 1]), np.interp(t, a[:, 0], a[:, 2])])

    def strain_offset(self, t: np.ndarray, n_walls: int) -> np.ndarray | None:
        """(n, n_walls) axial strain offsets, or None (no table)."""
        if self._strain is None:
            return None
        a = self._strain
        if a.shape[1] - 1 != n_walls:
            raise ParameterError(
                "strain",
                f"the strain offset table has {a.shape[1] - 1} walls, the sole {n_walls}",
            )
        t = np.asarray(t, dtype=float)
        return np.column_stack([np.interp(t, a[:, 0], a[:, 1 + i]) for i in range(n_walls)])


def _call_vectorised(fn, t: np.ndarray, what: str) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    out = None
    try:
        res = np.asarray(fn(t), dtype=float)
        if res.shape == t.shape:
            out = res
    except (TypeError, ValueError):
        pass
    if out is None:  # a scalar-only callable (or one returning a constant): call per element
        out = np.array([float(fn(float(x))) for x in t.ravel()]).reshape(t.shape)
    if not np.all(np.isfinite(out)):
        raise ParameterError(what, "profile returned a non-finite value")
    return out


def pitch_profile(pitch) -> PitchProfile | None:
    """None | PitchProfile (or FootMotion) | callable | (angle, rate) callables | [t, theta]
    table -> profile."""
    if pitch is None or isinstance(pitch, PitchProfile):
        return pitch
    if isinstance(pitch, tuple) and len(pitch) == 2 and all(callable(p) for p in pitch):
        return PitchProfile(pitch[0], pitch[1])
    if callable(pitch):
        return PitchProfile.from_callable(pitch)
    try:
        return PitchProfile.from_table(pitch)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(
            "pitch",
            "expected a callable theta(t), (theta, rate) callables or "
            f"a [t, theta] table, got {type(pitch).__name__}",
        ) from exc


# ---------------------------------------------------------------------------- output
@dataclass
class SensorStream:
    """Samples of one sensor: stamps (s, sample instants), values (n x channels), field names."""

    name: str
    fields: tuple
    units: tuple
    stamps: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return self.stamps.shape[0]

    def column(self, field_name: str) -> np.ndarray:
        try:
            return self.values[:, self.fields.index(field_name)]
        except ValueError:
            raise KeyError(
                f"{self.name} has no field {field_name!r}; fields: {', '.join(self.fields)}"
            ) from None

    @staticmethod
    def concat(parts: list) -> SensorStream:
        """Join consecutive streams of one sensor (e.g. from successive update_streams calls)."""
        p0 = parts[0]
        return SensorStream(
            p0.name,
            p0.fields,
            p0.units,
            np.concatenate([p.stamps for p in parts]),
            np.concatenate([p.values for p in parts]),
        )


def merge_streams(chunks: list) -> dict:
    """List of ``update_streams`` results -> one dict of joined SensorStreams."""
    if not chunks:
        return {}
    return {name: SensorStream.concat([c[name] for c in chunks]) for name in chunks[0]}


# ---------------------------------------------------------------------------- filter kernel
@njit(cache=True)
def _sos_filter(sos, x, zi):
    """Causal cascaded biquads (transposed direct form II, as scipy.signal.sosfilt); zi updated."""
    n, m = x.shape
    ns = sos.shape[0]
    y = np.empty_like(x)
    for i in range(n):
        for c in range(m):
            xc = x[i, c]
            for s in range(ns):
                xn = sos[s, 0] * xc + zi[s, 0, c]
                zi[s, 0, c] = sos[s, 1] * xc - sos[s, 4] * xn + zi[s, 1, c]
                zi[s, 1, c] = sos[s, 2] * xc - sos[s, 5] * xn
                xc = xn
            y[i, c] = xc
    return y


def first_sample_index(t0: float, rate: float) -> int:
    """Smallest k with k / rate >= t0."""
    k = math.ceil(t0 * rate)
    while (k - 1) / rate >= t0:
        k -= 1
    while k / rate < t0:
        k += 1
    return k


def last_sample_index(t1: float, rate: float) -> int:
    """Largest k with k / rate <= t1."""
    k = math.floor(t1 * rate)
    while (k + 1) / rate <= t1:
        k += 1
    while k / rate > t1:
        k -= 1
    return k


# ---------------------------------------------------------------------------- the bank
@functools.lru_cache(maxsize=64)
def _butter_lowpass(order: int, cutoff_hz: float, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Butterworth low-pass sections and their unit steady state, designed once per
    (order, cutoff, rate): the design costs more than filtering a whole stance. Shared
    between sensors: never written to (the filter state lives in ``_Sensor.zi``)."""
    sos = np.ascontiguousarray(
        signal.butter(order, cutoff_hz, btype="low", fs=rate, output="sos"), dtype=float
    )
    return sos, signal.sosfilt_zi(sos)


class _Sensor:
    """Per-sensor state: channel map from truth, filter state, noise stream, ADC."""

    def __init__(self, name, spec, fields, units, columns, transform, rng):
        self.name = name
        self.spec = spec
        self.fields = tuple(fields)
        self.units = tuple(units)
        self.columns = columns  # truth column names it reads
        self.transform = transform  # (V: dict col -> array, q: times) -> (n, m) channels
        self.rng = rng
        m = len(self.fields)
        path = f"sensors.{name}"
        validate_spec(spec, path, m)
        self.noise = _per_channel(spec.noise_std, f"{path}.noise_std", m, True)
        self.bias = _per_channel(spec.bias, f"{path}.bias", m, False)
        self.quant = _per_channel(spec.quantization, f"{path}.quantization", m, True)
        self.has_noise = bool(np.any(self.noise > 0))
        self.has_bias = bool(np.any(self.bias != 0))
        self.qmask = self.quant > 0
        self.has_quant = bool(np.any(self.qmask))
        self.qsafe = np.where(self.qmask, self.quant, 1.0)
        self.sos: np.ndarray | None
        if spec.cutoff_hz > 0:
            self.sos, self.zi_unit = _butter_lowpass(
                int(spec.filter_order), float(spec.cutoff_hz), float(spec.rate)
            )
        else:
            self.sos = None
        self.zi = None

    def process(self, x: np.ndarray) -> np.ndarray:
        """Truth channels at the sample instants -> reported values (stateful)."""
        if self.sos is not None:
            if self.zi is None:  # start at steady state on the first sample
                self.zi = np.ascontiguousarray(self.zi_unit[:, :, None] * x[0][None, None, :])
            x = _sos_filter(self.sos, np.ascontiguousarray(x), self.zi)
        if self.has_bias:
            x = x + self.bias
        if self.has_noise:
            x = x + self.rng.standard_normal(x.shape) * self.noise
        if self.has_quant:
            x = np.where(self.qmask, np.round(x / self.qsafe) * self.qsafe, x)
        return x


class _Group:
    """Sensors sharing rate and delay share sample instants and one truth interpolation."""

    def __init__(self, rate, delay, sensors):
        self.rate = rate
        self.delay = delay
        self.sensors = sensors
        self.k_next = None  # index of the next sample instant


class SensorBank:
    """Streaming sensor sampler: feed truth rows at increasing times, get the samples now due.

    ``suite``: SensorSuite; ``params``: the SoleParams of the run (gravity, slope, wall length,
    counts of walls and bladders); ``seed``: int, one independent PCG64 stream per sensor via
    ``SeedSequence(seed).spawn``; ``pitch``: sole pitch profile (see ``pitch_profile``).
    """

    def __init__(self, suite: SensorSuite, params: SoleParams, seed: int = 0, pitch=None):
        validate_suite(suite)
        if not isinstance(params, SoleParams):
            raise ParameterError("params", f"expected SoleParams, got {type(params).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterError("seed", f"must be an integer >= 0, got {seed!r}")
        self.suite = suite
        self.params = params
        self.seed = int(seed)
        self.pitch = pitch_profile(pitch)
        children = np.random.SeedSequence(self.seed).spawn(len(SENSOR_NAMES))
        rngs = {n: np.random.Generator(np.random.PCG64(c)) for n, c in zip(SENSOR_NAMES, children)}

        self._sensors: list[_Sensor] = []
        for name in SENSOR_NAMES:
            spec = getattr(suite, name)
            if not spec.enabled:
                continue
            fields, units, columns, transform = self._definition(name)
            if not fields:  # e.g. no inner walls: nothing to measure
                continue
            self._sensors.append(_Sensor(name, spec, fields, units, columns, transform, rngs[name]))
        self._by_name = {s.name: s for s in self._sensors}
        cols: list[str] = []
        for s in self._sensors:
            for c in s.columns:
                if c not in cols:
                    cols.append(c)
        self.columns = tuple(cols)  # truth columns this bank reads
        oc = {c: i for i, c in enumerate(OUT_NAMES)}
        # column indices for rows laid out as engine.OUT_NAMES; None if a column is not there
        # (e.g. p4 with more than 4 bladders: then the missing-column error names it)
        self._out_idx = (
            np.array([oc[c] for c in cols], dtype=int) if all(c in oc for c in cols) else None
        )
        groups: dict = {}
        for s in self._sensors:
            key = (float(s.spec.rate), float(s.spec.delay))
            groups.setdefault(key, []).append(s)
        self._groups = [_Group(r, d, ss) for (r, d), ss in groups.items()]
        self._order = {n: i for i, n in enumerate(SENSOR_NAMES)}
        self._bt = np.empty(0)  # buffered truth times
        self._bv = np.empty((0, len(self.columns)))  # buffered truth values
        self._t_last = -math.inf

    # ---------------------------------------------------------------- definitions
    def _definition(self, name):
        p = self.params
        th = math.radians(p.environment.slope_deg)
        g = p.environment.gravity
        gx, gy = -g * math.sin(th), -g * math.cos(th)  # gravity in the floor frame (plant)
        pitch = self.pitch
        lever = pitch.lever_accel if isinstance(pitch, FootMotion) else None
        if name == "imu_accel":

            def f(V, q):
                fx = V["ax2"] - gx  # specific force a - g_vec, floor frame (REP 145)
                fz = V["ay2"] - gy
                if lever is not None:  # the IMU's motion about the contact (FootMotion)
                    la = lever(q)
                    fx = fx + la[:, 0]
                    fz = fz + la[:, 1]
                out = np.zeros((q.shape[0], 3))
                if pitch is None:
                    out[:, 0] = fx
                    out[:, 2] = fz
                else:
                    a = pitch.angle(q)
                    c, s = np.cos(a), np.sin(a)
                    out[:, 0] = c * fx - s * fz  # R_y(theta)^T f
                    out[:, 2] = s * fx + c * fz
                return out

            return ("accel_x", "accel_y", "accel_z"), ("m/s^2",) * 3, ("ax2", "ay2"), f
        if name == "imu_gyro":

            def f(V, q):
                out = np.zeros((q.shape[0], 3))
                if pitch is not None:
                    out[:, 1] = pitch.rate(q)
                return out

            return ("gyro_x", "gyro_y", "gyro_z"), ("rad/s",) * 3, (), f
        if name == "imu_orientation":

            def f(V, q):
                out = np.zeros((q.shape[0], 1))
                if pitch is not None:
                    out[:, 0] = pitch.angle(q)
                return out

            return ("pitch",), ("rad",), (), f
        if name == "strain":
            nw = p.geometry.n_inner_walls
            L = p.geometry.bladder_height

            def f(V, q):
                ax = V["wall_u_axial"] / L
                sh = V["wall_u_transverse"] / L
                out = np.tile(np.stack([ax, sh], axis=1), (1, nw))
                off = pitch.strain_offset(q, nw) if isinstance(pitch, FootMotion) else None
                if off is not None:  # each wall's share of the load (centre of pressure)
                    out[:, 0::2] += off
                return out

            fields = tuple(x for i in range(nw) for x in (f"wall{i}_axial", f"wall{i}_shear"))
            return fields, ("m/m",) * len(fields), ("wall_u_axial", "wall_u_transverse"), f
        if name == "wrench":

            def f(V, q):
                out = np.zeros((q.shape[0], 6))
                out[:, 0] = V["friction_ground"]
                out[:, 2] = V["normal_ground"]
                return out

            return (
                ("force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z"),
                ("N",) * 3 + ("N m",) * 3,
                ("friction_ground", "normal_ground"),
                f,
            )
        if name == "pressure":
            nb = p.geometry.n_bladders
            cols = tuple(f"p{i}" for i in range(nb))

            def f(V, q):
                return np.stack([V[c] for c in cols], axis=1)

            return cols, ("Pa",) * nb, cols, f
        if name == "force_plate":

            def f(V, q):
                out = np.zeros((q.shape[0], 3))
                out[:, 0] = V["friction_ground"]
                out[:, 2] = V["normal_ground"]
                return out

            return (
                ("force_x", "force_y", "force_z"),
                ("N",) * 3,
                ("friction_ground", "normal_ground"),
                f,
            )
        if name == "load_cell":

            def f(V, q):
                return np.stack([V["drive_fx"], V["drive_fy"]], axis=1)

            return ("force_x", "force_z"), ("N",) * 2, ("drive_fx", "drive_fy"), f
        raise AssertionError(name)

    # ---------------------------------------------------------------- introspection
    @property
    def names(self) -> tuple:
        """Enabled sensors that produce samples, in SENSOR_NAMES order."""
        return tuple(s.name for s in self._sensors)

    def fields(self, name: str) -> tuple:
        return self._by_name[name].fields

    def units(self, name: str) -> tuple:
        return self._by_name[name].units

    # ---------------------------------------------------------------- input
    def _block(self, t, truth):
        """Normalise (t, truth) to (times array, values matrix over self.columns), checked."""
        scalar = np.ndim(t) == 0
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        if ts.ndim != 1:
            raise ParameterError(
                "truth.t", f"expected a time or 1-D array of times, got shape {ts.shape}"
            )
        n = ts.shape[0]
        # a plant Result holds its rows in .data (an ndarray's own .data is its buffer)
        rows = truth if isinstance(truth, np.ndarray) else getattr(truth, "data", None)
        if isinstance(rows, np.ndarray) and rows.ndim == 1 and scalar:
            rows = rows[None, :]  # one row
        if (
            self._out_idx is not None
            and isinstance(rows, np.ndarray)
            and rows.ndim == 2
            and rows.shape[1] == len(OUT_NAMES)
        ):
            # fast path: rows laid out as engine.OUT_NAMES (Result.data or a plant chunk)
            if rows.shape[0] != n:
                raise ParameterError("truth", f"has {rows.shape[0]} rows, t has {n} values")
            vals = rows[:, self._out_idx].astype(float, copy=True)
            return self._check(ts, vals)
        vals = np.empty((n, len(self.columns)))
        for j, c in enumerate(self.columns):
            try:
                v = truth[c]
            except (KeyError, IndexError, TypeError):
                users = ", ".join(s.name for s in self._sensors if c in s.columns)
                raise ParameterError(
                    f"truth.{c}", f"missing from the truth (needed by {users})"
                ) from None
            v = np.asarray(v, dtype=float)
            if scalar and v.ndim == 0:
                v = v.reshape(1)
            if v.shape != (n,):
                raise ParameterError(f"truth.{c}", f"has shape {v.shape}, t has {n} values")
            vals[:, j] = v
        return self._check(ts, vals)

    def _check(self, ts, vals):
        n = ts.shape[0]
        if n:
            if not np.all(np.isfinite(ts)):
                raise ParameterError("truth.t", "non-finite time")
            if ts[0] <= self._t_last or np.any(np.diff(ts) <= 0):
                raise ParameterError(
                    "truth.t",
                    "times must be strictly increasing across calls "
                    f"(last {self._t_last!r}, got {ts[0]!r}..{ts[-1]!r})",
                )
            bad = ~np.isfinite(vals)
            if bad.any():
                i, j = np.argwhere(bad)[0]
                raise ParameterError(
                    f"truth.{self.columns[j]}", f"non-finite value {vals[i, j]!r} at t={ts[i]!r}"
                )
        return ts, vals

    # ---------------------------------------------------------------- sampling core
    def update_streams(self, t, truth) -> dict:
        """Add truth rows (scalar t + dict of scalars, or arrays) -> {name: SensorStream} due now.

        ``truth`` is a mapping from column names (engine.OUT_NAMES) to values (only
        ``self.columns`` are read), a plant ``Result``, or an ndarray of rows laid out as
        engine.OUT_NAMES (the fast path; one row may be 1-D with scalar ``t``). Times must
        increase strictly across calls. Every enabled sensor gets a stream (possibly empty).
        """
        ts, vals = self._block(t, truth)
        out = {}
        if ts.shape[0]:
            self._bt = np.concatenate((self._bt, ts))
            self._bv = np.concatenate((self._bv, vals))
            self._t_last = float(ts[-1])
        bt, bv = self._bt, self._bv
        nb = bt.shape[0]
        colidx = {c: j for j, c in enumerate(self.columns)}
        for grp in self._groups:
            stamps = np.empty(0)
            if nb:
                if grp.k_next is None:
                    grp.k_next = first_sample_index(float(bt[0]), grp.rate)
                k1 = last_sample_index(self._t_last, grp.rate)
                if k1 >= grp.k_next:
                    stamps = np.arange(grp.k_next, k1 + 1) / grp.rate
                    grp.k_next = k1 + 1
            n = stamps.shape[0]
            if n:
                q = stamps - grp.delay
                if nb == 1:
                    V = np.repeat(bv[:1], n, axis=0)
                else:
                    i = np.clip(np.searchsorted(bt, q, side="right") - 1, 0, nb - 2)
                    w = np.clip((q - bt[i]) / (bt[i + 1] - bt[i]), 0.0, 1.0)[:, None]
                    V = bv[i] * (1.0 - w) + bv[i + 1] * w  # exact at the rows (w = 0 or 1)
                Vd = {c: V[:, j] for c, j in colidx.items()}
            for s in grp.sensors:
                if n:
                    values = s.process(s.transform(Vd, q))
                else:
                    values = np.empty((0, len(s.fields)))
                out[s.name] = SensorStream(s.name, s.fields, s.units, stamps, values)
        self._trim()
        return {s.name: out[s.name] for s in self._sensors}

    def _trim(self):
        """Drop truth rows no future sample can need (keep the row at/before the earliest query)."""
        nb = self._bt.shape[0]
        if nb <= 2 or not self._groups:
            return
        q_min = min(g.k_next / g.rate - g.delay for g in self._groups if g.k_next is not None)
        j = int(np.searchsorted(self._bt, q_min, side="right")) - 1
        j = min(max(j, 0), nb - 2)  # keep two rows at least
        if j > 0:
            self._bt = self._bt[j:]
            self._bv = self._bv[j:]

    def update(self, t, truth) -> list:
        """Add truth rows; return the samples now due as [(sensor_name, stamp, values)].

        Ordered by stamp, then by SENSOR_NAMES order. ``values`` is a 1-D array over the
        sensor's fields (``fields(name)``).
        """
        streams = self.update_streams(t, truth)
        items = []
        for name, st in streams.items():
            o = self._order[name]
            for k in range(st.stamps.shape[0]):
                items.append((float(st.stamps[k]), o, name, st.values[k]))
        items.sort(key=lambda x: (x[0], x[1]))
        return [(name, stamp, v) for stamp, _, name, v in items]


def sample_all(
    result, suite: SensorSuite, params: SoleParams | None = None, seed: int = 0, pitch=None
) -> dict:
    """All samples of a whole run: {name: SensorStream}; identical to streaming the rows.

    ``result``: a plant ``Result`` (or a mapping of truth columns including ``t``). ``params``
    defaults to ``result.setup.params``.
    """
    if params is None:
        try:
            params = result.setup.params
        except AttributeError:
            raise ParameterError(
                "params", "required when the truth is not a plant Result"
            ) from None
    bank = SensorBank(suite, params, seed, pitch)
    try:
        t = result["t"]
    except (KeyError, IndexError, TypeError):
        raise ParameterError("truth.t", "missing from the truth") from None
    return bank.update_streams(np.asarray(t, dtype=float), result)
