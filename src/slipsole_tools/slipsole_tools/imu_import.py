"""`import_imu CSV -o BAG`: a foot-IMU recording (CSV) as a rosbag2 bag the graph and `evaluate`
replay (ROS-free core + CLI; docs/real-gait.md).

Input: a CSV of the layout of gaitmap's example data (``../shared/fixtures/real-gait``): one
or two header rows (``sensor``, ``axis``: several sensors side by side), a time column (sample
index or seconds) and ``acc_x/y/z``, ``gyr_x/y/z`` per sensor. What the file does not say is
declared (options, or a YAML sidecar, :func:`load_spec`): the rate, the units (accelerometer
``m/s^2`` or ``g``, gyro ``deg/s`` or ``rad/s``), the sensor's mounting on the sole (lever
arm = its position in ``sole_link``, and a rotation, or ``level`` = estimate the roll and pitch
that level it at rest), the gait events if any, the load model (``gait_load.LoadSpec``).

Output, one message of each per IMU sample, stamped ``start_offset_s + index / rate`` (header
stamp = log time; no message at time zero, which ROS reads as "no clock yet"):

* ``/imu`` (sensor_msgs/Imu, frame ``sole_imu_link``, REP 145): linear_acceleration = the
  specific force in m/s^2 in the sole-aligned IMU frame (x to the toe, y left, z up: +9.81 on
  z at rest on a level floor), angular_velocity in rad/s, orientation = an onboard-AHRS-like
  attitude computed from the data itself (:func:`ahrs_quaternions`, a complementary filter of
  the Mahony kind, as a sole's IMU chip runs it; roll and pitch observed, yaw not: covariance
  diag(sigma^2, sigma^2, pi^2/3)), or with ``orientation: none`` the identity with
  orientation_covariance[0] = -1 ("no estimate"); the other covariances are zero (unknown);
* ``/wall_strain`` (slipsole_msgs/WallStrain, frame ``sole_link``): one axial gauge per bladder
  (``bladder<i>_axial``, 0 = heel) from the derived load (``gait_load``);
* ``/ground_wrench`` (geometry_msgs/WrenchStamped, frame ``sole_link``) only on request
  (``--ground-wrench``): the derived ground reaction (force z = F_z, force x = the floor's
  friction on the sole, - = braking). Off by default: ``evaluate``'s friction-impulse monitor
  takes the weight as the median F_z of the 0.3 s before a firing, which on a real recording
  starts in the swing (F_z = 0) and fails (docs/real-gait.md);
* ``/clock`` (rosgraph_msgs/Clock) at every sample;
* ``/tf_static`` (tf2_msgs/TFMessage, once): ``sole_link`` -> ``sole_imu_link`` at the lever arm
  (the data are rotated into the sole's axes, so the rotation is the identity).

``import.json`` in the bag folder records the spec, the checks and the stances. Bad input gets
:class:`RecordingError` naming the file, column, row or unit.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import itertools
import json
import math
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numba import njit

from slipsole_bags import qos as Q
from slipsole_bags.bagio import BagWriter
from slipsole_bags.types import TypeRegistry

from . import gait_load as GL

G0 = 9.80665
ACCEL_UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "g": G0}
GYRO_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
AXES = ("acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z")
LEVELS = ("none", "start", "foot_flat")
ORIENTATIONS = ("ahrs", "none")
# How the AHRS starts: "converged" (run over the first seconds forward and back first, so at
# the first sample it is as settled as a sole's filter that has run since power-on) or
# "gravity" (the first 50 ms' gravity reading, wrong when a recording starts mid-walk).
AHRS_STARTS = ("converged", "gravity")
STANCE_SOURCES = ("auto", "events", "imu")
GYRO_FULL_SCALE = 35.0  # rad/s (2000 deg/s, the largest common MEMS range)


class RecordingError(ValueError):
    """A recording, sidecar or option that cannot be imported; the message names it."""


# ------------------------------------------------------------------ the declared spec
@dataclass
class Mounting:
    """Where the sensor sits on the sole (``sole_link``: origin at the heel end of the tread
    on the sole's centre line, x to the toe, y left, z up)."""

    lever_arm: tuple = (0.0, 0.0, 0.0)  # m, the IMU's position in sole_link
    rotation_rpy_deg: tuple = (0.0, 0.0, 0.0)  # sensor axes in sole_link: R = Rz Ry Rx
    level: str = "none"  # none | start | foot_flat: also level the sensor at rest
    level_window_s: tuple = (0.0, 1.0)  # level: start uses this span (must be at rest)
    relocate: tuple | None = None  # m: move the IMU (rigid foot) to this sole_link point


@dataclass
class Events:
    file: str | None = None  # CSV with foot, ic / pre_ic, tc columns
    foot: str | None = None  # the rows of this foot
    unit: str = "samples"  # samples (of the recording's index) | s
    ic_column: str | None = None  # default: pre_ic if present (gaitmap min_vel strides), else ic
    tc_column: str = "tc"


@dataclass
class Orientation:
    source: str = "ahrs"  # ahrs | none
    gain: float = 1.0  # 1/s, accelerometer correction gain (time constant 1/gain)
    accel_gate: float = 0.05  # correct only while | |f| - g | < accel_gate g
    gain_rest: float = 10.0  # 1/s, the gain while the gyro is also quiet (foot flat)
    rest_rate: float = 0.35  # rad/s, "quiet" for gain_rest
    initial: str = "converged"  # converged | gravity (AHRS_STARTS)
    converge_s: float = 10.0  # s, the stretch run forward and back for the converged start
    sigma_deg: float = 1.0  # roll / pitch standard deviation reported in the covariance


@dataclass
class RecordingSpec:
    rate_hz: float | None = None
    sensor: str | None = None  # which sensor of a multi-sensor file
    accel_unit: str = "m/s^2"
    gyro_unit: str = "deg/s"
    time_column: str | None = None  # default: "index" if present, else the first column
    time_unit: str = "auto"  # auto | samples | s
    columns: dict = field(default_factory=dict)  # axis -> column name, if not acc_x ...
    start_offset_s: float = 1.0
    resample_hz: float | None = None  # linear interpolation onto a new rate
    check_units: bool = True
    stance_source: str = "auto"  # auto (events if an events file, else imu) | events | imu
    imu_frame: str = "sole_imu_link"
    sole_frame: str = "sole_link"
    mounting: Mounting = field(default_factory=Mounting)
    events: Events = field(default_factory=Events)
    orientation: Orientation = field(default_factory=Orientation)
    load: GL.LoadSpec = field(default_factory=GL.LoadSpec)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["load"] = self.load.to_dict()
        return d


_SECTIONS = {"mounting": Mounting, "events": Events, "orientation": Orientation}


def spec_from_dict(d: dict | None, base: Path | None = None) -> RecordingSpec:
    """A RecordingSpec from a mapping (the sidecar's content); unknown keys are an error.

    Accepts the sections ``recording`` (the top-level fields), ``mounting``, ``events``,
    ``orientation``, ``load``; relative ``events.file`` paths are taken from ``base``.
    """
    spec = RecordingSpec()
    d = dict(d or {})
    top = {f.name for f in dataclasses.fields(RecordingSpec)} - set(_SECTIONS) - {"load"}
    rec = dict(d.pop("recording", {}) or {})
    for k in list(d):
        if k in top:
            rec[k] = d.pop(k)
    for k, v in rec.items():
        if k not in top:
            raise RecordingError(f"spec: unknown key recording.{k}; known: {sorted(top)}")
        setattr(spec, k, v)
    for name, cls in _SECTIONS.items():
        sec = d.pop(name, None) or {}
        if not isinstance(sec, dict):
            raise RecordingError(f"spec: {name} must be a mapping, got {sec!r}")
        names = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(sec) - names)
        if bad:
            raise RecordingError(f"spec: unknown keys {name}.{bad}; known: {sorted(names)}")
        obj = getattr(spec, name)
        for k, v in sec.items():
            setattr(obj, k, tuple(v) if isinstance(v, list) else v)
    if "load" in d:
        try:
            spec.load = GL.LoadSpec.from_dict(d.pop("load"))
        except (GL.LoadError, TypeError, ValueError) as exc:
            raise RecordingError(f"spec: {exc}") from None
    if d:
        raise RecordingError(
            f"spec: unknown sections {sorted(d)}; known: recording, {', '.join(_SECTIONS)}, load"
        )
    if spec.events.file and base is not None and not Path(spec.events.file).is_absolute():
        spec.events.file = str(base / spec.events.file)
    return spec


