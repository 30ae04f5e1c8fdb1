"""The candidate models: which catalogue effects to try on these runs (one effect, then a
second on top of the first), fitting them (``fit.FitPool``) with the statistics that rank
them, and polishing the best (more evaluations; a finer step where the fitting step's
numerical error is a sizeable part of the noise).

A candidate is a dict: the fit's (``fit.fit_spec``) plus ``spec``, ``stats``
(``Problem.stats``), ``bic``, ``delta_bic`` (against the baseline), ``values_raw``, ``ratio`` /
``holdout_ratio`` (worst channel, fitted / held-out part) and ``explains``; or
``{"key", "skipped": why, "bic": None}`` for an effect that does not apply, or
``{"key", "failed": True, "bic": None, "error"}``.
"""

from __future__ import annotations

import time

import numpy as np

from .criteria import explains
from .effects import CATALOGUE
from .fit import FitPool, FitTask, fit_spec
from .options import log
from .problem import Spec, free_params
from .run_model import HOLDOUT_REFINE


def single_specs(models, opts) -> list:
    specs: list[Spec | tuple[str, str, str]] = []  # a model, or ("skip", effect, why)
    sensors = []
    for m in models:
        for s in m.sensors:
            if s not in sensors:
                sensors.append(s)
    for name in opts.effects:
        eff = CATALOGUE[name]
        why = eff.applicable(models[0].setup, sensors)
        if why:
            specs.append(("skip", name, why))
            continue
        if eff.kind == "sensor":
            for s in sensors:
                specs.append(Spec([(name, s)], {}))
        else:
            specs.append(Spec([(name, None)], {}))
    return specs


def pair_specs(best, models, opts) -> list:
    first = best["spec"].effects[0]
    out = []
    for s in single_specs(models, opts):
        if isinstance(s, tuple):
            continue
        e = s.effects[0]
        if e[0] == first[0]:
            continue
        out.append(Spec([first, e], {}))
    return out


def fit_candidates(
    pool: FitPool, prob, specs, offsets0, start_vals, base, opts, t_start, ref_cost=None
) -> list:
    """Fit the specs (``pool``: in parallel when it has workers); statistics of each fitted
    model. ``specs`` may hold ("skip", name, why) for effects that do not apply."""
    todo = [s for s in specs if not isinstance(s, tuple)]
    skipped = [s for s in specs if isinstance(s, tuple)]
    out = [{"key": n, "skipped": why, "bic": None} for _, n, why in skipped]
    for _, n, why in skipped:
        log(opts, f"  {n}: not applicable ({why})")
    results = pool.fit(prob, [FitTask(s, offsets0, start_vals, ref_cost) for s in todo])
    phases = [m.labels for m in prob.models]
    for s, r in zip(todo, results):
        if r.get("failed"):
            out.append({"key": s.key(), "failed": True, "bic": None, "error": r.get("error", "")})
            log(opts, f"  {s.key()}: fit failed {r.get('error', '')}")
            continue
        x = np.array(r["x"])
        st = prob.stats(s, x, phases)
        c = dict(r)
        c["spec"] = s
        c["stats"] = st
        c["bic"] = st["bic"]
        c["delta_bic"] = st["bic"] - base["bic"]
        c["values_raw"] = st["values"]
        c["ratio"] = max(d["ratio"] for ch in st["channels"] for d in ch.values())
        c["holdout_ratio"] = max(d["holdout_ratio"] for ch in st["channels"] for d in ch.values())
        c["explains"] = explains(st, opts) and not r.get("pruned")
        out.append(c)
        if r.get("pruned"):
            log(
                opts,
                f"  {s.key():34s} no improvement on its grid: not fitted further "
                f"[{r['nfev']} evals, {r['seconds']:.1f} s]",
            )
            continue
        vals = ", ".join(
            f"{p}={v:.4g}"
            for (n, sn), pv in st["values"].items()
            for p, v in pv.items()
            if CATALOGUE[n].param(p).fit
        )
        log(
            opts,
            f"  {s.key():34s} dBIC {c['delta_bic']:10.1f}  rms {c['ratio']:.3f}x "
            f"(held-out {c['holdout_ratio']:.3f}x) noise  {vals}  "
            f"[{r['nfev']} evals, {r['seconds']:.1f} s; "
            f"{time.perf_counter() - t_start:.0f} s]",
        )

    # a sensor delay is one candidate: keep its best sensor
    def single_delay(c):
        return c["key"].startswith("sensor_delay[") and "+" not in c["key"]

    best_delay = None
    for c in out:
        if single_delay(c) and c.get("bic") is not None:
            if best_delay is None or c["bic"] < best_delay["bic"]:
                best_delay = c
    if best_delay is not None:
        out = [c for c in out if not (single_delay(c) and c is not best_delay)]
    return out


def polish(prob, cand, base, opts, max_nfev: int | None = None):
    """Continue the least squares of a candidate from its solution (more evaluations)."""
    spec = cand["spec"]
    nf = len(free_params(spec))
    r = fit_spec(
        prob,
        spec,
        np.array(cand["x"][nf:]) * prob.off_scale,
        cand["values_raw"],
        max_nfev=max_nfev or 3 * opts.max_nfev,
    )
    if r.get("failed"):
        return None
    st = prob.stats(spec, np.array(r["x"]), [m.labels for m in prob.models])
    c = dict(r)
    c.update(
        spec=spec,
        stats=st,
        bic=st["bic"],
        delta_bic=st["bic"] - base["bic"],
        values_raw=st["values"],
        explains=explains(st, opts),
        ratio=max(d["ratio"] for ch in st["channels"] for d in ch.values()),
        holdout_ratio=max(d["holdout_ratio"] for ch in st["channels"] for d in ch.values()),
    )
    return c


def fine_polish(prob, cand, base, opts, num_err: dict):
    """The named effect refitted with a quarter of the fitting step, from its solution.

    Where the fitting step's numerical error is a sizeable part of the noise (rms at least
    ``opts.fine_polish`` noise floors on some channel), the fitted parameters absorb some of
    it: a 0.01 % frequency error of a ringing rig is worth 0.2 N on another run of it. The
    parameters reported, written and judged on the held-out run are the refitted ones (kept
    if they still explain the run). Returns the refitted candidate or None."""
    m0 = prob.models[0]
    worst = max((num_err.get(n, 0.0) / m0.sigma[n] for n in m0.names), default=0.0)
    if worst < opts.fine_polish:
        return None
    log(
        opts,
        f"  refitting {cand['key']} with a quarter step (numerical error "
        f"{worst:.2f}x noise at the fitting step)",
    )
    for m in prob.models:
        m.refine(HOLDOUT_REFINE)
        m.use_numerical_error(1.0 / HOLDOUT_REFINE)  # at the finer step: a quarter or less
    pol = polish(prob, cand, base, opts, max_nfev=opts.max_nfev)
    if pol is None or not pol["explains"]:
        return None
    pol["ci"] = pol.get("ci") or cand.get("ci")
    return pol
