"""Detector benchmark (issue 9): firing on dangerous slips vs firing on anything else, over the
firing policy's main threshold, on a step population given as input and on the real walks.

The population is a list of steps, each ``{"inputs": the detector's input arrays (the
keyword arguments of ``SlipDetector.run``: imu_t, accel, gyro, pitch, strain_t, strain_axial),
"truth": annotate_truth's labels (slip, dangerous, onset_time, t_05), "condition": floor, body
mass ...}``. :func:`simulated_population` makes one from main's step generator
(``slipsole_sim.gait.generate_steps`` via ``detector_eval.detector_inputs``); a more realistic
generator only has to produce the same dicts. The detector runs once per step and threshold
(the sensors are sampled once), so a sweep costs little beyond the simulation.

A step *fires* when the valve controller's gate would pass on some sample: a dangerous slide
(confidence >= min_confidence), in stance, estimated normal force >= load_fraction x body
weight (``ControllerConfig`` defaults; the per-sample gate, not the controller's state
machine, which fires at most once per stance anyway). On the real recordings the real
``ValveController`` runs (``real_gait_eval``).

Figures per threshold: dangerous slips fired before they reach 0.5 m/s (a dangerous slip that
never reaches it, by distance, counts when fired at all), firing latency from the true onset
(median, p95), declared slides, valve firings on normal steps and on recoverable slips per
10,000 steps with the exact Poisson 95 % upper bound (k = 0: 3.0 / n, the rule of three), and
the real walks' firings per step. Writes out/bench/detector_tradeoff.json and .png and merges
the default threshold's bars (with seeds and counts) into out/bench/graph.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from slipsole_common import schema
from slipsole_detector.detector import DetectorConfig, SlipDetector
from slipsole_valves.controller import ControllerConfig

THRESHOLDS = (0.3, 0.4, 0.5, 0.7, 1.0, 1.5)  # policy.fire_speed, m/s


def poisson_upper_95(k: int, n: int) -> float:
    """Exact one-sided 95 % upper bound of a Poisson rate, events per step (k = 0: 3.0 / n)."""
    if n <= 0:
        return math.nan
    return float(chi2.ppf(0.95, 2 * k + 2) / 2.0 / n)


# ------------------------------------------------------------------ the population
def _sim_chunk(args):
    kind, seed, start, stop = args
    from slipsole_sim import gait
    from slipsole_sim.plant import simulate

    from .detector_eval import detector_inputs

    rows = []
    for i, setup in enumerate(gait.generate_steps(stop, kind, seed)):
        if i < start:
            continue
        r = simulate(setup)
        truth = gait.annotate_truth(r, setup)
        inp = detector_inputs(r, setup, seed=seed * 100003 + i)
        rows.append(
            {
                "inputs": inp,
                "truth": {k: truth[k] for k in ("slip", "dangerous", "onset_time", "t_05")},
                "condition": {
                    "kind": kind,
                    "seed": seed,
                    "step": i,
                    "floor": setup.meta.get("floor"),
                    "body_mass": float(setup.meta["body_mass"]),
                },
            }
        )
    return rows


def simulated_population(kind: str, n: int, seed: int, workers: int = 1) -> list:
    """``n`` steps of main's generator (``kind`` 'slip' or 'normal'), sensors sampled once."""
    step = max(1, math.ceil(n / max(1, workers * 4)))
    chunks = [(kind, seed, a, min(n, a + step)) for a in range(0, n, step)]
    rows: list = []
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            for part in ex.map(_sim_chunk, chunks):
                rows.extend(part)
    else:
        for c in chunks:
            rows.extend(_sim_chunk(c))
    return rows


# ------------------------------------------------------------------ one step, one config
def judge_step(step: dict, cfg: DetectorConfig, ccfg: ControllerConfig | None = None) -> dict:
    """The detector over one step; when it declared and when the controller's gate passed."""
    mass = step["condition"].get("body_mass", cfg.body_mass)
    c = replace(cfg, body_mass=mass)
    cc = ccfg or ControllerConfig(body_mass=mass)
    out = SlipDetector(c).run(**step["inputs"])
    ok = out["accepted"]
    t = out["stamp"]
    gate = (
        ok
        & (out["slipping"] > 0.5)
        & (out["in_stance"] > 0.5)
        & (out["confidence"] >= cc.min_confidence)
        & (out["estimated_normal_force"] >= cc.load_fraction * mass * cfg.gravity)
    )
    decl = np.flatnonzero(ok & (out["slipping"] > 0.5))
    fire = np.flatnonzero(gate)
    return {
        "declared": bool(decl.size),
        "t_declare": float(t[decl[0]]) if decl.size else math.nan,
        "fired": bool(fire.size),
        "t_fire": float(t[fire[0]]) if fire.size else math.nan,
    }


