"""Typed sole parameters: one source of truth, loaded from YAML (plain or ROS params-file form).

Every value is SI (REP 103). Each field's comment says where its default comes from: the thesis
(``../shared/reference/smart-sole-thesis.txt``), its errata, or a documented choice where the
thesis gives no number (see docs/parameters.md).
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .physics.air import LOHM_K_AIR_SI


class ParameterError(ValueError):
    """A parameter or scenario value is malformed or physically impossible; names the field."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}")
        self.path = path


@dataclass
class Masses:
    m1: float = 70.0  # kg, wearer's foot and load above the bladders (ch. 3, Fig. 3.10)
    m2: float = 0.5  # kg, sole bottom (ch. 3)
    single_mass: bool = False  # True: only M2 exists (block, ball and slope checks)


@dataclass
class Geometry:
    sole_length: float = 0.25  # m (Combined Models, 25 cm)
    sole_width: float = 0.08  # m (8 cm)
    n_bladders: int = 4  # Combined Models
    bladder_height: float = 0.040  # m, 40 mm (Wang)
    wall_thickness: float = 0.0025  # m, 2.5 mm (Wang)
    n_inner_walls: int = 3  # walls separating 4 bladders in a row; outer walls not modelled
    wall_width: float = 0.08  # m, b in eq. 3.2: the wall spans the sole width
    min_gap: float = 0.0005  # m, smallest air gap kept in the volume (numerical floor)


@dataclass
class Walls:
    model: str = "post_buckled"  # post_buckled (eq. 3.1-3.10) | linear | off
    youngs_modulus: float = 3.0e6  # Pa; thesis prints 3e6 MPa, errata: 3 MPa (Mold Max 40)
    collapse_fraction: float = 0.9  # eq. 3.10: solid spring beyond 90 % collapse
    solid_length_fraction: float = 0.1  # L of eq. 3.10 = the collapsed stack, 10 % of the wall
    transition_half_width: float = 0.0008  # m, elliptical corners of Fig. 3.5 (2 % of 40 mm)
    damping_ratio: float = 0.9  # xi, eq. 3.6-3.7
    linear_stiffness: float = 2000.0  # N/m, model=linear: the empirical bladder (Fig. 4.4)
    attached: bool = True  # False: M1 only rests on the walls (drop test); walls never pull
    # m, unattached walls only: the compression over which the bladder's damping (eq. 3.5)
    # grows in proportion to compression as the load's contact spreads (Hunt-Crossley onset);
    # 0 switches the whole damping force on at touch-down (a force jump)
    damping_onset: float = 0.001


@dataclass
class Air:
    enabled: bool = True
    temperature: float = 293.15  # K, isothermal ideal gas (eq. 3.11)
    atmospheric_pressure: float = 101325.0  # Pa
    kinematic_viscosity: float = 1.568e-5  # m^2/s (thesis, ref. [41])
    density: float = 1.204  # kg/m^3, air at 20 C, 1 atm (outlet state of the tube flow)
    molar_mass: float = 0.0289647  # kg/mol


@dataclass
class Valves:
    law: str = "lohm"  # lohm (eq. 3.12-3.19 with tube) | iso6358
    lohms: float = 678.8  # Lohm rating per valve: calibrated so R2 gives 400 ms (make reproduce)
    units_constant: float = LOHM_K_AIR_SI  # K of eq. 3.12 for air, m^3/(s Pa)
    temperature_factor: float = 1.0  # f_T at 20 C (Lee)
    valves_per_bladder: int = 4  # Fig. 1.1: 4 solenoid valves per bladder
    flow_multiplier: float = 1.0  # Fig. 3.19
    response_delay: float = 0.004  # s, solenoid dead time (typical miniature solenoid valve)
    opening_time: float = 0.002  # s, stroke time after the dead time
    tube_length: float = 0.03  # m, exit tube per valve (choice; thesis gives none)
    tube_diameter: float = 0.0016  # m, 1/16 in bore (choice)
    tube_roughness: float = 1.5e-6  # m, drawn plastic tube
    minor_loss_coefficient: float = 0.0  # manifold/orifice K (thesis: neglected)
    haaland_iterations: int = 4  # fixed-point passes of eq. 3.16 on Re (errata)
    sonic_conductance: float = 3.0e-9  # m^3/(s Pa), law=iso6358 (0.3 dm^3/(s bar))
    critical_pressure_ratio: float = 0.4  # b, law=iso6358


