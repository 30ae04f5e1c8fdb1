"""The fitting problem: a model (``Spec``: the effects switched on, their free parameters) and
the measured runs fitted together (``Problem``: shared effect parameters, one time offset per
run), with the residual vector the least squares minimises and the statistics (RMS per
channel and phase against the floor, fitted and held-out parts, BIC) that judge a fit.

The parameter vector x is the free effect parameters in their normalised coordinate
(``effects.EffectParam.to_u``) followed by one time offset per run, divided by the run's
alignment window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .effects import CATALOGUE
from .phases import PHASES
from .run_model import rms, rms_trim


@dataclass
class Spec:
    """A model: the effects switched on, which parameters are free, and their values."""

    effects: list = field(default_factory=list)  # [(name, sensor or None)]
    values: dict = field(default_factory=dict)  # (name, sensor) -> {param: value}

    def key(self):
        return "+".join(n if s is None else f"{n}[{s}]" for n, s in self.effects) or "baseline"


def free_params(spec: Spec) -> list:
    """[(effect, sensor, EffectParam)] of the fitted parameters of ``spec``, in x order."""
    out = []
    for name, sensor in spec.effects:
        for p in CATALOGUE[name].fitted:
            out.append((name, sensor, p))
    return out


class Problem:
    """All fitting runs together: shared effect parameters, one time offset per run."""

    def __init__(self, models: list, opts, correlation_factor: float = 1.0):
        self.models = models
        self.opts = opts
        # effective samples per sample of the noise (``noise_correlation_factor``): divides
        # the evidence (BIC) and inflates the parameter covariance
        self.correlation_factor = correlation_factor
        # time offsets enter x divided by each run's alignment window (x in [-1, 1]), so that
        # the finite-difference step (relative, 3e-3) is a small fraction of a sample
        self.off_scale = np.array([m.max_off for m in models])

    def split(self, spec: Spec, x: np.ndarray):
        free = free_params(spec)
        nf = len(free)
        vals = {k: dict(v) for k, v in spec.values.items()}
        for (name, sensor, p), u in zip(free, x[:nf]):
            vals.setdefault((name, sensor), {})[p.name] = p.from_u(float(u))
        offsets = np.asarray(x[nf:]) * self.off_scale
        plant = []
        delays: dict[str, float] = {}  # sensor -> delay (s)
        for name, sensor in spec.effects:
            v = CATALOGUE[name].full_values(vals.get((name, sensor), {}))
            if CATALOGUE[name].kind == "plant":
                plant.append((name, v))
            else:
                delays[sensor] = delays.get(sensor, 0.0) + v["delay"]
        return tuple(plant), delays, offsets, vals

    def evaluate(self, spec: Spec, x: np.ndarray, tolerant: bool = False):
        plant, delays, offsets, vals = self.split(spec, x)
        out = []
        for m, off in zip(self.models, offsets):
            truth, setup = m.simulate(plant)
            pred = m.predict(truth, setup, float(off), delays)
            out.append((pred, m.residuals(pred, tolerant), truth, setup))
        return out, vals

    def coarse_offsets(self, spec: Spec, x: np.ndarray) -> np.ndarray:
        plant, delays, offsets, vals = self.split(spec, x)
        out = []
        for m in self.models:
            truth, setup = m.simulate(plant)
            out.append(m.coarse_offset(truth, setup, delays))
        return np.array(out) / self.off_scale

    def fit_vector(self, spec: Spec, x: np.ndarray) -> np.ndarray:
        ev, _ = self.evaluate(spec, x)
        parts = []
        for m, (_, res, _, _) in zip(self.models, ev):
            for n in m.names:
                parts.append(res[n][0][m.fit[n]])
        return np.concatenate(parts) if parts else np.zeros(1)

    def stats(self, spec: Spec, x: np.ndarray, phases=None) -> dict:
        ev, vals = self.evaluate(spec, x, tolerant=True)
        rss_fit = 0.0
        n_fit = 0
        rss_hold = 0.0
        n_hold = 0
        per = []
        for mi, (m, (_pred, res, _truth, _setup)) in enumerate(zip(self.models, ev)):
            ch = {}
            for n in m.names:
                z, b = res[n]
                f, h = m.fit[n], m.hold[n]
                rss_fit += float(np.sum(z[f] ** 2))
                n_fit += int(f.sum())
                rss_hold += float(np.sum(z[h] ** 2))
                n_hold += int(h.sum())
                fl = m.last_floor[n]
                d = {
                    "rms": rms((z * fl)[f]),
                    "holdout_rms": rms((z * fl)[h]),
                    "n_fit": int(f.sum()),
                    "n_hold": int(h.sum()),
                    "ratio": rms(z[f]),
                    "holdout_ratio": rms(z[h]),
                    "bias": b,
                    "ratio_trim": rms_trim(z[f]),
                    "holdout_ratio_trim": rms_trim(z[h]),
                    "rms_all": rms(z * fl),
                    "ratio_all": rms(z),
                    "measurement_floor": m.last_meas_floor[n],
                    "ratio_measurement_floor": rms(z * fl) / m.last_meas_floor[n]
                    if m.last_meas_floor[n] > 0
                    else math.inf,
                    "spread": m.spread[n],
                }
                if phases is not None:
                    lab = phases[mi][n]
                    d["phases"] = {}
                    for k, ph in enumerate(PHASES):
                        sel = lab == k
                        if sel.sum() >= 1:
                            d["phases"][ph] = {
                                "n": int(sel.sum()),
                                "rms": rms((z * fl)[sel]),
                                "ratio": rms(z[sel]),
                            }
                ch[n] = d
            per.append(ch)
        k = len(x)
        N = max(n_fit, 1)
        nu = self.correlation_factor
        bic = (N / nu) * math.log(max(rss_fit, 1e-300) / N) + k * math.log(N / nu)
        return {
            "rss": rss_fit,
            "n": n_fit,
            "rss_hold": rss_hold,
            "n_hold": n_hold,
            "bic": bic,
            "channels": per,
            "values": vals,
            "ev": ev,
        }


def noise_correlation_factor(models) -> float:
    """1 + 2 sum of the noise autocorrelation (lags 1..6, ``noise_estimate``; only positive
    correlation inflates), the median over channels (>= 1)."""
    fs = [
        1.0 + 2.0 * float(np.sum(np.clip(m.noise_rho[n][1:], 0.0, None)))
        for m in models
        for n in m.names
        if len(m.meas[n]) >= 64
    ]
    return float(np.median(fs)) if fs else 1.0


def soft_l1(z, f):
    """The soft-l1 loss of residuals z at scale f (scipy's, times 2 f^2: its cost per sample)."""
    return 2.0 * f * f * (np.sqrt(1.0 + (z / f) ** 2) - 1.0)