def metrics(rows: list) -> dict:
    """Figures of one threshold over judged steps (``rows``: truth + judge_step)."""
    dang = [r for r in rows if r["truth"]["dangerous"]]
    recov = [r for r in rows if r["truth"]["slip"] and not r["truth"]["dangerous"]]
    normal = [r for r in rows if not r["truth"]["slip"]]
    lat = np.array([r["t_fire"] - r["truth"]["onset_time"] for r in dang if r["fired"]])
    before = [
        r["fired"] and (not math.isfinite(r["truth"]["t_05"]) or r["t_fire"] < r["truth"]["t_05"])
        for r in dang
    ]
    others = recov + normal
    k = sum(r["fired"] for r in others)
    n = len(others)
    return {
        "dangerous_slips": len(dang),
        "recoverable_slips": len(recov),
        "normal_steps": len(normal),
        "dangerous_fired": int(sum(r["fired"] for r in dang)),
        "dangerous_fired_before_05": float(np.mean(before)) if dang else math.nan,
        "fire_latency_median_s": float(np.median(lat)) if lat.size else math.nan,
        "fire_latency_p95_s": float(np.percentile(lat, 95)) if lat.size else math.nan,
        "dangerous_declared": int(sum(r["declared"] for r in dang)),
        "recoverable_fired": int(sum(r["fired"] for r in recov)),
        "normal_fired": int(sum(r["fired"] for r in normal)),
        "normal_declared": int(sum(r["declared"] for r in normal)),
        "false_firings": int(k),
        "false_firing_steps": int(n),
        "false_firings_per_10k": 1e4 * k / n if n else math.nan,
        "false_firings_per_10k_upper95": 1e4 * poisson_upper_95(k, n),
    }


def sweep(population: list, thresholds=THRESHOLDS, base: DetectorConfig | None = None) -> dict:
    """metrics() per value of policy.fire_speed, overall and per condition (floor, mass band)."""
    base = base or DetectorConfig()
    out = {}
    for thr in thresholds:
        cfg = schema.validate(replace(base, policy=replace(base.policy, fire_speed=thr)))
        rows = [{**s, **judge_step(s, cfg)} for s in population]
        per = {"all": metrics(rows)}
        for key, fn in (
            ("floor", lambda r: r["condition"].get("floor")),
            ("mass", lambda r: "50-80 kg" if r["condition"]["body_mass"] < 80 else "80-110 kg"),
        ):
            for v in sorted({fn(r) for r in rows}, key=str):
                per[f"{key}={v}"] = metrics([r for r in rows if fn(r) == v])
        out[f"{thr:g}"] = per
    return out


def real_sweep(thresholds=THRESHOLDS, policy: dict | None = None) -> dict | None:
    """Valve firings per step on every real walking recording (real ValveController);
    ``policy``: further overrides of ``DetectorConfig.policy``."""
    from . import real_gait_eval as E

    folder = E.fixture_folder()
    if folder is None:
        return None
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for thr in thresholds:
            tot = {"steps": 0, "declared_steps": 0, "fired_steps": 0, "valve_firings": 0}
            per = {}
            for rec in E.CATALOGUE:
                pol = {**(policy or {}), "fire_speed": thr}
                r = E.evaluate_recording(rec, folder, Path(d), detector={"policy": pol})
                r.pop("_trace")
                per[rec.name] = {k: r[k] for k in tot}
                for k in tot:
                    tot[k] += r[k]
            tot["firings_per_step"] = tot["valve_firings"] / tot["steps"]
            tot["declared_per_step"] = tot["declared_steps"] / tot["steps"]
            out[f"{thr:g}"] = {"total": tot, "recordings": per}
    return out


