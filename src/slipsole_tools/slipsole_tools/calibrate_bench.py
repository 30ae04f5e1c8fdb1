"""Benchmark of the calibration workflow: the confusion matrix over seeds and noise levels.

``bench_calibrate()`` generates measured runs with a hidden effect (``runs_generator``) for
every catalogue effect, for runs without an effect and for hidden changes outside the
catalogue, at several noise levels and seeds, runs the whole workflow on each (with a
held-out run of the same rig, another seed), and returns a dict (``out/bench/calibrate.json``
when ``make bench`` writes it):

- ``confusion``: {true effect: {named effect(s) or verdict: count}};
- ``identification``: the share of runs with a catalogue effect whose gap is at least twice
  the noise (RMS over the channel, noise-free difference, ``effect_gap``) where exactly the
  right effect was named;
- ``false_positive``: the share of runs without an effect where anything was named;
- ``outside_unexplained``: the share of out-of-catalogue runs called "unexplained";
- ``parameter_error``: relative error of each fitted parameter (median, max) per effect;
- ``holdout_within_10pct``: the share of explained runs whose held-out RMS is within 10 %
  of the measurement's noise floor (sensor noise and the declared sample-time jitter times
  the slope) on every channel, the held-out run simulated with a quarter of the fitting
  step; ``holdout_within_10pct_white_noise`` the same against the white noise alone;
- ``holdout_within_10pct_true_floor`` / ``_true_noise``: the same against the generator's
  truth, which the workflow never sees: what a perfect model leaves on the held-out run
  (the run minus the same run generated clean), and the added white noise and ADC steps;
- ``noise_floor_estimate``: the data-only noise floor over the noise actually added;
- ``seconds``: per-run wall time (median, max) and the whole benchmark.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from slipsole_calibration.effects import CATALOGUE
from slipsole_calibration.options import Options
from slipsole_calibration.runs_generator import (
    CLEAN,
    NoiseModel,
    effect_gap,
    generate_run,
    generated_noise,
)
from slipsole_calibration.workflow import calibrate

COMPRESSION = {
    "scenario": {
        "type": "compression",
        "duration": 2.0,
        "compression": {"max_compression": 0.035, "speed": 0.035},
    }
}
DEFLATION = {"scenario": {"type": "standing_deflation", "duration": 1.2}}
HORIZONTAL = {"scenario": {"type": "horizontal_force", "duration": 1.0}}
DROP = {"scenario": {"type": "drop_test", "duration": 0.8}}
SLIP = {"scenario": {"type": "combined_slip", "duration": 1.5}}

# (label, scenario document, hidden catalogue effects, outside-catalogue change)
CASES = [
    ("outer_wall_stiffness", COMPRESSION, {"outer_wall_stiffness": {"stiffness": 27.0}}, None),
    (
        "initial_buckling",
        COMPRESSION,
        {"initial_buckling": {"peak_force": 5.0, "peak_compression": 0.003}},
        None,
    ),
    (
        "valve_manifold_loss",
        DEFLATION,
        {"valve_manifold_loss": {"minor_loss_coefficient": 25.0}},
        None,
    ),
    ("sensor_delay", HORIZONTAL, {"sensor_delay": {"sensor": "load_cell", "delay": 0.006}}, None),
    (
        "rubber_shear",
        HORIZONTAL,
        {"rubber_shear": {"coefficient": 0.05, "time_constant": 0.3}},
        None,
    ),
    ("viscous_friction", SLIP, {"viscous_friction": {"viscous": 0.1}}, None),
    ("rig_compliance", DROP, {"rig_compliance": {"frequency": 20.0, "damping_ratio": 0.1}}, None),
    ("air_film", HORIZONTAL, {"air_film": {"stiffness": 1e6, "time_constant": 0.02}}, None),
    (
        "impact_cof_rise",
        HORIZONTAL,
        {"impact_cof_rise": {"rise": 0.1, "reference_force": 1000.0, "scale": 500.0}},
        None,
    ),
    ("none", COMPRESSION, {}, None),
    ("none", DEFLATION, {}, None),
    ("none", HORIZONTAL, {}, None),
    ("none", DROP, {}, None),
    ("none", SLIP, {}, None),
    ("outside", DROP, {}, "heavier_drop_mass"),
    ("outside", DEFLATION, {}, "faster_valves"),
    ("outside", DROP, {}, "softer_bladder"),
]


def case_id(label: str, doc: dict, outside) -> str:
    """A CASES entry's unique name: label:rig (:change for one outside the catalogue)."""
    name = f"{label}:{doc['scenario']['type']}"
    return f"{name}:{outside}" if outside else name


