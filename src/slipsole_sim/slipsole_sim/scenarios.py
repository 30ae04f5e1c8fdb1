"""Scenario files: the thesis' slips and the rigs of chapter 4, as documented YAML.

A scenario file has one top-level mapping ``scenario`` with ``type`` naming a builder, the
common fields below, and a section named after the type with that builder's fields. The
schema is in docs/scenarios.md; every builder refuses unknown or impossible fields with a
``ParameterError`` naming the field.

Common fields: name, description, type, duration (s), seed, sole (overrides of the sole
parameters, same keys as config/sole.yaml), sole_file (a params YAML to start from), valves
(explicit events: list of {t, bladders, open}), sensors (sensor-suite overrides).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .params import ParameterError, SoleParams, load_sole_params, load_yaml, update_dataclass
from .plant import Setup

G0 = 9.80665
LB = 0.45359237  # kg per pound (mass)


# ---------------------------------------------------------------- builder parameter sets
@dataclass
class CombinedSlip:
    """Thesis ch. 3 combined model (Fig. 3.24): push both masses, let friction slow them, fire."""

    push_force: float = 0.6 * G0 * 70.5  # N, total, shared in proportion to the masses
    push_duration: float = 0.5  # s
    fire_velocity: float = 1.0  # m/s: valves open when the sole has slowed to this speed
    actuate: bool = True  # False: the non-actuated twin of the same slip (Table 3.3)
    bladders: list = field(default_factory=lambda: [0, 1, 2, 3])


@dataclass
class StandingActuation:
    """Thesis v = 0 case (Fig. 3.23): the wearer stands still and the valves open at t_fire."""

    t_fire: float = 0.2  # s (the thesis fires at 4 s after settling; we start settled)
    bladders: list = field(default_factory=lambda: [0, 1, 2, 3])


@dataclass
class StandingDeflation:
    """Ch. 4 air-model validation (Fig. 4.5): a 140 lb subject stands on the prototype."""

    subject_mass: float = 140 * LB  # kg
    t_fire: float = 0.2  # s
    bladders: list = field(default_factory=lambda: [0, 1, 2, 3])


@dataclass
class Compression:
    """Ch. 4 beam-model validation (Fig. 4.4): vertical saw-tooth displacement, holed bladders."""

    max_compression: float = 0.035  # m
    speed: float = 0.01  # m/s, quasi-static saw-tooth
    cycles: int = 1


@dataclass
class DropTest:
    """Ch. 4 simplified normal-force test (Fig. 4.8-4.11): a load dropped onto holed bladders."""

    drop_mass: float = 90 * LB  # kg (about 90 lb: 40.8 kg; thesis' eq. 4.3 implies 40.6)
    drop_height: float = 0.040  # m above the bladder top (free fall ~90 ms, Fig. 4.8)
    bladder_stiffness: float = 2000.0  # N/m, empirical (Fig. 4.4)
    contact_model: str = "flores"  # eq. 2.4 or gonthier (2.5)
    contact_stiffness: float = 1.07e6  # N/m^1.5: Hertz 4/3 E* sqrt(R), E* = 4 MPa, R = 40 mm
    foot_mass: float = 0.5  # kg, the holed bladder and sole on the force plate (M2)


@dataclass
class SlidingImpact:
    """Ch. 4 impulse test (Fig. 4.6-4.7): load dropped onto the bladders while the board slides."""

    drop_mass: float = 100 * LB  # kg
    drop_height: float = 0.040  # m
    board_speed: float = 0.05  # m/s, saw-tooth at constant speed (relative sliding)
    settle_time: float = 0.3  # s of sliding before the drop
    bladder_stiffness: float = 2000.0
    contact_model: str = "flores"
    contact_stiffness: float = 1.07e6


@dataclass
class HorizontalForce:
    """Ch. 4 simplified horizontal test (Fig. 4.14-4.15): held load plus an impulse, sliding."""

    held_load: float = 90 * LB * G0  # N, constant AFS load (region a)
    spike_peak: float = 2500.0  # N above the held load (Fig. 4.9 amplitude class)
    spike_start: float = 0.5  # s
    spike_duration: float = 0.08  # s, half-sine
    slide_speed: float = 0.05  # m/s
    plate_mass: float = 2.0  # kg, aluminium plate moved by the gantry (M1)
    sheet_mass: float = 0.05  # kg, silicone sheet stuck to the plate (M2)


@dataclass
class Block:
    """A single block on the floor (checks: sliding stop, slope, free fall, impacts)."""

    mass: float = 1.0
    velocity: float = 0.0  # m/s along x
    height: float = 0.0  # m of free fall before touching the floor
    vertical_velocity: float = 0.0


BUILDERS: dict[str, tuple] = {}  # scenario type -> (its dataclass, its setup builder)


def builder(name, cls):
    def deco(fn):
        BUILDERS[name] = (cls, fn)
        return fn

    return deco


def _mask(bladders, path, n_bladders):
    if not isinstance(bladders, list) or not bladders:
        raise ParameterError(path, "expected a non-empty list of bladder indices")
    m = 0
    for i in bladders:
        if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < n_bladders:
            raise ParameterError(path, f"bladder index {i!r} out of range 0..{n_bladders - 1}")
        m |= 1 << i
    return m


def _positive(obj, names, path):
    for n in names:
        v = getattr(obj, n)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
            raise ParameterError(f"{path}.{n}", f"must be a positive number, got {v!r}")


@builder("combined_slip", CombinedSlip)
def build_combined_slip(sole: SoleParams, b: CombinedSlip, duration, path):
    _positive(b, ["push_force", "push_duration", "fire_velocity"], path)
    m1, m2 = sole.masses.m1, sole.masses.m2
    f1 = b.push_force * m1 / (m1 + m2)
    f2 = b.push_force * m2 / (m1 + m2)
    te = b.push_duration
    forces = np.array(
        [[0.0, f1, 0.0, f2, 0.0], [te, f1, 0.0, f2, 0.0], [te + 1e-6, 0.0, 0.0, 0.0, 0.0]]
    )
    trig = (
        (b.fire_velocity, te, _mask(b.bladders, f"{path}.bladders", sole.geometry.n_bladders))
        if b.actuate
        else None
    )
    return Setup(sole, duration, forces=forces, trigger=trig)


@builder("standing_actuation", StandingActuation)
def build_standing(sole, b: StandingActuation, duration, path):
    _positive(b, ["t_fire"], path)
    m = _mask(b.bladders, f"{path}.bladders", sole.geometry.n_bladders)
    return Setup(sole, duration, valve_events=[(b.t_fire, m, True)])


@builder("standing_deflation", StandingDeflation)
def build_standing_deflation(sole, b: StandingDeflation, duration, path):
    _positive(b, ["subject_mass", "t_fire"], path)
    sole.masses.m1 = b.subject_mass
    m = _mask(b.bladders, f"{path}.bladders", sole.geometry.n_bladders)
    return Setup(sole, duration, valve_events=[(b.t_fire, m, True)])


def _holed_bladders(sole: SoleParams):
    """The validation prototype: bladder walls punctured with large holes (no air force)."""
    sole.air.enabled = False


@builder("compression", Compression)
def build_compression(sole, b: Compression, duration, path):
    _positive(b, ["max_compression", "speed", "cycles"], path)
    H = sole.geometry.bladder_height
    if b.max_compression >= H:
        raise ParameterError(f"{path}.max_compression", f"must be below the bladder height {H}")
    _holed_bladders(sole)
    sole.walls.damping_ratio = sole.walls.damping_ratio  # quasi-static: damping negligible
    T = b.max_compression / b.speed
    rows = [[0.0, 0.0, H]]
    t = 0.0
    for _ in range(int(b.cycles)):
        rows.append([t + T, 0.0, H - b.max_compression])
        rows.append([t + 2 * T, 0.0, H])
        t += 2 * T
    drive = np.array(rows)
    dur = duration if duration else t
    return Setup(sole, dur, drive=drive, drive_y=True, equilibrium=True, initial={"y1": H})


def _drop_sole(sole, mass, k, model, K, foot_mass):
    _holed_bladders(sole)
    sole.masses.m1 = mass
    sole.masses.m2 = foot_mass
    sole.walls.model = "linear"
    sole.walls.linear_stiffness = k
    sole.walls.attached = False
    sole.inner_contact.model = model
    sole.inner_contact.stiffness = K
    sole.inner_contact.engage_gap = sole.geometry.bladder_height


@builder("drop_test", DropTest)
def build_drop_test(sole, b: DropTest, duration, path):
    _positive(
        b, ["drop_mass", "drop_height", "bladder_stiffness", "contact_stiffness", "foot_mass"], path
    )
    if b.contact_model not in ("flores", "gonthier", "hertz", "kelvin_voigt", "aguirre"):
        raise ParameterError(f"{path}.contact_model", f"unknown contact model {b.contact_model!r}")
    _drop_sole(
        sole, b.drop_mass, b.bladder_stiffness, b.contact_model, b.contact_stiffness, b.foot_mass
    )
    H = sole.geometry.bladder_height
    # the load hangs at drop_height above the bladder top and is released at t = 0
    return Setup(
        sole,
        duration,
        initial={"y1": H + b.drop_height},
        equilibrium=True,
        meta={"release_time": 0.0, "drop_mass": b.drop_mass},
    )


@builder("sliding_impact", SlidingImpact)
def build_sliding_impact(sole, b: SlidingImpact, duration, path):
    _positive(
        b,
        [
            "drop_mass",
            "drop_height",
            "board_speed",
            "settle_time",
            "bladder_stiffness",
            "contact_stiffness",
        ],
        path,
    )
    _drop_sole(sole, b.drop_mass, b.bladder_stiffness, b.contact_model, b.contact_stiffness, 0.5)
    H = sole.geometry.bladder_height
    # Galilean frame of the board: the hinged load and the foot move at -board_speed over it
    drive = np.array([[0.0, 0.0, 0.0], [duration + 1.0, b.board_speed * (duration + 1.0), 0.0]])
    hold = H + b.drop_height
    forces = np.array(
        [
            [0.0, 0.0, sole.masses.m1 * G0, 0.0, 0.0],
            [b.settle_time, 0.0, sole.masses.m1 * G0, 0.0, 0.0],
            [b.settle_time + 1e-6, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    return Setup(
        sole,
        duration,
        drive=drive,
        drive_x=True,
        forces=forces,
        initial={"y1": hold, "vx2": 0.0},
        equilibrium=True,
        meta={"release_time": b.settle_time},
    )


@builder("horizontal_force", HorizontalForce)
def build_horizontal_force(sole, b: HorizontalForce, duration, path):
    _positive(
        b,
        [
            "held_load",
            "spike_peak",
            "spike_start",
            "spike_duration",
            "slide_speed",
            "plate_mass",
            "sheet_mass",
        ],
        path,
    )
    sole.air.enabled = False
    sole.walls.model = "off"
    sole.masses.m1 = b.plate_mass
    sole.masses.m2 = b.sheet_mass
    sole.inner_contact.engage_gap = 0.0005  # the plate presses straight on the sheet
    sole.geometry.min_gap = 1e-5
    sole.inner_friction.mu_s = 2.0  # silicone sheet glued by tack to the plate (stiction)
    sole.inner_friction.mu_k = 2.0
    ts = np.linspace(0.0, 1.0, 41)
    spike = [
        (b.spike_start + s * b.spike_duration, b.spike_peak * math.sin(math.pi * s)) for s in ts
    ]
    g = sole.environment.gravity
    rows = [[0.0, 0.0, -b.held_load + sole.masses.m1 * g, 0.0, 0.0]]
    for t, f in spike:
        rows.append([t, 0.0, -(b.held_load + f) + sole.masses.m1 * g, 0.0, 0.0])
    forces = np.array(rows)
    drive = np.array([[0.0, 0.0, 0.0], [duration + 1.0, b.slide_speed * (duration + 1.0), 0.0]])
    return Setup(
        sole,
        duration,
        forces=forces,
        drive=drive,
        drive_x=True,
        initial={"vx2": b.slide_speed, "vx1": b.slide_speed},
        equilibrium=True,
    )


@builder("block", Block)
def build_block(sole, b: Block, duration, path):
    _positive(b, ["mass"], path)
    sole.masses.single_mass = True
    sole.masses.m2 = b.mass
    sole.air.enabled = False
    sole.walls.model = "off"
    init = {"vx2": b.velocity, "vy2": -abs(b.vertical_velocity)}
    if b.height > 0:
        init["y2"] = b.height
        return Setup(sole, duration, initial=init, equilibrium=False)
    return Setup(sole, duration, initial=init, equilibrium=True)


RIG_TYPES = {"compression", "drop_test", "sliding_impact", "horizontal_force", "standing_deflation"}
COMMON = {
    "name",
    "description",
    "type",
    "duration",
    "seed",
    "sole",
    "sole_file",
    "valves",
    "sensors",
}


@dataclass
class Scenario:
    name: str
    description: str
    type: str
    duration: float
    seed: int
    setup: Setup
    sensors: dict
    source: str = ""


def _valve_events(items, path, n_bladders):
    if items is None:
        return []
    if not isinstance(items, list):
        raise ParameterError(path, "expected a list of {t, bladders, open}")
    events = []
    for k, it in enumerate(items):
        p = f"{path}[{k}]"
        if not isinstance(it, dict):
            raise ParameterError(p, "expected a mapping {t, bladders, open}")
        unknown = set(it) - {"t", "bladders", "open"}
        if unknown:
            raise ParameterError(
                f"{p}.{sorted(unknown)[0]}", "unknown field; known: bladders, open, t"
            )
        t = it.get("t")
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t):
            raise ParameterError(f"{p}.t", f"expected a time in seconds, got {t!r}")
        if t < 0:
            raise ParameterError(f"{p}.t", f"a valve cannot open before t = 0 (got {t})")
        opn = it.get("open", True)
        if not isinstance(opn, bool):
            raise ParameterError(f"{p}.open", f"expected true or false, got {opn!r}")
        m = _mask(it.get("bladders", list(range(n_bladders))), f"{p}.bladders", n_bladders)
        events.append((float(t), m, opn))
    return events


def scenario_from_dict(doc: dict, source: str = "<dict>", base_dir: Path | None = None) -> Scenario:
    """Validate a scenario document and build its Setup; errors name the offending field."""
    if not isinstance(doc, dict) or "scenario" not in doc:
        raise ParameterError(source, "expected a top-level 'scenario' mapping")
    sc = doc["scenario"]
    if not isinstance(sc, dict):
        raise ParameterError("scenario", "expected a mapping")
    typ = sc.get("type")
    if not isinstance(typ, str) or (typ not in BUILDERS and typ != "gait"):
        known = ", ".join(sorted(list(BUILDERS) + ["gait"]))
        raise ParameterError(
            "scenario.type", f"unknown scenario type {typ!r}; expected one of {known}"
        )
    allowed = COMMON | {typ} | ({"batch"} if typ == "gait" else set())
    for k in sc:
        if k not in allowed:
            raise ParameterError(
                f"scenario.{k}",
                f"unknown field for type {typ}; known: {', '.join(sorted(allowed))}",
            )
    duration = sc.get("duration", None if typ == "gait" else 1.0)
    if duration is not None and (
        not isinstance(duration, (int, float)) or isinstance(duration, bool) or not duration > 0
    ):
        raise ParameterError(
            "scenario.duration", f"must be a positive number of seconds, got {duration!r}"
        )
    seed = sc.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ParameterError("scenario.seed", f"must be a non-negative integer, got {seed!r}")
    if "sole_file" in sc:
        f = Path(sc["sole_file"])
        if not f.is_absolute() and base_dir is not None:
            f = base_dir / f
        sole = load_sole_params(f)
    else:
        sole = default_sole()
    update_dataclass(sole, sc.get("sole") or {}, "scenario.sole")
    sole.validate("scenario.sole")
    section = sc.get(typ) or {}
    if typ == "gait":
        from . import gait  # the stance-phase generator

        setup = gait.setup_from_scenario(sole, section, duration, seed, "scenario.gait")
    else:
        cls, fn = BUILDERS[typ]
        params = cls()
        update_dataclass(params, section, f"scenario.{typ}")
        assert duration is not None  # defaults to 1 s for every type but gait
        setup = fn(sole, params, float(duration), f"scenario.{typ}")
    setup.params.validate("scenario.sole")
    setup.valve_events = list(setup.valve_events) + _valve_events(
        sc.get("valves"), "scenario.valves", setup.params.geometry.n_bladders
    )
    setup.name = str(sc.get("name", typ))
    sensors = sc.get("sensors") or {}
    if not isinstance(sensors, dict):
        raise ParameterError("scenario.sensors", "expected a mapping")
    if typ in RIG_TYPES:  # rigs report through their force plate and load cell too
        # an override of one of them (its rate, say) keeps it enabled unless it says otherwise
        sensors = dict(sensors)
        for name in ("force_plate", "load_cell"):
            own = sensors.get(name, {})
            sensors[name] = {"enabled": True, **own} if isinstance(own, dict) else own
    return Scenario(
        setup.name,
        sc.get("description", ""),
        typ,
        float(setup.duration),
        seed,
        setup,
        sensors,
        source,
    )


def load_scenario(path) -> Scenario:
    path = Path(path)
    doc = load_yaml(path)
    return scenario_from_dict(doc, str(path), path.parent)


def package_share(*parts) -> Path:
    """A file shipped with slipsole_sim: the installed share/ directory or the source tree."""
    here = Path(__file__).resolve().parent.parent
    src = here.joinpath(*parts)
    if src.exists():
        return src
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("slipsole_sim")).joinpath(*parts)
    except Exception:  # noqa: BLE001 - not installed: fall back to the source path
        return src


def default_sole() -> SoleParams:
    """The default sole: config/sole.yaml (calibrated valve rating), else the dataclass defaults."""
    f = package_share("config", "sole.yaml")
    if f.exists():
        return load_sole_params(f)
    return SoleParams()


def setup_for(typ: str, sole: SoleParams | None = None, duration: float = 1.0, **fields) -> Setup:
    """Programmatic twin of a scenario file: ``setup_for('drop_test', drop_height=0.05)``."""
    sole = copy.deepcopy(sole) if sole is not None else default_sole()
    cls, fn = BUILDERS[typ]
    params = cls()
    update_dataclass(params, fields, typ)
    setup = fn(sole, params, duration, typ)
    setup.params.validate(typ)
    setup.name = typ
    return setup