def figure(doc: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    thr = [float(k) for k in doc["simulated"]]
    conds = sorted({c for v in doc["simulated"].values() for c in v})
    for c in conds:
        xs, ys, ls = [], [], []
        for k, v in doc["simulated"].items():
            if c in v and v[c]["dangerous_slips"]:
                xs.append(max(v[c]["false_firings_per_10k"], 0.5))
                ys.append(100 * v[c]["dangerous_fired_before_05"])
                ls.append(k)
        if xs:
            ax[0].plot(xs, ys, "o-", label=c)
            if c == "all":
                for x, y, lab in zip(xs, ys, ls, strict=True):
                    ax[0].annotate(lab, (x, y), fontsize=7)
    ax[0].set(
        xscale="log",
        xlabel="valve firings per 10k normal + recoverable steps (0 drawn at 0.5)",
        ylabel="dangerous slips fired before 0.5 m/s [%]",
        title="simulated (labels: fire_speed, m/s)",
    )
    ax[0].legend(fontsize=7)
    ax[0].grid(alpha=0.3)
    if doc.get("real"):
        ys = [doc["real"][f"{t:g}"]["total"]["firings_per_step"] for t in thr]
        ax[1].plot(thr, ys, "o-", label="real walks: firings per step")
        ys = [doc["real"][f"{t:g}"]["total"]["declared_per_step"] for t in thr]
        ax[1].plot(thr, ys, "s--", label="real walks: steps with a declared slide")
    lat = [1e3 * doc["simulated"][f"{t:g}"]["all"]["fire_latency_median_s"] for t in thr]
    ax2 = ax[1].twinx()
    ax2.plot(thr, lat, "^:", color="C3", label="simulated: firing latency median [ms]")
    ax2.set_ylabel("firing latency median [ms]")
    ax[1].set(xlabel="policy.fire_speed [m/s]", ylabel="per real step", title="real walks")
    ax[1].legend(fontsize=7, loc="upper right")
    ax2.legend(fontsize=7, loc="center right")
    ax[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slips", type=int, default=200)
    ap.add_argument("--normal", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=max(1, min(2, os.cpu_count() or 1)))
    ap.add_argument("--no-real", action="store_true", help="skip the real recordings")
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--cache", default=None, help="keep the simulated population in this file")
    ap.add_argument("--horizons", default="", help="also sweep policy.horizon (s, comma separated)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"detector bench: simulating {a.slips} slip + {a.normal} normal steps ...", flush=True)
    cache = Path(a.cache) if a.cache else None
    key = (a.slips, a.normal, a.seed)
    if cache and cache.exists() and pickle.loads(cache.read_bytes())["key"] == key:
        pop = pickle.loads(cache.read_bytes())["population"]
    else:
        pop = simulated_population("slip", a.slips, a.seed, a.workers)
        pop += simulated_population("normal", a.normal, a.seed + 1, a.workers)
        if cache:
            cache.write_bytes(pickle.dumps({"key": key, "population": pop}))
    t1 = time.perf_counter()
    print(f"  {t1 - t0:.0f} s; sweeping {len(THRESHOLDS)} thresholds ...", flush=True)
    sim = sweep(pop)
    t2 = time.perf_counter()
    real = None if a.no_real else real_sweep()
    t3 = time.perf_counter()
    default = f"{DetectorConfig().policy.fire_speed:g}"
    horizons = {}
    for h in [float(x) for x in a.horizons.split(",") if x]:
        base = DetectorConfig()
        base = replace(base, policy=replace(base.policy, horizon=h))
        thr = (float(default),)
        rs = None if a.no_real else real_sweep(thr, {"horizon": h})
        horizons[f"{h:g}"] = {
            "simulated": sweep(pop, thr, base)[default],
            "real": rs[default]["total"] if rs else None,
        }
        print(f"  horizon {h:g} s done", flush=True)
    doc = {
        "what": "issue 9 detector trade-off over policy.fire_speed (main generator + real walks)",
        "population": {
            "generator": "slipsole_sim.gait.generate_steps (main), sensors via "
            "detector_eval.detector_inputs",
            "slip_steps": a.slips,
            "slip_seed": a.seed,
            "normal_steps": a.normal,
            "normal_seed": a.seed + 1,
        },
        "thresholds_m_s": list(THRESHOLDS),
        "default_threshold": float(default),
        "simulated": sim,
        "real": real,
        "seconds": {"simulate": t1 - t0, "sweep": t2 - t1, "real": t3 - t2},
        "horizon_sweep": horizons,
    }
    (out / "detector_tradeoff.json").write_text(json.dumps(doc, indent=2, default=float))
    figure(doc, out / "detector_tradeoff.png")
    m = sim[default]["all"]
    bars = {
        "seeds": {"slip": a.seed, "normal": a.seed + 1},
        "counts": {k: m[k] for k in ("dangerous_slips", "recoverable_slips", "normal_steps")},
        "fire_speed_m_s": float(default),
        "dangerous_fired_before_05": m["dangerous_fired_before_05"],
        "fire_latency_median_s": m["fire_latency_median_s"],
        "fire_latency_p95_s": m["fire_latency_p95_s"],
        "false_firings_per_10k": m["false_firings_per_10k"],
        "false_firings_per_10k_upper95": m["false_firings_per_10k_upper95"],
        "real_walks": real[default]["total"] if real else None,
        "targets": "dangerous >= 99 % before 0.5 m/s, latency median <= 30 ms, p95 <= 50 ms; "
        "<= 1 firing per 10k normal + recoverable steps (95 % bound); no firing on real walks",
    }
    g = out / "graph.json"
    graph = json.loads(g.read_text()) if g.exists() else {}
    graph["detector_issue9"] = bars
    g.write_text(json.dumps(graph, indent=2, default=float))
    print(json.dumps(bars, indent=2, default=float))
    print(f"wrote {out / 'detector_tradeoff.json'}, detector_tradeoff.png, graph.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
