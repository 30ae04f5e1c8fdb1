"""The task functions of ``campaign`` (ROS-free: plant, sensors, detector and controller cores).

A campaign kind is a task generator plus a task function. The generator turns a spec (plain
numbers and lists) into a list of task dicts, each carrying its own seed (a numpy
``SeedSequence`` entropy and spawn key), so that a task's rows depend on the task alone and
never on which worker runs it, when, or next to what. The task function turns one task into
result rows (dicts of plain floats, ints, bools and strings; the column types are declared in
the kind's ``columns``).

Kinds:

* ``detector``: the batch gait-step evaluation of ``detector_eval``: one stance per task on
  the contaminated (``slip``) or the dry (``normal``) floor: plant, every sensor, the slip
  detector core and the valve controller's firing rule; truth (``gait.annotate_truth``) for
  scoring only.
* ``calibration``: the calibration benchmark (``calibrate_bench``): one task per case
  (a hidden catalogue effect, none, or a change outside the catalogue, on its rig) x noise
  scale x seed: the measured run and its held-out run generated with the effect hidden, the
  whole workflow on them (one fitting process per task: the workers are the parallelism),
  the verdict scored against the truth.
* ``design``: one drawn slip per task under one wearer mass and bladder height, run disarmed
  once and armed for every valve flow multiplier x detection latency: the valves open
  ``latency`` after the true slip onset (an idealised detector with that latency) and the
  plant does the rest (valve dynamics, deflation, impact). The sole is the demo's; its
  ``impact_cof_rise`` (the unmeasured COF rise under impact, docs/friction.md) can be set
  (0: plain Coulomb friction).
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import replace

import numpy as np

from slipsole_detector.detector import DetectorConfig, SlipDetector, run_batch
from slipsole_detector.impulse import slip_severity
from slipsole_sim import gait
from slipsole_sim.params import SoleParams
from slipsole_sim.plant import ALL_BLADDERS, Plant
from slipsole_sim.scenarios import load_scenario, package_share
from slipsole_sim.sensors import SensorSuite
from slipsole_valves.controller import ControllerConfig, ValveController

from .detector_eval import detector_inputs


class SpecError(ValueError):
    """A campaign spec or task the runner cannot use (unknown kind, field or value)."""


def task_rng(task: dict, stream: int = 0) -> np.random.Generator:
    """The task's own generator: SeedSequence(seed, spawn_key=(key, stream))."""
    ss = np.random.SeedSequence(int(task["seed"]), spawn_key=(int(task["seed_key"]), stream))
    return np.random.default_rng(ss)


def task_int_seed(task: dict, stream: int) -> int:
    """A 32-bit integer seed for APIs that take one (the sensor bank), from the task's seed."""
    ss = np.random.SeedSequence(int(task["seed"]), spawn_key=(int(task["seed_key"]), stream))
    return int(ss.generate_state(1)[0])


def _check_spec(spec: dict, defaults: dict, kind: str) -> dict:
    unknown = sorted(set(spec) - set(defaults))
    if unknown:
        raise SpecError(
            f"campaign {kind}: unknown field(s) {', '.join(unknown)}; expected some of "
            f"{', '.join(sorted(defaults))}"
        )
    out = copy.deepcopy(defaults)
    out.update(spec)
    return out


def _count(spec, name, kind):
    v = spec[name]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise SpecError(f"campaign {kind}: {name} must be a non-negative integer, got {v!r}")
    return v


def _levels(spec, name, kind, lo=None):
    v = spec[name]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, (list, tuple)) or not v:
        raise SpecError(f"campaign {kind}: {name} must be a non-empty list of numbers, got {v!r}")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise SpecError(f"campaign {kind}: {name} holds {x!r}, not a finite number")
        if lo is not None and x <= lo:
            raise SpecError(f"campaign {kind}: {name} holds {x!r}; each must be > {lo}")
        out.append(float(x))
    return out


# ---------------------------------------------------------------------------- detector
DETECTOR_DEFAULTS = {"n_slips": 20, "n_normal": 100}


