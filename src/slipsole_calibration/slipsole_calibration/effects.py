"""The catalogue of candidate effects: named model extensions the calibration can switch on.

Each entry is a documented extension of the sole model (docs/calibration.md) with physical
parameters, bounds and units, and the fields it sets in the sole parameters (``params.py``) or
the sensor specs (``sensors.py``). The physics is in ``physics/effects.py`` (new effects) or
already in the core (valve minor loss, viscous friction, impact COF rise, sensor delay);
this module only maps parameter values onto those fields.

Fitting happens in a normalised coordinate u in [0, 1] per parameter (logarithmic where the
parameter spans decades), so that every parameter has the same finite-difference step and
the same multi-start grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from slipsole_sim.params import SoleParams


@dataclass(frozen=True)
class EffectParam:
    name: str
    unit: str
    low: float
    high: float
    log: bool
    default: float  # used when the parameter is not fitted
    fit: bool = True
    description: str = ""

    def to_u(self, x: float) -> float:
        x = min(max(x, self.low), self.high)
        if self.log:
            return (math.log(x) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (x - self.low) / (self.high - self.low)

    def from_u(self, u: float) -> float:
        u = min(max(u, 0.0), 1.0)
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def dx_du(self, u: float) -> float:
        """Derivative of the physical value with respect to u (for confidence intervals)."""
        if self.log:
            return self.from_u(u) * (math.log(self.high) - math.log(self.low))
        return self.high - self.low


@dataclass(frozen=True)
class Effect:
    name: str
    kind: str  # "plant" (changes the simulation) or "sensor" (changes what a sensor reports)
    title: str
    evidence: str  # where the thesis saw it
    model: str  # the model extension, in one sentence
    params: tuple
    fields: dict = field(default_factory=dict)  # parameter -> sole field it sets

    @property
    def fitted(self) -> tuple:
        return tuple(p for p in self.params if p.fit)

    def param(self, name: str) -> EffectParam:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def full_values(self, values: dict) -> dict:
        out = {p.name: p.default for p in self.params}
        out.update(values)
        return out

    def apply(self, sole: SoleParams, values: dict) -> None:
        """Switch the effect on in ``sole`` (in place) with the given parameter values."""
        v = self.full_values(values)
        _APPLY[self.name](sole, v)

    def applicable(self, setup, sensors: list) -> str | None:
        """None if the effect can act on this set-up; otherwise why it cannot."""
        p = setup.params
        n = self.name
        if n in ("outer_wall_stiffness", "initial_buckling"):
            if p.masses.single_mass or p.walls.model == "off":
                return "the set-up has no bladder walls"
        if n == "valve_manifold_loss":
            if not p.air.enabled or p.masses.single_mass:
                return "the set-up has no air in the bladders"
            if not setup.valve_events and setup.trigger is None:
                return "no valve opens in this run"
        if n == "sensor_delay" and len(sensors) < 2:
            return "a delay of the only sensor is a time offset (needs two sensors)"
        return None


def _outer(sole, v):
    sole.outer_wall_stiffness.enabled = True
    sole.outer_wall_stiffness.stiffness = v["stiffness"]


def _buckling(sole, v):
    sole.initial_buckling.enabled = True
    sole.initial_buckling.peak_force = v["peak_force"]
    sole.initial_buckling.peak_compression = v["peak_compression"]


def _manifold(sole, v):
    sole.valves.minor_loss_coefficient = v["minor_loss_coefficient"]


def _rubber(sole, v):
    sole.rubber_shear.enabled = True
    sole.rubber_shear.coefficient = v["coefficient"]
    sole.rubber_shear.time_constant = v["time_constant"]


def _viscous(sole, v):
    f = sole.ground_friction
    if f.law == "coulomb":
        # Stribeck law with a vanishing Stribeck speed: Coulomb plus the viscous rise alone
        f.law = "stribeck"
        f.stribeck_velocity = 1e-6
    f.viscous = v["viscous"]


def _rig(sole, v):
    r = sole.rig_compliance
    r.enabled = True
    r.mass = v["mass"]
    r.frequency = v["frequency"]
    r.damping_ratio = v["damping_ratio"]


def _film(sole, v):
    sole.air_film.enabled = True
    sole.air_film.stiffness = v["stiffness"]
    sole.air_film.time_constant = v["time_constant"]


def _impact(sole, v):
    f = sole.ground_friction
    f.impact_cof_rise = v["rise"]
    f.impact_cof_ref = v["reference_force"]
    f.impact_cof_scale = v["scale"]


def _sensor_noop(sole, v):
    pass


_APPLY = {
    "outer_wall_stiffness": _outer,
    "initial_buckling": _buckling,
    "valve_manifold_loss": _manifold,
    "rubber_shear": _rubber,
    "viscous_friction": _viscous,
    "rig_compliance": _rig,
    "air_film": _film,
    "impact_cof_rise": _impact,
    "sensor_delay": _sensor_noop,
}

P = EffectParam
CATALOGUE = {
    e.name: e
    for e in [
        Effect(
            "outer_wall_stiffness",
            "plant",
            "Outer-wall stiffness",
            "compression test ~37 % stiffer than the post-buckled model in 5-30 mm (Fig. 4.4, R11)",
            "a linear spring F = k (H - gap) of the outer walls in parallel with the inner walls",
            (
                P(
                    "stiffness",
                    "N/m",
                    1.0,
                    1e5,
                    True,
                    30.0,
                    description="combined axial stiffness of the outer walls",
                ),
            ),
            {"stiffness": "outer_wall_stiffness.stiffness"},
        ),
        Effect(
            "initial_buckling",
            "plant",
            "Initial buckling (pre-buckling column stiffness)",
            "abrupt force rise in the first 0-5 mm of the compression test (Fig. 4.4)",
            "an extra wall force F_b s exp(1 - s), s = compression / u_b, before the walls buckle",
            (
                P(
                    "peak_force",
                    "N",
                    0.1,
                    5000.0,
                    True,
                    5.0,
                    description="extra force at the snap-through",
                ),
                P(
                    "peak_compression",
                    "m",
                    5e-4,
                    0.015,
                    True,
                    0.003,
                    description="compression at the peak",
                ),
            ),
            {
                "peak_force": "initial_buckling.peak_force",
                "peak_compression": "initial_buckling.peak_compression",
            },
        ),
        Effect(
            "valve_manifold_loss",
            "plant",
            "Valve-manifold (minor) flow loss",
            "standing deflation 600 ms measured vs 400 ms simulated (Fig. 4.5, R4)",
            "a minor-loss coefficient K: extra drop K rho Q^2 / (2 A^2) in each valve's tube flow",
            (
                P(
                    "minor_loss_coefficient",
                    "-",
                    0.1,
                    1e4,
                    True,
                    10.0,
                    description="manifold minor-loss coefficient K, on the tube bore",
                ),
            ),
            {"minor_loss_coefficient": "valves.minor_loss_coefficient"},
        ),
        Effect(
            "sensor_delay",
            "sensor",
            "Signal delay of one sensor",
            "6 ms filtering delay between load cell and force plate (ch. 4)",
            "the sensor's samples show the truth `delay` seconds late (sensors: per-sensor delay)",
            (
                P(
                    "delay",
                    "s",
                    0.0,
                    0.08,
                    False,
                    0.005,
                    description="delay of the sensor relative to the others",
                ),
            ),
            {"delay": "sensors.<sensor>.delay"},
        ),
        Effect(
            "rubber_shear",
            "plant",
            "Shear creep of the rubber layer",
            "horizontal force keeps rising while a high normal load is held (Fig. 4.14-4.15)",
            "an extra ground COF mu_sh z, z building up to 1 with time constant tau while sliding",
            (
                P("coefficient", "-", 1e-3, 2.0, True, 0.05, description="extra COF when sheared"),
                P("time_constant", "s", 0.01, 10.0, True, 0.3, description="build-up time"),
            ),
            {
                "coefficient": "rubber_shear.coefficient",
                "time_constant": "rubber_shear.time_constant",
            },
        ),
        Effect(
            "viscous_friction",
            "plant",
            "Viscous rise of friction",
            "Mold Max friction test: friction rising again after the kinetic dip (Fig. 3.15)",
            "the ground COF rises with sliding speed: mu_k + c_v |v| (Stribeck law's viscous term)",
            (P("viscous", "s/m", 1e-3, 5.0, True, 0.5, description="viscous COF slope c_v"),),
            {"viscous": "ground_friction.viscous"},
        ),
        Effect(
            "rig_compliance",
            "plant",
            "Rig compliance",
            "AFS natural frequency ~20 Hz, 6 Hz responses, load-holding dips (Fig. 4.3, 4.7)",
            "the force plate and frame are a mass on a spring and damper under the sole",
            (
                P(
                    "frequency",
                    "Hz",
                    2.0,
                    200.0,
                    True,
                    20.0,
                    description="support natural frequency",
                ),
                P("damping_ratio", "-", 0.01, 1.0, True, 0.1, description="support damping ratio"),
                P(
                    "mass",
                    "kg",
                    1.0,
                    500.0,
                    True,
                    20.0,
                    fit=False,
                    description="modal mass of plate and frame (fixed: weakly identifiable)",
                ),
            ),
            {
                "frequency": "rig_compliance.frequency",
                "damping_ratio": "rig_compliance.damping_ratio",
                "mass": "rig_compliance.mass",
            },
        ),
        Effect(
            "air_film",
            "plant",
            "Trapped-air film under the sole",
            "horizontal force falling as the normal force rises in the unloaded-impact test (ch. 4)",
            "a frictionless Maxwell element (film stiffness k_f, leak time tau) beside the contact",
            (
                P("stiffness", "N/m", 1e4, 1e9, True, 1e6, description="film stiffness k_f"),
                P("time_constant", "s", 1e-3, 1.0, True, 0.02, description="leak-out time tau"),
            ),
            {"stiffness": "air_film.stiffness", "time_constant": "air_film.time_constant"},
        ),
        Effect(
            "impact_cof_rise",
            "plant",
            "COF rising during impact",
            "simplified horizontal test: COF rising with the impact load (Fig. 4.15-4.16)",
            "mu_s, mu_k + rise (1 - exp(-max(0, N - N_ref) / N_c)) on the ground",
            (
                P("rise", "-", 1e-3, 2.0, True, 0.1, description="largest added COF"),
                P(
                    "reference_force",
                    "N",
                    0.0,
                    5000.0,
                    False,
                    1000.0,
                    description="normal force above which the COF rises",
                ),
                P(
                    "scale",
                    "N",
                    10.0,
                    1e4,
                    True,
                    500.0,
                    description="normal-force scale of the rise",
                ),
            ),
            {
                "rise": "ground_friction.impact_cof_rise",
                "reference_force": "ground_friction.impact_cof_ref",
                "scale": "ground_friction.impact_cof_scale",
            },
        ),
    ]
}
del P

EFFECT_NAMES = tuple(CATALOGUE)