def load_spec(path) -> RecordingSpec:
    """The YAML sidecar at ``path`` (see docs/real-gait.md for the keys)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise RecordingError(f"{path}: cannot read the spec ({exc})") from None
    if not isinstance(doc, dict):
        raise RecordingError(f"{path}: the spec must be a mapping of sections")
    try:
        return spec_from_dict(doc, path.parent)
    except RecordingError as exc:
        raise RecordingError(f"{path}: {exc}") from None


def validate_spec(spec: RecordingSpec) -> None:
    if spec.rate_hz is None:
        raise RecordingError("the sampling rate is not declared (rate_hz / --rate)")
    try:
        rate = float(spec.rate_hz)
    except (TypeError, ValueError):
        raise RecordingError(f"rate_hz {spec.rate_hz!r} is not a number") from None
    if not (rate > 0 and math.isfinite(rate)):
        raise RecordingError(f"rate_hz must be a positive number of Hz, got {spec.rate_hz!r}")
    spec.rate_hz = rate
    if spec.accel_unit not in ACCEL_UNITS:
        raise RecordingError(
            f"unknown accelerometer unit {spec.accel_unit!r}; expected one of "
            f"{', '.join(ACCEL_UNITS)}"
        )
    if spec.gyro_unit not in GYRO_UNITS:
        raise RecordingError(
            f"unknown gyro unit {spec.gyro_unit!r}; expected one of {', '.join(GYRO_UNITS)}"
        )
    if spec.time_unit not in ("auto", "samples", "s"):
        raise RecordingError(f"unknown time unit {spec.time_unit!r}; expected auto, samples or s")
    if spec.mounting.level not in LEVELS:
        raise RecordingError(
            f"unknown mounting.level {spec.mounting.level!r}; expected one of {', '.join(LEVELS)}"
        )
    if spec.orientation.source not in ORIENTATIONS:
        raise RecordingError(
            f"unknown orientation.source {spec.orientation.source!r}; "
            f"expected one of {', '.join(ORIENTATIONS)}"
        )
    if spec.orientation.initial not in AHRS_STARTS:
        raise RecordingError(
            f"unknown orientation.initial {spec.orientation.initial!r}; "
            f"expected one of {', '.join(AHRS_STARTS)}"
        )
    try:
        conv = float(spec.orientation.converge_s)
    except (TypeError, ValueError):
        conv = math.nan
    if not conv > 0:
        raise RecordingError(
            f"orientation.converge_s must be > 0 s, got {spec.orientation.converge_s!r}"
        )
    if spec.stance_source not in STANCE_SOURCES:
        raise RecordingError(
            f"unknown stance_source {spec.stance_source!r}; expected one of "
            f"{', '.join(STANCE_SOURCES)}"
        )
    if spec.stance_source == "auto":
        spec.stance_source = "events" if spec.events.file else "imu"
    if spec.stance_source == "events" and not spec.events.file:
        raise RecordingError(
            "stance_source is events but no events.file is declared "
            "(use stance_source: imu to detect the stances from the IMU)"
        )
    if spec.events.unit not in ("samples", "s"):
        raise RecordingError(f"unknown events.unit {spec.events.unit!r}; expected samples or s")
    for name, v in (
        ("lever_arm", spec.mounting.lever_arm),
        ("rotation_rpy_deg", spec.mounting.rotation_rpy_deg),
    ):
        _vec3(v, f"mounting.{name}")
    if spec.mounting.relocate is not None:
        _vec3(spec.mounting.relocate, "mounting.relocate")
    if spec.resample_hz is not None and not float(spec.resample_hz) > 0:
        raise RecordingError(f"resample_hz must be > 0, got {spec.resample_hz!r}")
    try:
        spec.load.validate()
    except GL.LoadError as exc:
        raise RecordingError(str(exc)) from None


def _vec3(v, name) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise RecordingError(f"{name} must be three numbers, got {v!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise RecordingError(f"{name} must be three finite numbers, got {v!r}")
    return a


# ------------------------------------------------------------------ reading the CSV
@dataclass
class ImuTable:
    """The raw columns of one sensor, in the file's units."""

    path: Path
    sensor: str | None
    time_column: str
    time_raw: np.ndarray
    acc: np.ndarray  # (n, 3) as in the file
    gyr: np.ndarray
    sensors: list
    header_rows: int = 2


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def read_csv(path, spec: RecordingSpec) -> ImuTable:
    """The time column and the six IMU columns of ``spec.sensor`` from a gaitmap-layout CSV."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RecordingError(f"{path}: cannot read the CSV ({exc})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    nhead = 0
    while nhead < len(rows) and not all(_is_number(c) for c in rows[nhead]):
        nhead += 1
    if nhead == 0:
        raise RecordingError(f"{path}: no header row (expected column names such as acc_x)")
    if nhead > 2:
        raise RecordingError(
            f"{path}: {nhead} header rows; expected one (axis) or two (sensor, axis)"
        )
    if nhead == len(rows):
        raise RecordingError(f"{path}: no data rows after the header")
    width = len(rows[0])
    names = []
    for i in range(width):
        axis = rows[nhead - 1][i].strip() if i < len(rows[nhead - 1]) else ""
        sensor = rows[0][i].strip() if nhead == 2 and i < len(rows[0]) else None
        names.append((sensor, axis))
    colmap = {ax: spec.columns.get(ax, ax) for ax in AXES}
    sensors = sorted({s for s, a in names if s and a in colmap.values()})
    sensor = spec.sensor
    if nhead == 2:
        if sensor is None:
            if len(sensors) != 1:
                raise RecordingError(
                    f"{path}: holds the sensors {sensors}: declare which one (sensor / --sensor)"
                )
            sensor = sensors[0]
        elif sensor not in sensors:
            raise RecordingError(f"{path}: no sensor {sensor!r}; the file holds {sensors}")
    elif sensor is not None:
        raise RecordingError(
            f"{path}: one header row, no sensor names; drop sensor {sensor!r} from the spec"
        )

    def find(axis_name, what):
        hits = [
            i for i, (s, a) in enumerate(names) if a == axis_name and (nhead == 1 or s == sensor)
        ]
        if not hits:
            raise RecordingError(
                f"{path}: no column {axis_name!r}"
                + (f" for sensor {sensor!r}" if nhead == 2 else "")
                + f" ({what}); columns: "
                + ", ".join(f"{s}/{a}" if s else a for s, a in names)
            )
        if len(hits) > 1:
            raise RecordingError(f"{path}: column {axis_name!r} appears {len(hits)} times")
        return hits[0]

    idx = [find(colmap[ax], ax) for ax in AXES]
    if spec.time_column is not None:
        tcol = find(spec.time_column, "time")
        tname = spec.time_column
    else:
        tcol = next((i for i, (_s, a) in enumerate(names) if a == "index"), 0)
        tname = names[tcol][1] or f"column {tcol}"
    n = len(rows) - nhead
    data = np.empty((n, 7))
    for r, row in enumerate(rows[nhead:]):
        line = r + nhead + 1
        if len(row) != width:
            raise RecordingError(f"{path}: line {line} has {len(row)} fields, the header {width}")
        for j, c in enumerate([tcol] + idx):
            try:
                data[r, j] = float(row[c])
            except ValueError:
                col = tname if j == 0 else colmap[AXES[j - 1]]
                raise RecordingError(
                    f"{path}: line {line}, column {col!r}: {row[c]!r} is not a number"
                ) from None
    bad = ~np.isfinite(data)
    if bad.any():
        r, j = map(int, np.argwhere(bad)[0])
        col = tname if j == 0 else colmap[AXES[j - 1]]
        raise RecordingError(f"{path}: line {r + nhead + 1}, column {col!r}: non-finite value")
    return ImuTable(path, sensor, tname, data[:, 0], data[:, 1:4], data[:, 4:7], sensors, nhead)


def stamps(table: ImuTable, spec: RecordingSpec) -> tuple[np.ndarray, str, np.ndarray]:
    """(t in s from the start offset, the time unit found, the sample index) of the rows."""
    raw = table.time_raw
    rate = float(spec.rate_hz)
    if len(raw) > 1:
        d = np.diff(raw)
        if np.any(d <= 0):
            k = int(np.flatnonzero(d <= 0)[0])
            raise RecordingError(
                f"{table.path}: time column {table.time_column!r} does not "
                f"increase at line {table.header_rows + k + 2} "
                f"({float(raw[k])!r} -> {float(raw[k + 1])!r})"
            )
    unit = spec.time_unit
    if unit == "auto":
        step = float(np.median(np.diff(raw))) if len(raw) > 1 else 1.0
        if abs(step - 1.0) < 1e-6 and np.allclose(raw, np.round(raw)):
            unit = "samples"
        elif abs(step * rate - 1.0) < 0.01:
            unit = "s"
        else:
            raise RecordingError(
                f"{table.path}: time column {table.time_column!r} steps by "
                f"{step:g}: neither one sample nor 1/rate = {1 / rate:g} s at "
                f"the declared {rate:g} Hz; check rate_hz or declare time_unit"
            )
    index = raw if unit == "samples" else raw * rate
    if unit == "s" and len(raw) > 1:
        step = float(np.median(np.diff(raw)))
        if abs(step * rate - 1.0) > 0.01:
            raise RecordingError(
                f"{table.path}: time column {table.time_column!r} steps by "
                f"{step:g} s, the declared rate {rate:g} Hz says {1 / rate:g} s"
            )
    t = float(spec.start_offset_s) + index / rate
    return t, unit, index


# ------------------------------------------------------------------ frames, units, attitude
def rpy_matrix(rpy_deg) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103 fixed-axis roll, pitch, yaw), angles in deg."""
    r, p, y = np.radians(np.asarray(rpy_deg, float))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rest_mask(t, acc, gyr, *, rate_limit=0.35, accel_tol=1.0, min_s=0.08) -> np.ndarray:
    """Samples at rest: over ~50 ms the gyro norm stays below ``rate_limit`` rad/s and the
    specific force within ``accel_tol`` m/s^2 of g, for at least ``min_s``."""
    n = len(t)
    if n < 3:
        return np.zeros(n, bool)
    rate = 1.0 / float(np.median(np.diff(t)))
    k = max(1, round(0.05 * rate))
    wn = GL._smooth(np.linalg.norm(gyr, axis=1), k)
    fn = GL._smooth(np.abs(np.linalg.norm(acc, axis=1) - G0), k)
    m = (wn < rate_limit) & (fn < accel_tol)
    out = np.zeros(n, bool)
    for a, b in GL._runs(m):
        if (b - a) / rate >= min_s:
            out[a:b] = True
    return out