def detector_tasks(spec: dict, seed: int) -> list[dict]:
    """n_slips contaminated-floor steps, then n_normal dry-floor steps; seed key = task index."""
    s = _check_spec(spec, DETECTOR_DEFAULTS, "detector")
    n_s, n_n = _count(s, "n_slips", "detector"), _count(s, "n_normal", "detector")
    labels = ["slip"] * n_s + ["normal"] * n_n
    return [{"task": i, "seed": seed, "seed_key": i, "label": lab} for i, lab in enumerate(labels)]


def _controller_fires(out: dict, body_mass: float) -> float:
    """Time the valve controller core (armed) first commands the valves open, NaN if never.

    The controller is fed the detector's estimates from the first declared slip on: before
    that it only accepts states (its watchdog starts with the first one), so the outcome is
    the same as feeding every estimate, at a fraction of the calls.
    """
    slipping = out["slipping"] > 0.5
    idx = np.flatnonzero(slipping)
    if not idx.size:
        return math.nan
    ctl = ValveController(ControllerConfig(body_mass=body_mass, armed_on_start=True))
    st, conf, stance = out["stamp"], out["confidence"], out["in_stance"]
    force, vel, dist = out["estimated_normal_force"], out["slip_velocity"], out["slip_distance"]
    for i in range(int(idx[0]), len(st)):
        cmd = ctl.on_slip_state(
            float(st[i]),
            bool(slipping[i]),
            float(conf[i]),
            bool(stance[i] > 0.5),
            float(force[i]),
            float(vel[i]),
            "sole_link",
            float(st[i]),
            slip_distance=float(dist[i]),
        )
        if cmd is not None and cmd.open:
            return float(st[i])
    return math.nan


_GAIT = None
_SOLE = None
_SUITE = None
# the lab instruments and the streams the detector does not read: not sampled (each sensor
# draws from its own noise stream, so the detector's inputs are the same without them)
NOT_DETECTOR_INPUTS = ("wrench", "pressure", "force_plate", "load_cell")


def _defaults():
    global _GAIT, _SOLE, _SUITE
    if _GAIT is None:
        _GAIT = gait.GaitParams().validate("gait")
        _SOLE = SoleParams()
        suite = SensorSuite()
        for name in NOT_DETECTOR_INPUTS:
            getattr(suite, name).enabled = False
        _SUITE = suite.validate()
    return _GAIT, _SOLE


def detector_step(task: dict) -> list[dict]:
    """One gait step through plant, sensors, detector and controller: one row."""
    g, sole = _defaults()
    floor = "contaminated" if task["label"] == "slip" else "dry"
    setup = gait.build_gait_setup(
        g, sole, task_rng(task), floor=floor, meta={"step_index": task["task"]}
    )
    r = Plant(setup).run()
    truth = gait.annotate_truth(r, setup)
    inp = detector_inputs(r, setup, suite=_SUITE, seed=task_int_seed(task, 1))
    mass = float(setup.meta["body_mass"])
    out = run_batch(SlipDetector(DetectorConfig(body_mass=mass)), **inp)
    det = np.flatnonzero(out["slipping"] > 0.5)
    t_det = float(out["stamp"][det[0]]) if det.size else math.nan
    t_fire = _controller_fires(out, mass)
    onset = float(truth["onset_time"])
    return [
        {
            "task": int(task["task"]),
            "label": task["label"],
            "truth_slip": bool(truth["slip"]),
            "truth_dangerous": bool(truth["dangerous"]),
            "onset_s": onset,
            "t_05_s": float(truth["t_05"]),
            "peak_speed_mps": float(truth["peak_speed"]),
            "slip_distance_m": float(truth["slip_distance"]),
            "declared": bool(det.size),
            "t_declared_s": t_det,
            "latency_s": t_det - onset if det.size else math.nan,
            "fired": bool(math.isfinite(t_fire)),
            "t_fired_s": t_fire,
            "body_mass_kg": mass,
            "mu_s": float(setup.meta["mu_s"]),
            "mu_k": float(setup.meta["mu_k"]),
            "stance_s": float(setup.duration),
        }
    ]


