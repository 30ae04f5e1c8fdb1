"""`make demo`: the closed loop on a heel-strike slip, armed and disarmed, side by side.

Starts the four nodes as separate processes (no launch files) plus the bag recorder, in a
ROS domain of their own, runs ``scenarios/demo_heel_slip.yaml`` once with the valve
controller armed and once disarmed, records every topic to ``out/demo/<mode>/bag`` and
writes ``out/demo/report.json`` and ``out/demo/slip.png``. The report's numbers come from
the recorded bags: ground truth from the plant's ``truth`` topic (evaluation only), the
detection from ``slip_state``, the actuation from ``valve_command`` / ``valve_state``, the
friction balance from the monitor's ``friction_impulse``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from slipsole_common.jsonutil import jsonable
from slipsole_sim.scenarios import load_scenario, package_share

SCENARIO = "demo_heel_slip.yaml"
MODES = ("armed", "disarmed")


def log(msg):
    print(msg, flush=True)


def _exe(pkg, exe):
    from ament_index_python.packages import get_package_prefix

    return str(Path(get_package_prefix(pkg)) / "lib" / pkg / exe)


class Proc:
    def __init__(self, name, cmd, env, logdir: Path):
        self.name = name
        self.out = open(logdir / f"{name}.log", "w")
        self.p = subprocess.Popen(
            cmd, stdout=self.out, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )

    def stop(self, timeout=15.0):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)
        self.out.close()
        return self.p.returncode


def run_mode(
    mode: str,
    scenario: Path,
    out: Path,
    body_mass: float,
    mu_k: float,
    timeout: float = 180.0,
    record_args=(),
    plant_args=(),
    name=None,
) -> dict:
    import domain_coordinator

    d = out / (name or mode)
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    logs = d / "logs"
    logs.mkdir()
    with domain_coordinator.domain_id() as dom:
        env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        sim = ["--ros-args", "-p", "use_sim_time:=true"]
        procs = [
            Proc(
                "bag_record",
                [_exe("slipsole_bags", "bag_record"), "-o", str(d / "bag"), "--all", *record_args],
                env,
                logs,
            ),
            Proc(
                "slip_detector",
                [_exe("slipsole_detector", "slip_detector"), *sim, "-p", f"body_mass:={body_mass}"],
                env,
                logs,
            ),
            Proc(
                "valve_controller",
                [
                    _exe("slipsole_valves", "valve_controller"),
                    *sim,
                    "-p",
                    f"body_mass:={body_mass}",
                    "-p",
                    f"armed_on_start:={'true' if mode == 'armed' else 'false'}",
                ],
                env,
                logs,
            ),
            Proc(
                "impulse_monitor",
                [
                    _exe("slipsole_detector", "impulse_monitor"),
                    *sim,
                    "-p",
                    f"mass:={body_mass}",
                    "-p",
                    f"mu:={mu_k}",
                ],
                env,
                logs,
            ),
        ]
        plant = Proc(
            "sole_plant",
            [
                _exe("slipsole_sim", "sole_plant"),
                "--ros-args",
                "-p",
                f"scenario:={scenario}",
                "-p",
                "scenario_valves:=false",
                "-p",
                "exit_when_done:=true",
                "-p",
                "lockstep:=true",
                "-p",
                "real_time_factor:=1.0",
                # every stream the recorder must catch from the first sample on
                "-p",
                "wait_for_subscribers:=[imu>=2, wall_strain>=2, ground_wrench>=2, truth, "
                "valve_state>=2, bladder_0/pressure, bladder_3/pressure, slip_state>=2, "
                "valve_command>=2]",
                "-p",
                "wait_for_publishers:=[slip_state, valve_controller/state, valve_command]",
                *plant_args,
            ],
            env,
            logs,
        )
        t0 = time.monotonic()
        try:
            plant.p.wait(timeout)
        except subprocess.TimeoutExpired:
            log(f"  {mode}: the plant did not finish in {timeout} s; stopping")
        code = plant.stop()
        codes = {"sole_plant": code}
        for p in reversed(procs):  # monitor first (final report), recorder last
            codes[p.name] = p.stop()
        wall = time.monotonic() - t0
    bad = {k: c for k, c in codes.items() if c != 0}
    if bad:
        raise RuntimeError(f"{mode}: processes exited with {bad}; logs in {logs}")
    return {"bag": str(d / "bag"), "wall_seconds": wall, "exit_codes": codes}


# ---------------------------------------------------------------------------- analysis
class _TruthResult:
    """The recorded truth topic as a plant Result for gait.annotate_truth."""

    def __init__(self, cols: dict, setup):
        self.cols = cols
        self.setup = setup

    def __getitem__(self, k):
        return self.cols[k]


def read_bag(bag: str) -> dict:
    """The demo's topics of a recorded run: {topic: [decoded messages]} (slipsole_bags reader,
    the project's one type registration)."""
    from slipsole_bags.bagio import BagReader

    want = {
        "truth",
        "slip_state",
        "valve_command",
        "valve_state",
        "ground_wrench",
        "friction_impulse",
    }
    out = {k: [] for k in want}
    with BagReader(bag) as r:
        topics = [t.name for t in r.topics.values() if t.name.lstrip("/") in want]
        for msg, obj in r.decoded(topics):
            out[msg.topic.lstrip("/")].append(obj)
    return out


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def analyse(bag: str, sc, onset: float | None = None) -> dict:
    """Report numbers of one recorded run. ``onset``: the true slip onset to measure from
    (armed vs disarmed is the same slip up to the actuation, so the demo measures both from
    the disarmed run's onset: the valves' impact can bounce the sole off the floor and
    split the armed run's own truth segments)."""
    from slipsole_detector import impulse as imp
    from slipsole_sim import gait

    m = read_bag(bag)
    tr = sorted(m["truth"], key=lambda x: _t(x.header.stamp))
    t = np.array([_t(x.header.stamp) for x in tr])
    cols = {
        "t": t,
        "vx2": np.array([x.m2_velocity[0] for x in tr]),
        "x2": np.array([x.m2_position[0] for x in tr]),
        "normal_ground": np.array([x.normal_force_ground for x in tr]),
        "friction_ground": np.array([x.friction_force_ground for x in tr]),
        "locked_ground": np.array([1.0 if x.stuck_ground else 0.0 for x in tr]),
    }
    truth = gait.annotate_truth(_TruthResult(cols, sc.setup), sc.setup)
    if onset is None:
        onset = truth["onset_time"]
    det = [x for x in m["slip_state"] if x.slipping]
    t_det = min(_t(x.header.stamp) for x in det) if det else math.nan
    opens = [x for x in m["valve_command"] if x.open]
    t_cmd = min(_t(x.header.stamp) for x in opens) if opens else math.nan
    vs = [x for x in m["valve_state"] if any(f > 0.0 for f in x.open_fraction)]
    t_act = min(_t(x.header.stamp) for x in vs) if vs else math.nan
    win = (t >= onset) if math.isfinite(onset) else np.ones_like(t, bool)
    v = cols["vx2"]
    peak_v = float(np.max(v[win])) if win.any() else math.nan
    st = imp.stopping_time_and_distance(t, v, onset if math.isfinite(onset) else t[0])
    # forward slide from the onset until the sole first stops or turns back (the truth's own
    # slip_distance ends at the first lift-off, and an impact can bounce the sole off the floor)
    dist = 0.0
    if math.isfinite(onset):
        i0 = int(np.searchsorted(t, onset))
        back = np.flatnonzero(v[i0:] <= 0.0)
        i1 = i0 + (int(back[0]) if back.size else len(v) - 1 - i0)
        dist = float(cols["x2"][i1] - cols["x2"][i0])
    w = m["ground_wrench"]
    fz = np.array([x.wrench.force.z for x in w])
    fx = np.array([x.wrench.force.x for x in w])
    cof = imp.coefficient_of_friction(fx, fz, min_normal=50.0)
    peak_cof = float(np.nanmax(cof)) if np.isfinite(cof).any() else math.nan
    rep = m["friction_impulse"][-1] if m["friction_impulse"] else None
    sev = imp.slip_severity(peak_v, dist)
    return {
        "slip_onset_s": onset,
        "detection_time_s": t_det,
        "detection_latency_s": t_det - onset if math.isfinite(t_det) else None,
        "actuated": bool(opens),
        "valve_command_s": t_cmd if opens else None,
        "actuation_time_s": t_act if vs else None,
        "actuation_after_onset_s": (t_act - onset) if vs else None,
        "peak_slip_velocity_mps": peak_v,
        "slip_distance_m": dist,
        "stopping_time_s": st.stopping_time,
        "net_velocity_change_mps": rep.net_velocity_change if rep else None,
        "net_momentum_change_kgmps": rep.net_momentum_change if rep else None,
        "peak_cof": peak_cof,
        "dangerous": bool(sev.dangerous),
        "dangerous_reasons": list(sev.reasons),
        "messages": {k: len(v) for k, v in m.items()},
    }


