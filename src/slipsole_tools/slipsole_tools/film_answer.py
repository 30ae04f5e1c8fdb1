"""`python -m slipsole_tools.film_answer`: does the armed sole shorten the slip? (issue 13)

The demo's heel-strike slip (``scenarios/demo_heel_slip.yaml``, step 0 of the gait, 70 kg) on
physical floors: each contaminant of ``slipsole_sim.floors`` under a treaded and a worn heel
(vinyl), the film in the plant (engine film state, docs/friction.md), closed loop, armed vs
disarmed, with the thesis prototype's valve flow (1x) and faster valves (5x, 10x, 20x). One
row more: the demo's former floor, Coulomb friction with the gait's drawn COFs and no film,
so the physical floors can be read against it. ``impact_cof_rise`` is 0 everywhere.

The closed loop without DDS (``closed_loop``): the plant runs, the sole's sensors are sampled
as the plant node streams them (``sensors.sample_all``, the scenario's seed), the detector core
runs over them (``run_batch``), the valve-controller core sees every estimate in stamp order
(its clock = the stamp, as ``evaluate`` feeds it) and each command applies at stamp +
``firmware_latency`` (the firmware's rule). The plant is re-run with those commands until
the command list no longer changes: causal, so the list up to any time depends only on the
samples before it, and the fixed point is the closed loop's (a command changes only what
follows it). Checked against the live graph's numbers for the former demo floor (README).

Measures, from the disarmed run's true slip onset (gait.annotate_truth) for both runs (as
``slipsole_tools.demo`` does): slide distance until the sole first stops or turns back, and
peak forward speed. Writes ``<out>/answer.json`` and ``<out>/answer.png``.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from slipsole_common.jsonutil import jsonable
from slipsole_detector.detector import DetectorConfig, SlipDetector, run_batch
from slipsole_sim import gait
from slipsole_sim.node_config import SolePlantConfig
from slipsole_sim.plant import simulate
from slipsole_sim.scenarios import load_scenario, package_share
from slipsole_sim.sensors import sensor_suite_from_dict
from slipsole_tools.detector_eval import detector_inputs
from slipsole_valves.controller import ControllerConfig, ValveController

SCENARIO = "demo_heel_slip.yaml"
CONTAMINANTS = ("water", "soapy_water", "glycerol_90", "vegetable_oil", "motor_oil")
FOOTWEAR = ("treaded", "worn")
SURFACE = "vinyl"
FLOWS = (1.0, 5.0, 10.0, 20.0)  # x the thesis prototype's valve flow (Fig. 3.19)
HELP_MARGIN_M = 0.005  # "helped": the armed slide more than 5 mm shorter than the disarmed one
COULOMB = "coulomb_demo"  # the demo's former floor: drawn mu_s/mu_k, no film


def firmware_latency() -> float:
    """The plant node's default valve-command latency (node_config.SolePlantConfig)."""
    return float(SolePlantConfig().firmware_latency)


def floor_setup(contaminant: str, footwear: str = "treaded", surface: str = SURFACE, flow=10.0):
    """The demo slip on one floor: the scenario with impact_cof_rise 0 and its floor section
    replaced (``COULOMB``: the dry film-free floor, friction = the gait's drawn COFs)."""
    sc = load_scenario(package_share("scenarios", SCENARIO))
    p = sc.setup.params
    p.ground_friction.impact_cof_rise = 0.0
    p.floor.contaminant = "dry" if contaminant == COULOMB else contaminant
    p.floor.footwear = footwear
    p.floor.surface = surface
    p.valves.flow_multiplier = float(flow)
    p.validate("film_answer")
    sc.setup.valve_events = []
    return sc