@dataclass
class Refill:
    model: str = "check_valve"  # check_valve | pump | none
    sonic_conductance: float = 2.0e-9  # m^3/(s Pa) of the inlet check valve
    critical_pressure_ratio: float = 0.45
    cracking_pressure: float = 300.0  # Pa below atmospheric before the check valve opens
    pump_pressure: float = 101325.0  # Pa absolute, model=pump: regulated supply


@dataclass
class Contact:
    model: str = "flores"  # hertz | kelvin_voigt | aguirre | flores | gonthier (eq. 2.1-2.5)
    stiffness: float = 2.0e7  # N/m^n; outsole on floor: ~1 mm static penetration at 70 kg
    exponent: float = 1.5  # n = 3/2
    restitution: float = 0.842  # Table 3.2 mean
    damping: float = 0.0  # D of eq. 2.2, c of eq. 2.3 (SI)
    engage_gap: float = -1.0  # m, inner contact only: gap where M1 meets M2; <0: collapse gap
    # m/s: floor of the approach speed delta-dot^(-) in eq. 2.4-2.5; their hysteresis damping
    # diverges as the approach speed goes to zero (resting contact loaded from above)
    min_approach_speed: float = 0.1


@dataclass
class Friction:
    law: str = "coulomb"  # coulomb (Fig. 3.8) | stribeck | lugre | naive (no stick test)
    mu_s: float = 0.30  # static COF (ground: assumed by the thesis)
    mu_k: float = 0.25  # kinetic COF (ground: PTFE on melamine, measured)
    epsilon: float = 1e-4  # m/s, stiction threshold of Fig. 3.8 (thesis gives none)
    stribeck_velocity: float = 0.01  # m/s
    stribeck_exponent: float = 2.0
    viscous: float = 0.0  # s/m, viscous rise of the coefficient with speed
    lugre_sigma0: float = 1.0e4  # 1/m, bristle stiffness per unit normal force
    lugre_sigma1: float = 100.0  # s/m
    lugre_sigma2: float = 0.0  # N s/m
    # impact COF rise (Fig. 4.15-4.16, named extension; off by default): + rise to mu_s, mu_k
    impact_cof_rise: float = 0.0  # dimensionless, the largest added COF
    impact_cof_ref: float = 1000.0  # N, normal force above which the COF rises
    impact_cof_scale: float = 500.0  # N, scale of the rise


def _inner_friction() -> Friction:
    # Mold Max on Mold Max (Fig. 3.15): values not printed; silicone on silicone, chosen 1.0/0.8
    return Friction(mu_s=1.0, mu_k=0.8)


def _inner_contact() -> Contact:
    # collapsed rubber walls and sole between M1 and M2: softer, lossier than the floor
    return Contact(model="flores", stiffness=2.0e7, exponent=1.5, restitution=0.842)


@dataclass
class Environment:
    gravity: float = 9.80665  # m/s^2
    slope_deg: float = 0.0  # floor inclination, degrees; +x points up the slope


@dataclass
class Integrator:
    dt: float = 2.0e-4  # s, fixed RK4 step (substepped automatically through stiff contact)
    record_interval: float = 4.0e-4  # s, truth sampling, a multiple of dt (sensors resample)


# ---- named model extensions (docs/calibration.md); each off by default, so every result of the
# thesis model is unchanged until a calibration (or a user) switches one on
@dataclass
class OuterWallStiffness:
    """Outer walls in parallel with the inner walls (ch. 4: compression test ~37 % stiffer)."""
    enabled: bool = False
    stiffness: float = 0.0  # N/m, combined axial stiffness of the outer walls, F = k (H - gap)


@dataclass
class InitialBuckling:
    """Pre-buckling column stiffness (ch. 4: abrupt force rise in the first 0-5 mm)."""
    enabled: bool = False
    peak_force: float = 0.0  # N, extra force at its peak (the walls' snap-through load)
    peak_compression: float = 0.003  # m, compression at which the extra force peaks


@dataclass
class RubberShear:
    """Shear creep of the rubber layer (ch. 4: horizontal force rising under a held load)."""
    enabled: bool = False
    coefficient: float = 0.0  # dimensionless, extra COF of surface B once fully sheared
    time_constant: float = 0.3  # s, build-up while sliding (and relaxation while stuck)


@dataclass
class AirFilm:
    """Trapped-air film under the sole (ch. 4: horizontal force falling as the normal rises)."""
    enabled: bool = False
    stiffness: float = 0.0  # N/m, film stiffness in parallel with the ground contact
    time_constant: float = 0.02  # s, leak-out time of the film


@dataclass
class RigCompliance:
    """Compliant rig support under the force plate (Fig. 4.3: AFS ~20 Hz mode)."""
    enabled: bool = False
    mass: float = 20.0  # kg, modal mass of the plate and frame
    frequency: float = 20.0  # Hz, natural frequency of the support
    damping_ratio: float = 0.1  # zeta of the support


