"""The thesis' four model-measurement discrepancies as calibration worked examples.

``python -m slipsole_tools.calibrate_examples [--out out/calibrate/examples]`` generates, for
each discrepancy of thesis-targets.md ("Where model and measurement disagreed"), a measured
run and a held-out run of the rig with the effect hidden (runs_generator), writes them in the
documented formats (two as rosbag2 bags, two as CSV folders), runs the calibration on each
(``calibrate RUN --holdout HELD_OUT``) and writes ``summary.json`` / ``summary.md``:
the numbers quoted in docs/calibration.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from slipsole_calibration.measured import read_run, write_bag_run, write_csv_run
from slipsole_calibration.options import Options
from slipsole_calibration.outputs import write_outputs
from slipsole_calibration.runs_generator import generate_run
from slipsole_calibration.workflow import calibrate
from slipsole_sim import evaluation as ev
from slipsole_sim.scenarios import load_yaml, package_share

EXAMPLES = [
    {
        "name": "compression_stiffer",
        "scenario": "rig_compression.yaml",
        "format": "bag",
        "effects": {"outer_wall_stiffness": {"stiffness": 0.37 * 72.3}},
        "thesis": "compression test ~37 % stiffer than the post-buckled model (Fig. 4.4)",
    },
    {
        "name": "deflation_600ms",
        "scenario": "rig_standing_deflation.yaml",
        "format": "csv",
        "effects": {"valve_manifold_loss": {"minor_loss_coefficient": 25.0}},
        "thesis": "standing deflation 600 ms measured vs 400 ms simulated (Fig. 4.5)",
    },
    {
        "name": "load_cell_delay_6ms",
        "scenario": "rig_horizontal_force.yaml",
        "format": "bag",
        "effects": {"sensor_delay": {"sensor": "load_cell", "delay": 0.006}},
        "thesis": "6 ms filtering delay between load cell and force plate (ch. 4)",
    },
    {
        "name": "horizontal_force_rising",
        "scenario": "rig_horizontal_force.yaml",
        "format": "csv",
        "effects": {"rubber_shear": {"coefficient": 0.05, "time_constant": 0.3}},
        "thesis": "horizontal force rising while the high normal load is held (Fig. 4.14-4.15)",
    },
]


def run_examples(out: Path, seed: int = 100) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for ex in EXAMPLES:
        d = out / ex["name"]
        doc = load_yaml(package_share("scenarios", ex["scenario"]))
        paths = []
        truths = []
        for k, sd in enumerate((seed, seed + 1)):
            run, truth = generate_run(doc, ex["effects"], sd)
            p = d / ("run" if k == 0 else "holdout")
            if p.exists():
                import shutil

                shutil.rmtree(p)
            if ex["format"] == "bag":
                write_bag_run(run, p)
            else:
                write_csv_run(run, p)
            paths.append(p)
            truths.append(truth)
        print(f"== {ex['name']}: {ex['thesis']}", flush=True)
        runs = [read_run(paths[0])]
        hold = [read_run(paths[1])]
        t0 = time.perf_counter()
        report = calibrate(runs, hold, Options())
        secs = time.perf_counter() - t0
        write_outputs(report, runs, d / "calibration")
        rep = report.to_dict()
        row = {
            "thesis": ex["thesis"],
            "format": ex["format"],
            "hidden": ex["effects"],
            "verdict": rep["verdict"],
            "named": [
                {
                    "name": e["name"],
                    "sensor": e.get("sensor"),
                    "parameters": e["parameters"],
                    "ci": e["ci"],
                }
                for e in rep["effects"]
            ],
            "rms_before": rep.get("rms_before"),
            "rms_after": rep.get("rms_after"),
            "holdout_rms_before": rep.get("holdout_rms_before"),
            "holdout_rms_after": rep.get("holdout_rms_after"),
            "noise_floor": rep.get("noise_floor"),
            "warnings": rep.get("warnings"),
            "seconds": secs,
        }
        if "valve_manifold_loss" in ex["effects"]:
            tr = truths[0]
            row["deflation_time_measured_s"] = ev.deflation_time(tr, tr.setup.params, 0.2)
        summary[ex["name"]] = row
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    lines = [
        "| example | thesis | hidden | named (95 % CI) | worst channel rms before -> after "
        "(held-out) / noise | s |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in summary.items():
        named = "; ".join(
            f"{e['name']}"
            + (f"[{e['sensor']}]" if e["sensor"] else "")
            + " "
            + ", ".join(
                f"{p}={v:.4g} ({e['ci'][p][0]:.4g}..{e['ci'][p][1]:.4g})"
                for p, v in e["parameters"].items()
                if p in e["ci"]
            )
            for e in r["named"]
        )
        worst = max(r["rms_before"], key=lambda c: r["rms_before"][c] / r["noise_floor"][c])
        nf = r["noise_floor"][worst]
        lines.append(
            f"| {name} | {r['thesis']} | {r['hidden']} | {r['verdict']}: {named} | "
            f"{worst}: {r['rms_before'][worst] / nf:.1f} -> "
            f"{r['rms_after'][worst] / nf:.2f} ({r['holdout_rms_before'][worst] / nf:.1f}"
            f" -> {r['holdout_rms_after'][worst] / nf:.2f}) | {r['seconds']:.1f} |"
        )
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/calibrate/examples")
    ap.add_argument("--seed", type=int, default=100)
    a = ap.parse_args(argv)
    run_examples(Path(a.out), a.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