DETECTOR_COLUMNS = {
    "task": "int64",
    "label": "string",
    "truth_slip": "bool",
    "truth_dangerous": "bool",
    "onset_s": "float64",
    "t_05_s": "float64",
    "peak_speed_mps": "float64",
    "slip_distance_m": "float64",
    "declared": "bool",
    "t_declared_s": "float64",
    "latency_s": "float64",
    "fired": "bool",
    "t_fired_s": "float64",
    "body_mass_kg": "float64",
    "mu_s": "float64",
    "mu_k": "float64",
    "stance_s": "float64",
}


# ---------------------------------------------------------------------------- design
DESIGN_SCENARIO = "demo_heel_slip.yaml"
DESIGN_DEFAULTS = {
    "n_slips": 10,
    "flow_multipliers": [1.0, 10.0],
    "latencies_s": [0.02, 0.06],
    "masses_kg": [70.0],
    "bladder_heights_m": [None],  # None: the scenario sole's own height
    "impact_cof_rise": None,  # None: the scenario sole's own (the demo's 0.1, docs/friction.md)
}


def _heights(spec):
    v = spec["bladder_heights_m"]
    if v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)):
        v = [v]
    if not isinstance(v, (list, tuple)) or not v:
        raise SpecError(f"campaign design: bladder_heights_m must be a non-empty list, got {v!r}")
    sole = load_scenario(package_share("scenarios", DESIGN_SCENARIO)).setup.params
    out = []
    for x in v:
        if x is None:
            out.append(float(sole.geometry.bladder_height))
        elif isinstance(x, bool) or not isinstance(x, (int, float)) or not 0.0 < x < 1.0:
            raise SpecError(f"campaign design: bladder_heights_m holds {x!r}, not a height in m")
        else:
            out.append(float(x))
    return out


def design_tasks(spec: dict, seed: int) -> list[dict]:
    """One task per (wearer mass, bladder height, slip i); seed key = the slip index i.

    Every mass and height sees the same n_slips draws (the mass is fixed, so it consumes no
    random numbers and the other draws stay in step): the factors are compared on paired
    slips.
    """
    s = _check_spec(spec, DESIGN_DEFAULTS, "design")
    n = _count(s, "n_slips", "design")
    flows = _levels(s, "flow_multipliers", "design", lo=0.0)
    lats = _levels(s, "latencies_s", "design", lo=-1e-12)
    masses = _levels(s, "masses_kg", "design", lo=0.0)
    heights = _heights(s)
    rise = s["impact_cof_rise"]
    if rise is not None and (
        isinstance(rise, bool) or not isinstance(rise, (int, float)) or not 0.0 <= rise < 1.0
    ):
        raise SpecError(f"campaign design: impact_cof_rise must be null or in [0, 1), got {rise!r}")
    tasks = []
    for mass, height in itertools.product(masses, heights):
        for i in range(n):
            tasks.append(
                {
                    "task": len(tasks),
                    "seed": seed,
                    "seed_key": i,
                    "slip": i,
                    "body_mass_kg": mass,
                    "bladder_height_m": height,
                    "flow_multipliers": flows,
                    "latencies_s": lats,
                    "impact_cof_rise": None if rise is None else float(rise),
                }
            )
    return tasks


_DESIGN_SOLE = None


def design_sole() -> SoleParams:
    """The demo scenario's sole (10x valves, impact COF rise), read once per process."""
    global _DESIGN_SOLE
    if _DESIGN_SOLE is None:
        _DESIGN_SOLE = load_scenario(package_share("scenarios", DESIGN_SCENARIO)).setup.params
    return _DESIGN_SOLE