@dataclass
class SoleParams:
    masses: Masses = field(default_factory=Masses)
    geometry: Geometry = field(default_factory=Geometry)
    walls: Walls = field(default_factory=Walls)
    air: Air = field(default_factory=Air)
    valves: Valves = field(default_factory=Valves)
    refill: Refill = field(default_factory=Refill)
    ground_contact: Contact = field(default_factory=Contact)
    inner_contact: Contact = field(default_factory=_inner_contact)
    ground_friction: Friction = field(default_factory=Friction)
    inner_friction: Friction = field(default_factory=_inner_friction)
    environment: Environment = field(default_factory=Environment)
    integrator: Integrator = field(default_factory=Integrator)
    outer_wall_stiffness: OuterWallStiffness = field(default_factory=OuterWallStiffness)
    initial_buckling: InitialBuckling = field(default_factory=InitialBuckling)
    rubber_shear: RubberShear = field(default_factory=RubberShear)
    air_film: AirFilm = field(default_factory=AirFilm)
    rig_compliance: RigCompliance = field(default_factory=RigCompliance)

    # ---- derived quantities (no state) ----
    def bladder_area(self) -> float:
        g = self.geometry
        return g.sole_length * g.sole_width / g.n_bladders

    def collapse_gap(self) -> float:
        return (1.0 - self.walls.collapse_fraction) * self.geometry.bladder_height

    def inner_engage_gap(self) -> float:
        e = self.inner_contact.engage_gap
        return self.collapse_gap() if e < 0 else e

    def validate(self, prefix: str = "sole") -> "SoleParams":
        validate_sole(self, prefix)
        return self


ENUMS = {
    ("walls", "model"): ("post_buckled", "linear", "off"),
    ("valves", "law"): ("lohm", "iso6358"),
    ("refill", "model"): ("check_valve", "pump", "none"),
    ("ground_contact", "model"): ("hertz", "kelvin_voigt", "aguirre", "flores", "gonthier"),
    ("inner_contact", "model"): ("hertz", "kelvin_voigt", "aguirre", "flores", "gonthier"),
    ("ground_friction", "law"): ("coulomb", "stribeck", "lugre", "naive"),
    ("inner_friction", "law"): ("coulomb", "stribeck", "lugre", "naive"),
}

# (section, field): (low, high, low_inclusive) physical ranges
RANGES = {
    ("masses", "m1"): (0.0, 1000.0, False),
    ("masses", "m2"): (0.0, 100.0, False),
    ("geometry", "sole_length"): (0.0, 1.0, False),
    ("geometry", "sole_width"): (0.0, 1.0, False),
    ("geometry", "n_bladders"): (1, 16, True),
    ("geometry", "bladder_height"): (0.0, 0.2, False),
    ("geometry", "wall_thickness"): (0.0, 0.05, False),
    ("geometry", "n_inner_walls"): (0, 32, True),
    ("geometry", "wall_width"): (0.0, 1.0, False),
    ("geometry", "min_gap"): (0.0, 0.01, False),
    ("walls", "youngs_modulus"): (0.0, 1e11, False),
    ("walls", "collapse_fraction"): (0.0, 1.0, False),
    ("walls", "solid_length_fraction"): (0.0, 1.0, False),
    ("walls", "transition_half_width"): (0.0, 0.01, True),
    ("walls", "damping_ratio"): (0.0, 10.0, True),
    ("walls", "damping_onset"): (0.0, 0.05, True),
    ("walls", "linear_stiffness"): (0.0, 1e9, True),
    ("air", "temperature"): (0.0, 1000.0, False),
    ("air", "atmospheric_pressure"): (0.0, 1e7, False),
    ("air", "kinematic_viscosity"): (0.0, 1.0, False),
    ("air", "density"): (0.0, 100.0, False),
    ("air", "molar_mass"): (0.0, 1.0, False),
    ("valves", "lohms"): (0.0, 1e9, False),
    ("valves", "units_constant"): (0.0, 1.0, False),
    ("valves", "temperature_factor"): (0.0, 10.0, False),
    ("valves", "valves_per_bladder"): (0, 64, True),
    ("valves", "flow_multiplier"): (0.0, 1e6, True),
    ("valves", "response_delay"): (0.0, 10.0, True),
    ("valves", "opening_time"): (0.0, 10.0, True),
    ("valves", "tube_length"): (0.0, 10.0, True),
    ("valves", "tube_diameter"): (0.0, 0.1, False),
    ("valves", "tube_roughness"): (0.0, 0.01, True),
    ("valves", "minor_loss_coefficient"): (0.0, 1e6, True),
    ("valves", "haaland_iterations"): (1, 50, True),
    ("valves", "sonic_conductance"): (0.0, 1e-3, True),
    ("valves", "critical_pressure_ratio"): (0.0, 0.999, True),
    ("refill", "sonic_conductance"): (0.0, 1e-3, True),
    ("refill", "critical_pressure_ratio"): (0.0, 0.999, True),
    ("refill", "cracking_pressure"): (0.0, 1e6, True),
    ("refill", "pump_pressure"): (0.0, 1e7, False),
    ("environment", "gravity"): (0.0, 100.0, True),
    ("environment", "slope_deg"): (-80.0, 80.0, True),
    ("integrator", "dt"): (0.0, 0.01, False),
    ("integrator", "record_interval"): (0.0, 1.0, False),
    ("outer_wall_stiffness", "stiffness"): (0.0, 1e7, True),
    ("initial_buckling", "peak_force"): (0.0, 1e5, True),
    ("initial_buckling", "peak_compression"): (0.0, 0.05, False),
    ("rubber_shear", "coefficient"): (0.0, 5.0, True),
    ("rubber_shear", "time_constant"): (0.0, 100.0, False),
    ("air_film", "stiffness"): (0.0, 1e10, True),
    ("air_film", "time_constant"): (0.0, 100.0, False),
    ("rig_compliance", "mass"): (0.0, 1e4, False),
    ("rig_compliance", "frequency"): (0.0, 1e4, False),
    ("rig_compliance", "damping_ratio"): (0.0, 10.0, True),
}
for _s in ("ground_contact", "inner_contact"):
    RANGES[(_s, "stiffness")] = (0.0, 1e15, False)
    RANGES[(_s, "exponent")] = (0.5, 3.0, True)
    RANGES[(_s, "restitution")] = (0.0, 1.0, False)
    RANGES[(_s, "damping")] = (0.0, 1e9, True)
    RANGES[(_s, "min_approach_speed")] = (0.0, 100.0, False)