def level_rotation(g_mean) -> np.ndarray:
    """The roll-pitch rotation (no yaw) that turns the mean rest specific force onto +z."""
    g = np.asarray(g_mean, float)
    g = g / np.linalg.norm(g)
    roll = math.atan2(g[1], g[2])
    pitch = math.atan2(-g[0], math.hypot(g[1], g[2]))
    # the sensor's attitude at rest is Ry(pitch) Rx(roll) (f = R^T e_z g); undo it
    return rpy_matrix((math.degrees(roll), math.degrees(pitch), 0.0))


@njit(cache=True)
def _mahony(t, acc, gyr, q0, gain, gate, g0, gain_rest, rest_rate):
    n = t.shape[0]
    out = np.empty((n, 4))
    w, x, y, z = q0[0], q0[1], q0[2], q0[3]
    for i in range(n):
        if i > 0:
            dt = t[i] - t[i - 1]
            ax, ay, az = acc[i, 0], acc[i, 1], acc[i, 2]
            # the rate over the step: the mean of its two samples (trapezoidal)
            gx = 0.5 * (gyr[i, 0] + gyr[i - 1, 0])
            gy = 0.5 * (gyr[i, 1] + gyr[i - 1, 1])
            gz = 0.5 * (gyr[i, 2] + gyr[i - 1, 2])
            fn = math.sqrt(ax * ax + ay * ay + az * az)
            if fn > 0 and abs(fn - g0) < gate * g0:
                k = gain
                if gyr[i, 0] ** 2 + gyr[i, 1] ** 2 + gyr[i, 2] ** 2 < rest_rate * rest_rate:
                    k = gain_rest
                ax, ay, az = ax / fn, ay / fn, az / fn
                # gravity direction (world z) in the body frame from the estimate
                vx = 2.0 * (x * z - w * y)
                vy = 2.0 * (y * z + w * x)
                vz = w * w - x * x - y * y + z * z
                gx += k * (ay * vz - az * vy)
                gy += k * (az * vx - ax * vz)
                gz += k * (ax * vy - ay * vx)
            h = 0.5 * dt
            dw = -x * gx - y * gy - z * gz
            dx = w * gx + y * gz - z * gy
            dy = w * gy - x * gz + z * gx
            dz = w * gz + x * gy - y * gx
            w, x, y, z = w + h * dw, x + h * dx, y + h * dy, z + h * dz
            nq = math.sqrt(w * w + x * x + y * y + z * z)
            w, x, y, z = w / nq, x / nq, y / nq, z / nq
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = w, x, y, z
    return out


