"""`python -m slipsole_tools.real_gait_eval`: the detector and valve controller on real walking.

Every recording of the real-gait folder (gaitmap's example data, ``../shared/fixtures/real-gait``,
docs/real-gait.md) is imported as a bag (``imu_import``: the IMU as recorded, attitude from an
onboard-style AHRS, the load derived from the stances by ``gait_load``) and replayed through
the *current* detector and valve-controller cores the way ``evaluate`` does
(``evaluate.read_streams`` + ``evaluate.evaluate_streams``: the cores the nodes call). The
recordings hold no slip, so every declared slip is a false alarm and the bar is no valve
firing on any of them.

Per recording and per step (stance): declared slips, valve firings, when in the step the slip
was declared (``WINDOWS``: the impact = the first 40 ms after initial contact; loading = on to
foot flat, the heel rocker after a heel strike or the heel drop after a forefoot strike; foot
flat; the forefoot rocker = the first 60 % of heel off to toe off; toe off = the rest), the
pitch rate and the load's centre of pressure at that instant; variants
of the load (peaks, timing, heel/forefoot split, gauge layout), of the attitude (none, a plain
complementary filter), of the rate (1 kHz) and of where the IMU sits show what the result
does and does not hinge on. The diagnosis fits the pivot the foot rolls about (heel, then
forefoot) from the IMU itself: a = alpha x r + omega x (omega x r) + gravity, r = the IMU's
position from the pivot, and compares the detector's integrated velocity with the velocity
that rolling alone gives the IMU (v = omega x r).

Writes ``<out>/real_gait.json`` and PNGs (``--docs`` copies them into docs/). Runtime: about
2 s per recording and variant on the 2-core development machine.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slipsole_common import schema
from slipsole_detector.detector import (
    DetectorConfig,
    SlipDetector,
    SoleGeometry,
    quaternion_pitch_array,
)
from slipsole_valves.controller import ControllerConfig

from . import gait_load as GL
from . import imu_import as I
from .evaluate import _axial, _frame_ok, evaluate_streams, read_streams

ROOT = Path(__file__).resolve().parents[3]
FIXTURE_ENV = "SLIPSOLE_REAL_GAIT"
STEP_MARGIN_S = 0.02  # a firing stamped this long after TC still belongs to the step


def fixture_folder() -> Path | None:
    """The real-gait folder: $SLIPSOLE_REAL_GAIT, else ../shared/fixtures/real-gait beside the
    checkout, else /work/shared/fixtures/real-gait; None if none exists."""
    cands = [os.environ.get(FIXTURE_ENV)] if os.environ.get(FIXTURE_ENV) else []
    cands += [
        ROOT.parent / "shared" / "fixtures" / "real-gait",
        Path("/work/shared/fixtures/real-gait"),
    ]
    for c in cands:
        if c and Path(c, "imu_sample.csv").exists():
            return Path(c)
    return None


@dataclass(frozen=True)
class Recording:
    name: str
    file: str
    rate_hz: float
    sensor: str | None
    foot: str | None  # the labelled events' foot (imu_sample.csv only)
    group: str  # level | ms | stairs


EVENTS_FILE = "stride_events_sample.csv"
CATALOGUE = (
    Recording("healthy_left", "imu_sample.csv", 204.8, "left_sensor", "left", "level"),
    Recording("healthy_right", "imu_sample.csv", 204.8, "right_sensor", "right", "level"),
    Recording("ms_left", "imu_sample_ms_left.csv", 102.4, None, None, "ms"),
    Recording("ms_right", "imu_sample_ms_right.csv", 102.4, None, None, "ms"),
    Recording(
        "stair_up_left", "imu_sample_healthy_stair_up.csv", 204.8, "left_sensor", None, "stairs"
    ),
    Recording(
        "stair_up_right", "imu_sample_healthy_stair_up.csv", 204.8, "right_sensor", None, "stairs"
    ),
    Recording(
        "stair_down_left", "imu_sample_healthy_stair_down.csv", 204.8, "left_sensor", None, "stairs"
    ),
    Recording(
        "stair_down_right",
        "imu_sample_healthy_stair_down.csv",
        204.8,
        "right_sensor",
        None,
        "stairs",
    ),
)
# The IMU's position in sole_link as the pivot fit places it on the healthy subject's shoe
# (median over both feet: 4-7 cm ahead of and 6-8 cm above the heel pivot, which the load
# model puts at 8 % of a 25 cm sole; docs/real-gait.md). Used only to move the IMU to sole
# level (the relocate variants); the baseline leaves the IMU where it was recorded.
SHOE_IMU_POSITION = (0.075, 0.0, 0.070)
SOLE_POINTS = {
    "heel": (0.03, 0.0, 0.01),
    "midfoot": (0.125, 0.0, 0.01),
    "metatarsals": (0.18, 0.0, 0.01),
}


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def baseline_spec_dict(rec: Recording, folder: Path) -> dict:
    """The declared spec of a catalogue recording (what a sidecar would hold)."""
    d = {
        "recording": {
            "rate_hz": rec.rate_hz,
            "sensor": rec.sensor,
            "accel_unit": "m/s^2",
            "gyro_unit": "deg/s",
        },
        "mounting": {"level": "foot_flat", "lever_arm": list(SHOE_IMU_POSITION)},
        "orientation": {"source": "ahrs"},
    }
    if rec.foot:
        d["events"] = {"file": str(folder / EVENTS_FILE), "foot": rec.foot}
        d["recording"]["stance_source"] = "events"
    else:
        d["recording"]["stance_source"] = "imu"
    return d


# name -> (what it varies, overrides of the spec, or a function of the recording giving
# them or None where the variant does not apply)
VARIANTS = {
    "baseline": ("AHRS attitude, native rate, per-bladder gauges, the mid-range GRF", {}),
    "gauges_uniform": (
        "every gauge reads the whole load's strain (mean-strain load exact)",
        {"load": {"gauge_layout": "uniform"}},
    ),
    "no_attitude": (
        "orientation covariance[0] = -1: the detector integrates the gyro",
        {"orientation": {"source": "none"}},
    ),
    "ahrs_plain": (
        "AHRS without the rest gain (a plain complementary filter, 1/s)",
        {"orientation": {"gain_rest": 1.0}},
    ),
    "ahrs_gravity_start": (
        "AHRS started from the first 50 ms' gravity reading, not converged (a recording that "
        "starts mid-walk: the MS walk's right sensor 27 deg off at its first foot flat)",
        {"orientation": {"initial": "gravity"}},
    ),
    "rate_1khz": (
        "resampled to 1 kHz (linear), the rate the detector was tuned at",
        {"recording": {"resample_hz": 1000.0}},
    ),
    "peaks_1.0bw": (
        "GRF peaks 1.0 BW",
        {"load": {"first_peak": 1.0, "second_peak": 1.0, "valley": 0.7}},
    ),
    "peaks_1.2bw": ("GRF peaks 1.2 BW", {"load": {"first_peak": 1.2, "second_peak": 1.2}}),
    "stance_early_20ms": (
        "load 20 ms earlier",
        {"load": {"ic_shift_s": -0.02, "tc_shift_s": -0.02}},
    ),
    "stance_late_20ms": ("load 20 ms later", {"load": {"ic_shift_s": 0.02, "tc_shift_s": 0.02}}),
    "stance_short_40ms": (
        "load starts 20 ms late and ends 20 ms early",
        {"load": {"ic_shift_s": 0.02, "tc_shift_s": -0.02}},
    ),
    "cop_heel": ("centre of pressure 2.5 cm toward the heel", {"load": {"cop_shift": -0.1}}),
    "cop_forefoot": ("centre of pressure 2.5 cm toward the toe", {"load": {"cop_shift": 0.1}}),
    "mass_50kg": ("50 kg wearer (load and detector)", {"load": {"body_mass": 50.0}}),
    "mass_110kg": ("110 kg wearer (load and detector)", {"load": {"body_mass": 110.0}}),
    "stance_from_imu": (
        "stances detected from the IMU instead of the labelled events",
        lambda rec: {"recording": {"stance_source": "imu"}} if rec.foot else None,
    ),
    "imu_sole_heel": (
        "IMU moved (rigid foot) to sole level under the heel",
        {"mounting": {"relocate": list(SOLE_POINTS["heel"])}},
    ),
    "imu_sole_midfoot": (
        "IMU moved to sole level under the midfoot",
        {"mounting": {"relocate": list(SOLE_POINTS["midfoot"])}},
    ),
    "imu_sole_metatarsals": (
        "IMU moved to sole level under the metatarsal heads",
        {"mounting": {"relocate": list(SOLE_POINTS["metatarsals"])}},
    ),
}
QUICK_VARIANTS = (
    "baseline",
    "gauges_uniform",
    "no_attitude",
    "peaks_1.2bw",
    "stance_early_20ms",
    "cop_forefoot",
)


def variant_overrides(name: str, rec: Recording) -> dict | None:
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; known: {', '.join(VARIANTS)}")
    ov = VARIANTS[name][1]
    return ov(rec) if callable(ov) else ov


def recording_spec(rec: Recording, folder: Path, overrides: dict | None = None) -> I.RecordingSpec:
    d = _merge(baseline_spec_dict(rec, folder), overrides or {})
    return I.spec_from_dict(d)


# ------------------------------------------------------------------ the cores over a bag
def detector_config(spec: I.RecordingSpec) -> DetectorConfig:
    """The detector as the recording's sole would be configured: the wearer's mass and the
    IMU's declared position in sole_link (``mounting.lever_arm``, or ``mounting.relocate``
    where the IMU was moved), the lever arm of the rolling compensation; the rest default."""
    pos = spec.mounting.relocate if spec.mounting.relocate is not None else spec.mounting.lever_arm
    geo = SoleGeometry(imu_x=float(pos[0]), imu_z=float(pos[2]))
    return DetectorConfig(body_mass=spec.load.body_mass, geometry=geo)


def detector_inputs(streams: dict, dcfg: DetectorConfig) -> dict:
    """The arrays ``evaluate_streams`` feeds ``SlipDetector.run`` (same selection and order)."""
    imu, ws = streams["imu"], streams["wall_strain"]
    ok_i, _ = _frame_ok(imu, dcfg.imu_frame)
    ok_s, _ = _frame_ok(ws, dcfg.strain_frame)
    ti = imu.stamp()[ok_i]
    oi = np.argsort(ti, kind="stable")
    acc = np.column_stack([imu.num(f"linear_acceleration.{a}") for a in "xyz"])[ok_i][oi]
    gyr = np.column_stack([imu.num(f"angular_velocity.{a}") for a in "xyz"])[ok_i][oi]
    q = [np.ascontiguousarray(imu.num(f"orientation.{a}")[ok_i][oi], dtype=float) for a in "wxyz"]
    has_pitch = imu.num("orientation_covariance")[:, 0][ok_i][oi] >= 0.0
    ts = ws.stamp()[ok_s]
    os_ = np.argsort(ts, kind="stable")
    return {
        "t": ti[oi],
        "acc": acc,
        "gyr": gyr,
        "pitch": quaternion_pitch_array(*q),
        "has_pitch": has_pitch,
        "strain_t": ts[os_],
        "axial": _axial(ws)[ok_s][os_],
        "quat": np.column_stack(q),
    }


def run_cores(bag, dcfg: DetectorConfig, ccfg: ControllerConfig) -> dict:
    """``evaluate``'s cores over the bag, plus the detector's full per-sample trace."""
    streams, problems = read_streams(bag)
    rep = evaluate_streams(streams, dcfg, ccfg, dcfg.body_mass)
    series = rep.pop("_series")
    x = detector_inputs(streams, dcfg)
    est = SlipDetector(dcfg).run(
        x["t"], x["acc"], x["gyr"], x["pitch"], x["strain_t"], x["axial"], has_pitch=x["has_pitch"]
    )
    good = est["accepted"]
    if not np.array_equal(est["slipping"][good] > 0.5, series["slipping"]):
        raise RuntimeError(f"{bag}: the detector trace differs from evaluate's")
    return {
        "report": rep,
        "problems": problems,
        "inputs": x,
        "trace": {k: v[good] for k, v in est.items() if k not in ("strain_accepted",)},
    }


# ------------------------------------------------------------------ rolling about a pivot
def _skew(w):
    z = np.zeros(len(w))
    return np.stack(
        [
            np.stack([z, -w[:, 2], w[:, 1]], -1),
            np.stack([w[:, 2], z, -w[:, 0]], -1),
            np.stack([-w[:, 1], w[:, 0], z], -1),
        ],
        axis=1,
    )


def gravity_in_body(quat_wxyz: np.ndarray, g: float = I.G0) -> np.ndarray:
    w, x, y, z = (quat_wxyz[:, k] for k in range(4))
    return g * np.column_stack(
        [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]
    )


def fit_pivot(t, acc, gyr, quat, i0: int, i1: int) -> dict | None:
    """The IMU's position r = (x, z) from a pivot the foot rotates about over samples [i0, i1):
    least squares of f - R^T g = alpha x r + omega x (omega x r) (sagittal plane: r_y = 0);
    None with fewer than 6 samples."""
    if i1 - i0 < 6:
        return None
    al = I.angular_acceleration(t, gyr)[i0:i1]
    w = gyr[i0:i1]
    a = acc[i0:i1] - gravity_in_body(quat[i0:i1])
    M = _skew(al) + np.einsum("nij,njk->nik", _skew(w), _skew(w))
    A = M[:, :, [0, 2]].reshape(-1, 2)
    b = a.reshape(-1)
    r, *_ = np.linalg.lstsq(A, b, rcond=None)
    pred = A @ r
    ss = float(np.sum((b - b.mean()) ** 2))
    return {
        "r": [float(r[0]), 0.0, float(r[1])],
        "r2": 1.0 - float(np.sum((b - pred) ** 2)) / ss if ss > 0 else float("nan"),
        "samples": int(i1 - i0),
    }


def pivot_windows(t, s: GL.Stance) -> dict:
    """Sample ranges to fit the pivots on: the heel rocker of a heel strike (after the
    impact) and the forefoot rocker (the first 60 % of heel off to toe off)."""

    def i(x):
        return int(np.searchsorted(t, x))

    out = {"forefoot": (i(s.heel_off), i(s.heel_off + FOREFOOT_FIT * (s.tc - s.heel_off)))}
    if s.strike == "heel":
        out["heel"] = (i(s.ic + IMPACT_S), i(s.foot_flat))
    return out


def rolling_kinematics(t, gyr, pitch, r_body) -> tuple[np.ndarray, np.ndarray]:
    """Forward (floor-frame x, pitch-only as the detector rotates) velocity and acceleration
    of a point at ``r_body`` from a pivot fixed on the floor: v = omega x r,
    a = alpha x r + omega x (omega x r)."""
    r = np.broadcast_to(np.asarray(r_body, float), gyr.shape)
    al = I.angular_acceleration(t, gyr)
    v = np.cross(gyr, r)
    a = np.cross(al, r) + np.cross(gyr, np.cross(gyr, r))
    cp, sp = np.cos(pitch), np.sin(pitch)
    return cp * v[:, 0] + sp * v[:, 2], cp * a[:, 0] + sp * a[:, 2]


# ------------------------------------------------------------------ per step
#: the windows of a stance the diagnosis looks at, and the pivot rolling is taken about there
WINDOWS = ("impact", "loading", "foot_flat", "forefoot_rocker", "toe_off")
# loading: the heel rocker after a heel strike (about the heel), the heel drop after a
# forefoot strike (about the forefoot, as on stairs down)
WINDOW_PIVOT = {
    "impact": None,
    "loading": {"heel": "heel", "forefoot": "forefoot"},
    "foot_flat": None,
    "forefoot_rocker": "forefoot",
    "toe_off": None,
}
IMPACT_S = 0.04  # the heel-strike transient: the first 40 ms after IC
FOREFOOT_FIT = 0.6  # the forefoot rocker = the first 60 % of heel off -> toe off


def step_windows(s: GL.Stance) -> dict:
    """[start, end) stamps of the stance windows (WINDOWS)."""
    ie = min(s.ic + IMPACT_S, s.foot_flat) if s.foot_flat > s.ic else s.ic + IMPACT_S
    ff = max(s.foot_flat, ie)
    ho = max(s.heel_off, ff)
    fe = ho + FOREFOOT_FIT * (s.tc - ho)
    return {
        "impact": (s.ic, ie),
        "loading": (ie, ff),
        "foot_flat": (ff, ho),
        "forefoot_rocker": (ho, fe),
        "toe_off": (fe, s.tc + STEP_MARGIN_S),
    }


def _phase(x: float, s: GL.Stance) -> str:
    for name, (a, b) in step_windows(s).items():
        if a <= x < b:
            return name
    return "toe_off"


def _rise(v: np.ndarray, reset: np.ndarray | None = None) -> float:
    """max(v - running minimum of v), the running minimum restarted where ``reset``."""
    peak, vmin = 0.0, math.inf
    for i, x in enumerate(v.tolist()):
        if reset is not None and reset[i]:
            vmin = x
        vmin = min(vmin, x)
        peak = max(peak, x - vmin)
    return peak


def step_rows(stances, trace, inputs, commands, load_cop, weight, pivots) -> list[dict]:
    """One row per stance: what the detector and the controller did, and, per window of the
    stance, how much the IMU's forward velocity rises, how much rolling about the pivot
    explains (v = omega x r) and what is left at the contact point (a_x minus rolling's
    acceleration, integrated over the window)."""
    t = trace["stamp"]
    sl = trace["slipping"] > 0.5
    opens = np.array([c["stamp"] for c in commands if c["open"]])
    wy = inputs["gyr"][:, 1]
    pitch = trace_pitch(inputs)
    roll = {
        k: rolling_kinematics(t, inputs["gyr"], pitch, pivots[k])
        for k in ("heel", "forefoot")
        if pivots.get(k)
    }
    vel, ax = trace["imu_velocity"], trace["accel_x"]  # the IMU's, as the old detector's v
    reset = vel == 0.0  # the detector restarts v (stance onset, zero-velocity update)
    rows = []
    for k, s in enumerate(stances):
        m = (t >= s.ic) & (t <= s.tc + STEP_MARGIN_S)
        idx = np.flatnonzero(m)
        row = {
            "step": k,
            "ic": s.ic,
            "tc": s.tc,
            "foot_flat": s.foot_flat,
            "heel_off": s.heel_off,
            "strike": s.strike,
            "declared": bool(sl[m].any()),
        }
        d = np.diff(np.concatenate([[False], sl[m]]).astype(int))
        row["onsets"] = int(np.count_nonzero(d == 1))
        f = opens[(opens >= s.ic) & (opens <= s.tc + STEP_MARGIN_S)] if opens.size else opens
        row["valve_firings"] = int(f.size)
        row["fired_after_ic_s"] = float(f[0] - s.ic) if f.size else None
        row["fired_phase"] = _phase(float(f[0]), s) if f.size else None
        row["phase"] = None
        if row["declared"]:
            j = int(idx[np.argmax(sl[m])])
            tj = float(t[j])
            row.update(
                {
                    "declared_after_ic_s": tj - s.ic,
                    "declared_stance_fraction": (tj - s.ic) / (s.tc - s.ic),
                    "phase": _phase(tj, s),
                    "pitch_rate_rad_s": float(wy[j]),
                    "cop_fraction": float(load_cop[j]) if np.isfinite(load_cop[j]) else None,
                    "estimated_load_bw": float(trace["estimated_normal_force"][j] / weight),
                    "velocity_rise_mps": float(trace["slip_velocity"][j]),
                    "onset_after_ic_s": float(trace["onset_stamp"][j] - s.ic),
                }
            )
        # the IMU's forward velocity at contact, as the detector's v (0 at stance onset) shows
        # it: the lowest v before foot flat (the foot's forward speed being arrested)
        early = m & (t <= s.foot_flat)
        row["velocity_min_before_foot_flat_mps"] = float(vel[early].min()) if early.any() else None
        win = {}
        for name, (a, b) in step_windows(s).items():
            w = (t >= a) & (t < b)
            if w.sum() < 2:
                continue
            e = {
                "declared": bool(sl[w].any()),
                "imu_rise_mps": _rise(vel[w], reset[w]),
                "mean_abs_pitch_rate_rad_s": float(np.mean(np.abs(wy[w]))),
                "accel_x_range_mps2": [float(ax[w].min()), float(ax[w].max())],
            }
            piv = WINDOW_PIVOT[name]
            if isinstance(piv, dict):
                piv = piv[s.strike]
            if piv in roll:
                vr, ar = roll[piv]
                e["rolling_rise_mps"] = _rise(vr[w])
                tw, ac = t[w], ax[w] - ar[w]
                vc = np.concatenate([[0.0], np.cumsum(0.5 * (ac[1:] + ac[:-1]) * np.diff(tw))])
                e["contact_point_rise_mps"] = _rise(vc)
            win[name] = e
        row["windows"] = win
        rows.append(row)
    return rows


def trace_pitch(inputs) -> np.ndarray:
    """The pitch the detector rotates with (the AHRS's, or the integrated gyro without it)."""
    if inputs["has_pitch"].all():
        return inputs["pitch"]
    t, wy = inputs["t"], inputs["gyr"][:, 1]
    p = np.concatenate([[0.0], np.cumsum(0.5 * (wy[1:] + wy[:-1]) * np.diff(t))])
    return np.where(inputs["has_pitch"], inputs["pitch"], p)


def window_summary(rows) -> dict:
    """Per window over the steps: the fraction declaring there and the median rises."""
    out = {}
    for name in WINDOWS:
        es = [r["windows"][name] for r in rows if name in r["windows"]]
        if not es:
            continue
        out[name] = {
            "steps": len(es),
            "declared_fraction": sum(e["declared"] for e in es) / len(es),
            "imu_rise_mps": _summ(e["imu_rise_mps"] for e in es),
            "rolling_rise_mps": _summ(e.get("rolling_rise_mps") for e in es),
            "contact_point_rise_mps": _summ(e.get("contact_point_rise_mps") for e in es),
            "mean_abs_pitch_rate_rad_s": _summ(e["mean_abs_pitch_rate_rad_s"] for e in es),
        }
    return out


def _summ(x) -> dict | None:
    a = np.asarray([v for v in x if v is not None and np.isfinite(v)], float)
    if not a.size:
        return None
    return {
        "median": float(np.median(a)),
        "p05": float(np.quantile(a, 0.05)),
        "p95": float(np.quantile(a, 0.95)),
        "n": int(a.size),
    }


def evaluate_recording(
    rec: Recording,
    folder: Path,
    work: Path,
    variant: str = "baseline",
    *,
    keep_bag: bool = False,
    detector: dict | None = None,
) -> dict | None:
    """Import one recording (one variant) as a bag, run the cores, tabulate per step.

    ``detector``: overrides of the detector's configuration (a partial, nested or dotted
    mapping, ``schema.overlay``), e.g. ``{"policy": {"fire_speed": 0.8}}`` for a sweep."""
    ov = variant_overrides(variant, rec)
    if ov is None:
        return None
    spec = recording_spec(rec, folder, ov)
    bag = Path(work) / f"{rec.name}__{variant}"
    if bag.exists():
        shutil.rmtree(bag)
    t0 = time.perf_counter()
    imp = I.import_recording(folder / rec.file, bag, spec)
    t1 = time.perf_counter()
    mass = spec.load.body_mass
    dcfg = detector_config(spec)
    if detector:
        dcfg = schema.validate(schema.overlay(dcfg, detector))
    ccfg = ControllerConfig(body_mass=mass)
    cores = run_cores(bag, dcfg, ccfg)
    t2 = time.perf_counter()
    stances = imp["_load"]["stances"]
    prep = imp["_prepared"]
    x, tr = cores["inputs"], cores["trace"]
    # pivots from the IMU as the bag holds it (the trace's stamps = the bag's samples)
    quat = x["quat"][:, [0, 1, 2, 3]]
    fits = {"heel": [], "forefoot": []}
    for s in stances:
        for k, (a, b) in pivot_windows(x["t"], s).items():
            f = fit_pivot(x["t"], x["acc"], x["gyr"], quat, a, b) if x["has_pitch"].all() else None
            if f is not None:
                fits[k].append(f)
    pivots = {
        k: np.median(np.array([f["r"] for f in v]), axis=0).tolist() if v else None
        for k, v in fits.items()
    }
    cop = np.interp(tr["stamp"], prep.t, np.nan_to_num(imp["_load"]["cop"], nan=-1.0))
    cop[cop < 0] = np.nan
    rows = step_rows(
        stances, tr, x, cores["report"]["valve_commands"], cop, spec.load.weight, pivots
    )
    n = len(rows)
    declared = sum(r["declared"] for r in rows)
    fired = sum(r["valve_firings"] > 0 for r in rows)
    opens = [c for c in cores["report"]["valve_commands"] if c["open"]]
    in_steps = sum(r["valve_firings"] for r in rows)
    sl = tr["slipping"] > 0.5
    inside = np.zeros(len(sl), bool)
    for s in stances:
        inside |= (tr["stamp"] >= s.ic) & (tr["stamp"] <= s.tc + STEP_MARGIN_S)
    out = {
        "recording": rec.name,
        "variant": variant,
        "file": rec.file,
        "group": rec.group,
        "sensor": rec.sensor,
        "rate_hz": float(spec.resample_hz or rec.rate_hz),
        "stance_source": imp["recording"]["stance_source"],
        "steps": n,
        "declared_steps": int(declared),
        "fired_steps": int(fired),
        "declared_fraction": declared / n if n else None,
        "fired_fraction": fired / n if n else None,
        "valve_firings": len(opens),
        "valve_firings_outside_steps": len(opens) - in_steps,
        "declared_samples_outside_steps": int(np.count_nonzero(sl & ~inside)),
        "declared_per_step": declared / n if n else None,
        "firings_per_step": len(opens) / n if n else None,
        "phase_of_first_declaration": {p: sum(r["phase"] == p for r in rows) for p in WINDOWS},
        "phase_of_firing": {p: sum(r["fired_phase"] == p for r in rows) for p in WINDOWS},
        "onsets_per_step": (sum(r["onsets"] for r in rows) / n) if n else None,
        "declared_after_ic_s": _summ(r.get("declared_after_ic_s") for r in rows),
        "pitch_rate_at_declaration_rad_s": _summ(r.get("pitch_rate_rad_s") for r in rows),
        "estimated_load_at_declaration_bw": _summ(r.get("estimated_load_bw") for r in rows),
        "fired_after_ic_s": _summ(r["fired_after_ic_s"] for r in rows),
        "velocity_min_before_foot_flat_mps": _summ(
            r["velocity_min_before_foot_flat_mps"] for r in rows
        ),
        "windows": window_summary(rows),
        "pivot_fits": {
            k: {
                "imu_from_pivot_m": pivots[k],
                "iqr_m": (
                    np.subtract(
                        *np.percentile(np.array([f["r"] for f in v]), [75, 25], axis=0)
                    ).tolist()
                    if v
                    else None
                ),
                "r2_median": _summ(f["r2"] for f in v),
                "steps": len(v),
            }
            for k, v in fits.items()
        },
        "refused": cores["report"]["refused"],
        "problems": cores["problems"],
        "import": {
            k: imp["recording"].get(k)
            for k in (
                "samples",
                "t0",
                "t1",
                "rest_tilt_deg",
                "rest_gravity_before_levelling",
                "unit_check",
                "ahrs_pitch_error_at_rest_deg",
                "stance_detection",
                "events",
                "imu_position_in_sole_link",
                "relocated_from",
                "resampled_hz",
                "swing_pitch_change_deg",
                "rotation_sensor_to_sole",
            )
        },
        "load": imp["load"],
        "seconds": {"import": t1 - t0, "cores": t2 - t1},
        "steps_table": rows,
    }
    if not keep_bag:
        shutil.rmtree(bag, ignore_errors=True)
    out["_trace"] = {
        "trace": tr,
        "inputs": x,
        "stances": stances,
        "pivots": pivots,
        "force_z": np.interp(tr["stamp"], prep.t, imp["_load"]["force_z"]),
        "weight": spec.load.weight,
    }
    return out


# ------------------------------------------------------------------ the whole folder
def evaluate_folder(
    folder=None,
    out=None,
    *,
    variants=tuple(VARIANTS),
    recordings=None,
    figures: bool = True,
    keep_bags: bool = False,
) -> dict:
    folder = Path(folder) if folder else fixture_folder()
    if folder is None or not folder.is_dir():
        raise FileNotFoundError("no real-gait folder (set $SLIPSOLE_REAL_GAIT or pass --folder)")
    recs = [r for r in CATALOGUE if recordings is None or r.name in recordings]
    unknown = set(recordings or ()) - {r.name for r in CATALOGUE}
    if unknown:
        raise ValueError(
            f"unknown recordings {sorted(unknown)}; known: {', '.join(r.name for r in CATALOGUE)}"
        )
    out = Path(out) if out else None
    work = (
        Path(tempfile.mkdtemp(prefix="real_gait_"))
        if not keep_bags or out is None
        else out / "bags"
    )
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results: dict = {}
    traces: dict = {}
    try:
        for v in variants:
            for rec in recs:
                r = evaluate_recording(rec, folder, work, v, keep_bag=keep_bags)
                if r is None:
                    continue
                tr = r.pop("_trace")
                if v == "baseline":
                    traces[rec.name] = (r, tr)
                results.setdefault(v, {})[rec.name] = r
    finally:
        if not keep_bags or out is None:
            shutil.rmtree(work, ignore_errors=True)
    report = {
        "what": "the current SlipDetector + ValveController cores (default config) on real "
        "foot-IMU walking recordings (gaitmap example data); every declared slip is "
        "a false alarm; the bar is no valve firing on any recording",
        "folder": str(folder),
        "detector_config": "DetectorConfig(body_mass=load.body_mass) defaults",
        "controller_config": "ControllerConfig(body_mass=load.body_mass) defaults",
        "variants": {v: VARIANTS[v][0] for v in variants},
        "totals": {v: _totals(res) for v, res in results.items()},
        # the baseline in full, the variants' counts (the per-step detail is the baseline's)
        "recordings": {
            v: {
                k: {
                    kk: vv
                    for kk, vv in r.items()
                    if kk != "steps_table" and (v == "baseline" or kk in SUMMARY)
                }
                for k, r in res.items()
            }
            for v, res in results.items()
        },
        "steps": {k: r["steps_table"] for k, r in results.get("baseline", {}).items()},
        "seconds": time.perf_counter() - t0,
    }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "real_gait.json").write_text(
            json.dumps(_rounded(I._jsonable(report)), indent=None, separators=(",", ":"))
        )
        (out / "real_gait_tables.md").write_text(tables_markdown(report))
        if figures and traces:
            report["figures"] = write_figures(out, traces, report)
    return report


