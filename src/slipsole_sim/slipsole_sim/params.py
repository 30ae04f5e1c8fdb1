"""Typed sole parameters: one source of truth, loaded from YAML (plain or ROS params-file form).

Every value is SI (REP 103). Each field is declared with ``slipsole_common.schema.param``: its
unit, allowed range and a description that says where its default comes from: the thesis
(``../shared/reference/smart-sole-thesis.txt``), its errata, or a documented choice where the
thesis gives no number. The same declaration validates, gives the sole_plant node its ROS
parameter descriptors and generates docs/parameters.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from slipsole_common import schema
from slipsole_common.schema import ParameterError, flatten, param, unflatten

from .floors import CONTAMINANTS, FOOTWEAR, SURFACES
from .physics.air import LOHM_K_AIR_SI

__all__ = [
    "ParameterError",
    "SoleParams",
    "flatten",
    "load_sole_params",
    "load_yaml",
    "ros_params_yaml",
    "sole_params_from_dict",
    "to_dict",
    "unflatten",
    "update_dataclass",
    "validate_sole",
]


MODELS_CONTACT = ("hertz", "kelvin_voigt", "aguirre", "flores", "gonthier")
LAWS_FRICTION = ("coulomb", "stribeck", "lugre", "naive")


@dataclass
class Masses:
    """The two lumped masses (ch. 3, Fig. 3.10)."""

    m1: float = param(
        70.0,
        unit="kg",
        lo=0.0,
        hi=1000.0,
        lo_open=True,
        desc="wearer's foot and load above the bladders (ch. 3, Fig. 3.10)",
    )
    m2: float = param(0.5, unit="kg", lo=0.0, hi=100.0, lo_open=True, desc="sole bottom (ch. 3)")
    single_mass: bool = param(False, desc="True: only M2 exists (block, ball and slope checks)")


@dataclass
class Geometry:
    """Sole and bladder geometry (ch. 3 Combined Models)."""

    sole_length: float = param(
        0.25, unit="m", lo=0.0, hi=1.0, lo_open=True, desc="sole length (Combined Models, 25 cm)"
    )
    sole_width: float = param(
        0.08, unit="m", lo=0.0, hi=1.0, lo_open=True, desc="sole width (8 cm)"
    )
    n_bladders: int = param(4, lo=1, hi=16, desc="bladders in a row (Combined Models)")
    bladder_height: float = param(
        0.040, unit="m", lo=0.0, hi=0.2, lo_open=True, desc="bladder (wall) height, 40 mm (Wang)"
    )
    wall_thickness: float = param(
        0.0025, unit="m", lo=0.0, hi=0.05, lo_open=True, desc="wall thickness, 2.5 mm (Wang)"
    )
    n_inner_walls: int = param(
        3, lo=0, hi=32, desc="walls separating 4 bladders in a row; outer walls not modelled"
    )
    wall_width: float = param(
        0.08,
        unit="m",
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="b in eq. 3.2: the wall spans the sole width",
    )
    min_gap: float = param(
        0.0005,
        unit="m",
        lo=0.0,
        hi=0.01,
        lo_open=True,
        desc="smallest air gap kept in the volume (numerical floor)",
    )


@dataclass
class Walls:
    """The bladder walls (eq. 3.1-3.10)."""

    model: str = param(
        "post_buckled",
        choices=("post_buckled", "linear", "off"),
        desc="post_buckled (eq. 3.1-3.10) | linear | off",
    )
    youngs_modulus: float = param(
        3.0e6,
        unit="Pa",
        lo=0.0,
        hi=1e11,
        lo_open=True,
        desc="thesis prints 3e6 MPa, errata: 3 MPa (Mold Max 40)",
    )
    collapse_fraction: float = param(
        0.9, lo=0.0, hi=1.0, lo_open=True, desc="eq. 3.10: solid spring beyond 90 % collapse"
    )
    solid_length_fraction: float = param(
        0.1,
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="L of eq. 3.10 = the collapsed stack, 10 % of the wall",
    )
    transition_half_width: float = param(
        0.0008, unit="m", lo=0.0, hi=0.01, desc="elliptical corners of Fig. 3.5 (2 % of 40 mm)"
    )
    damping_ratio: float = param(0.9, lo=0.0, hi=10.0, desc="xi, eq. 3.6-3.7")
    linear_stiffness: float = param(
        2000.0, unit="N/m", lo=0.0, hi=1e9, desc="model=linear: the empirical bladder (Fig. 4.4)"
    )
    attached: bool = param(
        True, desc="False: M1 only rests on the walls (drop test); walls never pull"
    )
    damping_onset: float = param(
        0.001,
        unit="m",
        lo=0.0,
        hi=0.05,
        desc="unattached walls only: the compression over which the "
        "bladder's damping (eq. 3.5) grows in proportion to "
        "compression as the load's contact spreads "
        "(Hunt-Crossley onset); 0 switches the whole damping "
        "force on at touch-down (a force jump)",
    )


@dataclass
class Air:
    """Air in the bladders (eq. 3.11-3.19)."""

    enabled: bool = param(True, desc="model the air in the bladders")
    temperature: float = param(
        293.15, unit="K", lo=0.0, hi=1000.0, lo_open=True, desc="isothermal ideal gas (eq. 3.11)"
    )
    atmospheric_pressure: float = param(
        101325.0, unit="Pa", lo=0.0, hi=1e7, lo_open=True, desc="ambient pressure"
    )
    kinematic_viscosity: float = param(
        1.568e-5, unit="m^2/s", lo=0.0, hi=1.0, lo_open=True, desc="thesis, ref. [41]"
    )
    density: float = param(
        1.204,
        unit="kg/m^3",
        lo=0.0,
        hi=100.0,
        lo_open=True,
        desc="air at 20 C, 1 atm (outlet state of the tube flow)",
    )
    molar_mass: float = param(
        0.0289647, unit="kg/mol", lo=0.0, hi=1.0, lo_open=True, desc="molar mass of air"
    )


@dataclass
class Valves:
    """The solenoid exhaust valves and their tubes (eq. 3.12-3.19)."""

    law: str = param(
        "lohm", choices=("lohm", "iso6358"), desc="lohm (eq. 3.12-3.19 with tube) | iso6358"
    )
    lohms: float = param(
        678.8,
        unit="Lohm",
        lo=0.0,
        hi=1e9,
        lo_open=True,
        desc="Lohm rating per valve: calibrated so R2 gives 400 ms (make reproduce)",
    )
    units_constant: float = param(
        LOHM_K_AIR_SI, unit="m^3/(s Pa)", lo=0.0, hi=1.0, lo_open=True, desc="K of eq. 3.12 for air"
    )
    temperature_factor: float = param(1.0, lo=0.0, hi=10.0, lo_open=True, desc="f_T at 20 C (Lee)")
    valves_per_bladder: int = param(4, lo=0, hi=64, desc="Fig. 1.1: 4 solenoid valves per bladder")
    flow_multiplier: float = param(1.0, lo=0.0, hi=1e6, desc="Fig. 3.19")
    response_delay: float = param(
        0.004,
        unit="s",
        lo=0.0,
        hi=10.0,
        desc="solenoid dead time (typical miniature solenoid valve)",
    )
    opening_time: float = param(
        0.002, unit="s", lo=0.0, hi=10.0, desc="stroke time after the dead time"
    )
    tube_length: float = param(
        0.03, unit="m", lo=0.0, hi=10.0, desc="exit tube per valve (choice; thesis gives none)"
    )
    tube_diameter: float = param(
        0.0016, unit="m", lo=0.0, hi=0.1, lo_open=True, desc="1/16 in bore (choice)"
    )
    tube_roughness: float = param(1.5e-6, unit="m", lo=0.0, hi=0.01, desc="drawn plastic tube")
    minor_loss_coefficient: float = param(
        0.0, lo=0.0, hi=1e6, desc="manifold/orifice K (thesis: neglected)"
    )
    haaland_iterations: int = param(
        4, lo=1, hi=50, desc="fixed-point passes of eq. 3.16 on Re (errata)"
    )
    sonic_conductance: float = param(
        3.0e-9, unit="m^3/(s Pa)", lo=0.0, hi=1e-3, desc="law=iso6358 (0.3 dm^3/(s bar))"
    )
    critical_pressure_ratio: float = param(0.4, lo=0.0, hi=0.999, desc="b, law=iso6358")


@dataclass
class Refill:
    """How the bladders refill after venting."""

    model: str = param(
        "check_valve", choices=("check_valve", "pump", "none"), desc="check_valve | pump | none"
    )
    sonic_conductance: float = param(
        2.0e-9, unit="m^3/(s Pa)", lo=0.0, hi=1e-3, desc="of the inlet check valve"
    )
    critical_pressure_ratio: float = param(
        0.45, lo=0.0, hi=0.999, desc="b of the inlet check valve"
    )
    cracking_pressure: float = param(
        300.0, unit="Pa", lo=0.0, hi=1e6, desc="below atmospheric before the check valve opens"
    )
    pump_pressure: float = param(
        101325.0,
        unit="Pa",
        lo=0.0,
        hi=1e7,
        lo_open=True,
        desc="absolute, model=pump: regulated supply",
    )


@dataclass
class Contact:
    """A compliant contact (eq. 2.1-2.5)."""

    model: str = param(
        "flores",
        choices=MODELS_CONTACT,
        desc="hertz | kelvin_voigt | aguirre | flores | gonthier (eq. 2.1-2.5)",
    )
    stiffness: float = param(
        2.0e7,
        unit="N/m^n",
        lo=0.0,
        hi=1e15,
        lo_open=True,
        desc="outsole on floor: ~1 mm static penetration at 70 kg",
    )
    exponent: float = param(1.5, lo=0.5, hi=3.0, desc="n = 3/2")
    restitution: float = param(0.842, lo=0.0, hi=1.0, lo_open=True, desc="Table 3.2 mean")
    damping: float = param(0.0, unit="SI", lo=0.0, hi=1e9, desc="D of eq. 2.2, c of eq. 2.3")
    engage_gap: float = param(
        -1.0, unit="m", desc="inner contact only: gap where M1 meets M2; <0: collapse gap"
    )
    min_approach_speed: float = param(
        0.1,
        unit="m/s",
        lo=0.0,
        hi=100.0,
        lo_open=True,
        desc="floor of the approach speed delta-dot^(-) in eq. "
        "2.4-2.5; their hysteresis damping diverges as the "
        "approach speed goes to zero (resting contact "
        "loaded from above)",
    )


@dataclass
class Friction:
    """A friction law (Fig. 3.8); the impact COF rise (Fig. 4.15-4.16) is a named extension,
    off by default."""

    law: str = param(
        "coulomb",
        choices=LAWS_FRICTION,
        desc="coulomb (Fig. 3.8) | stribeck | lugre | naive (no stick test)",
    )
    mu_s: float = param(0.30, lo=0.0, hi=10.0, desc="static COF (ground: assumed by the thesis)")
    mu_k: float = param(
        0.25, lo=0.0, hi=10.0, desc="kinetic COF (ground: PTFE on melamine, measured); <= mu_s"
    )
    epsilon: float = param(
        1e-4,
        unit="m/s",
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="stiction threshold of Fig. 3.8 (thesis gives none)",
    )
    stribeck_velocity: float = param(
        0.01,
        unit="m/s",
        lo=0.0,
        hi=10.0,
        lo_open=True,
        desc="law=stribeck/lugre: Stribeck velocity",
    )
    stribeck_exponent: float = param(2.0, lo=0.1, hi=10.0, desc="Stribeck exponent")
    viscous: float = param(
        0.0, unit="s/m", lo=0.0, hi=100.0, desc="viscous rise of the coefficient with speed"
    )
    lugre_sigma0: float = param(
        1.0e4,
        unit="1/m",
        lo=0.0,
        hi=1e9,
        lo_open=True,
        desc="bristle stiffness per unit normal force",
    )
    lugre_sigma1: float = param(100.0, unit="s/m", lo=0.0, hi=1e9, desc="bristle damping")
    lugre_sigma2: float = param(0.0, unit="N s/m", lo=0.0, hi=1e9, desc="viscous friction")
    impact_cof_rise: float = param(
        0.0,
        lo=0.0,
        hi=5.0,
        desc="impact COF rise (named extension, off at 0; Fig. 4.15-4.16 show a COF change "
        "on a dry rig but print no size, so no value is measured: a lab calibrates it, "
        "docs/plant.md): the largest COF added to mu_s, mu_k",
    )
    impact_cof_ref: float = param(
        1000.0, unit="N", lo=0.0, hi=1e6, desc="normal force above which the COF rises"
    )
    impact_cof_scale: float = param(
        500.0, unit="N", lo=0.0, hi=1e6, lo_open=True, desc="scale of the rise"
    )

    def cross_check(self, path: str):
        if self.mu_k > self.mu_s:
            raise ParameterError(
                f"{path}.mu_k", f"kinetic COF {self.mu_k} exceeds static COF {self.mu_s}"
            )


def _inner_friction() -> Friction:
    # Mold Max on Mold Max (Fig. 3.15): values not printed; silicone on silicone, chosen 1.0/0.8
    return Friction(mu_s=1.0, mu_k=0.8)


def _inner_contact() -> Contact:
    # collapsed rubber walls and sole between M1 and M2: softer, lossier than the floor
    return Contact(model="flores", stiffness=2.0e7, exponent=1.5, restitution=0.842)


@dataclass
class Environment:
    """Gravity and the floor's slope."""

    gravity: float = param(9.80665, unit="m/s^2", lo=0.0, hi=100.0, desc="standard gravity")
    slope_deg: float = param(
        0.0, unit="deg", lo=-80.0, hi=80.0, desc="floor inclination; +x points up the slope"
    )


