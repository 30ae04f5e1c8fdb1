"""Batch evaluation of the slip detector on simulated gait steps (no DDS).

Each step: simulate the stance (plant core), sample the sensors the sole has (the same
``sample_all`` the plant node streams), run the detector core on them, compare with the
step's ground truth (``gait.annotate_truth``). Truth is used here only, never by the
detector.

Definitions (docs/detector.md): latency = first detection stamp - true onset; a slip is
"detected before critical" when the detector declares it before the sole first reaches
0.5 m/s (slips that never reach 0.5 m/s count when they are detected at all); a false alarm
is a normal (dry-floor, truth: no slip) step on which the detector declares a slip at all.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from slipsole_detector.detector import DetectorConfig, SlipDetector, axial_gauges, run_batch
from slipsole_sim import gait
from slipsole_sim.imu_errors import ImuErrorModel, sample_with_errors
from slipsole_sim.plant import simulate
from slipsole_sim.run import scenario_pitch
from slipsole_sim.sensors import SensorSuite

DEFAULT_ERRORS = ImuErrorModel()


def detector_inputs(result, setup, suite=None, seed=0, errors=DEFAULT_ERRORS):
    """The detector's inputs for one step, from the sole's sensors.

    ``errors``: the IMU error model (imu_errors.py), one recording's errors drawn from
    ``seed``; on by default, None (or ``enabled`` false) = the ideal sensor model.
    """
    suite = suite or SensorSuite()
    # the same sole motion the sole_plant node's sensor bank sees (run.scenario_pitch): the
    # gait's foot pitch, the IMU's lever-arm motion about the contact, the load's CoP
    s, _draw = sample_with_errors(result, suite, setup.params, seed, scenario_pitch(setup), errors)
    imu, gyr, strain = s["imu_accel"], s["imu_gyro"], s["strain"]
    pitch = s["imu_orientation"].values[:, 0] if "imu_orientation" in s else None
    ax_cols = axial_gauges(strain.fields)
    return dict(
        imu_t=imu.stamps,
        accel=imu.values,
        gyro=gyr.values,
        pitch=pitch,
        strain_t=strain.stamps,
        strain_axial=strain.values[:, ax_cols],
    )


def evaluate_step(setup, config: DetectorConfig, seed=0, errors=DEFAULT_ERRORS):
    r = simulate(setup)
    truth = gait.annotate_truth(r, setup)
    inp = detector_inputs(r, setup, seed=seed, errors=errors)
    cfg = replace(config, body_mass=setup.meta["body_mass"])
    out = run_batch(SlipDetector(cfg), **inp)
    det = np.flatnonzero(out["slipping"] > 0.5)
    t_det = float(out["stamp"][det[0]]) if det.size else math.nan
    onset_est = float(out["onset_stamp"][det[0]]) if det.size else math.nan
    return {
        "slip": truth["slip"],
        "dangerous": truth["dangerous"],
        "onset": truth["onset_time"],
        "t_05": truth["t_05"],
        "peak_speed": truth["peak_speed"],
        "detected": bool(det.size),
        "t_detect": t_det,
        "onset_estimate": onset_est,
        "floor": setup.meta.get("floor"),
        "step": setup.meta.get("step_index"),
    }


def _run_chunk(args):
    kind, seed, start, stop, cfg, errors = args
    g = gait.GaitParams()
    rows = []
    for i, setup in enumerate(gait.generate_steps(stop, kind, seed, gait=g)):
        if i < start:
            continue
        rows.append(evaluate_step(setup, cfg, seed=seed * 100003 + i, errors=errors))
    return rows


def run_steps(kind, n, seed, cfg, workers=1, errors=DEFAULT_ERRORS):
    chunks = []
    step = max(1, math.ceil(n / max(1, workers * 4)))
    for a in range(0, n, step):
        chunks.append((kind, seed, a, min(n, a + step), cfg, errors))
    rows = []
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            for part in ex.map(_run_chunk, chunks):
                rows.extend(part)
    else:
        for c in chunks:
            rows.extend(_run_chunk(c))
    return rows


def metrics(slip_rows, normal_rows) -> dict:
    slips = [r for r in slip_rows if r["slip"]]
    lat = np.array([r["t_detect"] - r["onset"] for r in slips if r["detected"]])
    before = [
        r["detected"] and (not math.isfinite(r["t_05"]) or r["t_detect"] < r["t_05"]) for r in slips
    ]
    normals = [r for r in normal_rows if not r["slip"]]
    fa = sum(r["detected"] for r in normals)
    return {
        "slips": len(slips),
        "slip_steps_without_truth_slip": len(slip_rows) - len(slips),
        "normal_steps": len(normals),
        "normal_steps_with_truth_slip": len(normal_rows) - len(normals),
        "detected": int(sum(r["detected"] for r in slips)),
        "detected_before_critical": float(np.mean(before)) if slips else math.nan,
        "latency_median_s": float(np.median(lat)) if lat.size else math.nan,
        "latency_p95_s": float(np.percentile(lat, 95)) if lat.size else math.nan,
        "latency_max_s": float(lat.max()) if lat.size else math.nan,
        "false_alarms": int(fa),
        "false_alarms_per_10k_steps": 1e4 * fa / len(normals) if normals else math.nan,
    }


def evaluate(
    n_slips=200,
    n_normal=10000,
    seed=0,
    config=None,
    workers=None,
    progress=True,
    errors=DEFAULT_ERRORS,
):
    cfg = config or DetectorConfig()
    workers = workers or max(1, min(2, os.cpu_count() or 1))
    t0 = time.perf_counter()
    if progress:
        print(f"detector: {n_slips} slip steps ...", flush=True)
    sr = run_steps("slip", n_slips, seed, cfg, workers, errors)
    if progress:
        print(f"detector: {n_normal} normal steps ...", flush=True)
    nr = run_steps("normal", n_normal, seed + 1, cfg, workers, errors)
    m = metrics(sr, nr)
    m["wall_seconds"] = time.perf_counter() - t0
    return m, sr, nr


def main(argv=None):
    ap = argparse.ArgumentParser(description="Evaluate the slip detector on simulated steps")
    ap.add_argument("--slips", type=int, default=200)
    ap.add_argument("--normal", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None, help="write the metrics JSON here")
    ap.add_argument(
        "--ideal-sensors", action="store_true", help="no IMU error model (imu_errors.py)"
    )
    a = ap.parse_args(argv)
    errors = None if a.ideal_sensors else DEFAULT_ERRORS
    m, sr, nr = evaluate(a.slips, a.normal, a.seed, workers=a.workers, errors=errors)
    print(json.dumps(m, indent=2))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(
                {
                    "metrics": m,
                    "slips": sr,
                    "misses": [r for r in sr if not r["detected"]],
                    "false_alarms": [r for r in nr if r["detected"]],
                },
                f,
                indent=2,
                default=float,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