def controller_commands(sc, setup, r, latency: float) -> list:
    """The commands the armed detector and controller cores send on run ``r`` of ``setup``
    (its sensors sampled with the scenario's suite and seed): dicts (stamp, apply, mask,
    open, reason), ``apply`` = stamp + ``latency``."""
    body = float(setup.meta["body_mass"])
    suite = sensor_suite_from_dict(sc.sensors, "scenario.sensors")
    # the sensors exactly as the sole_plant node streams them: its suite, no IMU error model
    inp = detector_inputs(r, setup, suite=suite, seed=sc.seed, errors=None)
    est = run_batch(SlipDetector(DetectorConfig(body_mass=body)), **inp)
    ctl = ValveController(ControllerConfig(body_mass=body, armed_on_start=True))
    cmds = []
    for t, sl, cf, st, fn, v, d in zip(
        est["stamp"].tolist(),
        (est["slipping"] > 0.5).tolist(),
        est["confidence"].tolist(),
        (est["in_stance"] > 0.5).tolist(),
        est["estimated_normal_force"].tolist(),
        est["slip_velocity"].tolist(),
        est["slip_distance"].tolist(),
    ):
        c = ctl.on_slip_state(t, sl, cf, st, fn, v, "sole_link", t, slip_distance=d)
        if c is not None:
            cmds.append(
                {
                    "stamp": c.stamp,
                    "apply": c.stamp + latency,
                    "mask": c.bladder_mask,
                    "open": c.open,
                    "reason": c.reason,
                }
            )
    return cmds


def closed_loop(sc, armed: bool, latency: float | None = None, max_iter: int = 10):
    """(Result, commands, runs) of the scenario run closed loop (module docstring): the
    commands (controller_commands) of the last run, which are the ones it ran with;
    disarmed: no command, one run."""
    latency = firmware_latency() if latency is None else float(latency)
    setup = sc.setup
    base = list(setup.valve_events)
    events: list = []
    for it in range(1, max_iter + 1):
        s = copy.copy(setup)
        s.valve_events = base + events
        r = simulate(s)
        if not armed:
            return r, [], it
        cmds = controller_commands(sc, s, r, latency)
        new = [(c["apply"], c["mask"], c["open"]) for c in cmds]
        if new == events:
            return r, cmds, it
        events = new
    raise RuntimeError(f"closed loop did not settle in {max_iter} runs: {events}")


def slip_measures(r, onset: float) -> dict:
    """Slide from ``onset`` until the sole first stops or turns back, and the peak forward
    speed after it (slipsole_tools.demo.analyse's definitions)."""
    t, v, x = r["t"], r["vx2"], r["x2"]
    if not math.isfinite(onset):
        return {"slip_distance_m": 0.0, "peak_speed_mps": float(max(v.max(), 0.0))}
    i0 = int(np.searchsorted(t, onset))
    back = np.flatnonzero(v[i0:] <= 0.0)
    i1 = i0 + (int(back[0]) if back.size else len(v) - 1 - i0)
    return {
        "slip_distance_m": float(x[i1] - x[i0]),
        "peak_speed_mps": float(v[i0:].max()),
    }


def film_summary(r) -> dict:
    """What the film did: its largest load share and thickness in the run."""
    return {
        "max_film_share": float(r["film_share"].max()),
        "max_film_thickness_m": float(r["film_thickness"].max()),
    }


def floor_cell(contaminant: str, footwear: str, flows=FLOWS, surface: str = SURFACE) -> dict:
    """One floor: the disarmed run and the armed run per valve flow."""
    sc = floor_setup(contaminant, footwear, surface)
    r0, _, _ = closed_loop(sc, armed=False)
    truth = gait.annotate_truth(r0, sc.setup)
    onset = float(truth["onset_time"])
    row = {
        "contaminant": contaminant,
        "footwear": footwear if contaminant != COULOMB else None,
        "surface": surface if contaminant != COULOMB else None,
        "slip_onset_s": onset,
        "disarmed": {**slip_measures(r0, onset), **film_summary(r0)},
        "armed": {},
    }
    if contaminant == COULOMB:
        gf = sc.setup.params.ground_friction
        row["mu_s"], row["mu_k"] = gf.mu_s, gf.mu_k
    for flow in flows:
        scf = floor_setup(contaminant, footwear, surface, flow)
        ra, cmds, iters = closed_loop(scf, armed=True)
        opens = [c for c in cmds if c["open"]]
        a = {**slip_measures(ra, onset), **film_summary(ra)}
        a["valve_command_s"] = opens[0]["stamp"] if opens else None
        a["commands"] = cmds
        a["closed_loop_runs"] = iters
        d = row["disarmed"]["slip_distance_m"]
        a["distance_change_m"] = a["slip_distance_m"] - d
        a["helped"] = bool(a["slip_distance_m"] < d - HELP_MARGIN_M)
        row["armed"][f"{flow:g}x"] = a
    return row


