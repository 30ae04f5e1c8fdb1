"""The sole IMU's errors, drawn per recording (one step of the batch = one recording).

ROS-free. A real sole carries a consumer MEMS IMU whose errors the ideal sensor model
(``sensors.py``: noise, quantization, a low-pass) leaves out. :class:`ImuErrorModel` holds,
per error, the range a recording's value is drawn from (uniformly); :func:`draw_imu_errors`
draws one recording's errors and :func:`sample_with_errors` samples a plant run with them:

* output data rate: one of ``rates`` (200, 500, 1000 Hz), the on-chip low-pass at
  min(200 Hz, 0.4 x rate) (BMI088: 80 Hz at 200 Hz ODR, 145 Hz at 400 Hz, 230 Hz at 800 Hz);
* noise density (accelerometer, gyro) between the TDK ICM-42688-P and the Bosch BMI088;
  per-sample noise = density x sqrt(the filter's noise bandwidth) (``sensors``);
* bias per axis (accelerometer zero-g offset, gyro zero-rate offset) and scale error per
  axis, within the datasheets' typical ranges;
* mounting misalignment: the chip's axes rotated from the sole's by small roll, pitch and
  yaw angles (a few degrees), which the attitude estimate does not see;
* the onboard attitude estimate (AHRS): a constant pitch error and a latency;
* dropped samples (a fraction of the IMU messages lost, accelerometer, gyro and attitude
  together) and timestamp jitter (white, on the stamps, the values stay those of the true
  instants).

Datasheet values are the manufacturers' typical figures as remembered (the datasheets are
not stored in this repository; check them before relying on a number): Bosch BMI088
(BST-BMI088-DS001): accelerometer noise 160-190 ug/sqrt(Hz), zero-g offset +-20 mg; gyro
noise 0.014 dps/sqrt(Hz), zero-rate offset +-1 dps, sensitivity tolerance +-1 %. Bosch
BMI270: accelerometer 160 ug/sqrt(Hz), +-20 mg; gyro 0.008 dps/sqrt(Hz), +-0.5 dps. TDK
ICM-42688-P: accelerometer 70 ug/sqrt(Hz), +-20 mg, sensitivity +-0.5 %; gyro
0.0028 dps/sqrt(Hz), +-0.5 dps. Attitude: CEVA/Hillcrest BNO08x game rotation vector,
dynamic error ~2-3 deg; the latency covers the fusion output and the host link.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from slipsole_common.schema import ParameterError, param

from .sensors import (
    STANDARD_GRAVITY,
    SensorStream,
    SensorSuite,
    noise_std_from_density,
    sample_all,
)

Range = tuple[float, float]
MG = 1e-3 * STANDARD_GRAVITY  # m/s^2 per milli-g
DPS = math.pi / 180.0  # rad/s per deg/s
DEG = math.pi / 180.0
IMU_PARTS = ("imu_accel", "imu_gyro", "imu_orientation")


@dataclass
class ImuErrorModel:
    """Per-recording IMU error ranges (uniform draws); module doc for the sources."""

    enabled: bool = param(True, desc="draw and apply the errors (false: the ideal sensor model)")
    rates: float | list[float] = param(
        [200.0, 500.0, 1000.0],
        unit="Hz",
        lo=1.0,
        hi=1e5,
        desc="output data rates, one drawn per recording (consumer MEMS IMUs)",
    )
    accel_noise_density: Range = param(
        (70e-6 * STANDARD_GRAVITY, 190e-6 * STANDARD_GRAVITY),
        unit="m/s^2/sqrt(Hz)",
        lo=0.0,
        hi=1.0,
        desc="70 ug/sqrt(Hz) (ICM-42688-P) to 190 ug/sqrt(Hz) (BMI088)",
    )
    gyro_noise_density: Range = param(
        (0.0028 * DPS, 0.014 * DPS),
        unit="rad/s/sqrt(Hz)",
        lo=0.0,
        hi=1.0,
        desc="0.0028 dps/sqrt(Hz) (ICM-42688-P) to 0.014 dps/sqrt(Hz) (BMI088)",
    )
    accel_bias: Range = param(
        (-20 * MG, 20 * MG),
        unit="m/s^2",
        lo=-10.0,
        hi=10.0,
        desc="zero-g offset per axis, +-20 mg (BMI088, BMI270, ICM-42688-P)",
    )
    gyro_bias: Range = param(
        (-1.0 * DPS, 1.0 * DPS),
        unit="rad/s",
        lo=-1.0,
        hi=1.0,
        desc="zero-rate offset per axis, +-1 dps (BMI088; +-0.5 dps BMI270, ICM-42688-P)",
    )
    accel_scale_error: Range = param(
        (-0.01, 0.01), lo=-0.2, hi=0.2, desc="sensitivity error per axis, +-1 % (datasheets)"
    )
    gyro_scale_error: Range = param(
        (-0.01, 0.01), lo=-0.2, hi=0.2, desc="sensitivity error per axis, +-1 % (BMI088)"
    )
    misalignment: Range = param(
        (-3.0 * DEG, 3.0 * DEG),
        unit="rad",
        lo=-0.5,
        hi=0.5,
        desc="the chip's roll, pitch and yaw from the sole's axes (mounting, a few degrees); "
        "not seen by the attitude estimate",
    )
    attitude_error: Range = param(
        (-2.0 * DEG, 2.0 * DEG),
        unit="rad",
        lo=-0.5,
        hi=0.5,
        desc="constant error of the onboard pitch estimate (BNO08x class: ~2-3 deg dynamic)",
    )
    attitude_latency: Range = param(
        (0.0, 0.020),
        unit="s",
        lo=0.0,
        hi=1.0,
        desc="the attitude estimate's delay behind the motion (fusion output, host link)",
    )
    dropped_fraction: Range = param(
        (0.0, 0.01), lo=0.0, hi=0.5, desc="fraction of the IMU samples lost (radio / bus)"
    )
    timestamp_jitter: Range = param(
        (0.0, 1e-4),
        unit="s",
        lo=0.0,
        hi=0.01,
        desc="std of the white jitter on the IMU stamps (interrupt timestamping), kept "
        "below 0.4 of a sample period",
    )


def _u(r: Range, rng, size=None):
    lo, hi = r
    if hi <= lo:
        return np.full(size, lo) if size else float(lo)
    return rng.uniform(lo, hi, size) if size else float(rng.uniform(lo, hi))


def draw_imu_errors(model: ImuErrorModel, rng) -> dict:
    """One recording's errors (plain floats and 3-vectors), in a fixed draw order."""
    rates = np.atleast_1d(np.asarray(model.rates, dtype=float))
    return {
        "rate": float(rates[int(rng.integers(len(rates)))]),
        "accel_noise_density": _u(model.accel_noise_density, rng),
        "gyro_noise_density": _u(model.gyro_noise_density, rng),
        "accel_bias": _u(model.accel_bias, rng, 3),
        "gyro_bias": _u(model.gyro_bias, rng, 3),
        "accel_scale_error": _u(model.accel_scale_error, rng, 3),
        "gyro_scale_error": _u(model.gyro_scale_error, rng, 3),
        "misalignment": _u(model.misalignment, rng, 3),
        "attitude_error": _u(model.attitude_error, rng),
        "attitude_latency": _u(model.attitude_latency, rng),
        "dropped_fraction": _u(model.dropped_fraction, rng),
        "timestamp_jitter": _u(model.timestamp_jitter, rng),
    }


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103 fixed axes), angles in rad."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def suite_with_errors(suite: SensorSuite, draw: dict) -> SensorSuite:
    """A copy of ``suite`` with the recording's rate, filter, noise, biases and attitude
    error and latency on the IMU's three parts (the rest of the suite unchanged)."""
    s = copy.deepcopy(suite)
    rate = draw["rate"]
    cutoff = min(200.0, 0.4 * rate)
    for name, dens, bias in (
        ("imu_accel", "accel_noise_density", "accel_bias"),
        ("imu_gyro", "gyro_noise_density", "gyro_bias"),
    ):
        spec = getattr(s, name)
        spec.rate = rate
        spec.cutoff_hz = cutoff
        spec.noise_std = noise_std_from_density(draw[dens], rate, cutoff, spec.filter_order)
        spec.bias = [float(b) for b in draw[bias]]
    o = s.imu_orientation
    o.rate = rate
    o.delay = float(draw["attitude_latency"])
    o.bias = float(draw["attitude_error"])
    return s.validate()