def figure(out: Path, bags: dict, sc):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for mode, style in (("disarmed", "--"), ("armed", "-")):
        m = read_bag(bags[mode])
        tr = sorted(m["truth"], key=lambda x: _t(x.header.stamp))
        t = np.array([_t(x.header.stamp) for x in tr])
        ax[0].plot(t, [x.m2_velocity[0] for x in tr], style, label=f"sole speed, {mode}")
        ax[1].plot(t, [x.normal_force_ground for x in tr], style, label=f"normal force, {mode}")
        det = [_t(x.header.stamp) for x in m["slip_state"] if x.slipping]
        if det:
            ax[0].axvline(min(det), color="C1" if mode == "armed" else "C0", lw=0.8, ls=":")
        opens = [_t(x.header.stamp) for x in m["valve_command"] if x.open]
        if opens:
            ax[0].axvline(min(opens), color="r", lw=0.8, label="valve command (armed)")
    ax[0].axhline(0.5, color="k", lw=0.6, ls="-.", label="0.5 m/s: dangerous")
    ax[0].set(
        ylabel="sole speed over the floor [m/s]",
        title=f"heel-strike slip on {floor_name(sc.setup.params)}: controller armed vs disarmed",
    )
    ax[0].legend(fontsize=8)
    ax[1].set(xlabel="time from heel strike [s]", ylabel="ground normal force [N]")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "slip.png", dpi=110)
    plt.close(fig)


