"""A population of walkers and floors: steps drawn over gait speed, body mass and floor friction.

ROS-free. ``generate_population(n, seed)`` yields n independent gait steps (``plant.Setup``,
``gait.build_gait_setup``) whose walker and floor are drawn per step from
:class:`PopulationParams`:

* body mass, uniform over 50-110 kg;
* gait speed, uniform over 0.8-1.8 m/s (slow to fast walking); the stance duration and the
  duty factor follow from it by :func:`stance_from_speed` (stance shortens with speed, from
  ~0.8 s at 0.8 m/s to ~0.54 s at 1.8 m/s; approximate, after the speed dependence of
  stance and cadence in Winter 1991, The Biomechanics and Motor Control of Human Gait, and
  Hebenstreit et al. 2015, Hum Mov Sci 43: 118-124, from memory), with a +-4 % per-step
  variation; the heel's forward contact velocity and the required-COF peaks (braking and
  propulsive) scale with speed / 1.3 m/s, the speed the GaitParams defaults describe (an
  assumption, after the faster heel contact and higher utilised COF of faster walking,
  Lockhart et al. 2003, Burnfield and Powers 2006, Ergonomics 49(10): 982-995; the
  proportionality is not from the papers);
* the floor: a band drawn by its weight, then mu_s uniform in the band and mu_k = mu_s x a
  kinetic ratio. From icy (water, oil or soap on smooth floors, ice: mu 0.05-0.15; Chang et
  al. 2001) through low and the in-between band (0.25-0.35: the braking RCOF peak of
  0.17-0.25 is close, micro-slips that recover) to dry (0.35-0.6).

Every step carries truth labels from the ground truth (the contact point's sliding,
``gait.annotate_truth``), never given to a detector: :func:`step_label` = ``dangerous``
(reaches 0.5 m/s or slides 10 cm), ``recoverable`` (a slip, 3 cm or 0.2 m/s, that stays
below both) or ``normal``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from slipsole_common import schema
from slipsole_common.schema import ParameterError, param

from .gait import Floor, GaitParams, build_gait_setup
from .params import SoleParams

Range = tuple[float, float]

LABELS = ("normal", "recoverable", "dangerous")
REFERENCE_SPEED = 1.3  # m/s: the speed the GaitParams defaults describe


@dataclass
class FloorBand:
    """One band of floors: its share of the steps and its friction."""

    weight: float = param(1.0, lo=0.0, hi=1e6, desc="relative share of the steps on this band")
    mu_s: Range = param((0.45, 0.60), lo=0.0, hi=10.0, lo_open=True, desc="static COF, uniform")
    kinetic_ratio: Range = param(
        (0.75, 0.90),
        lo=0.0,
        hi=1.0,
        lo_open=True,
        desc="mu_k / mu_s (kinetic below static; Chang et al. 2001)",
    )


def _band(weight, mu_s, ratio=(0.75, 0.90)):
    return field(default_factory=lambda: FloorBand(weight, mu_s, ratio))


@dataclass
class FloorBands:
    """The floors of the population, icy to dry (Chang et al. 2001; module doc)."""

    icy: FloorBand = _band(0.25, (0.05, 0.15), (0.6, 0.9))
    low: FloorBand = _band(0.15, (0.15, 0.25))
    between: FloorBand = _band(0.35, (0.25, 0.35))
    dry: FloorBand = _band(0.25, (0.35, 0.60))

    def cross_check(self, path: str):
        if sum(b.weight for b in self.bands().values()) <= 0:
            raise ParameterError(f"{path}", "at least one band needs a positive weight")

    def bands(self) -> dict:
        return {"icy": self.icy, "low": self.low, "between": self.between, "dry": self.dry}


@dataclass
class PopulationParams:
    """Walkers and floors of a population of steps (module doc)."""

    body_mass: Range = param(
        (50.0, 110.0), unit="kg", lo=0.0, hi=500.0, lo_open=True, desc="uniform per step"
    )
    speed: Range = param(
        (0.8, 1.8),
        unit="m/s",
        lo=0.3,
        hi=2.5,
        desc="gait speed, uniform per step (slow to fast walking)",
    )
    stance_variation: float = param(
        0.04, lo=0.0, hi=0.5, desc="per-step relative spread of the stance time about the speed's"
    )
    floors: FloorBands = field(default_factory=FloorBands)

    def validate(self, path: str = "population") -> PopulationParams:
        schema.validate(self, path)
        return self


# (speed m/s, stance s, duty factor): approximate, module doc
_SPEED_TABLE = np.array(
    [
        [0.8, 0.80, 0.640],
        [1.0, 0.72, 0.630],
        [1.3, 0.65, 0.610],
        [1.6, 0.58, 0.600],
        [1.8, 0.54, 0.590],
    ]
)


def stance_from_speed(speed: float) -> tuple[float, float]:
    """(stance duration s, duty factor) at a gait speed (m/s), interpolated in the table."""
    if not 0.3 <= speed <= 2.5:
        raise ParameterError("speed", f"must be within [0.3, 2.5] m/s, got {speed!r}")
    tab = _SPEED_TABLE
    return float(np.interp(speed, tab[:, 0], tab[:, 1])), float(
        np.interp(speed, tab[:, 0], tab[:, 2])
    )


def draw_walker(pop: PopulationParams, rng) -> dict:
    """One step's walker and floor (fixed draw order)."""
    bands = pop.floors.bands()
    names = list(bands)
    w = np.array([bands[n].weight for n in names], dtype=float)
    band = names[int(rng.choice(len(names), p=w / w.sum()))]
    b = bands[band]
    mu_s = float(rng.uniform(*b.mu_s))
    mu_k = mu_s * float(rng.uniform(*b.kinetic_ratio))
    mass = float(rng.uniform(*pop.body_mass))
    speed = float(rng.uniform(*pop.speed))
    stance, duty = stance_from_speed(speed)
    stance *= 1.0 + pop.stance_variation * float(rng.uniform(-1.0, 1.0))
    return {
        "floor_band": band,
        "mu_s": mu_s,
        "mu_k": mu_k,
        "body_mass": mass,
        "speed": speed,
        "stance_time": stance,
        "duty_factor": duty,
    }