@dataclass
class Integrator:
    """The fixed-step RK4 integrator and the truth recording."""

    dt: float = param(
        2.0e-4,
        unit="s",
        lo=0.0,
        hi=0.01,
        lo_open=True,
        desc="fixed RK4 step (substepped automatically through stiff contact)",
    )
    record_interval: float = param(
        4.0e-4,
        unit="s",
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="truth sampling, a multiple of dt (sensors resample)",
    )

    def cross_check(self, path: str):
        ratio = self.record_interval / self.dt
        if ratio < 0.999 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ParameterError(
                f"{path}.record_interval",
                f"must be a whole multiple of dt = {self.dt} (got {self.record_interval})",
            )


@dataclass
class FloorFilm:
    """The floor under the sole: a contaminant film between outsole and floor (docs/friction.md,
    physics/film.py; the parameter sets and their sources in floors.py). Dry by default: no
    film, surface B's friction is ``ground_friction`` unchanged."""

    contaminant: str = param(
        "dry",
        choices=tuple(CONTAMINANTS),
        desc="liquid on the floor, by name (floors.CONTAMINANTS: viscosity, layer depth and "
        "the wetted asperities' boundary COF, each with its source, docs/friction.md); dry: no "
        "film, ground_friction's law and COFs apply as before; any other: the film's "
        "mixed-lubrication friction replaces ground_friction (coulomb or stribeck only)",
    )
    surface: str = param(
        "vinyl",
        choices=tuple(SURFACES),
        desc="floor surface, by name (floors.SURFACES: RMS roughness from the HSE Rz bands, "
        "docs/friction.md); unused on a dry floor",
    )
    footwear: str = param(
        "treaded",
        choices=tuple(FOOTWEAR),
        desc="outsole under the heel, by name (floors.FOOTWEAR: pads, inclination, drainage "
        "cell, rubber; treaded drains the film, worn/untreaded carry a wedge lift, "
        "docs/friction.md); unused on a dry floor",
    )
    boundary_reference_pressure: float = param(
        2.0e5,
        unit="Pa",
        lo=0.0,
        hi=1e8,
        lo_open=True,
        desc="nominal pressure at which the boundary COFs hold (slip testers: 250-500 N on "
        "~0.2 dm^2 of heel, Iraqi et al. 2018); matters only with pressure_exponent > 0",
    )
    pressure_exponent: float = param(
        0.0,
        lo=0.0,
        hi=1.0,
        desc="n of rubber's mu ~ p^(-n) (F9): 0 Amontons, many asperities (chosen); 1/3 one "
        "Hertzian contact (Schallamach 1952)",
    )
    flow_factor: bool = param(
        True,
        desc="Patir-Cheng (1978) pressure-flow factor in the squeeze flow (F8); False: "
        "smooth-film flow",
    )
    channel_depth: float = param(
        0.5,
        lo=0.0,
        hi=10.0,
        lo_open=True,
        desc="flow film held at this x sigma once the asperities touch (the valleys keep "
        "draining; chosen, docs/friction.md)",
    )

    def model(self):
        """The floors.FilmModel of these choices."""
        from .floors import FilmModel

        return FilmModel(
            boundary_reference_pressure=self.boundary_reference_pressure,
            pressure_exponent=self.pressure_exponent,
            flow_factor=self.flow_factor,
            channel_depth=self.channel_depth,
        )

    @property
    def wet(self) -> bool:
        return not CONTAMINANTS[self.contaminant].dry

    def film_parameters(self):
        """The film vector (physics.film.FILM_PARAM_NAMES) of this floor (floors.film_parameters)."""
        from .floors import film_parameters

        return film_parameters(self.contaminant, self.surface, self.footwear, self.model())


