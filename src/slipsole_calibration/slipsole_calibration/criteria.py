"""The verdict's criteria: when a channel or phase shows a discrepancy, when a candidate
brings real evidence, when a model explains the runs (every threshold of ``Options``, widened
for correlated noise).

``d`` below is one channel's statistics (``Problem.stats``: ratio, ratio_trim, phases...).
"""

from __future__ import annotations

import math

from .effects import CATALOGUE
from .report import Discrepancy


def spread_scale(d: dict) -> float:
    """sqrt(spread) of a channel's stats: how much wider than for white noise its RMS scatters.

    An RMS over correlated noise, and the floor estimated from it, scatter as if they had
    ``1 / spread`` as many samples (spread = 1 + 2 sum rho_k^2, 1 for white noise)."""
    return math.sqrt(max(d.get("spread", 1.0), 1.0))


def widened(ratio: float, d: dict) -> float:
    """A ratio threshold set for white noise, its margin above 1 times ``spread_scale``."""
    return 1.0 + (ratio - 1.0) * spread_scale(d)


def discrepancies(st, models, opts) -> list:
    """Every channel (over the run) and phase of each run whose RMS is above its floor by
    more than ``disc_ratio`` / ``phase_ratio`` (``Discrepancy``)."""
    out = []
    for mi, ch in enumerate(st["channels"]):
        for n, d in ch.items():
            if d["ratio"] > widened(opts.disc_ratio, d):
                out.append(Discrepancy(mi, n, "all", d["ratio"]))
            for ph, pd in d.get("phases", {}).items():
                if pd["n"] >= opts.min_phase and pd["ratio"] > widened(opts.phase_ratio, d):
                    out.append(Discrepancy(mi, n, ph, pd["ratio"]))
    return out


def significant(c, base, opts) -> bool:
    """A candidate that brings real evidence: BIC lower by min_delta_bic, and the residual of
    some channel lower by at least min_improvement noise floors (a systematic model error of
    a few per cent cannot name an effect)."""
    if c.get("bic") is None or c.get("pruned") or c["delta_bic"] >= -opts.min_delta_bic:
        return False
    # every fitted parameter must be determined: its 95 % interval narrower than half of
    # its (normalised) range; an undetermined parameter fits noise or a model error
    for (name, _sensor), pv in c.get("ci", {}).items():
        for pname, (lo, hi) in pv.items():
            par = CATALOGUE[name].param(pname)
            if par.to_u(hi) - par.to_u(lo) > 0.5:
                c["undetermined"] = f"{name}.{pname}"
                return False
    gain = 0.0
    for cb, ca in zip(base["channels"], c["stats"]["channels"]):
        for n in cb:
            # only the part above the floor counts: a channel already within its floor
            # (ratio <= 1) shows no discrepancy to explain
            gain = max(gain, max(cb[n]["ratio"], 1.0) - max(ca[n]["ratio"], 1.0))
    c["gain"] = gain
    return gain >= opts.min_improvement


def explains(st, opts) -> bool:
    """Every channel within explained_ratio of its floor, on the fitted and the held-out part
    (the latter allowing for its fewer samples: + 2.5 / sqrt(2 n)), and every phase within
    explained_phase_ratio. The channel RMS leaves out its worst 1 % of samples (scaled so
    that pure noise still reads 1): one event the model places a step off must not veto an
    effect that explains the rest; the phase test still sees it. Each margin is widened for a
    channel whose noise is correlated (``widened``; white noise: as stated)."""
    for ch in st["channels"]:
        for d in ch.values():
            tol_hold = 2.5 / math.sqrt(2.0 * max(d.get("n_hold", 1), 1)) * spread_scale(d)
            limit = widened(opts.explained_ratio, d)
            if d["ratio_trim"] > limit or d["holdout_ratio_trim"] > limit + tol_hold:
                return False
            for pd in d.get("phases", {}).values():
                if pd["n"] >= opts.min_phase and pd["ratio"] > widened(
                    opts.explained_phase_ratio, d
                ):
                    return False
    return True