def quaternion_from_gravity(f) -> np.ndarray:
    """(w, x, y, z) of the roll-pitch attitude whose gravity reading is ``f`` (yaw 0)."""
    f = np.asarray(f, float) / np.linalg.norm(f)
    roll = math.atan2(f[1], f[2])
    pitch = math.atan2(-f[0], math.hypot(f[1], f[2]))
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return np.array([cr * cp, sr * cp, cr * sp, -sr * sp])


def ahrs_quaternions(
    t,
    acc,
    gyr,
    gain: float = 1.0,
    accel_gate: float = 0.05,
    gain_rest: float = 10.0,
    rest_rate: float = 0.35,
    initial: str = "converged",
    converge_s: float = 10.0,
) -> np.ndarray:
    """(n, 4) attitude w, x, y, z (sensor -> gravity-aligned world, yaw unobserved): the gyro
    integrated and pulled toward the accelerometer's gravity with ``gain`` (1/s) while
    | |f| - g | < ``accel_gate`` g, with ``gain_rest`` while also |omega| < ``rest_rate``
    rad/s (a complementary filter of the Mahony kind with stationary detection, as IMU chips
    run on board).

    ``initial``: where the filter starts. ``"gravity"``: from the first 50 ms' gravity
    reading, which is wrong when the recording starts mid-walk (the foot accelerating and
    turning: the MS walk's right sensor was 27 deg off at its first foot flat). ``"converged"``
    (default): the same filter is first run from that reading forward over the first
    ``converge_s`` seconds and then back over them to the first sample (time reversed, the
    rates negated: the correction toward gravity is the same either way), and the forward
    run starts from the attitude that pass ends on. At the first sample the filter has then
    seen 2 ``converge_s`` of data, as a sole's filter that has run since power-on has; after
    that it is the plain causal filter."""
    t = np.ascontiguousarray(t, float)
    acc = np.ascontiguousarray(acc, float)
    gyr = np.ascontiguousarray(gyr, float)
    if initial not in AHRS_STARTS:
        raise ValueError(f"unknown initial {initial!r}; expected one of {', '.join(AHRS_STARTS)}")
    if len(t) == 0:
        return np.zeros((0, 4))
    k = 1 if len(t) < 2 else min(len(t), max(1, int(0.05 / float(np.median(np.diff(t))))))
    q0 = quaternion_from_gravity(acc[:k].mean(axis=0))
    args = (float(gain), float(accel_gate), G0, float(gain_rest), float(rest_rate))
    if initial == "converged" and len(t) > 1:
        m = int(np.searchsorted(t, t[0] + float(converge_s), side="right"))
        m = max(2, min(len(t), m))
        fwd = _mahony(t[:m], acc[:m], gyr[:m], q0, *args)
        back = _mahony(
            np.ascontiguousarray(-t[:m][::-1]),
            np.ascontiguousarray(acc[:m][::-1]),
            np.ascontiguousarray(-gyr[:m][::-1]),
            fwd[-1].copy(),
            *args,
        )
        q0 = back[-1].copy()
    return _mahony(t, acc, gyr, q0, *args)