def slide_after(t, v, x, onset: float) -> tuple[float, float]:
    """Peak forward speed after ``onset`` and the forward slide from it until the sole first
    stops or turns back (as the demo measures both runs)."""
    i0 = int(np.searchsorted(t, onset))
    if i0 >= len(t):
        return math.nan, 0.0
    back = np.flatnonzero(v[i0:] <= 0.0)
    i1 = i0 + (int(back[0]) if back.size else len(v) - 1 - i0)
    return float(np.max(v[i0:])), max(0.0, float(x[i1] - x[i0]))


def design_slip(task: dict) -> list[dict]:
    """One slip disarmed, then armed for every flow x latency: one row per armed variant."""
    g, _ = _defaults()
    m = task["body_mass_kg"]
    gp = replace(g, body_mass=(m, m), floor="contaminated")
    sole = copy.deepcopy(design_sole())
    sole.geometry.bladder_height = task["bladder_height_m"]
    if task.get("impact_cof_rise") is not None:
        sole.ground_friction.impact_cof_rise = task["impact_cof_rise"]
    sole.validate("sole")
    setup = gait.build_gait_setup(gp, sole, task_rng(task), floor="contaminated")
    r0 = Plant(setup).run()
    truth = gait.annotate_truth(r0, setup)
    onset = float(truth["onset_time"])
    base = {
        "task": int(task["task"]),
        "slip": int(task["slip"]),
        "body_mass_kg": float(m),
        "bladder_height_m": float(task["bladder_height_m"]),
        "mu_s": float(setup.meta["mu_s"]),
        "mu_k": float(setup.meta["mu_k"]),
        "truth_slip": bool(truth["slip"]),
        "truth_dangerous": bool(truth["dangerous"]),
        "onset_s": onset,
    }
    if math.isfinite(onset):
        v0, d0 = slide_after(r0["t"], r0["vx2"], r0["x2"], onset)
    else:
        v0, d0 = math.nan, math.nan
    sev0 = slip_severity(v0, d0) if math.isfinite(onset) else None
    base.update(
        {
            "disarmed_peak_speed_mps": v0,
            "disarmed_slide_m": d0,
            "disarmed_dangerous": bool(sev0.dangerous) if sev0 else False,
        }
    )
    rows = []
    for flow, lat in itertools.product(task["flow_multipliers"], task["latencies_s"]):
        row = dict(base, flow_multiplier=float(flow), latency_s=float(lat))
        if not math.isfinite(onset) or onset + lat >= setup.duration:
            row.update(
                armed_peak_speed_mps=v0,
                armed_slide_m=d0,
                armed_dangerous=row["disarmed_dangerous"],
                fired=False,
            )
            rows.append(row)
            continue
        p = copy.deepcopy(setup.params)
        p.valves.flow_multiplier = float(flow)
        armed = replace(setup, params=p, valve_events=[(onset + lat, ALL_BLADDERS, True)])
        r1 = Plant(armed).run()
        v1, d1 = slide_after(r1["t"], r1["vx2"], r1["x2"], onset)
        row.update(
            armed_peak_speed_mps=v1,
            armed_slide_m=d1,
            armed_dangerous=bool(slip_severity(v1, d1).dangerous),
            fired=True,
        )
        rows.append(row)
    return rows


DESIGN_COLUMNS = {
    "task": "int64",
    "slip": "int64",
    "body_mass_kg": "float64",
    "bladder_height_m": "float64",
    "mu_s": "float64",
    "mu_k": "float64",
    "truth_slip": "bool",
    "truth_dangerous": "bool",
    "onset_s": "float64",
    "disarmed_peak_speed_mps": "float64",
    "disarmed_slide_m": "float64",
    "disarmed_dangerous": "bool",
    "flow_multiplier": "float64",
    "latency_s": "float64",
    "armed_peak_speed_mps": "float64",
    "armed_slide_m": "float64",
    "armed_dangerous": "bool",
    "fired": "bool",
}