#: what the report keeps of a variant other than the baseline
SUMMARY = (
    "recording",
    "variant",
    "file",
    "group",
    "sensor",
    "rate_hz",
    "stance_source",
    "steps",
    "declared_steps",
    "fired_steps",
    "declared_fraction",
    "fired_fraction",
    "valve_firings",
    "valve_firings_outside_steps",
    "declared_samples_outside_steps",
    "onsets_per_step",
    "phase_of_first_declaration",
    "phase_of_firing",
    "declared_after_ic_s",
    "fired_after_ic_s",
    "load",
    "seconds",
)


def _rounded(x, digits: int = 5):
    """Floats to ``digits`` significant digits (the JSON stays readable and small)."""
    if isinstance(x, float):
        return float(f"{x:.{digits}g}")
    if isinstance(x, dict):
        return {k: _rounded(v, digits) for k, v in x.items()}
    if isinstance(x, list):
        return [_rounded(v, digits) for v in x]
    return x


def _totals(res: dict) -> dict:
    steps = sum(r["steps"] for r in res.values())
    dec = sum(r["declared_steps"] for r in res.values())
    fired = sum(r["fired_steps"] for r in res.values())
    firings = sum(r["valve_firings"] for r in res.values())
    return {
        "recordings": len(res),
        "steps": steps,
        "declared_steps": dec,
        "fired_steps": fired,
        "valve_firings": firings,
        "declared_fraction": dec / steps if steps else None,
        "fired_fraction": fired / steps if steps else None,
        "recordings_with_a_firing": sum(r["valve_firings"] > 0 for r in res.values()),
    }