def _named(report) -> str:
    if report["verdict"] in ("no_discrepancy", "unexplained", "bad_input"):
        return report["verdict"]
    return "+".join(sorted(e["name"] for e in report["effects"]))


def bench_row(
    label: str,
    doc: dict,
    effects: dict,
    outside,
    seed: int,
    ns: float,
    noise_cutoff_hz: float = 0.0,
    workers: int = 2,
    gap: dict | None = None,
) -> dict:
    """One run of the benchmark: generate the run and its held-out run (seed + 1000) with the
    hidden effect, calibrate, and score the report against the truth (the row of ``runs``).
    ``gap``: ``effect_gap(doc, effects)`` (computed here when None and there are effects)."""
    if effects and gap is None:
        gap = effect_gap(doc, effects)
    noise = NoiseModel(scale=ns, noise_cutoff_hz=noise_cutoff_hz)
    run, _ = generate_run(doc, effects, seed, noise, outside=outside)
    hold, _ = generate_run(doc, effects, seed + 1000, noise, outside=outside)
    t1 = time.perf_counter()
    rep = calibrate([run], [hold], Options(workers=workers, progress=False)).to_dict()
    dt = time.perf_counter() - t1
    named = _named(rep)
    row = {
        "case": label,
        "rig": doc["scenario"]["type"],
        "seed": seed,
        "noise_scale": ns,
        "outside": outside,
        "verdict": rep["verdict"],
        "named": named,
        "seconds": dt,
        "warnings": rep.get("warnings", []),
    }
    if effects and rep["verdict"] != "bad_input":
        nf = rep.get("noise_floor", {})
        row["gap_over_noise"] = max((gap[c] / nf[c] for c in gap if nf.get(c)), default=0.0)
        errs = {}
        for e in rep["effects"]:
            if e["name"] not in effects:
                continue
            true = effects[e["name"]]
            for p in e["fitted"]:
                if p in true and true[p] != 0:
                    errs[f"{e['name']}.{p}"] = abs(e["parameters"][p] / true[p] - 1)
        row["parameter_error"] = errs
    # the estimated noise floor against what the generator added (truth)
    if rep.get("noise_floor"):
        gn = generated_noise(run, noise)
        row["noise_floor_estimate_ratio"] = {
            c: rep["noise_floor"][c] / gn[c] for c in rep["noise_floor"] if gn.get(c)
        }
    if rep["verdict"] == "explained":
        # what a perfect model would leave on the held-out run: its noise, ADC
        # steps and sample jitter (the run minus the same run generated clean)
        clean, _ = generate_run(doc, effects, seed + 1000, CLEAN, outside=outside)
        true_floor = {
            c: float(np.std(hold.channels[c].values - clean.channels[c].values))
            for c in rep["holdout_rms_after"]
            if c in clean.channels
        }
        hgn = generated_noise(hold, noise)
        row["holdout_ratio_true_floor"] = max(
            (rep["holdout_rms_after"][c] / true_floor[c] for c in true_floor if true_floor[c] > 0),
            default=None,
        )
        row["holdout_ratio_true_noise"] = max(
            (rep["holdout_rms_after"][c] / hgn[c] for c in rep["holdout_rms_after"] if hgn.get(c)),
            default=None,
        )
        hf = rep.get("holdout_noise_floor", rep.get("noise_floor", {}))
        row["holdout_ratio"] = max(
            (rep["holdout_rms_after"][c] / hf[c] for c in rep["holdout_rms_after"] if hf.get(c)),
            default=None,
        )
        row["holdout_ratio_floor"] = rep.get("holdout_ratio_after_max")
        hm = rep.get("holdout_ratio_measurement_floor") or {}
        row["holdout_ratio_measurement"] = max(hm.values()) if hm else None
    return row