# ---- named model extensions (docs/calibration.md); each off by default, so every result of the
# thesis model is unchanged until a calibration (or a user) switches one on
@dataclass
class OuterWallStiffness:
    """Outer walls in parallel with the inner walls (ch. 4: compression test ~37 % stiffer)."""

    enabled: bool = param(False, desc="switch the extension on")
    stiffness: float = param(
        0.0,
        unit="N/m",
        lo=0.0,
        hi=1e7,
        desc="combined axial stiffness of the outer walls, F = k (H - gap)",
    )


@dataclass
class InitialBuckling:
    """Pre-buckling column stiffness (ch. 4: abrupt force rise in the first 0-5 mm)."""

    enabled: bool = param(False, desc="switch the extension on")
    peak_force: float = param(
        0.0, unit="N", lo=0.0, hi=1e5, desc="extra force at its peak (the walls' snap-through load)"
    )
    peak_compression: float = param(
        0.003,
        unit="m",
        lo=0.0,
        hi=0.05,
        lo_open=True,
        desc="compression at which the extra force peaks",
    )


@dataclass
class RubberShear:
    """Shear creep of the rubber layer (ch. 4: horizontal force rising under a held load)."""

    enabled: bool = param(False, desc="switch the extension on")
    coefficient: float = param(
        0.0, lo=0.0, hi=5.0, desc="extra COF of surface B once fully sheared"
    )
    time_constant: float = param(
        0.3,
        unit="s",
        lo=0.0,
        hi=100.0,
        lo_open=True,
        desc="build-up while sliding (and relaxation while stuck)",
    )