def quaternion_pitch_roll(q) -> tuple[np.ndarray, np.ndarray]:
    """ZYX pitch and roll (rad) of (n, 4) w, x, y, z quaternions."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return pitch, roll


def angular_acceleration(t, gyr, smooth_s: float = 0.02) -> np.ndarray:
    """d omega / dt (rad/s^2) by central differences of the gyro smoothed over ``smooth_s``."""
    rate = 1.0 / float(np.median(np.diff(t)))
    k = max(1, round(smooth_s * rate))
    ws = np.column_stack([GL._smooth(gyr[:, i], k) for i in range(3)])
    return np.gradient(ws, t, axis=0)


def relocate(t, acc, gyr, r) -> np.ndarray:
    """Specific force at a point displaced by ``r`` (m, IMU frame) on the same rigid body:
    f + alpha x r + omega x (omega x r)."""
    r = np.asarray(r, float)
    alpha = angular_acceleration(t, gyr)
    return acc + np.cross(alpha, r) + np.cross(gyr, np.cross(gyr, r))


@dataclass
class Prepared:
    """A recording in SI units and the sole's axes, with its attitude and stances."""

    t: np.ndarray
    acc: np.ndarray  # m/s^2, sole-aligned IMU frame
    gyr: np.ndarray  # rad/s
    quat: np.ndarray | None  # AHRS attitude, or None
    stances: list
    report: dict


def _check_units(t, acc, gyr, spec, path):
    """Errors for units that cannot be right (module doc of docs/real-gait.md)."""
    fn = np.linalg.norm(acc, axis=1)
    rest = rest_mask(t, acc, gyr, accel_tol=0.2 * G0)
    if not rest.any():  # no rest run: the most quiet tenth of the samples
        wn = np.linalg.norm(gyr, axis=1)
        rest = wn <= np.quantile(wn, 0.1)
    g_rest = float(np.median(fn[rest]))
    wmax = float(np.max(np.abs(gyr)))
    problems = []
    if not (0.8 * G0 < g_rest < 1.2 * G0):
        problems.append(
            f"accelerometer: the specific force at rest is {g_rest:.3g} m/s^2 "
            f"after converting from {spec.accel_unit!r}, expected ~9.81: is the "
            f"unit right (m/s^2 or g)?"
        )
    if wmax > GYRO_FULL_SCALE:
        problems.append(
            f"gyro: the angular rate reaches {wmax:.3g} rad/s after converting from "
            f"{spec.gyro_unit!r}, beyond any MEMS gyro's range "
            f"({GYRO_FULL_SCALE:g} rad/s): is the unit deg/s?"
        )
    moving = float(np.max(np.abs(fn - G0))) > 5.0
    if moving and wmax < 0.5:
        problems.append(
            f"gyro: the accelerometer shows motion but the angular rate never "
            f"exceeds {wmax:.3g} rad/s after converting from {spec.gyro_unit!r}: "
            f"is the unit rad/s declared as deg/s?"
        )
    if problems:
        raise RecordingError(
            f"{path}: " + " ".join(problems) + " (check_units: false skips these checks)"
        )
    return g_rest, wmax


def read_events(spec: RecordingSpec, index_to_t) -> list[tuple[float, float]]:
    """(ic, tc) stamps of the declared foot from the events file."""
    ev = spec.events
    path = Path(ev.file)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, csv.Error) as exc:
        raise RecordingError(f"events {path}: cannot read ({exc})") from None
    if not rows:
        raise RecordingError(f"events {path}: no rows")
    cols = set(rows[0])
    ic_col = ev.ic_column or ("pre_ic" if "pre_ic" in cols else "ic")
    for c in (ic_col, ev.tc_column):
        if c not in cols:
            raise RecordingError(f"events {path}: no column {c!r}; columns: {', '.join(rows[0])}")
    if ev.foot is not None:
        if "foot" not in cols:
            raise RecordingError(
                f"events {path}: events.foot {ev.foot!r} declared but no 'foot' column"
            )
        feet = sorted({r["foot"] for r in rows})
        rows = [r for r in rows if r["foot"] == ev.foot]
        if not rows:
            raise RecordingError(f"events {path}: no rows of foot {ev.foot!r}; feet: {feet}")
    out = []
    for k, r in enumerate(rows):
        try:
            a, b = float(r[ic_col]), float(r[ev.tc_column])
        except (TypeError, ValueError):
            raise RecordingError(
                f"events {path}: row {k + 2}: {ic_col}={r.get(ic_col)!r}, "
                f"{ev.tc_column}={r.get(ev.tc_column)!r} are not "
                f"numbers"
            ) from None
        if not (math.isfinite(a) and math.isfinite(b)):
            continue  # a stride without this event (gaitmap leaves NaN)
        out.append((index_to_t(a), index_to_t(b)))
    return out


