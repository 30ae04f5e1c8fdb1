"""Does the collapse impact raise friction on a contaminated floor? The film study (issue 13).

``python -m slipsole_tools.film_study [--out out/film]`` (ROS-free) takes the normal-force
histories of the plant on the demo slip (``scenarios/demo_heel_slip.yaml`` with plain Coulomb
friction, ``impact_cof_rise: 0``), disarmed and armed (valves commanded at 0.070 s, the time
the closed loop fires them in the demo, docs/graph.md), for valves with 1x (the thesis
prototype), 10x and 20x flow, and asks the film model of ``physics/film.py`` two questions:

1. **Pulse**: at a constant sliding speed (0.5 m/s), what friction impulse does each normal
   force history buy? With Coulomb friction the friction impulse is mu_k times the normal
   impulse; the film makes the apparent coefficient depend on how fast and how hard the load
   comes, so the ratio of friction to normal impulse says whether a hard, fast load is
   worth more than a slow one.
2. **Slip**: the sole's horizontal motion under the step's shear demand with the film's
   friction (the same normal force, shear demand, masses and touchdown speed as the plant),
   armed vs disarmed: slide distance, peak speed, friction impulse.

The horizontal harness is the plant's own equation on the demo slip, (m1 + m2) dv/dt =
fx1(t) + F_f, which holds while the foot-on-sole surface A stays stuck (measured: it slips
for at most 12 of 1580 samples, ~5 ms, armed) and because the film (um) does not change the
vertical motion (mm): the normal force history is the plant's whatever the floor's friction.
It is checked against the plant with Coulomb friction (``validation`` in the report). The
film state is advanced with backward Euler (the squeeze is stiff in deep asperity contact),
the motion with the plant's stick test (stuck while |fx1| <= the static capacity).

Writes ``film_study.json`` (every number), ``film_study.md`` (its tables) and the figures
``film_study.png`` (slide and peak speed per contaminant, footwear and valve flow) and
``film_study_timeline.png`` (normal force, fluid share and coefficient over two slips).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from pathlib import Path

import numpy as np
from numba import njit

from slipsole_sim import floors as FL
from slipsole_sim.physics import film as F

VALVE_COMMAND_TIME = 0.070  # s, the closed loop's command on the demo slip (docs/graph.md)
FLOWS = (1.0, 10.0, 20.0)  # valve flow multipliers: thesis prototype, demo, bags/slip_stopped
CONTAMINANTS = ("water", "soapy_water", "glycerol_90", "vegetable_oil", "motor_oil")
FOOTWEARS = ("treaded", "worn")
SURFACE = "vinyl"
DT = 2e-5  # s, harness step (the plant records every 0.2 ms)
EPS = 1e-4  # m/s, stiction threshold (the plant's default)
PULSE_SPEED = 0.5  # m/s


# ------------------------------------------------------------------ plant histories
def plant_histories(flows=FLOWS, command_time=VALVE_COMMAND_TIME) -> dict:
    """Normal force, shear demand and Coulomb motion of the plant on the demo slip (rise 0)."""
    from slipsole_sim import gait
    from slipsole_sim.plant import simulate
    from slipsole_sim.scenarios import load_scenario, package_share

    sc = load_scenario(package_share("scenarios", "demo_heel_slip.yaml"))
    base = copy.deepcopy(sc.setup)
    base.params.ground_friction.impact_cof_rise = 0.0
    base.params.floor.contaminant = "dry"  # the harness brings the film: the plant's Coulomb
    base.params.integrator.record_interval = base.params.integrator.dt
    runs = {}
    cases = [("disarmed", None)] + [(f"armed_{f:g}x", f) for f in flows]
    onset = None
    for name, flow in cases:
        s = copy.deepcopy(base)
        if flow is not None:
            s.params.valves.flow_multiplier = flow
            s.valve_events = [(command_time, 0b1111, True)]
        r = simulate(s)
        if onset is None:
            onset = float(gait.annotate_truth(r, s)["onset_time"])
        runs[name] = {
            k: np.asarray(r[k], float)
            for k in (
                "t",
                "normal_ground",
                "ext_fx1",
                "vx2",
                "x2",
                "friction_ground",
                "locked_inner",
            )
        }
        runs[name]["flow"] = flow
    p = base.params
    return {
        "runs": runs,
        "mass": p.masses.m1 + p.masses.m2,
        "v0": float(runs["disarmed"]["vx2"][0]),
        "mu_s": p.ground_friction.mu_s,
        "mu_k": p.ground_friction.mu_k,
        "onset": onset,
        "command_time": command_time,
    }


# ------------------------------------------------------------------ the harness
@njit(cache=True)
def _interp(tt, yy, t):
    n = tt.shape[0]
    if t <= tt[0]:
        return yy[0]
    if t >= tt[n - 1]:
        return yy[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tt[mid] <= t:
            lo = mid
        else:
            hi = mid
    a = (t - tt[lo]) / (tt[hi] - tt[lo])
    return yy[lo] * (1.0 - a) + yy[hi] * a


@njit(cache=True)
def run_harness(
    tt, nn, ff, mass, v0, fp, film_on, mu_s, mu_k, dt, t_end, eps, prescribed_v, rec_every
):
    """Sole on the floor under normal force nn(t) and shear demand ff(t) (tables at tt).

    film_on: friction from the film model (fp), else Coulomb with mu_s, mu_k. prescribed_v >= 0:
    the sole slides at that speed throughout (the pulse question), else it moves under
    (m1 + m2) dv/dt = ff + F_f with the stick test. Returns rows (t, x, v, N, F_f, d, h,
    fluid share) every rec_every steps.
    """
    n_steps = int(t_end / dt + 0.5)
    out = np.zeros((n_steps // rec_every + 1, 8))
    x = 0.0
    v = v0 if prescribed_v < 0.0 else prescribed_v
    locked = False
    d = F.supply_separation(fp) if film_on else 0.0
    row = 0
    for k in range(n_steps + 1):
        t = k * dt
        load = _interp(tt, nn, t)
        load = max(load, 0.0)
        fx = _interp(tt, ff, t) if prescribed_v < 0.0 else 0.0
        if film_on:
            d = F.film_implicit_step(d, load, v, fp, dt if k > 0 else 0.0)
            cap = F.static_friction_capacity(d, load, fp)
            fk = F.mixed_friction_force(d, load, v, fp)
        else:
            cap = mu_s * load
            fk = mu_k * load
        if prescribed_v >= 0.0:
            fric = -fk if v > 0.0 else 0.0
        else:
            if locked or abs(v) <= eps:
                if abs(fx) <= cap:
                    locked = True
                    v = 0.0
                    fric = -fx
                else:
                    locked = False
                    fric = -fk * (1.0 if fx > 0.0 else -1.0)
            else:
                fric = -fk * (1.0 if v > 0.0 else -1.0)
        if k % rec_every == 0 and row < out.shape[0]:
            out[row, 0] = t
            out[row, 1] = x
            out[row, 2] = v
            out[row, 3] = load
            out[row, 4] = fric
            out[row, 5] = d
            out[row, 6] = F.film_thickness(d, fp) if film_on else 0.0
            out[row, 7] = F.film_load_share(d, load, fp) if film_on else 0.0
            row += 1
        if prescribed_v >= 0.0:
            x += v * dt
            continue
        if locked:
            continue
        vn = v + (fx + fric) / mass * dt
        if v != 0.0 and vn * v < 0.0:  # sliding direction reversed: stick test next step
            vn = 0.0
        x += 0.5 * (v + vn) * dt
        v = vn
    return out[:row]


# ------------------------------------------------------------------ measures
def slide_measures(o, onset) -> dict:
    """Forward slide from the onset to the first stop or turn back (as the demo measures it)."""
    t, x, v, N, f = o[:, 0], o[:, 1], o[:, 2], o[:, 3], o[:, 4]
    i0 = int(np.searchsorted(t, onset))
    back = np.flatnonzero(v[i0:] <= 0.0)
    i1 = i0 + (int(back[0]) if back.size else len(v) - 1 - i0)
    w = slice(i0, i1 + 1)
    dt = np.diff(t[w]) if i1 > i0 else np.array([0.0])
    imp_f = float(np.sum(0.5 * (np.abs(f[w][1:]) + np.abs(f[w][:-1])) * dt)) if i1 > i0 else 0.0
    imp_n = float(np.sum(0.5 * (N[w][1:] + N[w][:-1]) * dt)) if i1 > i0 else 0.0
    peak = float(np.max(v[w]))
    fast = np.flatnonzero(v[i0:] >= 0.5)
    return {
        "slide_m": float(x[i1] - x[i0]),
        "peak_speed_mps": peak,
        "stop_time_s": float(t[i1]),
        "stopped": bool(back.size),
        "friction_impulse_Ns": imp_f,
        "normal_impulse_Ns": imp_n,
        "apparent_cof": imp_f / imp_n if imp_n > 0 else math.nan,
        "time_to_0p5_s": float(t[i0 + fast[0]] - onset) if fast.size else None,
        "dangerous": bool(peak > 0.5 or x[i1] - x[i0] > 0.10),
    }


def window_impulses(o, t0, t1) -> dict:
    t = o[:, 0]
    w = (t >= t0) & (t <= t1)
    tw, f, N = t[w], np.abs(o[w, 4]), o[w, 3]
    i_f = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(tw)))
    i_n = float(np.sum(0.5 * (N[1:] + N[:-1]) * np.diff(tw)))
    return {
        "friction_impulse_Ns": i_f,
        "normal_impulse_Ns": i_n,
        "apparent_cof": i_f / i_n if i_n > 0 else math.nan,
        "peak_normal_N": float(N.max()) if N.size else 0.0,
        "mean_fluid_share": float(np.mean(o[w, 7])) if N.size else 0.0,
    }


def squeeze_out_time(o, share=0.1, after=0.0):
    """First time the contaminant carries less than ``share`` of the load (after touchdown)."""
    t = o[:, 0]
    ok = np.flatnonzero((t > after) & (o[:, 3] > 50.0) & (o[:, 7] < share))
    return float(t[ok[0]]) if ok.size else None


# ------------------------------------------------------------------ the study
def study(
    hist=None, contaminants=CONTAMINANTS, footwears=FOOTWEARS, surface=SURFACE, model=None, dt=DT
) -> dict:
    hist = hist if hist is not None else plant_histories()
    runs = hist["runs"]
    mass, v0, onset, tc = hist["mass"], hist["v0"], hist["onset"], hist["command_time"]
    t_end = float(min(r["t"][-1] for r in runs.values()))
    rec = 10
    res = {
        "mass_kg": mass,
        "touchdown_speed_mps": v0,
        "onset_s": onset,
        "command_time_s": tc,
        "surface": surface,
        "dt_s": dt,
        "cases": {},
        "validation": {},
    }
    # validation: the harness with the plant's Coulomb friction against the plant itself
    for name, r in runs.items():
        tt, nn, ff = r["t"], r["normal_ground"], r["ext_fx1"]
        o = run_harness(
            tt,
            nn,
            ff,
            mass,
            v0,
            np.zeros(F.N_FILM_PARAMS),
            False,
            hist["mu_s"],
            hist["mu_k"],
            dt,
            t_end,
            EPS,
            -1.0,
            rec,
        )
        vp = np.interp(o[:, 0], r["t"], r["vx2"])
        xp = np.interp(o[:, 0], r["t"], r["x2"])
        res["validation"][name] = {
            "max_speed_error_mps": float(np.max(np.abs(o[:, 2] - vp))),
            "max_position_error_m": float(np.max(np.abs(o[:, 1] - xp))),
            "harness": slide_measures(o, onset),
            "plant_inner_surface_slipping_samples": int(np.sum(r["locked_inner"] < 0.5)),
        }
    for fw in footwears:
        for c in contaminants:
            fp = FL.film_parameters(c, surface, fw, model)
            key = f"{c}/{fw}"
            case = {
                "steady_cof_400N_0p5mps": float(F.mixed_friction_coefficient(400.0, 0.5, fp)),
                "runs": {},
            }
            for name, r in runs.items():
                tt, nn, ff = r["t"], r["normal_ground"], r["ext_fx1"]
                pulse = run_harness(
                    tt, nn, ff, mass, v0, fp, True, 0.0, 0.0, dt, t_end, EPS, PULSE_SPEED, rec
                )
                slip = run_harness(
                    tt, nn, ff, mass, v0, fp, True, 0.0, 0.0, dt, t_end, EPS, -1.0, rec
                )
                entry = {
                    "pulse_window": window_impulses(pulse, tc, tc + 0.2),
                    "pulse_squeeze_out_s": squeeze_out_time(pulse),
                    "slip": slide_measures(slip, onset),
                    "slip_window": window_impulses(slip, tc, tc + 0.2),
                    "slip_squeeze_out_s": squeeze_out_time(slip),
                }
                case["runs"][name] = entry
            case["curves"] = {
                "disarmed": _curve(
                    run_harness(
                        runs["disarmed"]["t"],
                        runs["disarmed"]["normal_ground"],
                        runs["disarmed"]["ext_fx1"],
                        mass,
                        v0,
                        fp,
                        True,
                        0.0,
                        0.0,
                        dt,
                        t_end,
                        EPS,
                        -1.0,
                        rec,
                    )
                )
            }
            res["cases"][key] = case
    return res


def _curve(o, every=5):
    return {
        "t": o[::every, 0].tolist(),
        "v": o[::every, 2].tolist(),
        "N": o[::every, 3].tolist(),
        "h": o[::every, 6].tolist(),
        "fluid_share": o[::every, 7].tolist(),
    }


SENSITIVITY_CASES = (("vegetable_oil", "worn"), ("glycerol_90", "worn"), ("glycerol_90", "treaded"))


def sensitivity(hist, cases=SENSITIVITY_CASES, dt=DT) -> dict:
    """Key cases under the model's uncertain choices (docs/friction.md): slide armed 10x vs disarmed."""
    base = FL.FilmModel()
    variants = {
        "baseline": (base, {}),
        "pressure_exponent_1/3": (FL.FilmModel(pressure_exponent=1.0 / 3.0), {}),
        "channel_depth_0.25": (FL.FilmModel(channel_depth=0.25), {}),
        "channel_depth_1.0": (FL.FilmModel(channel_depth=1.0), {}),
        "no_flow_factor": (FL.FilmModel(flow_factor=False), {}),
        "drainage_length_x0.5": (base, {"drainage_length": 0.5}),
        "drainage_length_x2": (base, {"drainage_length": 2.0}),
        "inclination_0.25deg": (base, {"inclination": math.radians(0.25)}),
        "inclination_1deg": (base, {"inclination": math.radians(1.0)}),
        "quarry_tile": (base, {"surface": "quarry_tile"}),
    }
    runs = hist["runs"]
    t_end = float(min(r["t"][-1] for r in runs.values()))
    out = {}
    for c, fw in cases:
        rows = {}
        for name, (m, change) in variants.items():
            w = copy.deepcopy(FL.FOOTWEAR[fw])
            if "drainage_length" in change:
                w.drainage_length *= change["drainage_length"]
            if "inclination" in change:
                if w.inclination == 0.0:
                    continue  # flat treaded blocks have no wedge to vary
                w.inclination = change["inclination"]
            fp = FL.film_parameters(c, change.get("surface", SURFACE), w, m)
            row = {}
            for run in ("disarmed", "armed_10x"):
                r = runs[run]
                o = run_harness(
                    r["t"],
                    r["normal_ground"],
                    r["ext_fx1"],
                    hist["mass"],
                    hist["v0"],
                    fp,
                    True,
                    0.0,
                    0.0,
                    dt,
                    t_end,
                    EPS,
                    -1.0,
                    10,
                )
                row[run] = slide_measures(o, hist["onset"])
            rows[name] = row
        out[f"{c}/{fw}"] = rows
    return out