def floor_name(p) -> str:
    """The floor in a figure title: 'vegetable_oil on vinyl (treaded heel)' or 'a dry floor'."""
    fl = p.floor
    return f"{fl.contaminant} on {fl.surface} ({fl.footwear} heel)" if fl.wet else "a dry floor"


def floor_report(p) -> dict:
    """The floor under the demo sole: the physical floor (``sole.floor``: contaminant, surface,
    footwear, the wetted asperities' COFs; docs/friction.md) or, dry, ground_friction's COFs."""
    from slipsole_sim.floors import CONTAMINANTS

    fl = p.floor
    if fl.wet:
        c = CONTAMINANTS[fl.contaminant]
        return {
            "friction": "contaminant film (docs/friction.md)",
            "contaminant": fl.contaminant,
            "surface": fl.surface,
            "footwear": fl.footwear,
            "viscosity_pa_s": c.viscosity,
            "mu_s": c.mu_s_boundary,
            "mu_k": c.mu_k_boundary,
        }
    gf = p.ground_friction
    return {
        "friction": f"{gf.law} (ground_friction)",
        "contaminant": "dry",
        "mu_s": gf.mu_s,
        "mu_k": gf.mu_k,
    }


def verdict(report: dict) -> dict:
    """Whether the armed sole helped on this floor: its slide more than HELP_MARGIN_M shorter
    than the disarmed one (the same slip, measured from the same onset)."""
    from slipsole_tools.film_answer import HELP_MARGIN_M

    a, d = report["armed"], report["disarmed"]
    da, dd = a["slip_distance_m"], d["slip_distance_m"]
    helped = bool(da < dd - HELP_MARGIN_M)
    f = report["floor"]
    where = (
        f"{f['contaminant']} on {f['surface']}, {f['footwear']} heel"
        if "surface" in f
        else f"{f['friction']}, mu_k {f['mu_k']:g}"
    )
    text = (
        f"On this floor ({where}) the armed sole {'shortened' if helped else 'did NOT shorten'} "
        f"the slip: armed {da * 100:.1f} cm / {a['peak_slip_velocity_mps']:.2f} m/s, disarmed "
        f"{dd * 100:.1f} cm / {d['peak_slip_velocity_mps']:.2f} m/s ({(da - dd) * 100:+.1f} cm)"
    )
    if a["dangerous"]:
        text += "; armed, it is still a dangerous slip"
    return {"helped": helped, "distance_change_m": da - dd, "margin_m": HELP_MARGIN_M, "text": text}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--scenario", default=str(package_share("scenarios", SCENARIO)))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    sc = load_scenario(a.scenario)
    body = float(sc.setup.meta["body_mass"])
    floor = floor_report(sc.setup.params)
    mu_k = float(floor["mu_k"])  # the impulse monitor's floor COF
    v = sc.setup.params.valves
    report = {
        "scenario": sc.name,
        "scenario_file": str(a.scenario),
        "valve_flow": {
            "flow_multiplier": v.flow_multiplier,
            "lohms_per_valve": v.lohms,
            "note": f"{v.flow_multiplier:g}x the thesis prototype's flow "
            "(its 400 ms deflation is too slow to help, Fig. 3.19)",
        },
        "floor": floor,
        "body_mass_kg": body,
    }
    bags, walls = {}, {}
    for mode in MODES:
        log(
            f"[{mode}] starting sole_plant, slip_detector, valve_controller, impulse_monitor, "
            f"bag_record ..."
        )
        run = run_mode(mode, Path(a.scenario), out, body, mu_k)
        bags[mode], walls[mode] = run["bag"], run["wall_seconds"]
        log(f"[{mode}] done in {run['wall_seconds']:.1f} s")
    report["disarmed"] = analyse(bags["disarmed"], sc)
    report["armed"] = analyse(bags["armed"], sc, onset=report["disarmed"]["slip_onset_s"])
    for mode in MODES:
        report[mode]["wall_seconds"] = walls[mode]
    report["verdict"] = verdict(report)
    (out / "report.json").write_text(json.dumps(jsonable(report), indent=2))
    figure(out, bags, sc)
    rows = [
        ("detection latency [ms]", "detection_latency_s", 1e3),
        ("actuation after onset [ms]", "actuation_after_onset_s", 1e3),
        ("actuated", "actuated", None),
        ("peak slip velocity [m/s]", "peak_slip_velocity_mps", 1),
        ("slip distance [cm]", "slip_distance_m", 100),
        ("stopping time [ms]", "stopping_time_s", 1e3),
        ("net velocity change [m/s]", "net_velocity_change_mps", 1),
        ("peak COF", "peak_cof", 1),
        ("dangerous", "dangerous", None),
    ]

    def fmt(x, k):
        if x is None or (isinstance(x, float) and not math.isfinite(x)):
            return "-"
        if k is None:
            return "yes" if x else "no"
        return f"{x * k:.3g}"

    print()
    print(f"SlipSole demo: {sc.name}; valves {report['valve_flow']['note']}")
    print(f"{'':28s} {'armed':>10s} {'disarmed':>10s}")
    for label, key, k in rows:
        print(
            f"{label:28s} {fmt(report['armed'].get(key), k):>10s} "
            f"{fmt(report['disarmed'].get(key), k):>10s}"
        )
    print(f"\n{report['verdict']['text']}")
    print(f"\nwrote {out / 'report.json'}, {out / 'slip.png'}, bags in {out}/armed|disarmed/bag")
    return 0


if __name__ == "__main__":
    sys.exit(main())