def prepare(csv_path, spec: RecordingSpec) -> Prepared:
    """Read, convert, rotate, (resample, relocate), attitude and stances of one recording."""
    validate_spec(spec)
    table = read_csv(csv_path, spec)
    t, tunit, index = stamps(table, spec)
    rate = float(spec.rate_hz)
    acc = table.acc * ACCEL_UNITS[spec.accel_unit]
    gyr = table.gyr * GYRO_UNITS[spec.gyro_unit]
    rep: dict = {
        "csv": str(table.path),
        "sensor": table.sensor,
        "sensors_in_file": table.sensors,
        "time_column": table.time_column,
        "time_unit": tunit,
        "rate_hz": rate,
        "samples": len(t),
        "first_index": float(index[0]),
        "t0": float(t[0]),
        "t1": float(t[-1]),
    }
    gaps = np.flatnonzero(np.diff(index) > 1.5) if len(index) > 1 else []
    rep["gaps"] = len(gaps)
    if spec.check_units:
        g_rest, wmax = _check_units(t, acc, gyr, spec, table.path)
        rep["unit_check"] = {"specific_force_at_rest_mps2": g_rest, "max_rate_rad_s": wmax}
    # mounting: declared rotation, then optional levelling at rest
    R = rpy_matrix(spec.mounting.rotation_rpy_deg)
    acc, gyr = acc @ R.T, gyr @ R.T
    rest = rest_mask(t, acc, gyr)
    rep["rest_samples"] = int(rest.sum())
    g_before = acc[rest].mean(axis=0) if rest.any() else None
    lvl = spec.mounting.level
    if lvl != "none":
        if lvl == "start":
            a, b = spec.mounting.level_window_s
            win = (t - t[0] >= a) & (t - t[0] <= b)
            wn = np.linalg.norm(gyr[win], axis=1)
            if not win.any() or float(np.max(wn)) > 0.35:
                raise RecordingError(
                    f"{table.path}: mounting.level start: the window "
                    f"{a}-{b} s is not at rest (gyro up to "
                    f"{float(np.max(wn)) if win.any() else float('nan'):.3g}"
                    f" rad/s); use level: foot_flat or another window"
                )
            g_mean = acc[win].mean(axis=0)
        else:
            if not rest.any():
                raise RecordingError(
                    f"{table.path}: mounting.level foot_flat: no rest "
                    f"(foot-flat) period found to level the sensor on"
                )
            g_mean = np.median(acc[rest], axis=0)
        L = level_rotation(g_mean)  # v_sole = L v
        acc, gyr = acc @ L.T, gyr @ L.T
        R = L @ R
    if rest.any():
        g_after = acc[rest].mean(axis=0)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, g_after[2] / np.linalg.norm(g_after)))))
        rep["rest_gravity_before_levelling"] = None if g_before is None else g_before.tolist()
        rep["rest_gravity"] = g_after.tolist()
        rep["rest_tilt_deg"] = tilt
        if g_after[2] < 0:
            raise RecordingError(
                f"{table.path}: at rest the sensor reads {g_after[2]:.2f} "
                f"m/s^2 on z (REP 145: +9.81 when level): mounted upside "
                f"down? declare mounting.rotation_rpy_deg, e.g. [180, 0, 0]"
            )
    rep["rotation_sensor_to_sole"] = R.tolist()
    if spec.resample_hz:
        new_rate = float(spec.resample_hz)
        tn = np.arange(t[0], t[-1] + 0.5 / new_rate, 1.0 / new_rate)
        tn = tn[tn <= t[-1]]
        acc = np.column_stack([np.interp(tn, t, acc[:, i]) for i in range(3)])
        gyr = np.column_stack([np.interp(tn, t, gyr[:, i]) for i in range(3)])
        t = tn
        rep["resampled_hz"] = new_rate
    lever = _vec3(spec.mounting.lever_arm, "mounting.lever_arm")
    if spec.mounting.relocate is not None:
        new = _vec3(spec.mounting.relocate, "mounting.relocate")
        acc = relocate(t, acc, gyr, new - lever)
        rep["relocated_from"] = lever.tolist()
        lever = new
    rep["imu_position_in_sole_link"] = lever.tolist()
    quat = None
    if spec.orientation.source == "ahrs":
        o = spec.orientation
        quat = ahrs_quaternions(
            t,
            acc,
            gyr,
            o.gain,
            o.accel_gate,
            o.gain_rest,
            o.rest_rate,
            o.initial,
            float(o.converge_s),
        )
        pitch, _roll = quaternion_pitch_roll(quat)
        rest2 = rest_mask(t, acc, gyr)
        if rest2.any():
            pa = np.arctan2(-acc[rest2, 0], np.hypot(acc[rest2, 1], acc[rest2, 2]))
            err = np.degrees(pitch[rest2] - pa)
            rep["ahrs_pitch_error_at_rest_deg"] = {
                "median": float(np.median(err)),
                "p95_abs": float(np.quantile(np.abs(err), 0.95)),
            }
    # stances
    det = spec.load.detection
    imu_st, imu_info = GL.detect_stances(t, gyr, det, acc)
    if spec.stance_source == "events":
        ev = read_events(
            spec,
            lambda s: (
                float(spec.start_offset_s) + (s / rate if spec.events.unit == "samples" else s)
            ),
        )
        inside = [(a, b) for a, b in ev if a >= t[0] and b <= t[-1]]
        rep["events"] = {
            "file": str(spec.events.file),
            "foot": spec.events.foot,
            "stances": len(ev),
            "outside_recording": len(ev) - len(inside),
        }
        try:
            stances = GL.stances_from_events(t, gyr, inside, det, acc)
        except GL.LoadError as exc:
            raise RecordingError(f"{spec.events.file}: {exc}") from None
        rep["events"]["imu_detection_vs_events"] = compare_stances(imu_st, stances)
    else:
        stances = imu_st
    rep["stance_detection"] = imu_info
    rep["stance_source"] = spec.stance_source
    # the frame check of docs/real-gait.md: in the swing the toes rise (y left: omega_y < 0)
    turns = []
    for a, b in itertools.pairwise(stances):
        m = (t > a.tc) & (t < b.ic)
        if m.sum() > 2:
            turns.append(math.degrees(float(np.trapezoid(gyr[m, 1], t[m]))))
    rep["swing_pitch_change_deg"] = float(np.median(turns)) if turns else None
    return Prepared(t, acc, gyr, quat, stances, rep)


def compare_stances(found: list, reference: list, tol_s: float = 0.15) -> dict:
    """How IMU-detected stances match reference ones: matched count, IC/TC errors (ms)."""
    dic, dtc = [], []
    for r in reference:
        best = min(found, key=lambda s: abs(s.ic - r.ic), default=None)
        if best is not None and abs(best.ic - r.ic) <= tol_s and abs(best.tc - r.tc) <= tol_s:
            dic.append(best.ic - r.ic)
            dtc.append(best.tc - r.tc)

    def stats(x):
        if not x:
            return None
        a = np.asarray(x) * 1e3
        return {
            "mean_ms": float(a.mean()),
            "sd_ms": float(a.std()),
            "max_abs_ms": float(np.max(np.abs(a))),
        }

    return {
        "reference": len(reference),
        "detected": len(found),
        "matched": len(dic),
        "ic_error": stats(dic),
        "tc_error": stats(dtc),
    }


