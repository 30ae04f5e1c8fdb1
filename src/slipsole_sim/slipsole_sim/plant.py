"""The sole plant: state, static equilibrium, advancing in time, valve commands, results.

This is the ROS-free core the plant node, batch sweeps, bag evaluation and calibration share.
It holds no physics of its own: forces come from ``physics/`` through ``engine``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from . import engine as E
from .params import SoleParams
from .physics.air import ideal_gas_moles, ideal_gas_pressure
from .physics.contact import hertz_contact_force
from .physics.film import steady_separation, supply_separation
from .physics.walls import axial_wall_force

ALL_BLADDERS = 0b1111


@dataclass
class Setup:
    """Everything one run needs: parameters, inputs, events and initial conditions."""

    params: SoleParams
    duration: float
    forces: np.ndarray | None = None  # rows: t, fx1, fy1, fx2, fy2 (N), piecewise linear
    drive: np.ndarray | None = None  # rows: t, x1, y1 (m) for a position-driven M1 (rigs)
    drive_x: bool = False
    drive_y: bool = False
    valve_events: list = field(default_factory=list)  # (t, mask, open)
    trigger: tuple | None = None  # (slip speed m/s, not before t s, mask)
    initial: dict = field(default_factory=dict)  # vx1, vx2, vy1, vy2, x1, x2, y1 (drop height)
    equilibrium: bool = True  # start from static equilibrium under the initial vertical load
    name: str = ""
    meta: dict = field(default_factory=dict)


class Plant:
    """Advance the sole model; read results as named arrays (SI units)."""

    def __init__(self, setup: Setup):
        self.setup = setup
        p = setup.params
        self.params = p
        self.P = E.pack_params(p, setup.drive_x, setup.drive_y, setup.trigger)
        self.ftab = _table(setup.forces, 5)
        self.dtab = _table(setup.drive, 3)
        ev = sorted(setup.valve_events, key=lambda e: e[0])
        self.events = np.array([[float(t), float(m), 1.0 if o else 0.0] for t, m, o in ev]).reshape(
            -1, 3
        )
        self.S = np.zeros(E.N_STATE)
        self.D = np.zeros(E.N_DISC)
        self.D[E.DVT0 : E.DVT0 + 4] = -1.0
        self.D[E.DDIR_A] = 0.0
        self.t = 0.0
        self.rec_every = max(1, int(round(p.integrator.record_interval / p.integrator.dt)))
        self._chunks: list[np.ndarray] = []
        self._initialise()

    # ------------------------------------------------------------------ set-up
    def _initialise(self):
        p, s, S = self.params, self.setup, self.S
        H = p.geometry.bladder_height
        A = p.bladder_area()
        T = p.air.temperature
        n_bl = p.geometry.n_bladders
        # bladders refilled to atmospheric at full height by the check valve in swing
        n0 = ideal_gas_moles(p.air.atmospheric_pressure, A * H, T) if p.air.enabled else 0.0
        S[E.SN0 : E.SN0 + n_bl] = n0
        gy = -p.environment.gravity * math.cos(math.radians(p.environment.slope_deg))
        fy1 = float(self.ftab[0, 2]) if len(self.ftab) else 0.0
        fy2 = float(self.ftab[0, 4]) if len(self.ftab) else 0.0
        m1 = 0.0 if p.masses.single_mass else p.masses.m1
        load_top = m1 * -gy - fy1  # N pressing on the bladders
        if s.equilibrium and not p.masses.single_mass and "y1" not in s.initial:
            gap = self.equilibrium_gap(load_top)
        else:
            gap = s.initial.get("y1", H)
        # what M1 presses onto M2 through the bladders at this gap (0 when it hangs above them)
        support = self.vertical_support(gap) if not p.masses.single_mass else 0.0
        load_ground = max(support, 0.0) + p.masses.m2 * -gy - fy2
        # a compliant rig support (effect rig_compliance) starts deflected by the load it carries
        rig = p.rig_compliance.enabled
        if s.equilibrium and load_ground > 0:
            c = p.ground_contact
            pen = (load_ground / c.stiffness) ** (1.0 / c.exponent)
            yb = -load_ground / self.P[E.P_RC_K] if rig else 0.0
            S[E.SYB] = yb
            S[E.SY2] = yb - pen
            self.D[E.DGC_ON] = 1.0
            self.D[E.DGC_V0] = 0.0
        else:
            S[E.SY2] = s.initial.get("y2", 0.0)
        S[E.SY1] = S[E.SY2] + gap if "y1" not in s.initial else S[E.SY2] + s.initial["y1"]
        if gap < p.inner_engage_gap():
            self.D[E.DIC_ON] = 1.0
        S[E.SX1] = s.initial.get("x1", 0.0)
        S[E.SX2] = s.initial.get("x2", 0.0)
        S[E.SVX1] = s.initial.get("vx1", s.initial.get("vx", 0.0))
        S[E.SVX2] = s.initial.get("vx2", s.initial.get("vx", 0.0))
        S[E.SVY1] = s.initial.get("vy1", 0.0)
        S[E.SVY2] = s.initial.get("vy2", 0.0)
        if p.masses.single_mass:
            S[E.SX1] = S[E.SY1] = S[E.SVX1] = S[E.SVY1] = 0.0
        self.D[E.DPREV_X1] = S[E.SX1]
        self.D[E.DPREV_X2] = S[E.SX2]
        self.D[E.DDIR_A] = np.sign(S[E.SVX1] - S[E.SVX2])
        self.D[E.DDIR_B] = np.sign(S[E.SVX2])
        if p.floor.wet:
            # the film: drained to its steady state under a sole that stands (or slides) on the
            # floor at the start, the full contaminant layer under one about to touch down
            fp = self.P[E.P_FM0 : E.P_FM1]
            if self.D[E.DGC_ON] > 0.5 and load_ground > 0.0:
                E.film_set(self.P, self.D, steady_separation(load_ground, abs(S[E.SVX2]), fp))
            else:
                E.film_set(self.P, self.D, supply_separation(fp))

    def vertical_support(self, gap: float) -> float:
        """Static upward force of air, walls and inner contact on M1 at a given gap (N)."""
        p = self.params
        P = self.P
        A = p.bladder_area()
        H = p.geometry.bladder_height
        f = 0.0
        if p.air.enabled:
            V = A * max(gap, p.geometry.min_gap)
            for i in range(p.geometry.n_bladders):
                f += (
                    ideal_gas_pressure(self.S[E.SN0 + i], V, p.air.temperature)
                    - p.air.atmospheric_pressure
                ) * A
        if p.walls.model == "post_buckled" and (p.walls.attached or gap < H):
            fw = p.geometry.n_inner_walls * axial_wall_force(
                gap - H,
                P[E.P_K_PB],
                P[E.P_K_SOLID],
                P[E.P_K_TENSION],
                P[E.P_U_COLLAPSE],
                P[E.P_W_FILLET],
            )
            f += max(fw, 0.0) if not p.walls.attached else fw
        elif p.walls.model == "linear" and (p.walls.attached or gap < H):
            f += -p.walls.linear_stiffness * (gap - H)
        if p.walls.model != "off" and (p.walls.attached or gap < H):
            f += E.vertical_effect_force(P, H - gap, p.walls.attached)
        c = p.inner_contact
        f += hertz_contact_force(c.stiffness, p.inner_engage_gap() - gap, c.exponent)
        return f

    def equilibrium_gap(self, load: float) -> float:
        """Gap at which the bladders carry ``load`` newtons statically (brentq on the support)."""
        H = self.params.geometry.bladder_height
        lo = self.params.geometry.min_gap * 0.5
        hi = H * 1.5 if self.params.walls.attached else H
        g = lambda x: self.vertical_support(x) - load
        if g(hi) >= 0.0:
            return hi if self.params.walls.attached else H
        if g(lo) <= 0.0:
            return lo
        return brentq(g, lo, hi, xtol=1e-12)

    # ------------------------------------------------------------------ running
    def advance(self, t_end: float) -> int:
        """Advance to t_end (s); returns how many rows were recorded."""
        p = self.params
        n_steps = int(math.floor(t_end / p.integrator.dt + 1e-9)) - int(self.D[E.DSTEP])
        if n_steps <= 0:
            return 0
        rows = n_steps // self.rec_every + 2
        out = np.empty((rows, E.N_OUT))
        self.t, n = E.run(
            self.P,
            self.S,
            self.D,
            self.t,
            t_end,
            self.ftab,
            self.dtab,
            self.events,
            self.rec_every,
            out,
            0,
        )
        if n:
            self._chunks.append(out[:n])
        return n

    def run(self) -> Result:
        self.advance(self.setup.duration)
        return self.result()

    def command_valves(self, mask: int, open_: bool) -> None:
        """Open or close the valves of the bladders in ``mask`` now (bit i = bladder i)."""
        E._command(self.P, self.D, int(mask), bool(open_), self.t)

    def valve_fraction(self, i: int) -> float:
        return float(E.valve_fraction(self.P, self.D, i, self.t))

    @property
    def fired_at(self) -> float | None:
        return float(self.D[E.DFIRE_T]) if self.D[E.DFIRED] > 0.5 else None

    def state(self) -> dict:
        return {
            name: float(self.S[i])
            for i, name in enumerate(["x1", "y1", "vx1", "vy1", "x2", "y2", "vx2", "vy2"])
        }

    def result(self) -> Result:
        if self._chunks:
            data = np.concatenate(self._chunks)
        else:
            data = np.empty((0, E.N_OUT))
        return Result(data, self.setup, self.fired_at)


class Result:
    """Recorded truth of a run: ``r["vx2"]`` etc., names from ``engine.OUT_NAMES``."""

    def __init__(self, data: np.ndarray, setup: Setup, fired_at: float | None):
        self.data = data
        self.setup = setup
        self.fired_at = fired_at

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, E.OC[name]]

    def __len__(self):
        return self.data.shape[0]

    @property
    def names(self):
        return list(E.OUT_NAMES)

    def as_dict(self) -> dict:
        return {n: self.data[:, i] for i, n in enumerate(E.OUT_NAMES)}


def _table(arr, width):
    if arr is None:
        return np.zeros((0, width))
    a = np.asarray(arr, dtype=float)
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"table must have {width} columns, got shape {a.shape}")
    if np.any(np.diff(a[:, 0]) < 0):
        raise ValueError("table times must be non-decreasing")
    return np.ascontiguousarray(a)


def simulate(setup: Setup) -> Result:
    """Run a setup to its duration and return the recorded result."""
    return Plant(setup).run()