def bench_calibrate(
    seeds=(0, 1, 2),
    noise_scales=(0.5, 1.0, 2.0),
    cases=None,
    noise_cutoff_hz: float = 0.0,
    workers: int = 2,
    progress: bool = True,
    out: Path | None = None,
) -> dict:
    """Run the confusion-matrix benchmark; returns (and optionally writes) the results dict."""
    cases = CASES if cases is None else cases
    t0 = time.perf_counter()
    rows = []
    gaps_cache: dict = {}
    total = len(cases) * len(seeds) * len(noise_scales)
    k = 0
    for label, doc, effects, outside in cases:
        key = (label, doc["scenario"]["type"])
        if effects and key not in gaps_cache:
            gaps_cache[key] = effect_gap(doc, effects)
        for ns in noise_scales:
            for seed in seeds:
                k += 1
                row = bench_row(
                    label,
                    doc,
                    effects,
                    outside,
                    seed,
                    ns,
                    noise_cutoff_hz,
                    workers,
                    gaps_cache.get(key),
                )
                named, dt = row["named"], row["seconds"]
                rows.append(row)
                if progress:
                    print(
                        f"calibrate bench [{k}/{total}] {label:22s} {row['rig']:18s} noise "
                        f"x{ns:g} seed {seed}: {named} ({dt:.1f} s)",
                        flush=True,
                    )
    res = summarize(rows)
    res["seconds_total"] = time.perf_counter() - t0
    res["runs"] = rows
    res["settings"] = {
        "seeds": list(seeds),
        "noise_scales": list(noise_scales),
        "generator": "dt/6, record 4 steps, datasheet noise x scale, random "
        "bias, ADC quantization, 5 us jitter, declared filters",
        "noise_cutoff_hz": noise_cutoff_hz,
        "workers": workers,
    }
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=2, default=float))
    return res


def summarize(rows: list) -> dict:
    conf: dict = {}
    for r in rows:
        conf.setdefault(r["case"], {})
        conf[r["case"]][r["named"]] = conf[r["case"]].get(r["named"], 0) + 1
    eff_rows = [r for r in rows if r["case"] in CATALOGUE]
    strong = [r for r in eff_rows if r.get("gap_over_noise", 0.0) >= 2.0]
    ident = sum(r["named"] == r["case"] for r in strong)
    none = [r for r in rows if r["case"] == "none"]
    fp = sum(r["verdict"] == "explained" for r in none)
    outside = [r for r in rows if r["case"] == "outside"]
    unexp = sum(r["verdict"] == "unexplained" for r in outside)
    perr: dict = {}
    for r in eff_rows:
        for p, e in (r.get("parameter_error") or {}).items():
            perr.setdefault(p, []).append(e)
    within5 = [
        all(e <= 0.05 for e in (r.get("parameter_error") or {}).values())
        for r in strong
        if r["named"] == r["case"]
    ]
    expl = [r for r in rows if r.get("holdout_ratio") is not None]
    times = [r["seconds"] for r in rows]
    per_effect = {}
    for name in CATALOGUE:
        rs = [r for r in strong if r["case"] == name]
        if rs:
            per_effect[name] = {"runs": len(rs), "named_right": sum(r["named"] == name for r in rs)}
    return {
        "confusion": conf,
        "identification": {
            "runs_gap_ge_2_noise": len(strong),
            "named_right": ident,
            "rate": ident / len(strong) if strong else None,
            "per_effect": per_effect,
        },
        "false_positive": {
            "runs": len(none),
            "named_something": fp,
            "rate": fp / len(none) if none else None,
        },
        "outside_unexplained": {
            "runs": len(outside),
            "unexplained": unexp,
            "rate": unexp / len(outside) if outside else None,
        },
        "parameter_error": {
            p: {"median": statistics.median(v), "max": max(v), "n": len(v)} for p, v in perr.items()
        },
        "parameters_within_5pct": {
            "runs": len(within5),
            "within": int(sum(within5)),
            "rate": sum(within5) / len(within5) if within5 else None,
        },
        "holdout_within_10pct": _within(
            expl,
            "holdout_ratio_measurement",
            "held-out run RMS after / its measurement noise floor "
            "(sensor noise and the DAQ's declared sample-time "
            "jitter x the slope), worst channel",
        ),
        "holdout_within_10pct_white_noise": _within(
            expl,
            "holdout_ratio",
            "the same against the sensor's white noise alone (no allowance for jitter)",
        ),
        "holdout_within_10pct_true_floor": _within(
            expl,
            "holdout_ratio_true_floor",
            "held-out RMS after / what a perfect model leaves on that run (the generator's "
            "noise, ADC steps and sample jitter: the run minus the same run generated clean); "
            "truth the workflow never sees",
        ),
        "holdout_within_10pct_true_noise": _within(
            expl,
            "holdout_ratio_true_noise",
            "held-out RMS after / the generator's white noise and ADC steps alone (truth)",
        ),
        "noise_floor_estimate": _estimate_accuracy(rows),
        "seconds_per_run": {
            "median": statistics.median(times) if times else None,
            "max": max(times) if times else None,
        },
    }