# ------------------------------------------------------------------ the bag
def _time(S, t: float):
    ns = round(t * 1e9)
    return S["builtin_interfaces/msg/Time"](ns // 1_000_000_000, ns % 1_000_000_000)


class _FixedLayout:
    """CDR bytes of a message type whose layout does not change from one message to the next
    (constant strings and sequence lengths): encoded once by rosbags with a sentinel in each
    numeric slot that varies, then the slots and the header stamp patched for all messages at
    once (tests decode the result with rosbags)."""

    def __init__(self, reg: TypeRegistry, typename: str, make, n_slots: int):
        sentinels = [1.0e6 + 0.123456789 * (k + 1) for k in range(n_slots)]
        data = reg.encode(typename, make(*sentinels))
        if data[1] != 1:
            raise RuntimeError(f"{typename}: expected little-endian CDR")
        self.template = np.frombuffer(data, dtype=np.uint8).copy()
        self.offsets = []
        for v in sentinels:
            b = struct.pack("<d", v)
            i = data.find(b)
            if i < 0 or data.find(b, i + 1) >= 0:
                raise RuntimeError(f"{typename}: cannot place a field in the CDR layout")
            self.offsets.append(i)

    def fill(self, stamps_ns: np.ndarray, slots: list) -> np.ndarray:
        """(n, L) uint8: one message per stamp; ``slots`` = one (n,) array per sentinel."""
        n = len(stamps_ns)
        buf = np.tile(self.template, (n, 1))
        sec, nsec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
        buf[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
        buf[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
        for off, v in zip(self.offsets, slots):
            buf[:, off : off + 8] = (
                np.ascontiguousarray(v, dtype="<f8").view(np.uint8).reshape(n, 8)
            )
        return buf


def write_bag(
    out, prep: Prepared, load: dict, spec: RecordingSpec, summary: dict, ground_wrench: bool = False
) -> dict:
    """Write the bag (module doc); returns the topic counts."""
    reg = TypeRegistry()
    S = reg.store.types
    V3, Qt = S["geometry_msgs/msg/Vector3"], S["geometry_msgs/msg/Quaternion"]
    Hdr = S["std_msgs/msg/Header"]
    sensor = Q.default_profile(5)
    sensor["reliability"] = "best_effort"
    latched = Q.default_profile(1)
    latched["durability"] = "transient_local"
    topics = {
        "/clock": ("rosgraph_msgs/msg/Clock", sensor),
        "/wall_strain": ("slipsole_msgs/msg/WallStrain", sensor),
        "/imu": ("sensor_msgs/msg/Imu", sensor),
        "/tf_static": ("tf2_msgs/msg/TFMessage", latched),
    }
    if ground_wrench:
        topics["/ground_wrench"] = ("geometry_msgs/msg/WrenchStamped", sensor)
    custom = {
        "slipsole.import": json.dumps(
            {
                "csv": summary["recording"]["csv"],
                "sensor": summary["recording"]["sensor"],
                "tool": "slipsole_tools.imu_import",
            }
        )
    }
    sig = math.radians(spec.orientation.sigma_deg) ** 2
    if prep.quat is not None:
        ocov = np.diag([sig, sig, math.pi**2 / 3.0]).reshape(-1)
    else:
        ocov = np.zeros(9)
        ocov[0] = -1.0
    names = list(load["gauge_names"])
    nb = len(names)
    t0 = S["builtin_interfaces/msg/Time"](0, 0)
    lay = {
        "/clock": _FixedLayout(
            reg, "rosgraph_msgs/msg/Clock", lambda: S["rosgraph_msgs/msg/Clock"](t0), 0
        ),
        "/wall_strain": _FixedLayout(
            reg,
            "slipsole_msgs/msg/WallStrain",
            lambda *v: S["slipsole_msgs/msg/WallStrain"](
                Hdr(t0, spec.sole_frame), np.array(v), names
            ),
            nb,
        ),
        "/imu": _FixedLayout(
            reg,
            "sensor_msgs/msg/Imu",
            lambda *v: S["sensor_msgs/msg/Imu"](
                Hdr(t0, spec.imu_frame),
                Qt(v[0], v[1], v[2], v[3]),
                ocov,
                V3(v[4], v[5], v[6]),
                np.zeros(9),
                V3(v[7], v[8], v[9]),
                np.zeros(9),
            ),
            10,
        ),
    }
    if prep.quat is not None:
        q = [prep.quat[:, 1], prep.quat[:, 2], prep.quat[:, 3], prep.quat[:, 0]]
    else:
        n = len(prep.t)
        q = [np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n)]
    stamps_ns = np.round(prep.t * 1e9).astype(np.int64)
    rows = {
        "/clock": lay["/clock"].fill(stamps_ns, []),
        "/wall_strain": lay["/wall_strain"].fill(
            stamps_ns, [load["strain"][:, k] for k in range(nb)]
        ),
        "/imu": lay["/imu"].fill(
            stamps_ns, q + [prep.gyr[:, k] for k in range(3)] + [prep.acc[:, k] for k in range(3)]
        ),
    }
    if ground_wrench:
        lay["/ground_wrench"] = _FixedLayout(
            reg,
            "geometry_msgs/msg/WrenchStamped",
            lambda fx, fz: S["geometry_msgs/msg/WrenchStamped"](
                Hdr(t0, spec.sole_frame),
                S["geometry_msgs/msg/Wrench"](V3(fx, 0.0, fz), V3(0.0, 0.0, 0.0)),
            ),
            2,
        )
        rows["/ground_wrench"] = lay["/ground_wrench"].fill(
            stamps_ns, [load["force_x"], load["force_z"]]
        )
    with BagWriter(out, "mcap", custom_data=custom) as w:
        ids = {}
        for name, (typ, prof) in topics.items():
            msgdef, rihs = reg.msgdef(typ)
            ids[name] = w.add_topic(name, typ, msgdef=msgdef, type_hash=rihs, qos=[prof])
        lever = prep.report["imu_position_in_sole_link"]
        first = float(prep.t[0])
        tf = S["geometry_msgs/msg/TransformStamped"](
            Hdr(_time(S, first), spec.sole_frame),
            spec.imu_frame,
            S["geometry_msgs/msg/Transform"](V3(*lever), Qt(0.0, 0.0, 0.0, 1.0)),
        )
        w.write(
            ids["/tf_static"],
            int(stamps_ns[0]),
            reg.encode("tf2_msgs/msg/TFMessage", S["tf2_msgs/msg/TFMessage"]([tf])),
        )
        # per sample: clock, the load (strain, wrench), then the IMU: the order the detector
        # node wants at equal stamps
        order = [k for k in ("/clock", "/wall_strain", "/ground_wrench", "/imu") if k in rows]
        write = w.write
        for i, ns in enumerate(stamps_ns.tolist()):
            for k in order:
                write(ids[k], ns, rows[k][i].tobytes())
        counts = w.counts
    return counts


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def import_recording(
    csv_path, out, spec: RecordingSpec, *, write: bool = True, ground_wrench: bool = False
) -> dict:
    """Import one recording: the bag at ``out`` (a new folder) and its ``import.json``.

    Returns the summary (what ``import.json`` holds); with ``write=False`` only the summary
    and the arrays (``summary['_prepared']``, ``summary['_load']``), no bag.
    """
    prep = prepare(csv_path, spec)
    load = GL.derive_load(prep.t, prep.stances, spec.load)
    fz, est = load["force_z"], load["estimated_load"]
    stance = fz > 0.15 * spec.load.weight
    summary = {
        "recording": {**prep.report, "sha256": _sha256(csv_path)},
        "spec": spec.to_dict(),
        "stances": [s.to_dict() for s in load["stances"]],
        "load": {
            "peak_force_z_N": float(fz.max()) if fz.size else 0.0,
            "body_weight_N": spec.load.weight,
            "gauge_layout": spec.load.gauge_layout,
            "strain_min": float(load["strain"].min()) if fz.size else 0.0,
            "mean_strain_estimate_over_force_in_stance": float(np.mean(est[stance] / fz[stance]))
            if stance.any()
            else None,
            "min_strain_estimate_over_force_in_stance": float(np.min(est[stance] / fz[stance]))
            if stance.any()
            else None,
        },
        "orientation": spec.orientation.source,
    }
    if write:
        out = Path(out)
        counts = write_bag(out, prep, load, spec, summary, ground_wrench)
        summary["topics"] = counts
        summary["bag"] = str(out)
        (out / "import.json").write_text(json.dumps(_jsonable(summary), indent=2))
    summary["_prepared"] = prep
    summary["_load"] = load
    return summary


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items() if not str(k).startswith("_")}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# ------------------------------------------------------------------ CLI
def _sidecar(csv_path: Path) -> Path | None:
    for cand in (csv_path.with_name(csv_path.name + ".yaml"), csv_path.with_suffix(".yaml")):
        if cand.exists():
            return cand
    return None


def build_spec(a) -> RecordingSpec:
    """The spec from --spec (or the sidecar beside the CSV) with the options on top."""
    csv_path = Path(a.csv)
    side = Path(a.spec) if a.spec else _sidecar(csv_path)
    spec = load_spec(side) if side else RecordingSpec()
    for opt, attr in (
        ("rate", "rate_hz"),
        ("sensor", "sensor"),
        ("accel_unit", "accel_unit"),
        ("gyro_unit", "gyro_unit"),
        ("time_column", "time_column"),
        ("time_unit", "time_unit"),
        ("resample", "resample_hz"),
        ("stance_source", "stance_source"),
        ("start_offset", "start_offset_s"),
    ):
        v = getattr(a, opt)
        if v is not None:
            setattr(spec, attr, v)
    if a.lever_arm is not None:
        spec.mounting.lever_arm = tuple(a.lever_arm)
    if a.rotation is not None:
        spec.mounting.rotation_rpy_deg = tuple(a.rotation)
    if a.level is not None:
        spec.mounting.level = a.level
    if a.relocate is not None:
        spec.mounting.relocate = tuple(a.relocate)
    if a.events is not None:
        spec.events.file = a.events
    if a.foot is not None:
        spec.events.foot = a.foot
    if a.orientation is not None:
        spec.orientation.source = a.orientation
    if a.body_mass is not None:
        spec.load.body_mass = a.body_mass
    if a.gauge_layout is not None:
        spec.load.gauge_layout = a.gauge_layout
    return spec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="import_imu", description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="the recording (gaitmap layout, docs/real-gait.md)")
    ap.add_argument("-o", "--out", required=True, help="the bag folder to write (must not exist)")
    ap.add_argument("--spec", help="YAML sidecar (default: CSV.yaml or STEM.yaml beside it)")
    ap.add_argument("--rate", type=float, help="Hz")
    ap.add_argument("--sensor", help="sensor of a two-header-row file, e.g. left_sensor")
    ap.add_argument("--accel-unit", choices=sorted(ACCEL_UNITS))
    ap.add_argument("--gyro-unit", choices=sorted(GYRO_UNITS))
    ap.add_argument("--time-column")
    ap.add_argument("--time-unit", choices=("auto", "samples", "s"))
    ap.add_argument("--start-offset", type=float, help="s added to every stamp (default 1)")
    ap.add_argument(
        "--lever-arm",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        help="m, the IMU's position in sole_link",
    )
    ap.add_argument(
        "--rotation",
        nargs=3,
        type=float,
        metavar=("ROLL", "PITCH", "YAW"),
        help="deg, the sensor's axes in sole_link",
    )
    ap.add_argument("--level", choices=LEVELS, help="also level the sensor at rest")
    ap.add_argument(
        "--relocate",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        help="m: move the IMU to this sole_link point (rigid foot)",
    )
    ap.add_argument("--resample", type=float, help="Hz: interpolate onto this rate")
    ap.add_argument("--events", help="gait-event CSV (foot, pre_ic/ic, tc columns)")
    ap.add_argument("--foot", help="the events' foot, e.g. left")
    ap.add_argument("--stance-source", choices=STANCE_SOURCES)
    ap.add_argument("--orientation", choices=ORIENTATIONS)
    ap.add_argument("--body-mass", type=float, help="kg, for the derived load (default 70)")
    ap.add_argument("--gauge-layout", choices=GL.GAUGE_LAYOUTS)
    ap.add_argument(
        "--ground-wrench", action="store_true", help="also write /ground_wrench (the derived GRF)"
    )
    a = ap.parse_args(argv)
    try:
        spec = build_spec(a)
        summary = import_recording(a.csv, a.out, spec, ground_wrench=a.ground_wrench)
    except (RecordingError, FileExistsError, OSError) as exc:
        print(f"import_imu: {exc}", file=sys.stderr)
        return 2
    r = summary["recording"]
    print(
        json.dumps(
            {
                "bag": summary["bag"],
                "samples": r["samples"],
                "rate_hz": r["rate_hz"],
                "stances": len(summary["stances"]),
                "topics": summary["topics"],
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