def chip_matrix(draw: dict, part: str) -> np.ndarray:
    """Sole axes -> chip reading: (I + diag(scale error)) R_mount^T."""
    key = "accel_scale_error" if part == "imu_accel" else "gyro_scale_error"
    r = rpy_matrix(*[float(a) for a in draw["misalignment"]])
    return np.diag(1.0 + np.asarray(draw[key], dtype=float)) @ r.T


def apply_imu_errors(streams: dict, draw: dict, rng) -> dict:
    """Misalignment and scale on the accelerometer and gyro, then the dropped samples and the
    stamp jitter on the three IMU parts together (a new dict; other streams untouched)."""
    out = dict(streams)
    parts = [p for p in IMU_PARTS if p in streams]
    if not parts:
        return out
    stamps = streams[parts[0]].stamps
    for p in parts[1:]:
        if not np.array_equal(streams[p].stamps, stamps):
            raise ParameterError(p, "the IMU parts must share their sample instants")
    n = stamps.shape[0]
    keep = rng.random(n) >= draw["dropped_fraction"]
    if n:
        keep[0] = True  # the recording starts with a sample
    period = 1.0 / draw["rate"]
    jit = np.clip(rng.standard_normal(n) * draw["timestamp_jitter"], -0.4 * period, 0.4 * period)
    new_stamps = (stamps + jit)[keep]
    for p in parts:
        st = streams[p]
        v = st.values
        if p in ("imu_accel", "imu_gyro"):
            v = v @ chip_matrix(draw, p).T
        out[p] = SensorStream(st.name, st.fields, st.units, new_stamps.copy(), v[keep])
    return out


def sample_with_errors(
    result, suite: SensorSuite, params, seed: int, pitch, model: ImuErrorModel | None
) -> tuple[dict, dict | None]:
    """``sensors.sample_all`` with one recording's IMU errors drawn from ``seed``.

    Returns (streams, the draw or None when ``model`` is None or disabled). The draw, the
    sensor noise and the drops / jitter use independent streams spawned from ``seed``.
    """
    if model is None or not model.enabled:
        return sample_all(result, suite, params, seed=seed, pitch=pitch), None
    ss = np.random.SeedSequence(seed).spawn(3)
    draw = draw_imu_errors(model, np.random.default_rng(ss[0]))
    noise_seed = int(ss[1].generate_state(1)[0])
    streams = sample_all(
        result, suite_with_errors(suite, draw), params, seed=noise_seed, pitch=pitch
    )
    return apply_imu_errors(streams, draw, np.random.default_rng(ss[2])), draw