def _estimate_accuracy(rows) -> dict:
    """How far the data-only noise floor is from the noise the generator added, per rig."""
    per_rig: dict = {}
    for r in rows:
        for c, q in (r.get("noise_floor_estimate_ratio") or {}).items():
            per_rig.setdefault(r["rig"], []).append((q, c, r))
    out = {
        "note": "estimated noise floor / generated noise (white + ADC steps), every channel "
        "of every fitted run"
    }
    allq = [q for v in per_rig.values() for q, _c, _r in v]
    if allq:
        out["within_10pct"] = sum(abs(q - 1) <= 0.1 for q in allq) / len(allq)
        out["channels"] = len(allq)
        out["ratio_min"], out["ratio_max"] = min(allq), max(allq)
    out["per_rig"] = {
        rig: {
            "median": statistics.median(q for q, _c, _r in v),
            "min": min(q for q, _c, _r in v),
            "max": max(q for q, _c, _r in v),
            "worst": max(v, key=lambda t: abs(t[0] - 1))[1],
        }
        for rig, v in per_rig.items()
    }
    return out


def _within(rows, key, note):
    rs = [r for r in rows if r.get(key) is not None]
    return {
        "runs": len(rs),
        "within": sum(r[key] <= 1.1 for r in rs),
        "rate": sum(r[key] <= 1.1 for r in rs) / len(rs) if rs else None,
        "ratio_median": statistics.median(r[key] for r in rs) if rs else None,
        "ratio_max": max(r[key] for r in rs) if rs else None,
        "misses": [
            f"{r['case']} {r['rig']} noise x{r['noise_scale']:g} seed {r['seed']}: {r[key]:.3f}"
            for r in rs
            if r[key] > 1.1
        ],
        "note": note,
    }


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench/calibrate.json")
    ap.add_argument("--quick", action="store_true", help="one seed, one noise level")
    ap.add_argument(
        "--noise-cutoff",
        type=float,
        default=0.0,
        metavar="HZ",
        help="low-pass the generated noise (2nd-order Butterworth; 0 = white)",
    )
    a = ap.parse_args(argv)
    if a.quick:
        res = bench_calibrate(
            seeds=(0,), noise_scales=(1.0,), out=Path(a.out), noise_cutoff_hz=a.noise_cutoff
        )
    else:
        res = bench_calibrate(out=Path(a.out), noise_cutoff_hz=a.noise_cutoff)
    s = {k: v for k, v in res.items() if k != "runs"}
    print(json.dumps(s, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