# ------------------------------------------------------------------ tables
def tables_markdown(report: dict) -> str:
    """The report's tables in Markdown (docs/real-gait.md quotes them)."""
    B = report["recordings"].get("baseline", {})
    W = WINDOWS
    out = []
    if B:
        out += [
            "### Units and frames, as found in the data",
            "",
            (
                "| recording | rate | stances | \\|f\\| at rest [m/s^2] | sensor roll / pitch at "
                "rest [deg] (+ pitch = toes down) | max \\|omega\\| [rad/s] | pitch change in "
                "swing [deg] | AHRS pitch error at rest, median / p95 [deg] |"
            ),
            "|---|---|---|---|---|---|---|---|",
        ]
        for k, v in B.items():
            im = v["import"]
            gx, gy, gz = im["rest_gravity_before_levelling"]
            roll = math.degrees(math.atan2(gy, gz))
            pitch = math.degrees(math.atan2(-gx, math.hypot(gy, gz)))
            a = im["ahrs_pitch_error_at_rest_deg"] or {
                "median": float("nan"),
                "p95_abs": float("nan"),
            }
            sw = im.get("swing_pitch_change_deg")
            out.append(
                f"| {k} | {v['rate_hz']:g} Hz | {v['steps']} ({v['stance_source']}) | "
                f"{im['unit_check']['specific_force_at_rest_mps2']:.2f} | {roll:+.1f} / "
                f"{pitch:+.1f} | {im['unit_check']['max_rate_rad_s']:.1f} | "
                f"{'-' if sw is None else f'{sw:.0f}'} | {a['median']:+.2f} / "
                f"{a['p95_abs']:.1f} |"
            )
        out += [
            "",
            "### Per recording (baseline)",
            "",
            (
                "| recording | steps | declared | fired | onsets / step | first declared in "
                "(impact / loading / foot flat / forefoot rocker / toe off) | fired in (same) | "
                "declared after IC [ms] | fired after IC [ms] | v before foot flat, min [m/s] | "
                "pitch rate at declaration [rad/s] | load estimate at declaration [BW] |"
            ),
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]

        def med(d, scale=1.0, fmt=".0f"):
            return "-" if d is None else format(scale * d["median"], fmt)

        for k, v in B.items():
            p1 = "/".join(str(v["phase_of_first_declaration"][w]) for w in W)
            p2 = "/".join(str(v["phase_of_firing"][w]) for w in W)
            out.append(
                f"| {k} | {v['steps']} | {v['declared_steps']} | {v['fired_steps']} | "
                f"{v['onsets_per_step']:.2f} | {p1} | {p2} | "
                f"{med(v['declared_after_ic_s'], 1e3)} | {med(v['fired_after_ic_s'], 1e3)} | "
                f"{med(v.get('velocity_min_before_foot_flat_mps'), 1, '+.2f')} | "
                f"{med(v['pitch_rate_at_declaration_rad_s'], 1, '+.1f')} | "
                f"{med(v['estimated_load_at_declaration_bw'], 1, '.2f')} |"
            )
        out += [
            "",
            "### Per window of the stance (baseline, medians over the steps)",
            "",
            (
                "| recording | window | steps declaring there | IMU rise [m/s] | rolling alone "
                "[m/s] | contact point, rolling removed [m/s] | mean \\|pitch rate\\| [rad/s] |"
            ),
            "|---|---|---|---|---|---|---|",
        ]
        for k, v in B.items():
            for w, e in v["windows"].items():
                out.append(
                    f"| {k} | {w} | {100 * e['declared_fraction']:.0f} % | "
                    f"{med(e['imu_rise_mps'], 1, '.3f')} | "
                    f"{med(e['rolling_rise_mps'], 1, '.3f')} | "
                    f"{med(e['contact_point_rise_mps'], 1, '.3f')} | "
                    f"{med(e['mean_abs_pitch_rate_rad_s'], 1, '.2f')} |"
                )
        out += [
            "",
            (
                "### The pivots the foot rolls about (fit of a = alpha x r + omega x (omega x "
                "r) + g)"
            ),
            "",
            (
                "| recording | IMU from the heel pivot x, z [cm] (IQR x, z) | R^2 | IMU from the "
                "forefoot pivot x, z [cm] (IQR x, z) | R^2 | pivot distance [cm] |"
            ),
            "|---|---|---|---|---|---|",
        ]
        for k, v in B.items():
            h, fo = v["pivot_fits"]["heel"], v["pivot_fits"]["forefoot"]
            if not (h["imu_from_pivot_m"] and fo["imu_from_pivot_m"]):
                continue
            hx, _, hz = h["imu_from_pivot_m"]
            fx, _, fz = fo["imu_from_pivot_m"]
            out.append(
                f"| {k} | {100 * hx:.1f}, {100 * hz:.1f} ({100 * h['iqr_m'][0]:.1f}, "
                f"{100 * h['iqr_m'][2]:.1f}); {h['steps']} steps | "
                f"{med(h['r2_median'], 1, '.2f')} | {100 * fx:.1f}, {100 * fz:.1f} "
                f"({100 * fo['iqr_m'][0]:.1f}, {100 * fo['iqr_m'][2]:.1f}); "
                f"{fo['steps']} steps | {med(fo['r2_median'], 1, '.2f')} | "
                f"{100 * (hx - fx):.1f} |"
            )
    names = [
        r.name for r in CATALOGUE if any(r.name in res for res in report["recordings"].values())
    ]
    out += [
        "",
        "### Variants: steps with a declared slip / with a valve firing",
        "",
        "| variant | " + " | ".join(names) + " | all |",
        "|---|" + "---|" * (len(names) + 1),
    ]
    for vn, res in report["recordings"].items():
        t = report["totals"][vn]
        cells = [
            f"{res[n]['declared_steps']}/{res[n]['fired_steps']} of {res[n]['steps']}"
            if n in res
            else "-"
            for n in names
        ]
        out.append(
            f"| {vn} | " + " | ".join(cells) + f" | {t['declared_steps']}/"
            f"{t['fired_steps']} of {t['steps']} |"
        )
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ figures
def write_figures(out: Path, traces: dict, report: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name, fname in (
        ("healthy_left", "real_gait_steps.png"),
        ("ms_left", "real_gait_steps_ms.png"),
        ("stair_down_left", "real_gait_steps_stairs.png"),
    ):
        if name in traces:
            r, tr = traces[name]
            files.append(_steps_figure(plt, out / fname, name, r, tr))
    files.append(_summary_figure(plt, out / "real_gait_summary.png", report))
    files.append(_rolling_figure(plt, out / "real_gait_rolling.png", traces))
    return [str(f) for f in files]


def _steps_figure(plt, path, name, r, tr, first=4, count=3):
    trace, x, stances = tr["trace"], tr["inputs"], tr["stances"]
    s0, s1 = stances[min(first, len(stances) - 1)], stances[min(first + count, len(stances)) - 1]
    lo, hi = s0.ic - 0.3, s1.tc + 0.3
    t = trace["stamp"]
    m = (t >= lo) & (t <= hi)
    tt = t[m] - lo
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    pitch = trace_pitch(x)
    ax[0].plot(tt, trace["accel_x"][m], lw=0.8, label="a_x (floor frame, the detector's)")
    ax[0].axhline(0.5, color="k", ls=":", lw=0.7, label="accel threshold 0.5 m/s^2")
    ax[0].set(ylabel="m/s^2", ylim=(-25, 25))
    ax[1].plot(tt, trace["imu_velocity"][m], lw=1.0, label="IMU velocity (detector's integral)")
    ax[1].plot(tt, trace["velocity"][m], lw=1.0, label="contact-point velocity v_c (detector)")
    for k, col in (("heel", "C2"), ("forefoot", "C3")):
        if tr["pivots"].get(k):
            vr, _ = rolling_kinematics(t, x["gyr"], pitch, tr["pivots"][k])
            ax[1].plot(
                tt,
                vr[m],
                color=col,
                lw=0.8,
                ls="--",
                label=f"rolling about the {k} pivot: omega x r (no slide)",
            )
    ax[1].set(ylabel="m/s")
    ax[2].plot(tt, x["gyr"][m, 1], lw=0.8, color="C4", label="pitch rate (gyro y)")
    ax[2].set(ylabel="rad/s")
    ax[3].plot(tt, tr["force_z"][m] / tr["weight"], lw=0.8, label="derived F_z")
    ax[3].plot(
        tt,
        trace["estimated_normal_force"][m] / tr["weight"],
        lw=0.8,
        ls="--",
        label="detector's load estimate (mean strain)",
    )
    ax[3].plot(tt, trace["in_stance"][m], lw=0.8, color="k", alpha=0.5, label="in stance")
    ax[3].set(ylabel="BW", xlabel=f"time [s] from {lo:.2f} s")
    sl = trace["slipping"][m] > 0.5
    for a in ax:
        ymin, ymax = a.get_ylim()
        a.fill_between(tt, ymin, ymax, where=sl, color="r", alpha=0.15, lw=0, label="declared slip")
        for s in stances:
            if lo <= s.ic <= hi:
                a.axvline(s.ic - lo, color="k", lw=0.5)
                a.axvline(s.foot_flat - lo, color="g", lw=0.5, ls=":")
                a.axvline(s.heel_off - lo, color="g", lw=0.5, ls=":")
                a.axvline(s.tc - lo, color="k", lw=0.5, ls="--")
        a.legend(fontsize=7, loc="upper right")
        a.set_xlim(0.0, hi - lo)
    fig.suptitle(
        f"{name}: {r['declared_steps']} of {r['steps']} steps declared a slip, "
        f"{r['valve_firings']} valve firings (lines: IC, foot flat, heel off, TC)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _summary_figure(plt, path, report):
    variants = list(report["recordings"])
    names = [r.name for r in CATALOGUE if any(r.name in report["recordings"][v] for v in variants)]
    M = np.full((len(variants), len(names)), np.nan)
    for i, v in enumerate(variants):
        for j, n in enumerate(names):
            rr = report["recordings"][v].get(n)
            if rr and rr["steps"]:
                M[i, j] = 100.0 * rr["fired_steps"] / rr["steps"]
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 3, 0.35 * len(variants) + 2))
    im = ax.imshow(M, vmin=0, vmax=100, cmap="Reds", aspect="auto")
    for i in range(len(variants)):
        for j in range(len(names)):
            if np.isfinite(M[i, j]):
                ax.text(j, i, f"{M[i, j]:.0f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(variants)), variants, fontsize=8)
    ax.set_title("steps with a valve firing [%] (current detector + controller)", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _rolling_figure(plt, path, traces):
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for name, (r, _tr) in traces.items():
        rows = r["steps_table"]
        ph = [q.get("declared_stance_fraction") for q in rows if q["declared"]]
        ax[0].hist(ph, bins=np.linspace(0, 1, 21), histtype="step", label=name)
    for wname, col in (("loading", "C2"), ("forefoot_rocker", "C3")):
        pts = [
            (q["windows"][wname]["imu_rise_mps"], q["windows"][wname].get("contact_point_rise_mps"))
            for r, _tr in traces.values()
            for q in r["steps_table"]
            if wname in q["windows"]
            and q["windows"][wname].get("contact_point_rise_mps") is not None
        ]
        if pts:
            a = np.maximum(np.array(pts), 1e-4)
            ax[1].scatter(
                a[:, 0],
                a[:, 1],
                s=5,
                color=col,
                alpha=0.6,
                label=f"{wname.replace('_', ' ')} (all recordings)",
            )
    ax[0].set(
        xlabel="stance fraction of the first declared slip",
        ylabel="steps",
        title="when the detector declares",
    )
    ax[0].legend(fontsize=6)
    ax[1].plot([1e-3, 5], [1e-3, 5], "k:", lw=0.7)
    ax[1].axhline(0.01, color="r", lw=0.7, ls="--", label="rise threshold 0.01 m/s")
    ax[1].set(
        xlabel="IMU: velocity rise in the window [m/s]",
        ylabel="contact point (rolling removed) [m/s]",
        title="rise per step and window",
        xscale="log",
        yscale="log",
    )
    ax[1].legend(fontsize=6)
    name = "healthy_left" if "healthy_left" in traces else next(iter(traces))
    r, tr = traces[name]
    trace, x, stances = tr["trace"], tr["inputs"], tr["stances"]
    t = trace["stamp"]
    grid = np.linspace(0, 1, 101)
    V, R = [], []
    pitch = trace_pitch(x)
    vr = {
        k: rolling_kinematics(t, x["gyr"], pitch, tr["pivots"][k])[0]
        for k in ("heel", "forefoot")
        if tr["pivots"].get(k)
    }
    for s in stances:
        m = (t >= s.ic) & (t <= s.tc)
        f = (t[m] - s.ic) / (s.tc - s.ic)
        V.append(np.interp(grid, f, trace["imu_velocity"][m]))
        roll = np.zeros(m.sum())
        tm = t[m]
        if "heel" in vr:
            roll = np.where(tm < s.foot_flat, vr["heel"][m], roll)
        if "forefoot" in vr:
            roll = np.where(tm > s.heel_off, vr["forefoot"][m], roll)
        R.append(np.interp(grid, f, roll))
    V, R = np.array(V), np.array(R)
    ax[2].plot(grid, np.median(V, 0), label="detector velocity v (median of steps)")
    ax[2].fill_between(grid, *np.percentile(V, [10, 90], 0), alpha=0.2)
    ax[2].plot(grid, np.median(R, 0), "--", label="rolling: omega x r about heel / forefoot")
    ax[2].fill_between(grid, *np.percentile(R, [10, 90], 0), alpha=0.2)
    ax[2].set(xlabel="stance fraction", ylabel="m/s", title=f"{name}: IMU forward velocity")
    ax[2].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ CLI
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m slipsole_tools.real_gait_eval", description=__doc__.splitlines()[0]
    )
    ap.add_argument(
        "--folder",
        help="the real-gait folder (default: $SLIPSOLE_REAL_GAIT, ../shared/fixtures/real-gait)",
    )
    ap.add_argument("--out", default=str(ROOT / "out" / "real-gait"))
    ap.add_argument(
        "--variants",
        nargs="*",
        default=None,
        help=f"default: all ({', '.join(VARIANTS)}); 'quick': {', '.join(QUICK_VARIANTS)}",
    )
    ap.add_argument("--recordings", nargs="*", default=None)
    ap.add_argument("--keep-bags", action="store_true", help="keep the bags in OUT/bags")
    ap.add_argument(
        "--docs",
        action="store_true",
        help="also copy the JSON and PNGs into docs/ (docs/data/real-gait.json)",
    )
    a = ap.parse_args(argv)
    variants = (
        tuple(VARIANTS)
        if a.variants is None
        else QUICK_VARIANTS
        if a.variants == ["quick"]
        else tuple(a.variants)
    )
    try:
        rep = evaluate_folder(
            a.folder, a.out, variants=variants, recordings=a.recordings, keep_bags=a.keep_bags
        )
    except (FileNotFoundError, ValueError, I.RecordingError) as exc:
        print(f"real_gait_eval: {exc}", file=sys.stderr)
        return 2
    out = Path(a.out)
    if a.docs:
        shutil.copy(out / "real_gait.json", ROOT / "docs" / "data" / "real-gait.json")
        shutil.copy(out / "real_gait_tables.md", ROOT / "docs" / "data" / "real-gait-tables.md")
        for f in rep.get("figures", []):
            shutil.copy(f, ROOT / "docs" / Path(f).name.replace("_", "-"))
    for v, tot in rep["totals"].items():
        print(
            f"{v:22s} steps {tot['steps']:4d}  declared {tot['declared_steps']:4d} "
            f"({100 * (tot['declared_fraction'] or 0):5.1f} %)  fired {tot['fired_steps']:4d} "
            f"({100 * (tot['fired_fraction'] or 0):5.1f} %)  firings {tot['valve_firings']}"
        )
    print(f"wrote {out / 'real_gait.json'} in {rep['seconds']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