for _s in ("ground_friction", "inner_friction"):
    RANGES[(_s, "mu_s")] = (0.0, 10.0, True)
    RANGES[(_s, "mu_k")] = (0.0, 10.0, True)
    RANGES[(_s, "epsilon")] = (0.0, 1.0, False)
    RANGES[(_s, "stribeck_velocity")] = (0.0, 10.0, False)
    RANGES[(_s, "stribeck_exponent")] = (0.1, 10.0, True)
    RANGES[(_s, "viscous")] = (0.0, 100.0, True)
    RANGES[(_s, "lugre_sigma0")] = (0.0, 1e9, False)
    RANGES[(_s, "lugre_sigma1")] = (0.0, 1e9, True)
    RANGES[(_s, "lugre_sigma2")] = (0.0, 1e9, True)
    RANGES[(_s, "impact_cof_rise")] = (0.0, 5.0, True)
    RANGES[(_s, "impact_cof_ref")] = (0.0, 1e6, True)
    RANGES[(_s, "impact_cof_scale")] = (0.0, 1e6, False)


def validate_sole(p: SoleParams, prefix: str = "sole") -> None:
    """Refuse malformed or physically impossible parameters with a message naming the field."""
    for (sec, name), allowed in ENUMS.items():
        v = getattr(getattr(p, sec), name)
        if v not in allowed:
            raise ParameterError(f"{prefix}.{sec}.{name}",
                                 f"unknown value {v!r}; expected one of {', '.join(allowed)}")
    for (sec, name), (lo, hi, incl) in RANGES.items():
        v = getattr(getattr(p, sec), name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ParameterError(f"{prefix}.{sec}.{name}", f"must be a finite number, got {v!r}")
        ok = (lo <= v <= hi) if incl else (lo < v <= hi)
        if not ok:
            rel = ">=" if incl else ">"
            raise ParameterError(f"{prefix}.{sec}.{name}",
                                 f"must be {rel} {lo} and <= {hi}, got {v!r}")
    for sec in ("ground_friction", "inner_friction"):
        f = getattr(p, sec)
        if f.mu_k > f.mu_s:
            raise ParameterError(f"{prefix}.{sec}.mu_k",
                                 f"kinetic COF {f.mu_k} exceeds static COF {f.mu_s}")
    ratio = p.integrator.record_interval / p.integrator.dt
    if ratio < 0.999 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ParameterError(f"{prefix}.integrator.record_interval",
                             f"must be a whole multiple of dt = {p.integrator.dt} "
                             f"(got {p.integrator.record_interval})")
    if p.inner_engage_gap() >= p.geometry.bladder_height + 1e-12 and p.walls.attached:
        raise ParameterError(f"{prefix}.inner_contact.engage_gap",
                             "an attached sole cannot engage inner contact above its walls")


# ---------------------------------------------------------------- dict <-> dataclass
def _coerce(value, typ, path):
    if typ is float:
        if isinstance(value, str):
            # PyYAML (YAML 1.1) reads 1e6 or 1.07e6 without a sign as a string
            try:
                return float(value)
            except ValueError:
                raise ParameterError(path, f"expected a number, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(path, f"expected a number, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ParameterError(path, f"expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ParameterError(path, f"expected true or false, got {value!r}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ParameterError(path, f"expected a string, got {value!r}")
        return value
    return value


def update_dataclass(obj, data: dict, path: str):
    """Overlay ``data`` onto dataclass ``obj`` in place; unknown keys are errors naming the field."""
    if data is None:
        return obj
    if not isinstance(data, dict):
        raise ParameterError(path, f"expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    for key, value in data.items():
        sub = f"{path}.{key}"
        if key not in names:
            raise ParameterError(sub, f"unknown field; known: {', '.join(sorted(names))}")
        typ = hints[key]
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            update_dataclass(current, value, sub)
        else:
            setattr(obj, key, _coerce(value, typ, sub))
    return obj


def to_dict(obj) -> dict:
    return dataclasses.asdict(obj)


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dict -> dotted names, the way ROS 2 flattens params-file mappings."""
    out = {}
    for k, v in d.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(flatten(v, name))
        else:
            out[name] = v
    return out


def unflatten(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        cur = out
        parts = k.split(".")
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = v
    return out


def ros_parameters_section(doc: dict, node_name: str | None = None) -> dict:
    """Return the ``ros__parameters`` mapping of a ROS 2 params file (or the doc itself)."""
    if not isinstance(doc, dict):
        return doc
    candidates = []
    for key, val in doc.items():
        if isinstance(val, dict) and "ros__parameters" in val:
            if node_name is None or key in (node_name, f"/{node_name}", "/**"):
                candidates.append(val["ros__parameters"])
    if candidates:
        merged: dict = {}
        for c in candidates:
            merged.update(c or {})
        return merged
    return doc


def load_yaml(path) -> dict:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(str(path), f"cannot read: {exc.strerror}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(str(path), f"malformed YAML: {exc}") from exc
    return {} if doc is None else doc


def sole_params_from_dict(data: dict | None, path: str = "sole") -> SoleParams:
    p = SoleParams()
    if data:
        if any("." in k for k in data):
            data = unflatten(data)
        update_dataclass(p, data, path)
    return p.validate(path)


def load_sole_params(path) -> SoleParams:
    """Load sole parameters from a YAML file: either ``{sole: {...}}`` or a ROS params file."""
    doc = ros_parameters_section(load_yaml(path))
    if isinstance(doc, dict) and any(k.startswith("sole.") for k in doc):
        doc = unflatten(doc)
    if not isinstance(doc, dict) or "sole" not in doc:
        raise ParameterError(f"{path}", "expected a top-level 'sole' mapping")
    return sole_params_from_dict(doc["sole"], "sole")


CONFIG_HEADER = """\
# SlipSole default sole: the thesis prototype (ch. 3 Combined Models), SI units.
# GENERATED from the dataclass defaults in slipsole_sim/params.py (which documents every
# field and its source): regenerate with `python -m slipsole_sim.params --write-config`.
# A ROS 2 params file: pass it to any node with --ros-args --params-file <this file>;
# the simulation core loads the same file (slipsole_sim.params.load_sole_params).
"""


def ros_params_yaml(params: SoleParams, node: str = "/**") -> str:
    """The sole parameters as a ROS 2 params file (nested under ``sole``)."""
    doc = {node: {"ros__parameters": {"sole": to_dict(params)}}}
    return CONFIG_HEADER + yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(description="Sole parameter utilities")
    ap.add_argument("--write-config", action="store_true",
                    help="regenerate config/sole.yaml from the dataclass defaults")
    ap.add_argument("--check", metavar="YAML", help="load and validate a params file")
    a = ap.parse_args(argv)
    if a.write_config:
        out = Path(__file__).resolve().parent.parent / "config" / "sole.yaml"
        out.write_text(ros_params_yaml(SoleParams()))
        print(f"wrote {out}")
    if a.check:
        load_sole_params(a.check)
        print(f"{a.check}: ok")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
