#!/usr/bin/env python3
"""Record the example bags in bags/ with the live graph (run inside the workspace env).

    . scripts/env.sh && python scripts/make_bags.py

Each bag is one closed-loop run of the four nodes recorded by bag_record (mcap, every topic
but /rosout and /parameter_events); bags/README.md describes them. Re-running rewrites them.
"""

import shutil
import sys
from pathlib import Path

from slipsole_sim.scenarios import load_scenario, package_share
from slipsole_tools import demo

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bags"
EXCLUDE = ["--exclude", "^/(rosout|parameter_events)$"]


def write_scenario(name, text):
    """The bag's scenario file: kept as it is when it exists (the bags' scenarios are their own
    record: re-recording replays the same slip through the current nodes), else written."""
    f = OUT / "scenarios" / f"{name}.yaml"
    if f.exists():
        return f
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(text)
    return f


def main():
    OUT.mkdir(exist_ok=True)
    demo_file = package_share("scenarios", "demo_heel_slip.yaml")
    proto = write_scenario(
        "heel_slip_prototype_valves",
        demo_file.read_text()
        .replace("valves: {flow_multiplier: 10.0}", "valves: {flow_multiplier: 1.0}")
        .replace("name: demo_heel_slip", "name: heel_slip_prototype_valves"),
    )
    fast = write_scenario(
        "heel_slip_fast_valves",
        demo_file.read_text()
        .replace("valves: {flow_multiplier: 10.0}", "valves: {flow_multiplier: 20.0}")
        .replace("name: demo_heel_slip", "name: heel_slip_fast_valves"),
    )
    dry = write_scenario(
        "normal_step_dry",
        "scenario:\n  name: normal_step_dry\n  type: gait\n"
        "  seed: 3\n  gait: {floor: dry, step: 0}\n",
    )
    runs = [
        ("slip_stopped", fast, "armed", []),
        ("slip_not_stopped", proto, "armed", []),
        ("normal_step", dry, "armed", []),
        ("rig_drop_test", package_share("scenarios", "rig_drop_test.yaml"), "armed", []),
    ]
    for name, scen, mode, extra in runs:
        sc = load_scenario(scen)
        body = float(sc.setup.meta.get("body_mass", sc.setup.params.masses.m1))
        print(f"{name}: {scen.name} ({mode}) ...", flush=True)
        tmp = OUT / f".{name}"
        r = demo.run_mode(
            mode,
            scen,
            tmp.parent,
            body,
            sc.setup.params.ground_friction.mu_k,
            record_args=EXCLUDE,
            plant_args=extra,
            name=tmp.name,
        )
        dest = OUT / name
        if dest.exists():
            shutil.rmtree(dest)
        shutil.move(r["bag"], dest)
        shutil.rmtree(tmp)
        size = sum(f.stat().st_size for f in dest.iterdir())
        print(f"  -> {dest} ({size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