# ------------------------------------------------------------------ report
def markdown(res, sens) -> str:
    lines = [
        "# Film study (python -m slipsole_tools.film_study)",
        "",
        (
            f"Demo slip, floor `{res['surface']}`, valves commanded at {res['command_time_s']} s, "
            f"slide measured from the onset {res['onset_s']:.4f} s to the first stop or turn back."
        ),
        "",
        "## Harness vs plant (Coulomb, the plant's mu_s/mu_k)",
        "",
        "| run | max speed error [m/s] | max position error [mm] | slide [cm] | peak [m/s] |",
        "|---|---|---|---|---|",
    ]
    for name, v in res["validation"].items():
        lines.append(
            f"| {name} | {v['max_speed_error_mps']:.4f} | {1e3 * v['max_position_error_m']:.2f} | "
            f"{100 * v['harness']['slide_m']:.1f} | {v['harness']['peak_speed_mps']:.3f} |"
        )
    lines += [
        "",
        (
            "## Pulse: friction / normal impulse over 200 ms from the valve command, sliding "
            "at 0.5 m/s"
        ),
        "",
        "| contaminant / footwear | steady COF (400 N) | disarmed | armed 1x | armed 10x | armed 20x |",
        "|---|---|---|---|---|---|",
    ]
    names = ["disarmed"] + [f"armed_{f:g}x" for f in FLOWS]
    for key, c in res["cases"].items():
        cells = [f"{c['runs'][n]['pulse_window']['apparent_cof']:.3f}" for n in names]
        lines.append(f"| {key} | {c['steady_cof_400N_0p5mps']:.3f} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Slip: slide [cm] / peak speed [m/s] (friction / normal impulse over the slide)",
        "",
        "| contaminant / footwear | disarmed | armed 1x | armed 10x | armed 20x |",
        "|---|---|---|---|---|",
    ]
    for key, c in res["cases"].items():
        cells = []
        for n in names:
            m = c["runs"][n]["slip"]
            cells.append(
                f"{100 * m['slide_m']:.1f} / {m['peak_speed_mps']:.2f} ({m['apparent_cof']:.3f})"
            )
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    lines += [
        "",
        (
            "## Squeeze-out: first time after heel strike the contaminant carries < 10 % of "
            "the load (disarmed slip; '-': never within the stance)"
        ),
        "",
        (
            "| contaminant / footwear | squeeze-out [ms] | fluid share in the 200 ms after the "
            "command, disarmed / armed 10x |"
        ),
        "|---|---|---|",
    ]
    for key, c in res["cases"].items():
        t = c["runs"]["disarmed"]["slip_squeeze_out_s"]
        a = c["runs"]["disarmed"]["pulse_window"]["mean_fluid_share"]
        b = c["runs"]["armed_10x"]["pulse_window"]["mean_fluid_share"]
        lines.append(f"| {key} | {'-' if t is None else f'{1e3 * t:.1f}'} | {a:.2f} / {b:.2f} |")
    for case, rows in sens.items():
        lines += [
            "",
            f"## Sensitivity ({case}): slide [cm] / peak [m/s]",
            "",
            "| variant | disarmed | armed 10x |",
            "|---|---|---|",
        ]
        for name, row in rows.items():
            lines.append(
                f"| {name} | {100 * row['disarmed']['slide_m']:.1f} / "
                f"{row['disarmed']['peak_speed_mps']:.2f} | "
                f"{100 * row['armed_10x']['slide_m']:.1f} / "
                f"{row['armed_10x']['peak_speed_mps']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def figure(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["disarmed"] + [f"armed_{f:g}x" for f in FLOWS]
    keys = list(res["cases"])
    fig, ax = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    xs = np.arange(len(keys))
    wdt = 0.8 / len(names)
    for j, n in enumerate(names):
        d = [100 * res["cases"][k]["runs"][n]["slip"]["slide_m"] for k in keys]
        p = [res["cases"][k]["runs"][n]["slip"]["peak_speed_mps"] for k in keys]
        ax[0].bar(xs + (j - 1.5) * wdt, d, wdt, label=n)
        ax[1].bar(xs + (j - 1.5) * wdt, p, wdt, label=n)
    ax[0].axhline(10, color="k", lw=0.7, ls="--")
    ax[1].axhline(0.5, color="k", lw=0.7, ls="--")
    ax[0].set_ylabel("slide from onset [cm]")
    ax[1].set_ylabel("peak slip speed [m/s]")
    ax[1].set_xticks(xs, keys, rotation=30, ha="right", fontsize=8)
    ax[0].legend(fontsize=8)
    ax[0].set_title(f"demo slip on {res['surface']}: film model, armed vs disarmed per valve flow")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def timeline_figure(
    hist, path, cases=(("glycerol_90", "worn"), ("vegetable_oil", "treaded")), dt=DT
):
    """Normal force, fluid share and friction coefficient over the slip, disarmed vs armed 10x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = hist["runs"]
    t_end = float(min(r["t"][-1] for r in runs.values()))
    fig, ax = plt.subplots(3, len(cases), figsize=(12, 8), sharex=True, squeeze=False)
    for j, (c, fw) in enumerate(cases):
        fp = FL.film_parameters(c, SURFACE, fw)
        for run, style in (("disarmed", "--"), ("armed_10x", "-")):
            r = runs[run]
            o = run_harness(
                r["t"],
                r["normal_ground"],
                r["ext_fx1"],
                hist["mass"],
                hist["v0"],
                fp,
                True,
                0.0,
                0.0,
                dt,
                t_end,
                EPS,
                -1.0,
                10,
            )
            ax[0, j].plot(o[:, 0], o[:, 3], style, label=run)
            ax[1, j].plot(o[:, 0], o[:, 7], style, label=run)
            cof = np.where(o[:, 3] > 50.0, np.abs(o[:, 4]) / np.maximum(o[:, 3], 1.0), np.nan)
            ax[2, j].plot(o[:, 0], cof, style, label=run)
        ax[0, j].set_title(f"{c} / {fw} on {SURFACE}")
        ax[0, j].set_ylabel("normal force [N]")
        ax[1, j].set_ylabel("fluid's share of the load")
        ax[2, j].set_ylabel("|friction| / normal")
        ax[2, j].set_xlabel("time from heel strike [s]")
        ax[0, j].axvline(hist["command_time"], color="r", lw=0.7)
        ax[0, j].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/film")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    hist = plant_histories()
    res = study(hist)
    sens = sensitivity(hist)
    res["sensitivity"] = sens
    res["wall_seconds"] = time.perf_counter() - t0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "film_study.json").write_text(json.dumps(res, indent=1))
    md = markdown(res, sens)
    (out / "film_study.md").write_text(md)
    figure(res, out / "film_study.png")
    timeline_figure(hist, out / "film_study_timeline.png")
    print(md)
    print(
        f"wrote {out}/film_study.{{json,md,png}}, film_study_timeline.png in "
        f"{res['wall_seconds']:.1f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
