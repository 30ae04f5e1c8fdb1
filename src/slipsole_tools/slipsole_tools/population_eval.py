"""The slip detector and the valve controller on the realistic population (a benchmark).

Each step of ``population.generate_population`` (gait speed 0.8-1.8 m/s, body mass 50-110 kg,
floors icy to dry through the 0.25-0.35 band, the foot rolling over its rockers): simulate
the stance, sample the sole's sensors with one recording's IMU errors (imu_errors.py, on by
default), run the detector core (``SlipDetector.run``, the node's step) and the valve
controller core (``ValveController``, fed each estimate as the node is) on them, and compare
with the step's truth label (population.step_label, from the contact point's sliding: never
given to the detector).

Reported per label (dangerous / recoverable / normal), floor band, speed and mass class:
declared slips and valve firings per step; for dangerous slips the share declared and fired
before the contact reaches 0.5 m/s (slips that never reach it: declared or fired at all) and
the latencies from the true onset; for normal and recoverable steps the firings per 10,000
steps with the one-sided 95 % Clopper-Pearson upper bound.

``python -m slipsole_tools.population_eval --steps 2000 --out out/bench/population.json``
(``--declared-geometry``: the detector told the simulated sole's IMU mounting from the gait's
``foot`` section, as real_gait_eval tells it each recording's; the detector's defaults are
that mounting, so this matters only for a changed foot.)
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
from pathlib import Path

import numpy as np
from scipy import stats

from slipsole_detector.detector import DetectorConfig, SlipDetector, SoleGeometry
from slipsole_sim import gait
from slipsole_sim.gait import GaitParams
from slipsole_sim.imu_errors import ImuErrorModel
from slipsole_sim.plant import simulate
from slipsole_sim.population import LABELS, generate_population, step_label
from slipsole_tools.detector_eval import detector_inputs
from slipsole_valves.controller import ControllerConfig, ValveController


def first_firing(est: dict, body_mass: float, frame: str = "sole_link") -> float:
    """Stamp of the controller's first open command over the detector's estimates (NaN: none)."""
    ctl = ValveController(ControllerConfig(body_mass=body_mass))
    ok = est["accepted"] if "accepted" in est else np.ones(len(est["stamp"]), bool)
    for t, sl, cf, st, fn, v, d in zip(
        est["stamp"][ok].tolist(),
        (est["slipping"][ok] > 0.5).tolist(),
        est["confidence"][ok].tolist(),
        (est["in_stance"][ok] > 0.5).tolist(),
        est["estimated_normal_force"][ok].tolist(),
        est["slip_velocity"][ok].tolist(),
        est["slip_distance"][ok].tolist(),
    ):
        cmd = ctl.on_slip_state(t, sl, cf, st, fn, v, frame, t, slip_distance=d)
        if cmd is not None and cmd.open:
            return float(cmd.stamp)
    return math.nan


def evaluate_step(setup, config: DetectorConfig, seed: int, errors) -> dict:
    r = simulate(setup)
    truth = gait.annotate_truth(r, setup)
    inp = detector_inputs(r, setup, seed=seed, errors=errors)
    m = setup.meta
    cfg = replace(config, body_mass=m["body_mass"])
    est = SlipDetector(cfg).run(**inp)
    det = np.flatnonzero((est["slipping"] > 0.5) & est["accepted"])
    return {
        "step": m["step_index"],
        "label": step_label(truth),
        "band": m["floor"],
        "mu_s": m["mu_s"],
        "speed": m["speed"],
        "body_mass": m["body_mass"],
        "imu_rate": float(1.0 / np.median(np.diff(inp["imu_t"]))),
        "onset": truth["onset_time"],
        "t_05": truth["t_05"],
        "peak_speed": truth["peak_speed"],
        "slip_distance": truth["slip_distance"],
        "declared": bool(det.size),
        "t_declare": float(est["stamp"][det[0]]) if det.size else math.nan,
        "t_fire": first_firing(est, m["body_mass"]),
        "refused": int((~est["accepted"]).sum()),
    }


def _chunk(args):
    seed, start, stop, cfg, errors, rolling = args
    g = GaitParams()
    g.foot.rolling = rolling
    return [
        evaluate_step(s, cfg, seed * 100003 + s.meta["step_index"], errors)
        for s in generate_population(stop, seed, gait=g, start=start)
    ]


def run(n, seed=0, config=None, errors=None, rolling=True, workers=1) -> list:
    cfg = config or DetectorConfig()
    step = max(1, math.ceil(n / max(1, workers * 8)))
    chunks = [(seed, a, min(n, a + step), cfg, errors, rolling) for a in range(0, n, step)]
    rows: list = []
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            for part in ex.map(_chunk, chunks):
                rows.extend(part)
    else:
        for c in chunks:
            rows.extend(_chunk(c))
    return rows


def upper95(k: int, n: int) -> float:
    """One-sided 95 % Clopper-Pearson upper bound of a rate with k events in n trials."""
    if n == 0:
        return math.nan
    return 1.0 if k >= n else float(stats.beta.ppf(0.95, k + 1, n - k))


def _rates(rows) -> dict:
    n = len(rows)
    dec = sum(r["declared"] for r in rows)
    fired = sum(math.isfinite(r["t_fire"]) for r in rows)
    return {
        "steps": n,
        "declared": dec,
        "fired": fired,
        "declared_per_10k": 1e4 * dec / n if n else math.nan,
        "fired_per_10k": 1e4 * fired / n if n else math.nan,
        "fired_per_10k_upper95": 1e4 * upper95(fired, n) if n else math.nan,
    }


def _dangerous(rows) -> dict:
    out = _rates(rows)
    if not rows:
        return out

    def before(t, r):
        return math.isfinite(t) and (not math.isfinite(r["t_05"]) or t < r["t_05"])

    lat_d = np.array([r["t_declare"] - r["onset"] for r in rows if r["declared"]])
    lat_f = np.array([r["t_fire"] - r["onset"] for r in rows if math.isfinite(r["t_fire"])])
    out.update(
        {
            "declared_before_05": float(np.mean([before(r["t_declare"], r) for r in rows])),
            "fired_before_05": float(np.mean([before(r["t_fire"], r) for r in rows])),
            "declare_latency_median_s": float(np.median(lat_d)) if lat_d.size else math.nan,
            "declare_latency_p95_s": float(np.percentile(lat_d, 95)) if lat_d.size else math.nan,
            "fire_latency_median_s": float(np.median(lat_f)) if lat_f.size else math.nan,
            "fire_latency_p95_s": float(np.percentile(lat_f, 95)) if lat_f.size else math.nan,
        }
    )
    return out


def metrics(rows) -> dict:
    by = {lab: [r for r in rows if r["label"] == lab] for lab in LABELS}
    out: dict = {
        "steps": len(rows),
        "labels": {lab: len(v) for lab, v in by.items()},
        "dangerous": _dangerous(by["dangerous"]),
        "recoverable": _rates(by["recoverable"]),
        "normal": _rates(by["normal"]),
        "not_dangerous": _rates(by["normal"] + by["recoverable"]),
    }
    conds: dict = {}
    for key, fn in (
        ("band", lambda r: r["band"]),
        (
            "speed",
            lambda r: (
                "slow <1.1" if r["speed"] < 1.1 else ("fast >1.5" if r["speed"] > 1.5 else "mid")
            ),
        ),
        (
            "mass",
            lambda r: (
                "<70" if r["body_mass"] < 70 else ("90+" if r["body_mass"] >= 90 else "70-90")
            ),
        ),
        ("imu_rate", lambda r: f"{round(r['imu_rate'] / 100) * 100:.0f} Hz"),
    ):
        groups: dict = {}
        for r in rows:
            groups.setdefault(fn(r), []).append(r)
        conds[key] = {
            g: {
                "dangerous": _dangerous([r for r in v if r["label"] == "dangerous"]),
                "not_dangerous": _rates([r for r in v if r["label"] != "dangerous"]),
            }
            for g, v in sorted(groups.items())
        }
    out["conditions"] = conds
    return out


def declared_geometry_config(gait: GaitParams | None = None) -> DetectorConfig:
    """The detector configured with the simulated sole's IMU mounting (``foot.imu_x``,
    ``foot.imu_z``: 45 mm up, on the bladders, the detector's default too), the way
    real_gait_eval configures it with each recording's declared mounting."""
    ft = (gait or GaitParams()).foot
    return DetectorConfig(geometry=SoleGeometry(imu_x=float(ft.imu_x), imu_z=float(ft.imu_z)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--ideal-sensors", action="store_true", help="no IMU error model")
    ap.add_argument("--flat-foot", action="store_true", help="gait.foot.rolling = false")
    ap.add_argument(
        "--declared-geometry",
        action="store_true",
        help="configure the detector with the simulated sole's IMU mounting (foot.imu_x, imu_z)",
    )
    ap.add_argument("--out", default=None, help="write metrics and rows (JSON) here")
    a = ap.parse_args(argv)
    workers = a.workers or max(1, min(2, os.cpu_count() or 1))
    errors = None if a.ideal_sensors else ImuErrorModel()
    t0 = time.perf_counter()
    cfg = declared_geometry_config() if a.declared_geometry else DetectorConfig()
    rows = run(a.steps, a.seed, config=cfg, errors=errors, rolling=not a.flat_foot, workers=workers)
    m = metrics(rows)
    m.update(
        {
            "seed": a.seed,
            "imu_errors": not a.ideal_sensors,
            "rolling": not a.flat_foot,
            "detector": (
                "DetectorConfig(geometry: the sole's declared IMU mounting), body_mass per step"
                if a.declared_geometry
                else "DetectorConfig() defaults, body_mass per step"
            ),
            "detector_geometry": {"imu_x": cfg.geometry.imu_x, "imu_z": cfg.geometry.imu_z},
            "controller": "ControllerConfig(body_mass) defaults",
            "wall_seconds": time.perf_counter() - t0,
            "workers": workers,
        }
    )
    summary = {k: m[k] for k in ("steps", "labels", "dangerous", "recoverable", "normal")}
    print(json.dumps(summary, indent=2, default=float))
    print(f"wall {m['wall_seconds']:.0f} s on {workers} workers", file=sys.stderr)
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        with open(a.out, "w") as f:
            json.dump({"metrics": m, "rows": rows}, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