# ---------------------------------------------------------------------------- calibration
CALIBRATION_DEFAULTS = {"cases": None, "seeds": 3, "noise_scales": [0.5, 1.0, 2.0]}
CALIBRATION_COLUMNS = {
    "task": "int64",
    "case": "string",
    "label": "string",
    "rig": "string",
    "seed": "int64",
    "noise_scale": "float64",
    "verdict": "string",
    "named": "string",
    "named_right": "bool",
    "gap_over_noise": "float64",
    "parameter_error_max": "float64",
    "holdout_ratio_measurement": "float64",
    "seconds": "float64",
}


def _calibration_cases() -> dict:
    from .calibrate_bench import CASES, case_id

    return {case_id(label, doc, out): (label, doc, eff, out) for label, doc, eff, out in CASES}


def calibration_tasks(spec: dict, seed: int) -> list[dict]:
    """cases (ids, default all of calibrate_bench.CASES) x noise_scales x seeds: the run's
    seed is seed * 1000 + k (k < seeds; its held-out run + 1000), the same on any worker."""
    s = _check_spec(spec, CALIBRATION_DEFAULTS, "calibration")
    known = _calibration_cases()
    cases = list(known) if s["cases"] is None else s["cases"]
    if not isinstance(cases, list) or not cases:
        raise SpecError(f"campaign calibration: cases must be a non-empty list, got {cases!r}")
    unknown = [c for c in cases if c not in known]
    if unknown:
        raise SpecError(
            f"campaign calibration: unknown case(s) {', '.join(map(str, unknown))}; "
            f"expected some of {', '.join(known)}"
        )
    n = _count(s, "seeds", "calibration")
    scales = _levels(s, "noise_scales", "calibration", lo=0.0)
    grid = itertools.product(cases, scales, range(n))
    return [
        {"task": i, "case": c, "noise_scale": float(ns), "seed": seed * 1000 + k}
        for i, (c, ns, k) in enumerate(grid)
    ]


def calibration_run(task: dict) -> list[dict]:
    """One benchmark run (calibrate_bench.bench_row, one fitting process) as a campaign row."""
    from .calibrate_bench import bench_row

    label, doc, effects, outside = _calibration_cases()[task["case"]]
    r = bench_row(label, doc, effects, outside, task["seed"], task["noise_scale"], workers=1)
    errs = list((r.get("parameter_error") or {}).values())
    hm = r.get("holdout_ratio_measurement")
    return [
        {
            "task": task["task"],
            "case": task["case"],
            "label": label,
            "rig": r["rig"],
            "seed": task["seed"],
            "noise_scale": task["noise_scale"],
            "verdict": r["verdict"],
            "named": r["named"],
            "named_right": r["named"] == label if effects else r["verdict"] != "explained",
            "gap_over_noise": float(r.get("gap_over_noise", math.nan)),
            "parameter_error_max": max(errs) if errs else math.nan,
            "holdout_ratio_measurement": math.nan if hm is None else float(hm),
            "seconds": r["seconds"],
        }
    ]


# ---------------------------------------------------------------------------- registry
KINDS = {
    "detector": {
        "tasks": detector_tasks,
        "run": detector_step,
        "columns": DETECTOR_COLUMNS,
        "defaults": DETECTOR_DEFAULTS,
    },
    "calibration": {
        "tasks": calibration_tasks,
        "run": calibration_run,
        "columns": CALIBRATION_COLUMNS,
        "defaults": CALIBRATION_DEFAULTS,
    },
    "design": {
        "tasks": design_tasks,
        "run": design_slip,
        "columns": DESIGN_COLUMNS,
        "defaults": DESIGN_DEFAULTS,
    },
}


def kind(name: str) -> dict:
    if name not in KINDS:
        raise SpecError(f"unknown campaign kind {name!r}; expected one of {', '.join(KINDS)}")
    return KINDS[name]


def run_chunk(kind_name: str, tasks: list[dict]) -> list[dict]:
    """Run tasks in order and return their rows (the function the workers execute)."""
    fn = kind(kind_name)["run"]
    rows = []
    for t in tasks:
        rows.extend(fn(t))
    return rows