def answer(flows=FLOWS, cells=None) -> dict:
    """Every floor of the study (or ``cells``: (contaminant, footwear) pairs)."""
    if cells is None:
        cells = [(COULOMB, "treaded")] + [(c, f) for f in FOOTWEAR for c in CONTAMINANTS]
    t0 = time.perf_counter()
    rows = [floor_cell(c, f, flows) for c, f in cells]
    return {
        "scenario": SCENARIO,
        "what": "closed loop (detector + valve controller cores, firmware latency), the plant "
        "with the contaminant film (docs/friction.md), impact_cof_rise 0; distances from the "
        "disarmed run's true slip onset to the first stop or turn-back",
        "valve_flows": [f"{f:g}x" for f in flows],
        "firmware_latency_s": firmware_latency(),
        "helped_means": "armed slide more than 5 mm shorter than disarmed",
        "rows": rows,
        "wall_seconds": time.perf_counter() - t0,
    }


def _label(row):
    if row["contaminant"] == COULOMB:
        return f"Coulomb mu_k {row['mu_k']:.3f}\n(former demo floor)"
    return f"{row['contaminant']}\n{row['footwear']}"


def figure(rep: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = rep["rows"]
    flows = rep["valve_flows"]
    x = np.arange(len(rows))
    w = 0.8 / (len(flows) + 1)
    fig, ax = plt.subplots(2, 1, figsize=(12, 7.5), sharex=True)
    for k, (key, scale, label) in enumerate(
        (
            ("slip_distance_m", 100.0, "slip distance [cm]"),
            ("peak_speed_mps", 1.0, "peak speed [m/s]"),
        )
    ):
        ax[k].bar(
            x - 0.4 + w / 2,
            [r["disarmed"][key] * scale for r in rows],
            w,
            color="0.55",
            label="disarmed",
        )
        for j, fl in enumerate(flows):
            ax[k].bar(
                x - 0.4 + w * (j + 1.5),
                [r["armed"][fl][key] * scale for r in rows],
                w,
                color=f"C{j}",
                label=f"armed, {fl} valve flow",
            )
        ax[k].set_ylabel(label)
        ax[k].grid(axis="y", lw=0.4)
    ax[0].axhline(10.0, color="k", lw=0.6, ls="-.", label="10 cm: dangerous")
    ax[1].axhline(0.5, color="k", lw=0.6, ls="-.", label="0.5 m/s: dangerous")
    ax[0].legend(fontsize=7, ncol=3)
    ax[0].set_title(
        "demo heel-strike slip, closed loop, film in the plant: armed vs disarmed per floor "
        "and valve flow (1x = thesis prototype)",
        fontsize=9,
    )
    ax[1].set_xticks(x)
    ax[1].set_xticklabels([_label(r) for r in rows], fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(rep: dict) -> str:
    flows = rep["valve_flows"]
    head = "| floor | disarmed | " + " | ".join(f"armed {f}" for f in flows) + " |"
    lines = [head, "|" + "---|" * (2 + len(flows))]
    for r in rep["rows"]:
        d = r["disarmed"]
        cells = [f"{d['slip_distance_m'] * 100:.1f} cm / {d['peak_speed_mps']:.2f} m/s"]
        for f in flows:
            a = r["armed"][f]
            if a["valve_command_s"] is None:
                cells.append("not fired")
            else:
                cells.append(
                    f"{a['slip_distance_m'] * 100:.1f} cm / {a['peak_speed_mps']:.2f} m/s"
                    f" ({a['distance_change_m'] * 100:+.1f})"
                )
        lines.append(f"| {_label(r).replace(chr(10), ' ')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/friction")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rep = answer()
    (out / "answer.json").write_text(json.dumps(jsonable(rep), indent=2))
    figure(rep, out / "answer.png")
    md = table(rep)
    (out / "answer.md").write_text(md + "\n")
    print(md)
    print(f"\n{rep['wall_seconds']:.1f} s; wrote {out / 'answer.json'}, {out / 'answer.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
