"""The phases of a test (static load, valve opening, impact, sliding...): where in a run a
residual is judged, labelled from the simulated baseline's truth."""

from __future__ import annotations

import numpy as np

PHASES = (
    "static_load",
    "valve_opening",
    "deflation",
    "free_fall",
    "impact",
    "post_impact_sliding",
    "stick_slip",
    "sliding",
    "quasi_static_loading",
    "other",
)


def phase_labels(truth, setup) -> np.ndarray:
    """Phase of the test at each truth row (PHASES): from the simulated baseline's truth."""
    t = truth["t"]
    n = len(t)
    lab = np.full(n, PHASES.index("other"), dtype=int)
    if n == 0:
        return lab
    p = setup.params
    dt = float(np.median(np.diff(t))) if n > 1 else 1e-3

    def dilate(mask, before, after):
        out = mask.copy()
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return out
        nb, na = int(round(before / dt)), int(round(after / dt))
        for i in idx:
            out[max(0, i - nb) : min(n, i + na + 1)] = True
        return out

    speed = (
        np.abs(truth["vx2"])
        + np.abs(truth["vy2"])
        + np.abs(truth["vy1"])
        + (0.0 if p.masses.single_mass else np.abs(truth["vx1"] - truth["vx2"]))
    )
    sliding = (np.abs(truth["vx2"]) > 1e-3) & (truth["normal_ground"] > 0)
    if setup.drive_x:
        sliding |= np.abs(truth["vx2"]) > 1e-3
    static = speed < 1e-3
    moving_drive = np.zeros(n, bool)
    if setup.drive_y:
        moving_drive = np.abs(truth["vy1"]) > 1e-4
    valves = np.vstack([truth[f"valve{i}"] for i in range(4)])
    opening = np.any((valves > 0) & (valves < 1), axis=0)
    cmd_times = [e[0] for e in setup.valve_events]
    for tc in cmd_times:
        opening |= (t >= tc) & (t <= tc + p.valves.response_delay + p.valves.opening_time)
    open_ = np.any(valves >= 1.0, axis=0)
    deflating = open_ & (truth["gap"] > p.collapse_gap() + 1e-4)
    if p.masses.single_mass:
        deflating[:] = False
    if not p.masses.single_mass:
        free = (
            (truth["normal_inner"] <= 0)
            & (np.abs(truth["wall_fy"]) < 1e-9)
            & (truth["air_force"] <= 1e-9)
            & (truth["vy1"] < -1e-3)
        )
    else:
        free = truth["normal_ground"] <= 0
    onset = np.zeros(n, bool)
    for col in ("normal_inner", "normal_ground"):
        c = truth[col] > 0
        onset[1:] |= c[1:] & ~c[:-1]
    NG = truth["normal_ground"]
    dN = np.abs(np.gradient(NG, t)) if n > 2 else np.zeros(n)
    med = float(np.median(dN)) if n else 0.0
    spike = dN > max(5000.0, 20.0 * med)
    settle = t < t[0] + 0.01  # the first 10 ms: the start from equilibrium, not an event
    onset &= ~settle
    spike &= ~settle
    impact = dilate(onset, 0.005, 0.06) | dilate(spike, 0.01, 0.02)
    lock = truth["locked_ground"] + 2 * truth["locked_inner"]
    change = np.zeros(n, bool)
    change[1:] = lock[1:] != lock[:-1]
    change &= ~settle
    stick = dilate(change, 0.01, 0.01)
    first_impact = np.flatnonzero(impact)
    after_impact = np.zeros(n, bool)
    if first_impact.size:
        after_impact[first_impact[0] :] = True
    # priority: later assignments win
    lab[static] = PHASES.index("static_load")
    lab[moving_drive] = PHASES.index("quasi_static_loading")
    lab[sliding] = PHASES.index("sliding")
    lab[sliding & after_impact] = PHASES.index("post_impact_sliding")
    lab[free] = PHASES.index("free_fall")
    lab[deflating] = PHASES.index("deflation")
    lab[opening] = PHASES.index("valve_opening")
    lab[stick & ~static] = PHASES.index("stick_slip")
    lab[impact] = PHASES.index("impact")
    return lab