@dataclass
class AirFilm:
    """Trapped-air film under the sole (ch. 4: horizontal force falling as the normal rises)."""

    enabled: bool = param(False, desc="switch the extension on")
    stiffness: float = param(
        0.0, unit="N/m", lo=0.0, hi=1e10, desc="film stiffness in parallel with the ground contact"
    )
    time_constant: float = param(
        0.02, unit="s", lo=0.0, hi=100.0, lo_open=True, desc="leak-out time of the film"
    )


@dataclass
class RigCompliance:
    """Compliant rig support under the force plate (Fig. 4.3: AFS ~20 Hz mode)."""

    enabled: bool = param(False, desc="switch the extension on")
    mass: float = param(
        20.0, unit="kg", lo=0.0, hi=1e4, lo_open=True, desc="modal mass of the plate and frame"
    )
    frequency: float = param(
        20.0, unit="Hz", lo=0.0, hi=1e4, lo_open=True, desc="natural frequency of the support"
    )
    damping_ratio: float = param(0.1, lo=0.0, hi=10.0, desc="zeta of the support")


@dataclass
class SoleParams:
    """The sole plant's parameters (``sole.*``; defaults = config/sole.yaml)."""

    masses: Masses = field(default_factory=Masses)
    geometry: Geometry = field(default_factory=Geometry)
    walls: Walls = field(default_factory=Walls)
    air: Air = field(default_factory=Air)
    valves: Valves = field(default_factory=Valves)
    refill: Refill = field(default_factory=Refill)
    ground_contact: Contact = field(default_factory=Contact)
    inner_contact: Contact = field(default_factory=_inner_contact)
    ground_friction: Friction = field(default_factory=Friction)
    floor: FloorFilm = field(default_factory=FloorFilm)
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

    def validate(self, prefix: str = "sole") -> SoleParams:
        validate_sole(self, prefix)
        return self

    def cross_check(self, path: str):
        if self.inner_engage_gap() >= self.geometry.bladder_height + 1e-12 and self.walls.attached:
            raise ParameterError(
                f"{path}.inner_contact.engage_gap",
                "an attached sole cannot engage inner contact above its walls",
            )
        if self.floor.wet and self.ground_friction.law not in ("coulomb", "stribeck"):
            raise ParameterError(
                f"{path}.ground_friction.law",
                f"a contaminated floor ({self.floor.contaminant}) takes its friction from the "
                f"film (coulomb or stribeck stick test); {self.ground_friction.law!r} has none",
            )


def validate_sole(p: SoleParams, prefix: str = "sole") -> None:
    """Refuse malformed or physically impossible parameters with a message naming the field."""
    schema.validate(p, prefix)


# ---------------------------------------------------------------- dict <-> dataclass
def update_dataclass(obj, data: dict, path: str):
    """Overlay ``data`` onto dataclass ``obj`` in place; unknown keys are errors naming the field."""
    return schema.overlay(obj, data, path)


def to_dict(obj) -> dict:
    return dataclasses.asdict(obj)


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
    """The defaults overlaid with a (partial, nested or dotted) mapping, validated."""
    return schema.from_dict(SoleParams, data, path)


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
    ap.add_argument(
        "--write-config",
        action="store_true",
        help="regenerate config/sole.yaml from the dataclass defaults",
    )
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