def walker_gait(base: GaitParams, w: dict) -> GaitParams:
    """``base`` with the walker's mass, stance, heel speed and floor fixed (a copy)."""
    g = copy.deepcopy(base)
    g.body_mass = (w["body_mass"], w["body_mass"])
    g.stance_time = (w["stance_time"], w["stance_time"])
    g.duty_factor = (w["duty_factor"], w["duty_factor"])
    k = w["speed"] / REFERENCE_SPEED
    lo, hi = g.heel.horizontal_velocity
    g.heel.horizontal_velocity = (lo * k, hi * k)
    sh = g.shear
    sh.rcof_peak = (sh.rcof_peak[0] * k, sh.rcof_peak[1] * k)
    sh.propulsion_rcof_peak = (sh.propulsion_rcof_peak[0] * k, sh.propulsion_rcof_peak[1] * k)
    g.dry_floor = Floor(mu_s=(w["mu_s"], w["mu_s"]), mu_k=(w["mu_k"], w["mu_k"]))
    g.floor = "dry"  # the drawn floor, whatever its band
    return g


def generate_population(
    n: int,
    seed: int = 0,
    *,
    population: PopulationParams | None = None,
    gait: GaitParams | None = None,
    sole: SoleParams | None = None,
    start: int = 0,
):
    """Yield steps ``start .. n-1`` of the population (Setup); step i draws from its own
    stream ``SeedSequence(seed, spawn_key=(i,))``, so it is the same whatever n is.

    ``setup.meta`` holds the walker (``floor_band``, ``speed``, ``body_mass``, mu) and the
    step's drawn values; its ``floor`` is the band name and ``kind`` is ``population``.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ParameterError("n", f"must be a non-negative integer, got {n!r}")
    pop = (population or PopulationParams()).validate()
    base = (gait or GaitParams()).validate("gait")
    sole = sole or SoleParams()
    for i in range(start, n):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
        w = draw_walker(pop, rng)
        g = walker_gait(base, w)
        meta = {
            "seed": seed,
            "step_index": i,
            "batch_kind": "population",
            "kind": "population",
            "floor": w["floor_band"],
            **w,
        }
        yield build_gait_setup(g, sole, rng, name=f"gait-population-{seed}-{i}", meta=meta)


def step_label(truth: dict) -> str:
    """``dangerous`` | ``recoverable`` | ``normal`` from gait.annotate_truth's result."""
    if truth["dangerous"]:
        return "dangerous"
    if truth["slip"]:
        return "recoverable"
    return "normal"
