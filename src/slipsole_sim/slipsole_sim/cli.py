"""`simulate SCENARIO.yaml [--out DIR]`: run a scenario file, write its time series and summary.

Writes DIR/truth.csv (every recorded truth channel, SI units, one row per record interval),
DIR/sensors/<sensor>.csv (what the sole and rig sensors report, at their own rates), and
DIR/summary.json (scenario, timing, events and headline numbers). Exit status 2 with a
message naming the field for a malformed or impossible scenario.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import evaluation as ev
from .params import ParameterError
from .plant import Plant
from .scenarios import load_scenario

UNITS = {
    "t": "s",
    "x1": "m",
    "y1": "m",
    "vx1": "m/s",
    "vy1": "m/s",
    "x2": "m",
    "y2": "m",
    "vx2": "m/s",
    "vy2": "m/s",
    "ax1": "m/s^2",
    "ay1": "m/s^2",
    "ax2": "m/s^2",
    "ay2": "m/s^2",
    "flow": "m^3/s",
    "gap": "m",
    "wall_u_axial": "m",
    "wall_u_transverse": "m",
    "reynolds": "-",
    "locked_inner": "bool",
    "locked_ground": "bool",
}


def unit_of(name: str) -> str:
    if name in UNITS:
        return UNITS[name]
    if name[0] == "n" and name[1:].isdigit():
        return "mol"
    if name[0] == "p" and name[1:].isdigit():
        return "Pa"
    if name.startswith("valve"):
        return "fraction"
    return "N"


def write_truth_csv(result, path: Path) -> None:
    names = result.names
    header = ",".join(f"{n} [{unit_of(n)}]" for n in names)
    np.savetxt(path, result.data, delimiter=",", header=header, comments="", fmt="%.9g")


def summarize(result, scenario, runtime_s: float) -> dict:
    r = result
    p = r.setup.params
    t = r["t"]
    s = {
        "scenario": scenario.name,
        "type": scenario.type,
        "source": scenario.source,
        "duration_s": scenario.duration,
        "runtime_s": runtime_s,
        "realtime_factor": scenario.duration / runtime_s if runtime_s > 0 else None,
        "rows": len(r),
        "record_interval_s": p.integrator.record_interval,
        "peak_normal_ground_N": float(np.max(r["normal_ground"])) if len(r) else None,
        "peak_sole_speed_mps": float(np.max(np.abs(r["vx2"]))) if len(r) else None,
        "sole_travel_m": float(r["x2"][-1] - r["x2"][0]) if len(r) else None,
    }
    events = sorted(e[0] for e in r.setup.valve_events)
    fired = r.fired_at if r.fired_at is not None else (events[0] if events else None)
    s["valves_opened_at_s"] = fired
    if fired is not None and not p.masses.single_mass:
        d = ev.deflation_time(r, p, fired)
        s["deflation_time_s"] = d if math.isfinite(d) else None
        ti = ev.impact_time(r, fired)
        s["impact_time_s"] = ti if math.isfinite(ti) else None
    ts = ev.stop_time(r, t[0] + 1e-9, "vx2") if len(r) else math.nan
    s["sole_stopped_at_s"] = ts if math.isfinite(ts) else None
    return s


def run_scenario(path, out: Path, sensors: bool = True) -> dict:
    sc = load_scenario(path)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    plant = Plant(sc.setup)
    result = plant.run()
    runtime = time.perf_counter() - t0
    write_truth_csv(result, out / "truth.csv")
    summary = summarize(result, sc, runtime)
    if sensors:
        from .run import scenario_pitch
        from .sensors import sample_all, sensor_suite_from_dict

        suite = sensor_suite_from_dict(sc.sensors, "scenario.sensors")
        # the sole motion as the node samples it (a gait step: the rolling foot)
        streams = sample_all(
            result, suite, sc.setup.params, seed=sc.seed, pitch=scenario_pitch(sc.setup)
        )
        write_streams_csv(streams, out / "sensors")
        summary["sensors"] = {
            k: {"samples": int(len(v.stamps)), "rate_hz": suite_rate(suite, k)}
            for k, v in streams.items()
        }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def write_streams_csv(streams: dict, folder: Path) -> None:
    """One CSV per sensor: stamp [s] then each field with its unit."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, s in streams.items():
        header = ",".join(["stamp [s]"] + [f"{f} [{u}]" for f, u in zip(s.fields, s.units)])
        data = (
            np.column_stack([s.stamps, s.values])
            if len(s.stamps)
            else np.empty((0, 1 + len(s.fields)))
        )
        np.savetxt(
            folder / f"{name}.csv", data, delimiter=",", header=header, comments="", fmt="%.9g"
        )


def suite_rate(suite, name):
    spec = getattr(suite, name, None)
    return getattr(spec, "rate", None)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="simulate", description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="scenario YAML file (see docs/scenarios.md)")
    ap.add_argument("--out", default=None, help="output directory (default out/sim/<name>)")
    ap.add_argument("--no-sensors", action="store_true", help="write the truth only")
    a = ap.parse_args(argv)
    try:
        out = Path(a.out) if a.out else Path("out/sim") / Path(a.scenario).stem
        s = run_scenario(a.scenario, out, sensors=not a.no_sensors)
    except ParameterError as exc:
        print(f"simulate: invalid scenario: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(s, indent=2))
    print(f"wrote {out}/truth.csv, {out}/summary.json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
